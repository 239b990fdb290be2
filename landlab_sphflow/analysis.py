"""What a finished run says along its path: runout length and angle, the flow's thalweg,
and the profile of terrain, peak depth and peak speed along it with the energy line.

Runout (:func:`runout_metrics`): the horizontal distance from the uppermost source node
(highest initial elevation) to the farthest node whose deposit thickness exceeds a
threshold, the *runout point*; the runout angle is atan(drop / length), the drop being the
initial elevation difference between those two nodes (the Fahrboeschung of the deposit's
tip). Because a few particles strung out ahead of the body also leave a deposit, the
distance within which 95 % of the deposited volume lies is reported as well.

Path (:func:`flow_path`): the thalweg of the flow from the release's top to the runout
point, the path through the nodes the flow covered that keeps to where it ran deepest
(a least-cost path, see the function). Along it (:func:`path_profile`): distance s,
terrain, peak flow depth, peak speed and deposit at each node, and the energy line of the
travel angle alpha, tan(alpha) = drop / s at the runout point, measured along the path as
AvaFrame's ana3AIMEC measures it.
"""
import math

import numpy as np
import xarray as xr

DEPOSIT_THRESHOLD = 0.1
"""Deposit thickness (m) above which a node counts towards the runout length."""

GRAVITY = 9.81
OFF_FLOW_WEIGHT = 0.01
"""In :func:`flow_path`, the relative depth given to nodes the flow never covered: a step
there costs 1 / 0.01 = 100 times one through the deepest flow, so the path leaves the
footprint only to join two parts of it that do not touch."""


def runout_metrics(grid, elevation, source_mask, threshold=DEPOSIT_THRESHOLD):
    """Runout length, drop, angle and 95 % deposit distance of a finished run.

    Parameters
    ----------
    grid : RasterModelGrid
        With ``runout__deposit_thickness``.
    elevation : ndarray
        Initial ``topographic__elevation`` at nodes (before any deposit).
    source_mask : ndarray of bool
    threshold : float
        Deposit thickness (m) above which a node counts.

    Returns
    -------
    dict
        ``runout_length`` (m), ``drop`` (m), ``runout_angle`` (degrees), ``length_95``
        (m), ``top_node`` and ``far_node`` (the runout point, -1 without one); lengths are
        NaN without any deposit above the threshold.

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 6), xy_spacing=10.0)
    >>> z = 100.0 - grid.x_of_node
    >>> deposit = grid.add_zeros("runout__deposit_thickness", at="node")
    >>> deposit[[9, 10]] = 1.0
    >>> source = np.zeros(18, dtype=bool); source[7] = True
    >>> m = runout_metrics(grid, z, source)
    >>> m["runout_length"], m["drop"], round(m["runout_angle"], 1)
    (30.0, 30.0, 45.0)
    """
    deposit = np.asarray(grid.at_node["runout__deposit_thickness"])
    elevation = np.asarray(elevation)
    source_nodes = np.flatnonzero(source_mask)
    if source_nodes.size == 0:
        raise ValueError("source_mask selects no node: no runout without a source")
    top = int(source_nodes[np.argmax(elevation[source_nodes])])
    dist = np.hypot(grid.x_of_node - grid.x_of_node[top], grid.y_of_node - grid.y_of_node[top])
    reached = deposit > threshold
    result = {"top_node": top, "far_node": -1, "runout_length": math.nan, "drop": math.nan,
              "runout_angle": math.nan, "length_95": math.nan, "threshold": threshold}
    if not reached.any():
        return result
    far = int(np.argmax(np.where(reached, dist, -1.0)))
    length = float(dist[far])
    drop = float(elevation[top] - elevation[far])
    order = np.argsort(dist)
    volume = np.cumsum(deposit[order])
    k = int(np.searchsorted(volume, 0.95 * volume[-1]))
    result.update(
        far_node=far,
        runout_length=length,
        drop=drop,
        runout_angle=math.degrees(math.atan2(drop, length)),
        length_95=float(dist[order][min(k, order.size - 1)]),
    )
    return result


