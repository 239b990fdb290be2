"""Set-ups shared by the tests: walled channels; which loops a pair pass takes."""
import numpy as np
from landlab import RasterModelGrid

from landlab_sphflow.particles import CCHANGES, CELL, ELL, X, Y
from landlab_sphflow.sph.kernels import SUPPORT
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
