"""The pair search against brute force: one-sided and reverse lists exact, depths equal to
the full sum (own support over the cells, plus the reverse lists)."""
import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_sphflow import Frictional, SPHRunout
from landlab_sphflow.layout import SELF_DEPTH
from landlab_sphflow.particles import (
    CCHANGES,
    CELL,
    ELL,
    N_CELL_ROWS,
    REMOVED,
    VOL,
    H,
    ParticleState,
    X,
    Y,
)
from landlab_sphflow.sph.boundaries import make_ghosts
from landlab_sphflow.sph.depth import reverse_depth
from landlab_sphflow.sph.evaluation import evaluate_rates, find_pairs_and_depth
from landlab_sphflow.sph.kernels import SUPPORT, kernel_w
from landlab_sphflow.sph.neighbours import (
    MAX_CELLS_PER_PARTICLE,
    bin_particles,
    count_length_changes,
    shares_smoothing_length,
)

from .helpers import run_kinds


def brute_force(x, y, ell, volume):
    """All pairs: each particle's one-sided partners (within its support, beyond theirs),
    its reverse partners (within theirs only), and the SPH depths."""
    r = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    reach = SUPPORT * ell
    own = r < reach[:, None]  # own[i, j]: j within the support of i
    one_sided = [set(np.flatnonzero(own[i] & ~own[:, i])) for i in range(len(x))]
    reverse = [set(np.flatnonzero(own[:, i] & ~own[i])) for i in range(len(x))]
    w = np.array([[0.5 * (kernel_w(r[i, j], ell[i]) + kernel_w(r[i, j], ell[j]))
                   for j in range(len(x))] for i in range(len(x))])
    return one_sided, reverse, w @ volume


def check_lists(s, i, one_sided, reverse):
    """Particle i's one-sided and reverse lists hold exactly the given partners, once each."""
    first = s.pair_start[i]
    listed = list(s.partners[first:first + s.pair_count[i]])
    turned = list(s.reverse[s.reverse_start[i]:s.reverse_start[i + 1]])
    assert len(listed) == len(set(listed)), f"particle {i}: a one-sided partner listed twice"
    assert len(turned) == len(set(turned)), f"particle {i}: a reverse partner listed twice"
    assert set(listed) == one_sided, f"particle {i}: one-sided partners differ"
    assert set(turned) == reverse, f"particle {i}: reverse partners differ"


def test_length_changes_tell_which_runs_share_a_smoothing_length():
    ell = np.array([1.0, 1.0, 2.0, 2.0, 2.0, 1.0, 1.0])
    by_cell = np.zeros((N_CELL_ROWS, len(ell)))
    by_cell[CELL] = ell
    count_length_changes(by_cell, len(ell))
    assert list(by_cell[CCHANGES]) == [0, 0, 1, 1, 1, 2, 2]
    cell, changes = by_cell[CELL], by_cell[CCHANGES]
    for a, b, ell_i, expected in [(0, 2, 1.0, True), (1, 3, 1.0, False), (2, 5, 2.0, True),
                                  (2, 5, 1.0, False), (4, 6, 2.0, False), (5, 7, 1.0, True),
                                  (3, 3, 5.0, True)]:  # an empty run shares any length
        assert shares_smoothing_length(cell, changes, a, b, ell_i) == expected, (a, b, ell_i)
        assert expected == bool(np.all(ell[a:b] == ell_i))


@pytest.mark.parametrize("seed", [0, 1])
def test_one_sided_and_reverse_lists_and_depths_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 400
    x = rng.uniform(0.0, 40.0, n)
    y = rng.uniform(0.0, 25.0, n)
    volume = rng.uniform(0.5, 1.5, n)
    ell = np.full(n, 1.0)
    wide = rng.random(n) < 0.15
    ell[wide] = rng.uniform(1.0, 6.0, wide.sum())  # thin-sheet particles: wide supports
    s = ParticleState(x, y, volume, ell)
    s.partners = s.partners[:10]  # too few slots: the lists must grow
    (cell_start, grid), s.pair_lists = find_pairs_and_depth(s.arrays, n, n, s.pair_lists)
    shared, other = run_kinds(s, grid, cell_start, n)
    assert shared > 0 and other > 0, "one of the two depth loops went untested"
    assert len(s.partners) > 10, "the one-sided lists did not grow"
    assert s.reverse_start[n] > 0, "no one-sided pair: the reverse lists went untested"
    for i in range(n):  # the reverse partners' share, as the engine's next pass adds it
        s.fields[H, i] += reverse_depth(i, s.fields[X], s.fields[Y], s.fields[VOL],
                                        s.fields[ELL], s.reverse_start, s.reverse)
    one_sided, reverse, depth = brute_force(x, y, ell, volume)
    for i in range(n):
        check_lists(s, i, one_sided[i], reverse[i])
    np.testing.assert_allclose(s.fields[H, :n], depth, rtol=1e-12)
    assert np.all(s.fields[[X, Y, VOL, ELL], :n] == np.array([x, y, volume, ell]))


