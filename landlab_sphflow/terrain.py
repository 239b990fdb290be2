"""Terrain: elevation, its gradient and Hessian on nodes, sampled bilinearly at particles.

Node kinds tell the engine what a particle finds in a node's cell: ``ACTIVE`` cells hold
the flow, ``WALL`` cells (closed nodes) are frictionless walls on the faces between them and
active cells, and ``OPEN`` cells (open boundary nodes) remove particles into the outflow.
"""
import math

import numpy as np
from numba import njit
from scipy import ndimage

from .layout import DX, DY, X0, Y0, TerrainArrays

ACTIVE = 0
WALL = 1
OPEN = 2


def fill_unusable(z, usable):
    """Copy of ``z`` with unusable values replaced by linear extrapolation from usable ones.

    Only used for derivatives near walls and NODATA holes; the flow never enters those cells.
    """
    z = np.array(z, dtype=np.float64)
    ok = np.array(usable, dtype=bool)
    if not ok.any():
        return np.zeros_like(z)
    for _ in range(2):  # linear extrapolation for the first two rings, then nearest values
        if ok.all():
            break
        total = np.zeros_like(z)
        count = np.zeros_like(z)
        for axis in (0, 1):
            for step in (1, -1):
                near = np.roll(z, step, axis)
                far = np.roll(z, 2 * step, axis)
                ok1 = np.roll(ok, step, axis)
                ok2 = np.roll(ok, 2 * step, axis)
                n = z.shape[axis]
                index = np.arange(n)
                edge1 = (index < step) if step > 0 else (index >= n + step)
                edge2 = (index < 2 * step) if step > 0 else (index >= n + 2 * step)
                shape = [1, 1]
                shape[axis] = n
                ok1 = ok1 & ~edge1.reshape(shape)
                ok2 = ok2 & ~edge2.reshape(shape) & ok1
                value = np.where(ok2, 2.0 * near - far, near)
                use = ok1 & ~ok
                total += np.where(use, value, 0.0)
                count += use
        new = count > 0
        z[new] = total[new] / count[new]
        ok = ok | new
    if not ok.all():
        index = ndimage.distance_transform_edt(~ok, return_distances=False, return_indices=True)
        z = z[tuple(index)]
    return z


class Terrain:
    """Basal surface of a raster grid, prepared for the engine.

    Parameters
    ----------
    elevation : ndarray of shape (n_rows, n_cols)
        Elevation Z at nodes (m); values at non-active nodes may be NaN or NODATA.
    kind : ndarray of int8, shape (n_rows, n_cols)
        ``ACTIVE``, ``WALL`` or ``OPEN`` per node.
    x0, y0, dx, dy : float
        Position of node (0, 0) and the node spacing (m).
    """

    def __init__(self, elevation, kind, x0, y0, dx, dy):
        self.kind = np.ascontiguousarray(kind, dtype=np.int8)
        usable = np.isfinite(elevation) & (self.kind != WALL)
        z = fill_unusable(np.where(usable, elevation, np.nan), usable)
        zy, zx = np.gradient(z, dy, dx)
        zyy, zyx = np.gradient(zy, dy, dx)
        zxy, zxx = np.gradient(zx, dy, dx)
        self.surfaces = np.ascontiguousarray(
            np.stack([z, zx, zy, zxx, 0.5 * (zxy + zyx), zyy]), dtype=np.float64
        )
        # layout.X0, Y0, DX, DY, HAS_WALLS (no wall: no mirror ghost is ever needed)
        self.geometry = np.array([x0, y0, dx, dy, float((self.kind == WALL).any())],
                                 dtype=np.float64)
        self.wall_distance = wall_distance(self.kind)

    @property
    def arrays(self):
        """The terrain as the engine reads it, a :class:`~landlab_sphflow.layout.TerrainArrays`."""
        return TerrainArrays(self.kind, self.wall_distance, self.surfaces, self.geometry)


def wall_distance(kind):
    """Chessboard distance (in cells) from each node to the nearest WALL node, as uint16.

    Capped at 65535 (also where there is no wall). The ghost builder skips particles whose
    node is farther from every wall than their search reaches.
    """
    walls = kind == WALL
    if not walls.any():
        return np.full(kind.shape, np.iinfo(np.uint16).max, dtype=np.uint16)
    distance = ndimage.distance_transform_cdt(~walls, metric="chessboard")
    return np.minimum(distance, np.iinfo(np.uint16).max).astype(np.uint16)


@njit(cache=True, inline="always")
def sample_terrain(surfaces, geometry, x, y):
    """Bilinear values of (Z, Z_x, Z_y, Z_xx, Z_xy, Z_yy) at (x, y)."""
    n_rows = surfaces.shape[1]
    n_cols = surfaces.shape[2]
    fx = (x - geometry[X0]) / geometry[DX]
    fy = (y - geometry[Y0]) / geometry[DY]
    col = min(max(int(math.floor(fx)), 0), n_cols - 2)
    row = min(max(int(math.floor(fy)), 0), n_rows - 2)
    tx = fx - col
    ty = fy - row
    w00 = (1.0 - tx) * (1.0 - ty)
    w10 = tx * (1.0 - ty)
    w01 = (1.0 - tx) * ty
    w11 = tx * ty
    return (
        _bilinear(surfaces, 0, row, col, w00, w10, w01, w11),
        _bilinear(surfaces, 1, row, col, w00, w10, w01, w11),
        _bilinear(surfaces, 2, row, col, w00, w10, w01, w11),
        _bilinear(surfaces, 3, row, col, w00, w10, w01, w11),
        _bilinear(surfaces, 4, row, col, w00, w10, w01, w11),
        _bilinear(surfaces, 5, row, col, w00, w10, w01, w11),
    )


@njit(cache=True, inline="always")
def _bilinear(surfaces, k, row, col, w00, w10, w01, w11):
    return (
        w00 * surfaces[k, row, col]
        + w10 * surfaces[k, row, col + 1]
        + w01 * surfaces[k, row + 1, col]
        + w11 * surfaces[k, row + 1, col + 1]
    )
