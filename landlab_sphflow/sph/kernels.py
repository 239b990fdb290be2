"""The 2D Wendland C2 kernel used for every SPH sum.

Support radius is ``2 * ell`` (ell is the smoothing length), so ``q = r / ell`` lies in
[0, 2]. It satisfies the kernel conditions (42a-e) of Pastor et al. (2009): unit integral,
compact support, positive, monotonically decreasing, radially symmetric. Wendland C2 is
used rather than the cubic spline because it does not suffer the pairing instability when
the smoothing length grows relative to the particle spacing.
"""
import math

import numpy as np
from numba import njit

SMOOTHING_RATIO = 1.3
"""Initial smoothing length over particle spacing at the default spacing, half the node
spacing, and coarser (about 21 neighbours in the support); see :func:`smoothing_ratio`."""
REFINED_NEIGHBOUR_EXPONENT = 1.0 / 3.0
"""Below the default spacing the smoothing ratio grows as (default / spacing) to this
power (:func:`smoothing_ratio`)."""
SUPPORT = 2.0
_SIGMA = 7.0 / (4.0 * math.pi)


def smoothing_ratio(spacing, node_spacing):
    """Initial smoothing length over particle spacing, ell0 / d, for a particle spacing d on
    a grid of ``node_spacing``.

    ``SMOOTHING_RATIO`` at the default spacing (half the node spacing) and coarser; finer
    spacings take more neighbours: the ratio grows as (node_spacing / (2 d))**(1/3), so that
    ell0 ~ d**(2/3) shrinks while the neighbour count grows as d**(-2/3). SPH with a fixed
    neighbour count does not converge: the error of the discrete sums over the particles
    (zeroth order: the lattice's, larger where a flow stretches it one way) keeps its size
    as the spacing halves, and only the neighbour count reduces it (Zhu, Hernquist and Li
    2015, ApJ 800, 6). On the Ritter dam break L1(h) falls 1.80x and 1.64x over two
    halvings below the default, against 1.57x and 1.07x at a fixed ratio 1.3
    (``python benchmarks/fronts.py convergence``, ``docs/physics.md``).

    Examples
    --------
    >>> from landlab_sphflow.sph.kernels import smoothing_ratio
    >>> smoothing_ratio(0.5, 1.0), smoothing_ratio(2.0, 1.0)
    (1.3, 1.3)
    >>> round(smoothing_ratio(0.125, 1.0), 4)
    2.0636
    """
    refinement = 0.5 * node_spacing / spacing
    if refinement <= 1.0:
        return SMOOTHING_RATIO
    return SMOOTHING_RATIO * refinement ** REFINED_NEIGHBOUR_EXPONENT


@njit(cache=True, inline="always")
def kernel_w(r, ell):
    """Kernel value W(r, ell) in 1/m**2.

    Examples
    --------
    >>> from landlab_sphflow.sph.kernels import kernel_w
    >>> round(kernel_w(0.0, 1.0), 6)
    0.557042
    >>> kernel_w(2.0, 1.0)
    0.0
    """
    inv_support, w_norm, _ = kernel_constants(ell)
    return kernel_w_from(r, inv_support, w_norm)


@njit(cache=True, inline="always")
def kernel_constants(ell):
    """A particle's kernel constants ``(1/(2 ell), 4 sigma/(2 ell)**2 ... )``: the reciprocal
    support and the factors in front of W and of its gradient factor.

    With s = 1/(2 ell) (so q/2 = r s), W = sigma/ell**2 t**4 (1 + 2q) = 4 sigma s**2 t**4
    (1 + 4 r s) and (1/r) dW/dr = -5 sigma/ell**4 t**3 = -80 sigma s**4 t**3, where
    t = 1 - r s. The pair loops take them from the cell-ordered copy (worked out once a
    particle, not once a pair).
    """
    s = 1.0 / (SUPPORT * ell)
    s2 = s * s
    return s, 4.0 * _SIGMA * s2, -80.0 * _SIGMA * s2 * s2


@njit(cache=True, inline="always")
def kernel_w_from(r, inv_support, w_norm):
    """W(r, ell) from the constants of :func:`kernel_constants`. Branch-free (zero beyond
    the support through the clipped factor), so loops over candidates run in SIMD lanes."""
    rs = r * inv_support
    t = max(1.0 - rs, 0.0)
    t2 = t * t
    return w_norm * t2 * t2 * (1.0 + 4.0 * rs)


@njit(cache=True, inline="always")
def kernel_gradient_from(r, inv_support, gradient_norm):
    """(1/r) dW/dr(r, ell) in 1/m**4 from the constants of :func:`kernel_constants`: grad W
    = this times the separation vector.

    dW/dr carries a factor q = r/ell, so over r it needs no division by r and stays finite
    at r = 0 (where the gradient, factor times a zero vector, is zero). Branch-free, zero
    beyond the support.
    """
    t = max(1.0 - r * inv_support, 0.0)
    return gradient_norm * t * t * t


def lattice_self_correction(ratio, extent=8):
    """Fraction epsilon of a particle's own kernel weight to take out of its SPH depth so
    that a square lattice of spacing d with smoothing length ``ratio`` d sums to its
    thickness exactly.

    The kernel sum sum_J V_J W_IJ over a lattice overestimates the depth by the kernel's
    lattice error, most of it the particle's own weight V_I W(0) (Wendland C2 at
    ``ratio`` 1.3: +1.05 %); h_I = sum_J V_J W_IJ - epsilon V_I W(0, l_I) removes it (a
    self-contribution correction as in Dehnen and Aly, 2012, MNRAS 425, 1068), exactly at
    the seeding spacing and to a few 0.1 % as l/d grows to 2.
    """
    offsets = np.arange(-extent, extent + 1, dtype=np.float64)
    r = np.hypot(*np.meshgrid(offsets, offsets)).ravel()
    total = sum(kernel_w(float(value), ratio) for value in r)
    return (total - 1.0) / kernel_w(0.0, ratio)
