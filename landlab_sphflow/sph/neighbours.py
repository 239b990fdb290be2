"""Cell linked lists by counting sort.

Particles are binned into square cells of side ``cell_size`` (at least the largest support
radius) over the bounding box of the live particles only, so the cost follows the flow and
not the raster. ``order`` lists particle indices cell by cell; the particles of cell ``c``
are ``order[cell_start[c]:cell_start[c + 1]]``. A particle's neighbours all lie in the 3 x 3
block of cells around its own. The binning is serial and deterministic, so the neighbour
order (and every floating-point sum over it) does not depend on the number of threads.
"""
import numpy as np
from numba import njit


@njit(cache=True)
def bin_particles(x, y, n, live, cell_size, cell_of, order):
    """Sort the first ``n`` particles (those with ``live`` true) into cells.

    Returns ``(x_min, y_min, n_cols, n_rows, cell_start)``; ``cell_of[i]`` is set to the cell
    of particle ``i`` (-1 for dead ones) and ``order`` to the particle indices by cell.
    """
    x_min = np.inf
    y_min = np.inf
    x_max = -np.inf
    y_max = -np.inf
    for i in range(n):
        if live[i]:
            x_min = min(x_min, x[i])
            x_max = max(x_max, x[i])
            y_min = min(y_min, y[i])
            y_max = max(y_max, y[i])
    if x_min > x_max:
        return 0.0, 0.0, 1, 1, np.zeros(2, dtype=np.int64)
    n_cols = int((x_max - x_min) / cell_size) + 1
    n_rows = int((y_max - y_min) / cell_size) + 1
    cell_start = np.zeros(n_cols * n_rows + 1, dtype=np.int64)
    for i in range(n):
        if live[i]:
            c = int((y[i] - y_min) / cell_size) * n_cols + int((x[i] - x_min) / cell_size)
            cell_of[i] = c
            cell_start[c + 1] += 1
        else:
            cell_of[i] = -1
    for c in range(n_cols * n_rows):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        if c >= 0:
            order[fill[c]] = i
            fill[c] += 1
    return x_min, y_min, n_cols, n_rows, cell_start
