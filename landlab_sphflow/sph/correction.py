"""The first-moment correction of the pressure gradient (Bonet and Lok 1999, Comput.
Methods Appl. Mech. Engrg. 180, 97-115), kept antisymmetric.

The SPH gradient of the depth, sum_J V_J grad W_IJ, is exact only where the particles'
first moment M_I = sum_J V_J x_JI (x) grad W_IJ equals h_I times the identity, as it does
on a square lattice. Where a flow stretches its particles one way (a rarefaction: columns
1.5 times as long as wide along the flow), M_I is anisotropic, the pressure gradient is off
by a few per cent along the stretch, and the error keeps its size as the spacing halves:
at a fixed neighbour count the Ritter dam break stalls at L1(h) 0.015 (``docs/physics.md``).
Each particle therefore carries L_I = h_I M_I^-1 (rows ``LXX``, ``LXY``, ``LYY``), which the
force pass works out from the same pairs it sums (:func:`first_moment_correction`) and the
next step applies (a step's lag). The pressure term of the pair is
-V_J g (q_I + q_J) x_IJ with q = (p / h**2) L (:func:`corrected_pressure`), so the pair
forces stay antisymmetric: momentum is conserved exactly. A particle whose correction would
scale its gradient by more than ``MAX_GRADIENT_CORRECTION`` (or less than its inverse) in
any direction, at a free edge, a tip or in a disordered neighbourhood, keeps the plain
gradient (L = I).
"""
from numba import njit

from ..particles import LXX, LXY, LYY, PF, QXX, QXY, QYY

MAX_GRADIENT_CORRECTION = 1.5
"""Largest scaling of the pressure gradient the correction may apply (row sums of L, and
1 / its diagonal); beyond it the particle keeps L = I. At 2 the dam-break tips run ahead
(Ritter's 1 % front +8.8 %), at 1.25 and 1.5 they do not (``docs/physics.md``)."""


@njit(cache=True, inline="always")
def first_moment_correction(mxx, mxy, myy, h):
    """L = h M^-1 from the first moment's sums ``m`` = sum_J V_J g x_IJ (x) x_IJ (g the pair's
    gradient factor, grad W_IJ = g x_IJ, so M = -m), as ``(l_xx, l_xy, l_yy)``; the identity
    where M is not positive definite or L would scale by more than
    ``MAX_GRADIENT_CORRECTION``."""
    axx = -mxx
    axy = -mxy
    ayy = -myy
    det = axx * ayy - axy * axy
    if not (det > 0.0 and axx > 0.0):
        return 1.0, 0.0, 1.0
    scale = h / det
    lxx = scale * ayy
    lxy = -scale * axy
    lyy = scale * axx
    limit = MAX_GRADIENT_CORRECTION
    if (max(lxx, lyy) + abs(lxy) > limit or min(lxx, lyy) - abs(lxy) < 1.0 / limit):
        return 1.0, 0.0, 1.0
    return lxx, lxy, lyy


@njit(cache=True, inline="always")
def corrected_pressure(fields, i):
    """q_I = (p_I / h_I**2) L_I, rows ``QXX``, ``QXY``, ``QYY``: the particle's side of the
    corrected pressure term (form after eq. 50)."""
    p = fields[PF, i]
    fields[QXX, i] = p * fields[LXX, i]
    fields[QXY, i] = p * fields[LXY, i]
    fields[QYY, i] = p * fields[LYY, i]
