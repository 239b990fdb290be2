"""The shape of a particle's column: its deformation gradient F (rows ``FXX`` .. ``FYY``).

F is the identity when a particle is seeded, made by a split or merged, and is kept at a
unit determinant (the column's area is V / h): it says only how the column has been
stretched and turned. The force pass advances it with the SPH velocity gradient
(:func:`deform`), for the particles that may split only (:func:`tracks_shape`: the others
never read it), and :mod:`.splitting` cuts a column across its longest axis
(:func:`longest_axis`, :func:`halve_along`).
"""
import math

from numba import njit

from ..layout import SPLIT_GENERATIONS, SPLIT_VOLUME
from ..particles import FXX, FXY, FYX, FYY, GENERATION, VOL


@njit(cache=True, inline="always")
def square_shape(fields, i):
    """F_I = I: a square column (a merged particle, or one whose shape degenerated)."""
    fields[FXX, i] = 1.0
    fields[FXY, i] = 0.0
    fields[FYX, i] = 0.0
    fields[FYY, i] = 1.0


MAX_ASPECT = 1.0e4
"""A deformation gradient whose column would be longer than this many times its width is
reset to a square one (a column that may split no more, sheared on and on)."""


@njit(cache=True, inline="always")
def deform(fields, i, dt_gradient):
    """F_I <- (I + dt L_I) F_I, rescaled to a unit determinant, with ``dt_gradient`` = dt L
    (row-major) and L_I = grad v_I = (1/h_I) sum_J V_J (v_J - v_I) (x) grad W_IJ, the SPH
    velocity gradient of the pair sums. Tracks the shape of the particle's column; its
    area is V / h. Reset to I where it degenerates or grows past ``MAX_ASPECT``."""
    lxx, lxy, lyx, lyy = dt_gradient
    fxx, fxy, fyx, fyy = fields[FXX, i], fields[FXY, i], fields[FYX, i], fields[FYY, i]
    nxx = fxx + lxx * fxx + lxy * fyx
    nxy = fxy + lxx * fxy + lxy * fyy
    nyx = fyx + lyx * fxx + lyy * fyx
    nyy = fyy + lyx * fxy + lyy * fyy
    det = nxx * nyy - nxy * nyx
    scale = 1.0 / math.sqrt(det) if det > 0.0 else 0.0
    nxx *= scale
    nxy *= scale
    nyx *= scale
    nyy *= scale
    squares = nxx * nxx + nxy * nxy + nyx * nyx + nyy * nyy  # lambda1^2 + lambda2^2
    if not (det > 0.0 and squares < MAX_ASPECT):
        square_shape(fields, i)
        return
    fields[FXX, i] = nxx
    fields[FXY, i] = nxy
    fields[FYX, i] = nyx
    fields[FYY, i] = nyy


@njit(cache=True, inline="always")
def tracks_shape(fields, i, law):
    """True if particle i may split (:mod:`.splitting`): its line has splits left and its
    volume is at least ``law[SPLIT_VOLUME]`` (every particle when splitting is on, else
    those holding a merged volume, which may split back). Only these have their shape
    advanced (the force pass sums their velocity gradient)."""
    return fields[GENERATION, i] < law[SPLIT_GENERATIONS] and fields[VOL, i] >= law[SPLIT_VOLUME]


@njit(cache=True, inline="always")
def longest_axis(fields, i):
    """``(e_x, e_y, lambda^2)``: the direction of the longest axis of particle i's column
    and the square of its stretch, from its unit-determinant deformation gradient F (the
    largest eigenvalue of F F^T and its eigenvector). A square column (F F^T = I, no axis
    longer) gives ``(0, 0, 1)``."""
    fxx, fxy, fyx, fyy = fields[FXX, i], fields[FXY, i], fields[FYX, i], fields[FYY, i]
    a = fxx * fxx + fxy * fxy
    b = fxx * fyx + fxy * fyy
    c = fyx * fyx + fyy * fyy
    half = 0.5 * (a - c)
    root = math.sqrt(half * half + b * b)
    if half >= 0.0:
        ex, ey = half + root, b
    else:
        ex, ey = b, root - half
    norm = math.hypot(ex, ey)
    if not norm > 1e-9 * (a + c):
        return 0.0, 0.0, 1.0
    return ex / norm, ey / norm, 0.5 * (a + c) + root


@njit(cache=True, inline="always")
def halve_along(fields, d, ex, ey):
    """Daughter d's deformation gradient: its parent's with the axis (ex, ey) halved,
    (I - e e^T / 2) F, rescaled to a unit determinant (times sqrt 2)."""
    scale = math.sqrt(2.0)
    fxx, fxy, fyx, fyy = fields[FXX, d], fields[FXY, d], fields[FYX, d], fields[FYY, d]
    along_x = ex * fxx + ey * fyx  # e^T F
    along_y = ex * fxy + ey * fyy
    fields[FXX, d] = scale * (fxx - 0.5 * ex * along_x)
    fields[FXY, d] = scale * (fxy - 0.5 * ex * along_y)
    fields[FYX, d] = scale * (fyx - 0.5 * ey * along_x)
    fields[FYY, d] = scale * (fyy - 0.5 * ey * along_y)
