"""The SPH depth by summation, and the one-sided partner lists found on the way.

h_I = sum_J V_J W_IJ (the paper's form after eq. 50) over the particles within the support
of I, each row of cells of its search window one contiguous run of the cell-ordered copy
(SIMD, see :mod:`.simd`). With variable smoothing lengths a narrower partner may lie within
the support of I but not reach back: the depth pass lists those *one-sided* partners, so
that :func:`~landlab_sphflow.sph.neighbours.reverse_partners` can turn them round for the
narrow particle (see :mod:`.neighbours`); :func:`reverse_depth` then adds them to its
depth.
"""
import math

import numpy as np
from numba import njit, prange

from ..layout import CELL_COLUMNS
from ..particles import CCHANGES, CELL, CINVS, CVOL, CWNORM, CX, CY, ELL, REMOVED, H, X, Y
from .kernels import SUPPORT, kernel_constants, kernel_w_from
from .neighbours import search_window, shares_smoothing_length
from .rates import separation, symmetric_w
from .simd import DEPTH_BLOCK, PAIR_ERROR_MODEL, PAIR_FASTMATH, whole_blocks


@njit(cache=True, inline="always")
def own_depth_run(x, y, volume, ell, inv_support, w_norm, x_i, y_i, inv_support_i, w_norm_i,
                  reach2):
    """Over one contiguous run of cell-ordered candidates (their x, y, V): sum V_J W_IJ of
    those within the support of I (at ``x_i, y_i``, kernel constants ``inv_support_i,
    w_norm_i``, ``reach2`` its radius squared), and how many of them are one-sided (beyond
    their own support). Branch-free, so it runs in SIMD lanes.

    ``ell, inv_support, w_norm`` (the candidates' kernel lengths) None: every candidate of
    the run shares the smoothing length of I (see
    :func:`~landlab_sphflow.sph.neighbours.shares_smoothing_length`), so W_IJ = W(r, l_I),
    bit for bit, and none is one-sided: one kernel a candidate and half the rows read (the
    branch is pruned at compile time, so this is a second loop). Its arguments stay
    positional: with the run passed as a tuple of arrays, the loop compiled in a process
    and the copy numba caches differed in the last bit of the depth
    (``tests/test_cache_reproducible.py``).
    """
    acc = 0.0
    one_sided = 0
    for k in range(len(x)):
        _, _, r2 = separation(x_i, y_i, x[k], y[k])
        inside = r2 < reach2
        if ell is None:
            w = volume[k] * kernel_w_from(math.sqrt(r2), inv_support_i, w_norm_i)
        else:
            w = volume[k] * symmetric_w(math.sqrt(r2), inv_support_i, w_norm_i,
                                        inv_support[k], w_norm[k])
            reach_k = SUPPORT * ell[k]
            one_sided += 1 if inside & (r2 >= reach_k * reach_k) else 0
        acc += w if inside else 0.0
    return acc, one_sided


