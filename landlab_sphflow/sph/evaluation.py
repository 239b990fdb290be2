"""Rate evaluation: everything the model's equations give at the current positions.

Mirror ghosts at walls, the pair search with the SPH depth (form after eq. 50), the terrain
terms (normal gravity, slope gravity, the pore-pressure cap) and the pair forces (pressure,
artificial viscosity; forms after eq. 50, :mod:`.forces`) with the shapes of the columns
that may split (:mod:`.deformation`), then the Bingham in-plane stress (eq. 22) over the step
(:mod:`.viscous`). :func:`evaluate_rates` runs them in order; the integrator calls it once
a step.
"""

import numpy as np
from numba import njit, prange

from ..layout import RHO, RHO_W, SELF_DEPTH, G, PairLists
from ..particles import (
    AX,
    AY,
    CCS,
    CELL,
    CH,
    CPF,
    CS,
    CVOL,
    CVX,
    CVY,
    CX,
    CY,
    ELL,
    GN,
    HWREL,
    P1,
    PF,
    REMOVED,
    VOL,
    VX,
    VY,
    ZS,
    ZX,
    ZY,
    H,
    X,
    Y,
)
from ..rheology import FRICTIONAL
from ..terrain import sample_terrain
from .boundaries import make_ghosts, sync_ghosts
from .depth import depth_and_partners, relist_outgrown, reverse_depth
from .forces import pair_forces
from .kernels import SUPPORT, kernel_w
from .neighbours import (
    bin_particles,
    copy_rows_by_cell,
    count_length_changes,
    partner_capacity,
    reverse_partners,
)
from .rates import (
    normal_gravity,
    pore_pressure_limit,
    pressure_coefficient,
    slope_gravity,
    wave_speed,
)
from .simd import (
    PAIR_ERROR_MODEL,
    PAIR_FASTMATH,
)
from .viscous import stress_update

# fields the pair loops read from the cell-ordered copy, and their rows there
POSITION_ROWS = np.array([X, Y, VOL, ELL])
POSITION_ROWS_BY_CELL = np.array([CX, CY, CVOL, CELL])
FLOW_ROWS = np.array([VX, VY, CS, PF, H])
FLOW_ROWS_BY_CELL = np.array([CVX, CVY, CCS, CPF, CH])
GHOST_FLOW_ROWS = np.array([H, PF, CS])
"""Rows a ghost copies from its source once the depths and terrain terms are known."""


@njit(cache=True, inline="always")
def terrain_terms(fields, i, surfaces, geometry, physics, rheo_kind):
    """Particle i's g_n, pressure coefficient, wave speed and slope gravity.

    With the frictional rheology its basal pore pressure is also capped at liquefaction of
    its current column (it needs the new g_n and depth).
    """
    z, zx, zy, zxx, zxy, zyy = sample_terrain(surfaces, geometry, fields[X, i], fields[Y, i])
    fields[ZS, i] = z
    fields[ZX, i] = zx
    fields[ZY, i] = zy
    c2, g_n = normal_gravity(physics[G], zx, zy, zxx, zxy, zyy, fields[VX, i], fields[VY, i])
    fields[GN, i] = g_n
    # the pressure takes the normal gravity of the plane tangent to the surface: the
    # curvature term of g_n acts on the basal friction, but in the pressure gradient its
    # cell-to-cell changes (the DEM's third derivative) would push the flow
    g_plane = c2 * physics[G]
    fields[PF, i] = pressure_coefficient(c2, g_plane)
    fields[CS, i] = wave_speed(c2, g_plane, fields[H, i])
    fields[AX, i], fields[AY, i] = slope_gravity(g_n, zx, zy)
    if rheo_kind == FRICTIONAL:
        fields[P1, i] = pore_pressure_limit(fields[P1, i], g_n, fields[H, i], physics[RHO],
                                            physics[RHO_W], fields[HWREL, i])


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def reverse_depth_and_terrain(fields, status, n, reverse_start, reverse, surfaces, geometry,
                              physics, rheo_kind, self_depth):
    """Per real particle: the reverse partners' share of its depth and the self-contribution
    correction (``self_depth`` times V_I W(0, l_I)), which complete it, then the terrain
    terms that need it (one pass: one parallel region, the particle's fields read once)."""
    for i in prange(n):
        if status[i] == REMOVED:
            continue
        fields[H, i] += reverse_depth(i, fields[X], fields[Y], fields[VOL], fields[ELL],
                                      reverse_start, reverse)
        fields[H, i] -= self_depth * fields[VOL, i] * kernel_w(0.0, fields[ELL, i])
        terrain_terms(fields, i, surfaces, geometry, physics, rheo_kind)