def flow_path(grid, start, end, depth="runout__peak_flow_depth"):
    """The flow's thalweg from node ``start`` to node ``end``: node ids along it.

    The least-cost path over the grid's open nodes (eight neighbours, closed nodes
    excluded) where a step of horizontal length L between nodes i and j costs
    L (w_i + w_j) / 2 with w = 1 / max(h / h_max, 0.01), h the ``depth`` field (the peak
    flow depth): the path keeps to the deepest part of the flow and leaves the area it
    covered only where it must (see :data:`OFF_FLOW_WEIGHT`). On a flow down a channel
    that is its axis; from the release's top to the runout point it is the track of the
    mass.

    Parameters
    ----------
    grid : RasterModelGrid
    start, end : int
        Node ids (e.g. ``top_node`` and ``far_node`` of :func:`runout_metrics`).
    depth : str or ndarray, optional
        Node field (or node array) the path follows.

    Returns
    -------
    ndarray of int
        Nodes from ``start`` to ``end``.

    Examples
    --------
    A flow from node 5 to node 9 of a 3 x 5 grid that swung north through row 2 (the
    straight line along row 1 is shorter, but the flow never went there):

    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 5))
    >>> h = np.zeros(15); h[[5, 11, 12, 13, 9]] = 1.0
    >>> flow_path(grid, 5, 9, h).tolist()
    [5, 11, 12, 13, 9]
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    h = np.asarray(grid.at_node[depth] if isinstance(depth, str) else depth, dtype=float)
    h = np.where(np.isfinite(h), h, 0.0)
    top = h.max()
    relative = h / top if top > 0 else np.zeros_like(h)
    weight = 1.0 / np.maximum(relative, OFF_FLOW_WEIGHT)
    usable = grid.status_at_node != grid.BC_NODE_IS_CLOSED
    for name, node in (("start", start), ("end", end)):
        if not (0 <= node < grid.number_of_nodes and usable[node]):
            raise ValueError(f"{name} must be a node that is not closed, got {node}")
    rows, cols = grid.shape
    ids = np.arange(grid.number_of_nodes).reshape(rows, cols)
    heads, tails, costs = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = ids[:rows - dr, c0:c1].ravel()
        b = ids[dr:, c0 + dc:c1 + dc].ravel()
        keep = usable[a] & usable[b]
        a, b = a[keep], b[keep]
        length = math.hypot(dr * grid.dy, dc * grid.dx)
        heads.append(a)
        tails.append(b)
        costs.append(0.5 * length * (weight[a] + weight[b]))
    heads, tails, costs = map(np.concatenate, (heads, tails, costs))
    graph = coo_matrix((costs, (heads, tails)), shape=(ids.size, ids.size)).tocsr()
    distance, previous = dijkstra(graph, directed=False, indices=start,
                                  return_predecessors=True)
    if not np.isfinite(distance[end]):
        raise ValueError(f"no path over open nodes from node {start} to node {end}")
    path = [end]
    while path[-1] != start:
        path.append(int(previous[path[-1]]))
    return np.array(path[::-1], dtype=int)


def path_profile(grid, elevation, source_mask, threshold=DEPOSIT_THRESHOLD):
    """The profile of a finished run along its thalweg, from the release's top to the
    runout point.

    Parameters
    ----------
    grid : RasterModelGrid
        With the run's output fields.
    elevation : ndarray
        Initial ``topographic__elevation`` at nodes (before any deposit).
    source_mask : ndarray of bool
    threshold : float
        Deposit thickness (m) that defines the runout point (see :func:`runout_metrics`).

    Returns
    -------
    xarray.Dataset
        On dim ``point`` (the nodes of :func:`flow_path`): ``node``, ``x``, ``y``, ``s``
        (horizontal distance along the path, m), ``elevation`` (initial terrain),
        ``peak_flow_depth``, ``peak_velocity``, ``deposit_thickness``,
        ``energy_line`` (z_top - s tan(alpha)) and ``velocity_head`` (terrain plus
        v_peak**2 / 2g, the height the peak speed could climb; peaks of different times,
        so an upper envelope). Attributes: ``travel_angle`` (alpha, degrees, along the
        path), ``runout_angle`` (over the straight line, :func:`runout_metrics`),
        ``path_length``, ``drop``, the runout point ``runout_x``, ``runout_y`` and the
        top ``top_x``, ``top_y``.

    Raises
    ------
    ValueError
        If no deposit exceeds ``threshold`` (no runout point).

    Examples
    --------
    >>> import numpy as np
    >>> from landlab import RasterModelGrid
    >>> grid = RasterModelGrid((3, 6), xy_spacing=10.0)
    >>> z = 100.0 - grid.x_of_node
    >>> for name in ("runout__peak_flow_depth", "runout__peak_velocity"):
    ...     _ = grid.add_field(name, np.where(grid.y_of_node == 10.0, 1.0, 0.0), at="node")
    >>> deposit = grid.add_zeros("runout__deposit_thickness", at="node")
    >>> deposit[[9, 10]] = 1.0
    >>> source = np.zeros(18, dtype=bool); source[7] = True
    >>> profile = path_profile(grid, z, source)
    >>> profile["node"].values.tolist(), profile["s"].values.tolist()
    ([7, 8, 9, 10], [0.0, 10.0, 20.0, 30.0])
    >>> profile.attrs["travel_angle"], profile["energy_line"].values.tolist()
    (45.0, [90.0, 80.0, 70.0, 60.0])
    """
    metrics = runout_metrics(grid, elevation, source_mask, threshold=threshold)
    if metrics["far_node"] < 0:
        raise ValueError(f"no deposit thicker than {threshold} m: the run has no runout "
                         "point to draw a path to")
    at = grid.at_node
    nodes = flow_path(grid, metrics["top_node"], metrics["far_node"])
    x, y = grid.x_of_node[nodes], grid.y_of_node[nodes]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    z = np.asarray(elevation, dtype=float)[nodes]
    drop = float(z[0] - z[-1])
    tan_alpha = drop / s[-1] if s[-1] > 0 else math.nan
    speed = np.asarray(at["runout__peak_velocity"], dtype=float)[nodes]

    def var(values, units, long_name):
        return ("point", np.asarray(values, dtype=float), {"units": units,
                                                           "long_name": long_name})

    ds = xr.Dataset(
        {
            "node": ("point", nodes, {"long_name": "node id on the grid"}),
            "x": var(x, "m", "x of the node"),
            "y": var(y, "m", "y of the node"),
            "s": var(s, "m", "horizontal distance along the path from the release's top"),
            "elevation": var(z, "m", "initial terrain elevation"),
            "peak_flow_depth": var(at["runout__peak_flow_depth"][nodes], "m",
                                   "largest flow depth during the event"),
            "peak_velocity": var(speed, "m/s", "largest speed during the event"),
            "deposit_thickness": var(at["runout__deposit_thickness"][nodes], "m",
                                     "deposit thickness"),
            "energy_line": var(z[0] - s * tan_alpha, "m",
                               "energy line of the travel angle: z_top - s tan(alpha)"),
            "velocity_head": var(z + speed**2 / (2.0 * GRAVITY), "m",
                                 "terrain plus peak speed squared over 2 g"),
        },
        coords={"point": np.arange(nodes.size)},
        attrs={
            "travel_angle": math.degrees(math.atan(tan_alpha)),
            "runout_angle": metrics["runout_angle"],
            "runout_length": metrics["runout_length"],
            "path_length": float(s[-1]),
            "drop": drop,
            "deposit_threshold": threshold,
            "top_x": float(x[0]), "top_y": float(y[0]),
            "runout_x": float(x[-1]), "runout_y": float(y[-1]),
        },
    )
    return ds


def run_summary(sph, metrics, wall_time):
    """The numbers of a finished run: ``metrics`` (:func:`runout_metrics`), the run's
    attributes (:func:`~landlab_sphflow.results.run_attrs`: rheology, volumes, steps), the
    wall time (s), the largest peak speed at any node and the balance as text."""
    from .results import run_attrs

    return {
        **metrics,
        **run_attrs(sph),
        "wall_time": wall_time,
        "peak_velocity_max": float(np.nanmax(sph.grid.at_node["runout__peak_velocity"])),
        "volume_balance": str(sph.volume_balance),
    }
