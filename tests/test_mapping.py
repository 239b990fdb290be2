"""Particles to nodes (sph/mapping.py): the parallel kernel scatter against a plain one."""
import math

import numba
import numpy as np
import pytest

from landlab_sphflow.particles import N_FIELDS, REMOVED, VOL, VX, VY, ZX, ZY, H, X, Y
from landlab_sphflow.sph import kernel_scatter, mapping
from landlab_sphflow.sph.kernels import kernel_w
from landlab_sphflow.terrain import WALL, Terrain

SHAPE = (37, 29)
DX = DY = 2.0


def quadratic_spline(d):
    """The three weights of the quadratic B-spline for an offset d in [-1/2, 1/2] from
    the nearest node."""
    return 0.5 * (0.5 - d) ** 2, 0.75 - d * d, 0.5 * (0.5 + d) ** 2


def reference_scatter(fields, status, kind, geometry):
    """Node by node, particle by particle: quadratic B-splines over the nine nodes around
    their own for particles within a cell (nodes clamped off the perimeter), the
    kernel over the whole square footprint for wider ones, weights renormalised over the
    nodes that are not walls (the same rules, written plainly)."""
    n_rows, n_cols = kind.shape
    volume = np.zeros(kind.size)
    momentum = np.zeros(kind.size)
    x0, y0 = geometry[mapping.X0], geometry[mapping.Y0]
    wide = []
    for i in range(fields.shape[1]):
        if status[i] == REMOVED:
            continue
        speed = mapping.surface_speed(fields[VX, i], fields[VY, i], fields[ZX, i],
                                      fields[ZY, i])
        if fields[VOL, i] > fields[H, i] * DX * DY:
            wide.append((i, speed))
            continue
        corners = []
        fx, fy = (fields[X, i] - x0) / DX, (fields[Y, i] - y0) / DY
        col, row = int(math.floor(fx + 0.5)), int(math.floor(fy + 0.5))
        dx, dy = fx - col, fy - row
        col, row = min(max(col, 1), n_cols - 2), min(max(row, 1), n_rows - 2)
        for a, wy in enumerate(quadratic_spline(dy)):
            for b, wx in enumerate(quadratic_spline(dx)):
                corners.append((row - 1 + a, col - 1 + b, wy * wx))
        corners = [(r, c, w if kind[r, c] != WALL else 0.0) for r, c, w in corners]
        total = sum(w for _, _, w in corners)
        for r, c, w in corners:
            volume[r * n_cols + c] += fields[VOL, i] * w / total
            momentum[r * n_cols + c] += fields[VOL, i] * w / total * speed
    for i, speed in wide:
        row_lo, row_hi, col_lo, col_hi, ell = kernel_scatter.footprint(fields, i, geometry)
        weights = {}
        for r in range(row_lo, row_hi + 1):
            for c in range(col_lo, col_hi + 1):
                if 0 <= r < n_rows and 0 <= c < n_cols and kind[r, c] != WALL:
                    dist = math.hypot(x0 + c * DX - fields[X, i], y0 + r * DY - fields[Y, i])
                    weights[r * n_cols + c] = kernel_w(dist, ell)
        total = sum(weights.values())
        assert total > 0.0
        for node, w in weights.items():
            volume[node] += fields[VOL, i] * w / total
            momentum[node] += fields[VOL, i] * w / total * speed
    return volume, momentum


def random_case(seed, n=300):
    """A walled grid with an inner wall block and random particles on its active cells, a
    third of them wider than a cell (up to past the footprint cap), some removed."""
    rng = np.random.default_rng(seed)
    kind = np.zeros(SHAPE, dtype=np.int8)
    kind[0, :] = kind[-1, :] = kind[:, 0] = kind[:, -1] = WALL
    kind[10:14, 8:20] = WALL
    geometry = np.zeros(16)
    geometry[mapping.X0], geometry[mapping.Y0] = 0.0, 0.0
    geometry[mapping.DX], geometry[mapping.DY] = DX, DY
    fields = np.zeros((N_FIELDS, n))
    active = np.argwhere(kind == 0)
    cells = active[rng.integers(len(active), size=n)]
    fields[X] = (cells[:, 1] + rng.random(n) * 0.999) * DX
    fields[Y] = (cells[:, 0] + rng.random(n) * 0.999) * DY
    fields[H] = rng.uniform(0.01, 1.0, n)
    spread = rng.choice([0.5, 2.0, 30.0, 400.0], size=n, p=[0.5, 0.2, 0.2, 0.1])
    fields[VOL] = fields[H] * DX * DY * spread
    fields[VX], fields[VY] = rng.normal(0.0, 3.0, (2, n))
    fields[ZX], fields[ZY] = rng.normal(0.0, 0.3, (2, n))
    status = np.zeros(n, dtype=np.int8)
    status[rng.random(n) < 0.1] = REMOVED
    return fields, status, kind, geometry


