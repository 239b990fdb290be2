"""The 2D Wendland C2 kernel used for every SPH sum.

Support radius is ``2 * ell`` (ell is the smoothing length), so ``q = r / ell`` lies in
[0, 2]. It satisfies the kernel conditions (42a-e) of Pastor et al. (2009): unit integral,
compact support, positive, monotonically decreasing, radially symmetric. Wendland C2 is
used rather than the cubic spline because it does not suffer the pairing instability when
the smoothing length grows relative to the particle spacing.
"""
import math

from numba import njit

SUPPORT = 2.0
_SIGMA = 7.0 / (4.0 * math.pi)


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
    return kernel_w_reciprocal(r, 1.0 / ell)


@njit(cache=True, inline="always")
def kernel_w_reciprocal(r, inv_ell):
    """W(r, ell) from 1/ell: the pair loops take each particle's reciprocal once, not per
    pair (a division costs several multiplications). Branch-free (zero beyond the support
    through the clipped factor), so loops over candidates can run in SIMD lanes."""
    q = r * inv_ell
    t = max(1.0 - 0.5 * q, 0.0)
    return _SIGMA * inv_ell * inv_ell * t * t * t * t * (1.0 + 2.0 * q)


@njit(cache=True, inline="always")
def kernel_gradient_factor(r, inv_ell):
    """(1/r) dW/dr(r, ell) in 1/m**4, from 1/ell: grad W = this times the separation vector.

    dW/dr carries a factor q = r/ell, so over r it needs no division by r and stays finite
    at r = 0 (where the gradient, factor times a zero vector, is zero). Branch-free, zero
    beyond the support.
    """
    q = r * inv_ell
    t = max(1.0 - 0.5 * q, 0.0)
    inv_ell2 = inv_ell * inv_ell
    return -5.0 * _SIGMA * inv_ell2 * inv_ell2 * t * t * t
