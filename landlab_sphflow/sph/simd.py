"""What the pair loops need so that LLVM's loop vectoriser turns them into SIMD code.

The loops over a contiguous run of cell-ordered candidates (:mod:`.neighbours`) are
branch-free: every candidate is evaluated and the ones outside the support are masked
to zero. LLVM then vectorises them if the reductions may be reordered (``reassoc``: each
particle's sum is split over the SIMD lanes, in an order fixed by the loop alone, so
results stay independent of the thread count) and divisions need no zero checks
(numba's ``error_model="numpy"``). A running maximum written as a comparison is not
recognised as a reduction (numba sets no function-wide no-NaN attribute);
:func:`maximum`, LLVM's ``maxnum`` intrinsic, is.
"""
from llvmlite import ir
from numba import types
from numba.core.extending import intrinsic

PAIR_FASTMATH = {"reassoc", "arcp", "nsz", "nnan"}
"""LLVM may reorder sums and use reciprocals in the pair loops, and assume no NaN and no
signed zeros there (without ``nnan`` and ``nsz`` the masked sums of the force loop stay
scalar; the inputs are finite: a non-finite position ends the run before the rates, see
``apply_boundaries``). The same code runs on every thread, so results are independent of
the thread count. No fused multiply-adds (``contract``, ~10-15 % faster): with ``reassoc``
numba's freshly compiled force loop and the one it caches formed them differently, so a
process that compiled and one that loaded the cache differed in the last bits (a dask
ensemble's workers from its serial run, ``tests/test_hazard_runner.py`` on a cold cache).
Without them the dry frictional cases checked (the ensemble test's plane, a channel) agree
bit for bit; a Bingham run (~1e-14 m of peak depth) and a saturated run in a walled box
(~1e-8 m after 30 s) still differ between the two. Traced to ``pair_forces`` alone (its
cache file loaded into a compiling process gives the cached result); the cause is not
found (not solved). Runs that load the cache agree with each other exactly."""
PAIR_ERROR_MODEL = "numpy"
"""Float divisions in the pair loops carry no zero check (none divides by zero: the
denominators are bounded away from it), which would keep them scalar."""


@intrinsic
def maximum(typingctx, a, b):
    """max(a, b) of two floats as ``llvm.maxnum``: vectorisable as a running maximum."""
    signature = types.float64(types.float64, types.float64)

    def codegen(context, builder, sig, args):
        double = ir.DoubleType()
        function_type = ir.FunctionType(double, [double, double])
        fn = builder.module.declare_intrinsic("llvm.maxnum", [double], function_type)
        return builder.call(fn, args)

    return signature, codegen
