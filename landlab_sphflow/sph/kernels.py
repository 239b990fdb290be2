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
    q = r / ell
    if q >= SUPPORT:
        return 0.0
    t = 1.0 - 0.5 * q
    return _SIGMA / (ell * ell) * t * t * t * t * (1.0 + 2.0 * q)


@njit(cache=True, inline="always")
def kernel_dw(r, ell):
    """Radial derivative dW/dr(r, ell) in 1/m**3 (zero at r = 0 and beyond the support)."""
    q = r / ell
    if q >= SUPPORT:
        return 0.0
    t = 1.0 - 0.5 * q
    return -5.0 * _SIGMA / (ell * ell * ell) * q * t * t * t
