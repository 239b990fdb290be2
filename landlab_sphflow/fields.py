"""The grid fields of :class:`~landlab_sphflow.SPHRunout`: the catalogue Landlab's ``_info``
is built from, and the writing of the outputs over the nodes the flow has reached."""

OUTPUTS = {
    "runout__flow_depth": ("m", "Vertical thickness of the flowing mass now"),
    "runout__flow_speed": (
        "m/s", "Depth-averaged speed of the flowing mass now, along the terrain surface"),
    "runout__peak_flow_depth": ("m", "Largest flow depth reached during the event"),
    "runout__peak_velocity": (
        "m/s",
        "Largest depth-averaged speed along the terrain surface while the node was reached",
    ),
    "runout__peak_momentum_flux": (
        "m**3/s**2",
        "Largest vertical flow depth times the squared speed along the surface while the node "
        "was reached",
    ),
    "runout__arrival_time": (
        "s",
        "Time the flow depth first exceeded the depth threshold (NaN where never reached)",
    ),
    "runout__deposit_thickness": (
        "m",
        "Vertical thickness of the mass at rest (of all the mass once the event has ended)",
    ),
    "runout__erosion_depth": ("m", "Vertical depth of bed material entrained by the flow"),
}

OPTIONAL_INPUTS = {
    "soil__depth": ("inout", "m", "Depth of soil or weathered bedrock"),
    "soil__thickness": ("inout", "m", "soil depth to restrictive layer"),
    "soil__mean_relative_wetness": (
        "in",
        "None",
        "Indicator of soil wetness; relative depth perched water table within the soil layer",
    ),
    "water_table__elevation": ("in", "m", "elevation of water table"),
    "aquifer_base__elevation": ("in", "m", "elevation of impervious layer"),
}
"""Landlab fields read on request (docs and units as Landlab's own components have them)."""


def component_info():
    """The component's ``_info``: topography, the optional inputs, the outputs (all nodes)."""
    def entry(intent, optional, units, doc):
        return {"dtype": float, "intent": intent, "optional": optional, "units": units,
                "mapping": "node", "doc": doc}

    return {
        "topographic__elevation": entry("inout", False, "m", "Land surface topographic elevation"),
        **{name: entry(intent, True, units, doc)
           for name, (intent, units, doc) in OPTIONAL_INPUTS.items()},
        **{name: entry("out", False, units, doc) for name, (units, doc) in OUTPUTS.items()},
    }


def write_outputs(grid, sim, finished, whole=False):
    """Write the output fields of ``sim`` over the window of nodes the flow has reached.

    The nodes outside it hold the values written at set-up (``whole``: every node), so a
    run on a large DEM does not rewrite the whole raster after every call. ``finished``:
    the event has ended, all the mass counts as deposit.
    """
    rows, cols, depth, speed, deposit = sim.node_fields(finished=finished, whole=whole)

    def window(values):
        return values.reshape(grid.shape)[rows, cols]

    at = grid.at_node
    window(at["runout__flow_depth"])[:] = depth
    window(at["runout__flow_speed"])[:] = speed
    window(at["runout__deposit_thickness"])[:] = deposit
    window(at["runout__peak_flow_depth"])[:] = window(sim.peak_depth)
    window(at["runout__peak_velocity"])[:] = window(sim.peak_speed)
    window(at["runout__peak_momentum_flux"])[:] = window(sim.peak_flux)
    window(at["runout__arrival_time"])[:] = window(sim.arrival)
    window(at["runout__erosion_depth"])[:] = window(sim.eroded_volume) / (grid.dx * grid.dy)
