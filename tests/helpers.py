"""Set-ups shared by the tests: walled channels and SPH profiles along them; which loops a
pair pass takes."""
import numpy as np
from landlab import RasterModelGrid
from numba import njit

from landlab_sphflow.particles import CCHANGES, CELL, ELL, X, Y
from landlab_sphflow.sph.kernels import SUPPORT, kernel_w
from landlab_sphflow.sph.neighbours import search_window, shares_smoothing_length


def channel_grid(x_min, x_max, width, spacing, left="wall", right="open", elevation=None):
    """A straight channel along x between walls at y = 0 and y = width.

    The active cells cover exactly [x_min, x_max] x [0, width]; the column of cells beyond
    each end is a wall (``"wall"``) or an open boundary (``"open"``). ``elevation(x)`` gives
    the terrain (flat by default).
    """
    n_cols = int(round((x_max - x_min) / spacing)) + 2
    n_rows = int(round(width / spacing)) + 2
    grid = RasterModelGrid(
        (n_rows, n_cols), xy_spacing=spacing,
        xy_of_lower_left=(x_min - 0.5 * spacing, -0.5 * spacing),
    )
    x = grid.x_of_node
    z = np.zeros(grid.number_of_nodes) if elevation is None else elevation(x)
    grid.add_field("topographic__elevation", z, at="node")
    grid.set_closed_boundaries_at_grid_edges(
        right == "wall", True, left == "wall", True
    )
    return grid


def sph_depth_profile(particles, x, y, width, x_wall=None):
    """SPH depth sum_J V_J W(|x - x_J|, l_J) at points, with the channel's mirror images.

    Particles are imaged across the walls y = 0 and y = width (repeatedly, as a kernel may
    be wider than the channel) and across a wall at x = ``x_wall``.
    """
    px = particles["x"].values
    py = particles["y"].values
    vol = particles["volume"].values
    ell = particles["smoothing_length"].values
    images_y = []
    for k in range(-2, 3):
        images_y.append(py + 2 * k * width)
        images_y.append(-py + 2 * k * width)
    images_x = [px] if x_wall is None else [px, 2 * x_wall - px]
    x = np.asarray(x, dtype=float)
    depth = np.zeros_like(x)
    for ix in images_x:
        for iy in images_y:
            _add_kernel_sum(x, float(y), ix, iy, vol, ell, depth)
    return depth


@njit(cache=True)
def _add_kernel_sum(x, y, px, py, vol, ell, depth):
    for j in range(px.size):
        if abs(py[j] - y) >= 2.0 * ell[j]:
            continue
        for k in range(x.size):
            r = np.hypot(x[k] - px[j], y - py[j])
            depth[k] += vol[j] * kernel_w(r, ell[j])


def front_position(x, depth, threshold):
    """Largest x where depth exceeds threshold."""
    above = np.flatnonzero(depth > threshold)
    return float(x[above[-1]]) if above.size else float("nan")


def run_kinds(s, grid, cell_start, n):
    """How many of the particles' runs (rows of their search windows) share the particle's
    smoothing length (the one-kernel loops) and how many do not."""
    shared = 0
    other = 0
    cols = int(grid[3])
    cell, changes = s.by_cell[CELL], s.by_cell[CCHANGES]
    for i in range(n):
        row_lo, row_hi, col_lo, col_hi = search_window(s.fields[X, i], s.fields[Y, i],
                                                       SUPPORT * s.fields[ELL, i], grid)
        for row in range(row_lo, row_hi + 1):
            a = cell_start[row * cols + col_lo]
            b = cell_start[row * cols + col_hi + 1]
            if shares_smoothing_length(cell, changes, a, b, s.fields[ELL, i]):
                shared += 1
            else:
                other += 1
    return shared, other