@njit(cache=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def list_one_sided_run(candidates, span, position_i, reach2, n_real, partners, slots):
    """List the one-sided partners of I (at ``position_i``) among the cell-ordered
    candidates ``span`` = ``[a, b)`` (``candidates`` = the cell-ordered x, y, ell and
    particle index): within its support (``reach2``), beyond their own. Written from
    ``slots[0]`` on; ``slots[1]`` is the list's scratch slot, after its room: a list that
    reaches it has outgrown the room. Returns how many there are and how many of them are
    real particles (the first ``n_real``).

    Branch-free: every candidate is written to the next free slot, which only the
    partners then keep (a branch on a condition true for some of the candidates is
    mispredicted often). Not inlined: the depth pass and the relisting share one compiled
    copy (its call costs little next to a run, and only runs with one-sided partners make
    it).
    """
    x, y, ell, order = candidates
    x_i, y_i = position_i
    slot, last = slots
    found = 0
    real = 0
    for k in range(span[0], span[1]):
        dx, dy, r2 = separation(x_i, y_i, x[k], y[k])
        reach_k = SUPPORT * ell[k]
        partner = (r2 < reach2) & (r2 >= reach_k * reach_k)
        j = order[k]
        partners[min(slot + found, last)] = j
        found += 1 if partner else 0
        real += 1 if partner & (j < n_real) else 0
    return found, real


@njit(cache=True)
def relist_outgrown(n_total, fields, by_cell, order, cell_start, grid, slots, start, count,
                    partners):
    """Give the one-sided lists that outgrew their room (count above it) new room after the
    ``slots`` laid out, and list them again (a few particles, the same entries in the same
    order as a whole new pass would give). ``start[i]`` then points there; the room of a
    list is not used again before the next layout. Returns the ``partners`` array, a larger
    new one if the new room did not fit in it."""
    needed = slots
    for i in range(n_total):
        if count[i] > start[i + 1] - start[i] - 1:
            needed += count[i] + 1
    if needed > len(partners):
        grown = np.empty(needed + needed // 4, dtype=np.int32)
        for k in range(slots):  # a loop: a slice copy compiles numba's shape-error messages
            grown[k] = partners[k]
        partners = grown
    cx, cy, cell = by_cell[CX], by_cell[CY], by_cell[CELL]
    tail = slots
    for i in range(n_total):  # ascending: start[i + 1] is still the layout's
        if count[i] <= start[i + 1] - start[i] - 1:
            continue
        start[i] = tail
        reach = SUPPORT * fields[ELL, i]
        row_lo, row_hi, col_lo, col_hi = search_window(fields[X, i], fields[Y, i], reach, grid)
        found = 0
        for row in range(row_lo, row_hi + 1):
            first = row * int(grid[CELL_COLUMNS])
            listed, _ = list_one_sided_run(
                (cx, cy, cell, order),
                (cell_start[first + col_lo], cell_start[first + col_hi + 1]),
                (fields[X, i], fields[Y, i]), reach * reach, n_total, partners,
                (tail + found, tail + count[i]))  # (the count of real partners: not needed)
            found += listed
        tail += count[i] + 1  # its entries and a scratch slot
    return partners


@njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH, error_model=PAIR_ERROR_MODEL)
def depth_and_partners(particles, n_real, n_total, cells, lists):
    """Depth by SPH summation over the own support, and the one-sided lists, in one pass.

    h_I = sum_J V_J W_IJ (the paper's form after eq. 50) over the particles within the
    support of I (itself included), each row of cells of its window one contiguous run of
    the cell-ordered copy ``by_cell``; the partners whose support alone covers I are added
    by :func:`reverse_depth`. Each particle, ghosts included, lists the partners it
    reaches that do not reach back (one-sided) in the slots of ``lists`` from
    ``lists.start[i]``; ``lists.count[i]`` is set to their number, ``particles.cell_of[i]``
    to the number of them on real particles (the first ``n_real``). ``cells`` =
    ``(cell_start, grid)`` of the binning. Returns the number of lists that did not fit
    their slots (then only their first slots are written: see :func:`relist_outgrown`).
    """
    by_cell, status, order = particles.by_cell, particles.status, particles.order
    h, one_sided = particles.fields[H], particles.cell_of
    cell_start, grid = cells
    start, count, partners = lists.start, lists.count, lists.partners
    for i in range(n_total):  # serial: a parallel region costs more than this loop
        if status[i] == REMOVED:  # not binned
            count[i] = 0
            one_sided[i] = 0
    grid_cols = int(grid[CELL_COLUMNS])
    overflow = 0
    cx, cy, cvol, cell = by_cell[CX], by_cell[CY], by_cell[CVOL], by_cell[CELL]
    cinvs, cwnorm, changes = by_cell[CINVS], by_cell[CWNORM], by_cell[CCHANGES]
    for m in prange(cell_start[-1]):
        i = order[m]
        x_i = cx[m]
        y_i = cy[m]
        inv_support_i = cinvs[m]
        w_norm_i = cwnorm[m]
        reach = SUPPORT * cell[m]
        reach2 = reach * reach
        row_lo, row_hi, col_lo, col_hi = search_window(x_i, y_i, reach, grid)
        first_slot = start[i]
        room = start[i + 1] - first_slot - 1  # and a scratch slot
        found = 0
        reaching = 0
        acc = 0.0
        for row in range(row_lo, row_hi + 1):
            first = row * grid_cols  # a row of cells is one run of the cell order
            a = cell_start[first + col_lo]
            b = cell_start[first + col_hi + 1]
            lo, hi = whole_blocks(a, b, cell_start[first], cell_start[first + grid_cols],
                                  DEPTH_BLOCK)
            if shares_smoothing_length(cell, changes, a, b, cell[m]):
                summed, _ = own_depth_run(cx[lo:hi], cy[lo:hi], cvol[lo:hi], None, None, None,
                                          x_i, y_i, inv_support_i, w_norm_i, reach2)
                acc += summed
                continue
            summed, n_one_sided = own_depth_run(
                cx[lo:hi], cy[lo:hi], cvol[lo:hi], cell[lo:hi], cinvs[lo:hi], cwnorm[lo:hi],
                x_i, y_i, inv_support_i, w_norm_i, reach2)
            acc += summed
            if n_one_sided > 0:  # rare: a wide particle next to narrow ones
                listed, real = list_one_sided_run(
                    (cx, cy, cell, order), (a, b), (x_i, y_i), reach2, n_real, partners,
                    (first_slot + found, first_slot + room))
                found += listed
                reaching += real
        h[i] = acc
        count[i] = found
        one_sided[i] = reaching
        if found > room:
            overflow += 1
    return overflow


@njit(cache=True, inline="always")
def reverse_depth(i, x, y, volume, ell, reverse_start, reverse):
    """sum_J V_J W_IJ over the partners whose support alone covers I (its reverse list): the
    part of h_I that :func:`depth_and_partners` leaves out."""
    acc = 0.0
    inv_support_i, w_norm_i, _ = kernel_constants(ell[i])
    for k in range(reverse_start[i], reverse_start[i + 1]):
        j = reverse[k]
        _, _, r2 = separation(x[i], y[i], x[j], y[j])
        inv_support_j, w_norm_j, _ = kernel_constants(ell[j])
        acc += volume[j] * symmetric_w(math.sqrt(r2), inv_support_i, w_norm_i, inv_support_j,
                                       w_norm_j)
    return acc