def mapped(fields, status, kind, geometry):
    volume = np.zeros(kind.size)
    momentum = np.zeros(kind.size)
    terrain = Terrain(np.zeros(kind.shape), kind, geometry[mapping.X0], geometry[mapping.Y0],
                      geometry[mapping.DX], geometry[mapping.DY])
    mapping.map_volume(fields, status, fields.shape[1], terrain.arrays, volume, momentum)
    return volume, momentum


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_scatter_matches_a_plain_one_and_conserves_volume(seed):
    """Random particles near edges and walls: the mapped volume and momentum equal a plain
    scatter's to rounding, walls get nothing, and the volume sums to the particles'."""
    fields, status, kind, geometry = random_case(seed)
    volume, momentum = mapped(fields, status, kind, geometry)
    expected_volume, expected_momentum = reference_scatter(fields, status, kind, geometry)
    assert (volume[kind.ravel() == WALL] == 0.0).all()
    np.testing.assert_allclose(volume, expected_volume, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(momentum, expected_momentum, rtol=1e-12, atol=1e-13)
    live = status != REMOVED
    assert volume.sum() == pytest.approx(fields[VOL, live].sum(), rel=1e-13)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_kernel_scatter_is_the_same_on_one_and_two_threads():
    """The bands of node rows sum each node's particles in index order: bit for bit the
    same sums whatever the threads (3,000 particles, most of them wide)."""
    case = random_case(7, n=3000)
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = mapped(*case)
        numba.set_num_threads(2)
        two = mapped(*case)
    finally:
        numba.set_num_threads(previous)
    assert np.array_equal(one[0], two[0]) and np.array_equal(one[1], two[1])


@pytest.mark.parametrize("spacing", [1.2, 2.0, 3.0])
def test_a_uniform_sheet_of_wide_particles_maps_uniform(spacing):
    """A square lattice of equal particles wider than a cell (a uniform sheet 0.1 m deep)
    maps to a depth within 2 % (standard deviation) and 6 % (range) of the sheet's over its
    interior, at spacings of 1.2 to 3 cells: the mapping kernel smooths the lattice out
    (``benchmarks/map_ripple.py`` prints the figures: 0.9-1.5 % and 3.2-5.1 %)."""
    depth, per_side = 0.1, 20
    a, b = np.meshgrid(np.arange(per_side), np.arange(per_side))
    x = (12.3 + spacing * a.ravel()) * DX
    y = (12.7 + spacing * b.ravel()) * DY
    shape = (int(per_side * spacing) + 25,) * 2
    fields = np.zeros((N_FIELDS, x.size))
    fields[X], fields[Y], fields[H] = x, y, depth
    fields[VOL] = depth * (spacing * DX) * (spacing * DY)
    geometry = np.zeros(16)
    geometry[mapping.DX], geometry[mapping.DY] = DX, DY
    volume, _ = mapped(fields, np.zeros(x.size, dtype=np.int8), np.zeros(shape, np.int8),
                       geometry)
    assert volume.sum() == pytest.approx(fields[VOL].sum(), rel=1e-13)
    lo, hi = int(12 + 0.3 * per_side * spacing), int(12 + 0.7 * per_side * spacing)
    inner = volume.reshape(shape)[lo:hi, lo:hi] / (DX * DY)
    assert inner.mean() == pytest.approx(depth, rel=0.01)
    assert inner.std() / depth <= 0.02
    assert (inner.max() - inner.min()) / depth <= 0.06


@pytest.mark.parametrize("spacing, stretch", [(0.3, 1.0), (0.62, 1.0), (0.8, 1.0),
                                              (0.45, 2.0)])
def test_a_uniform_lattice_of_narrow_particles_maps_uniform(spacing, stretch):
    """A lattice of particles narrower than a cell (a uniform flow 2 m deep, spacing in
    cells, ``stretch`` x that along x as in a rarefaction) maps within 2 % (standard
    deviation) and 6 % (range) of its depth over its interior: the quadratic weights
    leave 0.1-1.3 % and 0.4-4.9 %, where bilinear ones left 1.7-7.4 % and 5-29 %
    (``benchmarks/map_ripple.py``)."""
    depth = 2.0
    x1 = np.arange(12.0 + 0.3 * spacing, 32.0, spacing * stretch) * DX
    y1 = np.arange(12.0 + 0.7 * spacing, 32.0, spacing) * DY
    x, y = (a.ravel() for a in np.meshgrid(x1, y1))
    shape = (45, 45)
    fields = np.zeros((N_FIELDS, x.size))
    fields[X], fields[Y], fields[H] = x, y, depth
    fields[VOL] = depth * (spacing * stretch * DX) * (spacing * DY)
    geometry = np.zeros(16)
    geometry[mapping.DX], geometry[mapping.DY] = DX, DY
    volume, _ = mapped(fields, np.zeros(x.size, dtype=np.int8), np.zeros(shape, np.int8),
                       geometry)
    assert volume.sum() == pytest.approx(fields[VOL].sum(), rel=1e-13)
    inner = volume.reshape(shape)[16:28, 16:28] / (DX * DY)
    assert inner.mean() == pytest.approx(depth, rel=0.01)
    assert inner.std() / depth <= 0.02
    assert (inner.max() - inner.min()) / depth <= 0.06
