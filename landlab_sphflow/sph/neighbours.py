"""Cell linked lists by counting sort, the cell-ordered copy, and the one-sided lists.

Particles are binned into square cells of side ``cell_size`` over the bounding box of the
live particles only, so the cost follows the flow and not the raster. ``order`` lists
particle indices cell by cell, row by row of cells; the particles of cell ``c`` are
``order[cell_start[c]:cell_start[c + 1]]``, and a run of cells along a row is one run of
``order``. The fields the pair loops read are copied in that order every step
(:func:`copy_rows_by_cell`): each row of cells of a
search window is then one contiguous run of memory, which the loops walk branch-free in
SIMD lanes (every candidate evaluated, those outside the support masked). The engine's
cells are one support of the smallest smoothing length tall and a quarter of it wide.

With variable smoothing lengths a pair interacts if either support covers the other
particle. Each particle sums over the cells within its own support only; a candidate
inside it whose own support does not reach back is a *one-sided* partner, and the
particle lists those (:func:`partner_capacity` sizes the lists). The partners that reach a
particle with their support alone come from those entries, turned round by
:func:`reverse_partners`. Every pair is found exactly, and a particle next to a wide one
never searches that wide support. The binning and the turning round are serial or in a
fixed order, so every list (and every floating-point sum over it) is the same whatever
the number of threads.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import CELL_COLUMNS, CELL_HEIGHT, CELL_ROWS, CELL_WIDTH, CELLS_X0, CELLS_Y0
from ..particles import CCHANGES, CELL, CGNORM, CINVS, CWNORM, REMOVED, X, Y
from .kernels import kernel_constants

COLUMNS_PER_CELL_HEIGHT = 4
"""Cells are this many times taller than wide. The pair loops walk each row of cells of a
search window as one run; narrow columns end the runs closer to the support's disc (a
window of a support of the cell height spans 4.5 instead of 6 smoothing lengths of a row
on average: a quarter fewer candidates), while a particle still has three runs, as long
as with square cells but for that trim."""
MAX_CELLS_PER_PARTICLE = 4
"""Cells are made coarser (doubled) until there are at most this many per binned particle,
so a thin flow spread over a large box cannot make the cell index outgrow the particles."""
PARTNER_SLACK = 8
PARTNER_SPARE = 2
"""A one-sided list has room for its last count plus 1/PARTNER_SLACK of it and
PARTNER_SPARE more, then a scratch slot (the branch-free listing writes every candidate
to the next free slot); the few lists that outgrow their room are listed again in new
room."""


@njit(cache=True)
def bin_particles(x, y, status, n, cell_size, cell_of, order):
    """Sort the first ``n`` particles (those not removed) into cells.

    Cells are ``cell_size`` tall and ``cell_size / COLUMNS_PER_CELL_HEIGHT`` wide. Returns
    ``(grid, cell_start)`` with ``grid = [x_min, y_min, height, n_cols, n_rows, width]``
    (``layout.CELLS_X0`` .. ``CELL_WIDTH``)
    (both sizes doubled as often as ``MAX_CELLS_PER_PARTICLE`` needs); ``cell_of[i]`` is
    set to the cell of particle ``i`` (-1 for removed ones) and ``order`` to the particle
    indices by cell.
    """
    x_min = np.inf
    y_min = np.inf
    x_max = -np.inf
    y_max = -np.inf
    for i in range(n):
        if status[i] != REMOVED:
            x_min = min(x_min, x[i])
            x_max = max(x_max, x[i])
            y_min = min(y_min, y[i])
            y_max = max(y_max, y[i])
    width = cell_size / COLUMNS_PER_CELL_HEIGHT
    if x_min > x_max:
        return (np.array([0.0, 0.0, cell_size, 1.0, 1.0, width]),
                np.zeros(2, dtype=np.int64))
    n_cols = int((x_max - x_min) / width) + 1
    n_rows = int((y_max - y_min) / cell_size) + 1
    while n_cols * n_rows > MAX_CELLS_PER_PARTICLE * n + 1:
        cell_size *= 2.0
        width *= 2.0
        n_cols = int((x_max - x_min) / width) + 1
        n_rows = int((y_max - y_min) / cell_size) + 1
    cell_start = np.zeros(n_cols * n_rows + 1, dtype=np.int64)
    for i in range(n):
        if status[i] != REMOVED:
            c = int((y[i] - y_min) / cell_size) * n_cols + int((x[i] - x_min) / width)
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
    return np.array([x_min, y_min, cell_size, n_cols, n_rows, width]), cell_start


@njit(cache=True, inline="always")
def search_window(x, y, radius, grid):
    """Rows and columns ``(row_lo, row_hi, col_lo, col_hi)`` of the cells within ``radius``.

    An empty window has ``row_lo > row_hi`` (callers index ``cell_start`` only inside it).
    """
    n_cols = int(grid[CELL_COLUMNS])
    n_rows = int(grid[CELL_ROWS])
    col_lo = max(int(math.floor((x - radius - grid[CELLS_X0]) / grid[CELL_WIDTH])), 0)
    col_hi = min(int(math.floor((x + radius - grid[CELLS_X0]) / grid[CELL_WIDTH])), n_cols - 1)
    row_lo = max(int(math.floor((y - radius - grid[CELLS_Y0]) / grid[CELL_HEIGHT])), 0)
    row_hi = min(int(math.floor((y + radius - grid[CELLS_Y0]) / grid[CELL_HEIGHT])),
                 n_rows - 1)
    if col_lo > col_hi or row_lo > row_hi:
        return 0, -1, 0, -1
    return row_lo, row_hi, col_lo, col_hi


@njit(cache=True, parallel=True)
def copy_rows_by_cell(fields, order, m, by_cell, rows, targets):
    """Rows ``rows`` of the ``m`` binned particles, in cell order, into rows ``targets`` of
    ``by_cell``; with the smoothing length (target ``CELL``) also its kernel constants
    (``CINVS``, ``CWNORM``, ``CGNORM``)."""
    for k in prange(m):
        j = order[k]
        for r in range(len(rows)):
            value = fields[rows[r], j]
            by_cell[targets[r], k] = value
            if targets[r] == CELL:
                by_cell[CINVS, k], by_cell[CWNORM, k], by_cell[CGNORM, k] = kernel_constants(
                    value)


@njit(cache=True, inline="always")
def count_length_changes(by_cell, m):
    """Row ``CCHANGES`` of the ``m`` binned particles: how many times the smoothing length
    changes along the cell order up to each one, so that a run ``[a, b)`` shares one
    length exactly when the counts at ``a`` and ``b - 1`` are equal (an O(1) test; most
    runs in a flow's bulk do, its smoothing lengths at their floor)."""
    ell = by_cell[CELL]
    changes = by_cell[CCHANGES]
    total = 0.0
    for k in range(m):
        if k > 0 and ell[k] != ell[k - 1]:
            total += 1.0
        changes[k] = total


@njit(cache=True, inline="always")
def shares_smoothing_length(ell, changes, a, b, ell_i):
    """True if every cell-ordered candidate in ``[a, b)`` has the smoothing length ``ell_i``
    (``changes``: the row of :func:`count_length_changes`). Then the symmetrised kernel of
    each pair is I's own, bit for bit, and the pair loops can evaluate one kernel instead
    of two."""
    return a == b or (changes[b - 1] == changes[a] and ell[a] == ell_i)


@njit(cache=True)
def partner_capacity(count, start, n, n_total, source):
    """Lay out the one-sided lists: ``start[i]`` is list i's first slot; returns the slots.

    Each list gets its last count with some slack, and a scratch slot after it; a ghost
    (columns from ``n`` on, rebuilt every step) gets the count of its source particle.
    """
    start[0] = 0
    for i in range(n_total):
        c = count[i] if i < n else count[source[i]]
        start[i + 1] = start[i] + c + c // PARTNER_SLACK + PARTNER_SPARE + 1
    return start[n_total]


@njit(cache=True, parallel=True)
def reverse_partners(n, n_total, start, count, partners, reverse_start, reverse, one_sided):
    """For each real particle, the partners whose support alone covers it.

    Turns the one-sided lists round: particle j's reverse partners are
    ``reverse[reverse_start[j]:reverse_start[j + 1]]``, in ascending order.
    ``one_sided[i]`` holds the number of list i's entries on a real particle (the search
    counts them) and is overwritten. The lists that have some are read in parallel and
    those entries gathered behind the reverse lists' slots, then sorted by partner,
    serially, so the result does not depend on the threads. Returns the ``reverse`` array,
    a larger new one if it had too few slots.
    """
    total = 0
    for i in range(n_total):  # one_sided[i] becomes where list i's entries go
        found = one_sided[i]
        one_sided[i] = total
        total += found
    if total > np.iinfo(np.int32).max:
        raise OverflowError("reverse_partners: more one-sided pairs than int32 offsets hold")
    if 2 * total > len(reverse):
        reverse = np.empty(2 * total + total // 2 + 16, dtype=np.int32)
    for i in prange(n_total):
        m = total + one_sided[i]
        end = total + (one_sided[i + 1] if i + 1 < n_total else total)
        if m == end:
            continue
        for k in range(start[i], start[i] + count[i]):
            j = partners[k]
            if j < n:
                reverse[m] = j
                m += 1
    reverse_start[: n + 1] = 0
    for m in range(total, 2 * total):
        reverse_start[reverse[m]] += 1
    for j in range(1, n):
        reverse_start[j] += reverse_start[j - 1]
    reverse_start[n] = total
    # filled backwards, each count running down to its list's first slot
    for i in range(n_total - 1, -1, -1):
        end = one_sided[i + 1] if i + 1 < n_total else total
        for m in range(total + end - 1, total + one_sided[i] - 1, -1):
            j = reverse[m]
            reverse_start[j] -= 1
            reverse[reverse_start[j]] = i
    return reverse


@njit(cache=True)
def sort_by_cell(fields, status, n, cell_size, cell_of, order, count):
    """Reorder the real particles' columns by cell, so that neighbours sit together in memory.

    Particles that left the domain go last; their partner counts move with them.
    ``cell_of``, ``order`` and the columns ``[n, 2n)`` of row ``X`` (ghost space, rebuilt
    every step) are scratch: one row of it, so the ghost columns of the other rows are not
    touched (their memory stays unused unless ghosts need it). Serial: it runs every
    ``SORT_INTERVAL`` steps and compiles faster without a parallel loop.
    """
    grid, cell_start = bin_particles(fields[X], fields[Y], status, n, cell_size, cell_of,
                                     order)
    permutation = cell_of[:n]
    m = cell_start[-1]
    for k in range(m):  # a loop: a slice copy compiles numba's shape-error messages
        permutation[k] = order[k]
    for i in range(n):
        if status[i] == REMOVED:
            permutation[m] = i
            m += 1
    scratch = fields[X, n:2 * n]
    for r in range(fields.shape[0]):
        row = fields[r]
        for k in range(n):
            scratch[k] = row[permutation[k]]
        for k in range(n):
            row[k] = scratch[k]
    for k in range(n):
        status[n + k] = status[permutation[k]]
    for k in range(n):
        status[k] = status[n + k]
    for k in range(n):
        order[k] = count[permutation[k]]
    for k in range(n):
        count[k] = order[k]
