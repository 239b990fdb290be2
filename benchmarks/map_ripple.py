"""How uniform a uniform sheet maps: the kernel scatter's ripple against its kernel width.

    python benchmarks/map_ripple.py

A square lattice of equal particles of spacing s (in node spacings, all wider than a
cell) covers a uniform sheet; mapped with the normalised Wendland kernel of a smoothing
length ``ratio`` s, the depth at the nodes of the sheet's interior ripples at the
lattice's scale. Prints its standard deviation and its range over the mean for the
engine's mapping ratio (``kernel_scatter.MAP_RATIO``, the engine's own scatter) and, with
a plain scatter written out here, for the engine's SPH smoothing ratio 1.3 and for 0.8.
The scatter's work grows as the kernel's area, the ratio squared.

A second table does the same for lattices of particles narrower than a cell (spacings
0.3-0.9 cells, square and stretched 2:1 along x, as in a dam break's rarefaction), which
the engine maps with quadratic B-splines over the nine nodes around their own, against
the bilinear weights over four nodes it used until 2026-12-18 (written out here).
"""
import math

import numpy as np

from landlab_sphflow.particles import N_FIELDS, VOL, H, X, Y
from landlab_sphflow.sph import kernel_scatter, mapping
from landlab_sphflow.sph.kernels import kernel_w
from landlab_sphflow.terrain import Terrain

SPACINGS = (1.2, 1.5, 2.0, 3.0)
OFFSET = (0.3, 0.7)
"""The lattice's offset from the nodes, in node spacings."""
PER_SIDE = 20


def lattice(spacing):
    """Positions of the lattice's particles (node spacing 1, the first node at 0) and the
    shape of a grid that holds their footprints."""
    a, b = np.meshgrid(np.arange(PER_SIDE), np.arange(PER_SIDE))
    x = 12 + OFFSET[0] + spacing * a.ravel()
    y = 12 + OFFSET[1] + spacing * b.ravel()
    size = int(PER_SIDE * spacing) + 25
    return x, y, (size, size)


def plain_depth(spacing, ratio):
    """Depth of the lattice mapped by a normalised Wendland scatter of smoothing length
    ``ratio`` x spacing (unit particle depth)."""
    x, y, shape = lattice(spacing)
    ell = ratio * spacing
    reach = 2.0 * ell
    depth = np.zeros(shape)
    for xi, yi in zip(x, y, strict=True):
        cols = np.arange(math.ceil(xi - reach), math.floor(xi + reach) + 1)
        rows = np.arange(math.ceil(yi - reach), math.floor(yi + reach) + 1)
        r = np.hypot(cols[None, :] - xi, rows[:, None] - yi)
        w = np.vectorize(kernel_w)(r, ell)
        depth[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1] += w / w.sum() * spacing**2
    return depth


def engine_depth(spacing):
    """Depth of the lattice mapped by the engine (``mapping.map_volume``)."""
    x, y, shape = lattice(spacing)
    fields = np.zeros((N_FIELDS, x.size))
    fields[X], fields[Y] = x, y
    fields[H] = 1.0
    fields[VOL] = spacing**2
    kind = np.zeros(shape, dtype=np.int8)
    volume = np.zeros(kind.size)
    momentum = np.zeros(kind.size)
    mapping.map_volume(fields, np.zeros(x.size, dtype=np.int8), x.size,
                       Terrain(np.zeros(shape), kind, 0.0, 0.0, 1.0, 1.0).arrays, volume,
                       momentum)
    return volume.reshape(shape)


NARROW_SPACINGS = (0.3, 0.45, 0.62, 0.8, 0.9)


def narrow_lattice(spacing, stretch):
    """A lattice of spacing ``spacing`` x ``stretch`` along x and ``spacing`` along y
    over the square [12, 32) (node spacing 1), and the grid's shape."""
    x1 = np.arange(12.0 + OFFSET[0] * spacing, 32.0, spacing * stretch)
    y1 = np.arange(12.0 + OFFSET[1] * spacing, 32.0, spacing)
    x, y = (a.ravel() for a in np.meshgrid(x1, y1))
    return x, y, (45, 45)


def narrow_depths(spacing, stretch):
    """(engine, bilinear) depth of a narrow lattice of unit depth."""
    x, y, shape = narrow_lattice(spacing, stretch)
    area = spacing * spacing * stretch
    fields = np.zeros((N_FIELDS, x.size))
    fields[X], fields[Y], fields[H], fields[VOL] = x, y, 1.0, area
    kind = np.zeros(shape, dtype=np.int8)
    volume = np.zeros(kind.size)
    mapping.map_volume(fields, np.zeros(x.size, dtype=np.int8), x.size,
                       Terrain(np.zeros(shape), kind, 0.0, 0.0, 1.0, 1.0).arrays, volume,
                       np.zeros(kind.size))
    bilinear = np.zeros(shape)
    col, row = np.floor(x).astype(int), np.floor(y).astype(int)
    tx, ty = x - col, y - row
    for dr, dc, w in ((0, 0, (1 - tx) * (1 - ty)), (0, 1, tx * (1 - ty)),
                      (1, 0, (1 - tx) * ty), (1, 1, tx * ty)):
        np.add.at(bilinear, (row + dr, col + dc), w * area)
    return volume.reshape(shape), bilinear


def narrow_ripple(depth):
    """(standard deviation, range) over the mean well inside the lattice."""
    inner = depth[16:28, 16:28]
    return inner.std() / inner.mean(), (inner.max() - inner.min()) / inner.mean()


def ripple(depth, spacing):
    """(standard deviation, range) over the mean in the middle of the sheet."""
    lo = int(12 + 0.3 * PER_SIDE * spacing)
    hi = int(12 + 0.7 * PER_SIDE * spacing)
    inner = depth[lo:hi, lo:hi]
    return inner.std() / inner.mean(), (inner.max() - inner.min()) / inner.mean()


def main():
    ratios = (kernel_scatter.MAP_RATIO, 1.3, 0.8)
    print("spacing (cells) | " + " | ".join(
        f"ratio {r}{' (engine)' if k == 0 else ''}: std / range" for k, r in enumerate(ratios)))
    for spacing in SPACINGS:
        cells = [ripple(engine_depth(spacing), spacing)]
        cells += [ripple(plain_depth(spacing, r), spacing) for r in ratios[1:]]
        print(f"{spacing:>15} | " + " | ".join(f"{100 * s:.2f} % / {100 * g:.1f} %"
                                               for s, g in cells))
    plain = ripple(plain_depth(2.0, kernel_scatter.MAP_RATIO), 2.0)
    engine = ripple(engine_depth(2.0), 2.0)
    print(f"check, spacing 2: plain scatter at the engine's ratio {100 * plain[0]:.2f} %, "
          f"engine {100 * engine[0]:.2f} %")
    print()
    print("narrow particles: spacing (cells) x stretch | engine (quadratic): std / range "
          "| bilinear: std / range")
    for stretch in (1.0, 2.0):
        for spacing in NARROW_SPACINGS:
            if spacing * stretch > 1.0:
                continue
            cells = [narrow_ripple(d) for d in narrow_depths(spacing, stretch)]
            print(f"{spacing:>5} x {stretch} | " + " | ".join(
                f"{100 * s:.2f} % / {100 * g:.1f} %" for s, g in cells))


if __name__ == "__main__":
    main()