def test_cells_coarsen_when_a_few_particles_span_a_large_box():
    x = np.array([0.0, 1.0e6, 5.0e5])
    y = np.array([0.0, 1.0e6, 2.0])
    status = np.zeros(3, np.int8)
    cell_of = np.zeros(3, np.int32)
    order = np.zeros(3, np.int32)
    grid, cell_start = bin_particles(x, y, status, 3, 1.0, cell_of, order)
    assert grid[3] * grid[4] <= MAX_CELLS_PER_PARTICLE * 3 + 1
    assert len(cell_start) == grid[3] * grid[4] + 1
    assert sorted(order) == [0, 1, 2] and cell_start[-1] == 3
    for i in range(3):  # each particle sits in the cell that lists it
        col = int((x[i] - grid[0]) / grid[5])
        row = int((y[i] - grid[1]) / grid[2])
        assert cell_of[i] == row * grid[3] + col


def test_partner_lists_with_mirror_ghosts_match_brute_force():
    """In a walled box the lists also hold the mirror ghosts: checked over all columns."""
    grid = RasterModelGrid((12, 12), xy_spacing=2.0)
    grid.add_field("topographic__elevation", 0.3 * (22.0 - grid.x_of_node), at="node")
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    rows, cols = np.divmod(np.arange(grid.number_of_nodes), grid.shape[1])
    mask = (rows >= 1) & (rows < 5) & (cols >= 1) & (cols < 6)  # in a corner of the box
    sph = SPHRunout(grid, source_mask=mask, source_thickness=1.0, particle_spacing=1.0,
                    rheology=Frictional(tan_phi=0.3), max_duration=5.0)
    sim = sph._sim
    sim.run(2.0)  # moved and thinned: unequal smoothing lengths
    s, t = sim.state, sim.terrain
    f, n = s.fields, s.n
    reach = 2.0 * f[ELL, :n].max()
    n_total = n + make_ghosts(f, s.status, n, t.kind, t.wall_distance, t.geometry, reach,
                              s.ghost_source, s.ghost_mirror)  # the same ghosts again
    assert n_total > n, "no ghost: the case does not test them"
    # the lists at these smoothing lengths (a step updates them after its rates)
    s.pair_lists = evaluate_rates(s.arrays, n, s.pair_lists, t.arrays, sim.parameters, 0.0)
    assert (s.reverse[:s.reverse_start[n]] >= n).any(), "no ghost in a reverse list"
    live = s.status[:n_total] != REMOVED
    x, y, ell, vol = f[X, :n_total], f[Y, :n_total], f[ELL, :n_total], f[VOL, :n_total]
    one_sided, reverse, depth = brute_force(x[live], y[live], ell[live], vol[live])
    columns = np.flatnonzero(live)
    for k, i in enumerate(columns[columns < n]):
        check_lists(s, i, set(columns[list(one_sided[k])]), set(columns[list(reverse[k])]))
    real = columns < n
    # the engine's depth leaves out a fraction of each particle's own kernel weight
    own_weight = np.array([kernel_w(0.0, value) for value in ell[live][real]])
    depth = depth[real] - sim.law[SELF_DEPTH] * vol[live][real] * own_weight
    np.testing.assert_allclose(f[H, columns[real]], depth, rtol=1e-12)


@pytest.mark.parametrize("refinement", [1, 2, 4, 8])
def test_a_seeded_layer_has_its_thickness_at_every_spacing(refinement):
    """Spacings below the default take a larger smoothing ratio (more neighbours, see
    ``sph.kernels.smoothing_ratio``) and the self-contribution correction of that ratio:
    away from the source's edge the SPH depth of a uniform layer is its thickness."""
    from landlab_sphflow.sph.kernels import smoothing_ratio

    grid = RasterModelGrid((24, 24), xy_spacing=1.0)
    grid.add_field("topographic__elevation", np.zeros(grid.number_of_nodes), at="node")
    spacing = 1.0 / refinement
    sph = SPHRunout(grid, source_mask=grid.status_at_node == grid.BC_NODE_IS_CORE,
                    source_thickness=2.0, particle_spacing=spacing,
                    rheology=Frictional(tan_phi=0.3))
    s = sph._sim.state
    f, n = s.fields, s.n
    centre = np.hypot(f[X, :n] - 11.5, f[Y, :n] - 11.5) < 4.0
    assert centre.sum() > 20
    np.testing.assert_allclose(f[H, :n][centre], 2.0, rtol=1e-3)
    np.testing.assert_allclose(f[ELL, :n][centre], smoothing_ratio(spacing, 1.0) * spacing,
                               rtol=1e-3)
