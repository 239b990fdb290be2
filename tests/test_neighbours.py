"""The pair search against brute force: every pair found once, depths equal to the full sum."""
import numpy as np
import pytest

from landlab_sphflow.particles import ELL, H, VOL, X, Y, ParticleState
from landlab_sphflow.sph.integrator import find_pairs_and_depth
from landlab_sphflow.sph.kernels import SUPPORT, kernel_w
from landlab_sphflow.sph.neighbours import MAX_CELLS_PER_PARTICLE, bin_particles, partner_index


def brute_force(x, y, ell, volume):
    """Partners (either support covers the other) and SPH depths, all pairs."""
    n = len(x)
    r = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    reach = SUPPORT * np.maximum(ell[:, None], ell[None, :])
    partners = [set(np.flatnonzero((r[i] < reach[i]) & (np.arange(n) != i))) for i in range(n)]
    w = np.array([[0.5 * (kernel_w(r[i, j], ell[i]) + kernel_w(r[i, j], ell[j]))
                   for j in range(n)] for i in range(n)])
    return partners, w @ volume


@pytest.mark.parametrize("seed", [0, 1])
def test_partner_lists_hold_every_pair_once_and_depths_match(seed):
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
    s.partners, s.reverse = find_pairs_and_depth(
        s.fields, s.status, n, n, s.cell_of, s.order, s.ghost_source, s.pair_count,
        s.pair_start, s.partners, s.reverse_start, s.reverse)
    assert len(s.partners) > 10, "the partner lists did not grow"
    assert s.reverse_start[n] > 0, "no one-sided pair: the reverse lists went untested"
    expected, depth = brute_force(x, y, ell, volume)
    for i in range(n):
        first = s.pair_start[i]
        own = [partner_index(e) for e in s.partners[first:first + s.pair_count[i]]]
        reverse = list(s.reverse[s.reverse_start[i]:s.reverse_start[i + 1]])
        found = own + reverse
        assert len(found) == len(set(found)), f"particle {i}: a partner listed twice"
        assert set(found) == expected[i], f"particle {i}: partners differ from brute force"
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
        col = int((x[i] - grid[0]) / grid[2])
        row = int((y[i] - grid[1]) / grid[2])
        assert cell_of[i] == row * grid[3] + col