@njit(cache=True)
def find_pairs_and_depth(particles, n, n_total, lists):
    """Bin the particles, copy their positions in cell order, sum the depths over the own
    supports and list every particle's one-sided partners, then turn them round (the
    reverse partners' share of the depth is added by :func:`reverse_depth_and_terrain`).

    Cells are one support of the smallest real smoothing length tall and a quarter of it
    wide (``neighbours.COLUMNS_PER_CELL_HEIGHT``); the one-sided lists that outgrow the
    room laid out for them are listed again in new room
    (:func:`~landlab_sphflow.sph.depth.relist_outgrown`). Returns ``(cells, lists)``:
    ``cells = (cell_start, grid)`` of the binning, and the
    :class:`~landlab_sphflow.layout.PairLists` (with new larger arrays when the lists
    outgrew them; rare). The binning's cell index, at most four cells a particle, is the
    only array a step allocates every time.
    """
    fields, status, by_cell = particles.fields, particles.status, particles.by_cell
    ell_min = np.inf
    for i in range(n):
        if status[i] != REMOVED:
            ell_min = min(ell_min, fields[ELL, i])
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n_total, SUPPORT * ell_min,
                                     particles.cell_of, particles.order)
    copy_rows_by_cell(fields, particles.order, cell_start[-1], by_cell, POSITION_ROWS,
                      POSITION_ROWS_BY_CELL)
    count_length_changes(by_cell, cell_start[-1])
    slots = partner_capacity(lists.count, lists.start, n, n_total, particles.ghost_source)
    partners = lists.partners
    if slots > len(partners):
        partners = np.empty(slots + slots // 4, dtype=np.int32)
    lists = PairLists(lists.count, lists.start, partners, lists.reverse_start, lists.reverse)
    # cell_of, free once the particles are binned, takes each list's one-sided count
    overflow = depth_and_partners(particles, n, n_total, (cell_start, grid), lists)
    if overflow > 0:
        partners = relist_outgrown(n_total, fields, by_cell, particles.order, cell_start,
                                   grid, slots, lists.start, lists.count, partners)
    reverse = reverse_partners(n, n_total, lists.start, lists.count, partners,
                               lists.reverse_start, lists.reverse, particles.cell_of)
    return (cell_start, grid), PairLists(lists.count, lists.start, partners,
                                         lists.reverse_start, reverse)


@njit(cache=True)
def evaluate_rates(particles, n, lists, terrain, parameters, stress_dt):
    """All rates at the current positions (accelerations, depths, signal speeds), the
    change of the shapes of the columns that may split over the step ``stress_dt`` just
    drifted (:func:`~landlab_sphflow.sph.forces.pair_forces`), then the in-plane stress's
    change of the velocities over it.

    The arguments are the named structures of :mod:`~landlab_sphflow.layout`.
    ``parameters.stress`` is the rheology's parameters if it has an in-plane stress (Bingham
    with eq. 22), else None: numba then compiles no stress pass at all (branches on None
    are pruned at compile time), which keeps the first compilation of a frictional run
    short. The stress acts through :func:`~landlab_sphflow.sph.viscous.stress_update`
    (none at ``stress_dt = 0``, the set-up). Returns the
    :class:`~landlab_sphflow.layout.PairLists` (see :func:`find_pairs_and_depth`).
    """
    fields, status = particles.fields, particles.status
    source, mirror = particles.ghost_source, particles.ghost_mirror
    physics = parameters.physics
    ell_max = 0.0
    for i in range(n):
        if status[i] != REMOVED:
            ell_max = max(ell_max, fields[ELL, i])
    if ell_max == 0.0:
        return lists
    n_ghosts = make_ghosts(fields, status, n, terrain.kind, terrain.wall_distance,
                           terrain.geometry, 2.0 * ell_max, source, mirror)
    n_total = n + n_ghosts
    cells, lists = find_pairs_and_depth(particles, n, n_total, lists)
    cell_start, grid = cells
    reverse_depth_and_terrain(fields, status, n, lists.reverse_start, lists.reverse,
                              terrain.surfaces, terrain.geometry, physics,
                              parameters.rheo_kind, parameters.law[SELF_DEPTH])
    sync_ghosts(fields, n, n_total, source, mirror, GHOST_FLOW_ROWS)
    copy_rows_by_cell(fields, particles.order, cell_start[-1], particles.by_cell, FLOW_ROWS,
                      FLOW_ROWS_BY_CELL)
    pair_forces(fields, particles.by_cell, status, n, cells,
                (lists.reverse_start, lists.reverse), (parameters.law, stress_dt))
    stress_update(particles, n, n_total, cells, lists, parameters.stress, physics[RHO],
                  stress_dt)
    return lists
