"""What the pair loops need so that LLVM's loop vectoriser turns them into SIMD code.

The loops over a contiguous run of cell-ordered candidates (:mod:`.neighbours`) are
branch-free: every candidate is evaluated and the ones outside the support are masked
to zero. LLVM then vectorises them if the reductions may be reordered (``reassoc``: each
particle's sum is split over the SIMD lanes, in an order fixed by the loop alone, so
results stay independent of the thread count) and divisions need no zero checks
(numba's ``error_model="numpy"``). The force loop's running maximum of the signal speed
is taken over integers (:func:`signal_ticks`): a float one would need ``nsz``.
"""
import math

import numpy as np
from numba import njit

PAIR_FASTMATH = {"reassoc", "arcp", "nnan"}
"""LLVM may reorder sums and use reciprocals in the pair loops, and assume no NaN there
(without ``nnan`` the masked sums stay scalar; the inputs are finite: a non-finite position
ends the run before the rates, see ``apply_boundaries``). The same code runs on every
thread, so results are independent of the thread count. Not ``nsz`` nor ``contract``:
with either (and ``reassoc``) numba's freshly compiled force loop and the copy it caches
gave different last bits (traced by loading single functions' cache files), so the run
that compiled and later runs differed (up to 1e-8 m of peak depth after 30 s of a walled,
saturated case; a dask ensemble's workers against its serial run). Without them both agree
exactly (checked on a dry plane, a walled saturated box and a Bingham case). Costs: ~10-15 %
without fused multiply-adds; without ``nsz`` the force loop's float maximum would not
vectorise, hence :func:`signal_ticks`."""
PAIR_ERROR_MODEL = "numpy"
"""Float divisions in the pair loops carry no zero check (none divides by zero: the
denominators are bounded away from it), which would keep them scalar."""


SIGNAL_TICK = 2.0 ** -16
"""Resolution (m/s) of the pair signal speeds' maximum: it is taken over whole ticks (32-bit
integers, so up to ``MAX_SIGNAL_TICKS`` of them: 32.8 km/s)."""
MAX_SIGNAL_TICKS = float(2**31 - 1)
"""The most ticks a signal speed counts; a faster pair (a speed no run reaches before the
driver's speed limit ends it, :mod:`~landlab_sphflow.guards`) counts as this fast."""


@njit(cache=True, inline="always")
def signal_ticks(speed):
    """A non-negative signal speed as a whole number of ``SIGNAL_TICK``, rounded up (the
    CFL step from it is never longer), as a 32-bit integer. An integer maximum vectorises
    without ``nsz``, a float one does not; a 64-bit conversion and maximum would not
    vectorise on AVX2 (no packed conversion to 64-bit integers), so each lane of them
    took several scalar instructions."""
    return np.int32(min(speed * (1.0 / SIGNAL_TICK) + 1.0, MAX_SIGNAL_TICKS))


DEPTH_BLOCK = 8
"""Candidates one iteration of the depth and velocity-gradient loops' SIMD code handles."""
FORCE_BLOCK = 4
"""Candidates one iteration of the force loop's SIMD code handles. Both as LLVM's loop
vectoriser lays the loops out on this x86 machine (vector width times interleave, seen as
the steps in the cost per run: ``benchmarks/run_length.py``); another CPU may differ, which
costs speed, never correctness."""


@njit(cache=True, inline="always")
def whole_blocks(a, b, row_start, row_end, block):
    """The run ``[a, b)`` of a row of cells ``[row_start, row_end)`` widened to a whole
    number of ``block`` candidates where the row has them, forward first.

    A candidate left over from the vector iterations is evaluated in scalar code, which
    costs several times as much (a depth run of 23 candidates took 1.7x as long as one of
    24: ``benchmarks/run_length.py``). The added candidates lie in cells of the same row
    outside the search window, so beyond the support: the loops mask them like any other
    candidate outside it.
    """
    extra = (block - (b - a) % block) % block
    hi = min(b + extra, row_end)
    lo = max(a - (extra - (hi - b)), row_start)
    return lo, hi


@njit(cache=True, inline="always")
def magnitude(x, y):
    """sqrt(x**2 + y**2): a speed, an acceleration or a distance. ``math.hypot`` guards
    against overflow with a library call several times as costly and not vectorisable;
    these values are nowhere near overflow."""
    return math.sqrt(x * x + y * y)
