"""The SIMD force pass (own support over the cell order, then the reverse lists) against a
brute-force sum over all pairs written from the formulas (forms after eq. 50)."""
import math

import numpy as np
import pytest

from landlab_sphflow.layout import SPLIT_GENERATIONS, SPLIT_VOLUME
from landlab_sphflow.particles import (
    AX,
    AY,
    CS,
    ELL,
    FXX,
    FXY,
    FYX,
    FYY,
    GENERATION,
    PF,
    PRESSURE_ACCEL,
    SIGNAL,
    VOL,
    VX,
    VY,
    ZX,
    ZY,
    H,
    ParticleState,
    X,
    Y,
)
from landlab_sphflow.sph.evaluation import FLOW_ROWS, FLOW_ROWS_BY_CELL, find_pairs_and_depth
from landlab_sphflow.sph.forces import pair_forces
from landlab_sphflow.sph.kernels import SUPPORT
from landlab_sphflow.sph.neighbours import copy_rows_by_cell
from landlab_sphflow.sph.rates import ARTIFICIAL_VISCOSITY, QUADRATIC_VISCOSITY
from landlab_sphflow.sph.simd import SIGNAL_TICK

from .helpers import run_kinds

SIGMA = 7.0 / (4.0 * math.pi)


def gradient_factor(r, ell):
    """(1/r) dW/dr of the Wendland C2 kernel, zero beyond 2 ell."""
    q = r / ell
    return np.where(q < 2.0, -5.0 * SIGMA / ell**4 * (1.0 - 0.5 * q) ** 3, 0.0)


def brute_force(f, n):
    x, y, vx, vy = f[X, :n], f[Y, :n], f[VX, :n], f[VY, :n]
    ell, c, p, h, vol = f[ELL, :n], f[CS, :n], f[PF, :n], f[H, :n], f[VOL, :n]
    zx, zy = f[ZX, :n], f[ZY, :n]
    ax = np.zeros(n)
    ay = np.zeros(n)
    pressure_accel = np.zeros(n)
    signal = np.zeros(n)
    for i in range(n):
        dx = x[i] - x
        dy = y[i] - y
        r = np.hypot(dx, dy)
        pair = (r < SUPPORT * np.maximum(ell[i], ell)) & (np.arange(n) != i)
        g = 0.5 * (gradient_factor(r, ell[i]) + gradient_factor(r, ell))
        vr = (vx[i] - vx) * dx + (vy[i] - vy) * dy
        ell_mean = 0.5 * (ell[i] + ell)
        h_mean = 0.5 * (h[i] + h)
        mu = ell_mean * np.minimum(vr, 0.0) / (r * r + 0.01 * ell_mean**2)
        w = np.minimum(vr, 0.0) / np.where(r > 0, r, 1.0)  # the approach speed
        # -V_J Pi_IJ grad W_IJ, Pi_IJ = (-alpha c_IJ mu_IJ + beta w_IJ**2) / h_IJ
        viscosity = -vol * (-ARTIFICIAL_VISCOSITY * 0.5 * (c[i] + c) * mu
                            + QUADRATIC_VISCOSITY * w * w) / h_mean * g
        pressure = -vol * (p[i] + p) * g
        # the viscosity moves a particle held on the surface by M^-1 of it, M = I + grad Z
        # grad Z^T
        metric = np.eye(2) + np.outer([zx[i], zy[i]], [zx[i], zy[i]])
        fx, fy = np.linalg.solve(metric, [np.sum((viscosity * dx)[pair]),
                                          np.sum((viscosity * dy)[pair])])
        px = np.sum((pressure * dx)[pair])
        py = np.sum((pressure * dy)[pair])
        ax[i] = px + fx
        ay[i] = py + fy
        pressure_accel[i] = np.hypot(px, py)
        # the approach speed counts whole within the pair's mean smoothing length, by
        # ell / r beyond it
        speeds = c[i] + c - w * np.minimum(1.0, ell_mean / np.where(r > 0, r, 1.0))
        # the own-support loop also visits the self pair (r = 0, no approach): 2 c_I, the
        # floor the time step takes anyway
        signal[i] = max(speeds[pair].max(), 2.0 * c[i])
    return ax, ay, pressure_accel, signal


def random_forces_case(dt=0.0, law=None):
    """500 random particles, some wide (one-sided pairs), random velocities and flow rows,
    every 11th with no splits left: the pair pass run on them over a step ``dt`` with the
    ``law`` (which particles track their shape; splitting on by default). Returns the
    fields and n."""
    rng = np.random.default_rng(3)
    n = 500
    x = rng.uniform(0.0, 40.0, n)
    y = rng.uniform(0.0, 25.0, n)
    ell = np.full(n, 1.0)
    wide = rng.random(n) < 0.15
    ell[wide] = rng.uniform(1.0, 6.0, wide.sum())  # one-sided pairs: reverse lists used
    s = ParticleState(x, y, rng.uniform(0.5, 1.5, n), ell)
    f = s.fields
    (cell_start, grid), s.pair_lists = find_pairs_and_depth(s.arrays, n, n, s.pair_lists)
    assert s.reverse_start[n] > 0, "no reverse partner: the reverse part went untested"
    shared, other = run_kinds(s, grid, cell_start, n)
    assert shared > 0 and other > 0, "one of the two force loops went untested"
    f[VX, :n] = rng.normal(0.0, 3.0, n)  # approaching and receding pairs
    f[VY, :n] = rng.normal(0.0, 3.0, n)
    f[CS, :n] = rng.uniform(1.0, 4.0, n)
    f[PF, :n] = rng.uniform(1.0, 5.0, n)
    f[H, :n] = rng.uniform(0.5, 2.0, n)
    f[ZX, :n] = rng.normal(0.0, 1.5, n)  # slopes up to ~80 deg under the particles
    f[ZY, :n] = rng.normal(0.0, 1.5, n)
    copy_rows_by_cell(f, s.order, cell_start[-1], s.by_cell, FLOW_ROWS, FLOW_ROWS_BY_CELL)
    f[AX, :n] = 0.0
    f[AY, :n] = 0.0
    f[GENERATION, :n] = np.where(np.arange(n) % 11 == 0, 6.0, 0.0)
    if law is None:
        law = np.zeros(12)
        law[SPLIT_GENERATIONS] = 6.0
    pair_forces(f, s.by_cell, s.status, n, (cell_start, grid), (s.reverse_start, s.reverse),
                (law, dt))
    return f, n


def test_pair_forces_match_a_brute_force_sum_over_all_pairs():
    f, n = random_forces_case()
    ax, ay, pressure_accel, signal = brute_force(f, n)
    scale = np.abs(np.concatenate([ax, ay])).max()
    np.testing.assert_allclose(f[AX, :n], ax, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(f[AY, :n], ay, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(f[PRESSURE_ACCEL, :n], pressure_accel, rtol=1e-10,
                               atol=1e-12 * scale)
    # the largest signal speed is kept rounded up to a whole tick (an integer maximum)
    assert np.all(f[SIGNAL, :n] >= signal * (1.0 - 1e-12)), "signal speed below the exact one"
    assert np.all(f[SIGNAL, :n] <= signal * (1.0 + 1e-12) + SIGNAL_TICK), "more than a tick up"


@pytest.mark.parametrize("tracked", ["all", "some"])
def test_the_deformation_gradient_follows_the_velocity_gradient(tracked):
    """Over a step dt from F = I the pass gives F = (I + dt L) / sqrt(det), with L = grad v
    = (1/h_I) sum_J V_J (v_J - v_I) (x) grad W_IJ summed over all pairs (1e-10), for the
    particles that may split (splits left; all of them with splitting on, else those of
    at least the split-back volume); the others keep F = I exactly."""
    dt = 1e-3
    law = np.zeros(12)
    law[SPLIT_GENERATIONS] = 6.0
    law[SPLIT_VOLUME] = 0.0 if tracked == "all" else 1.2
    f, n = random_forces_case(dt, law)
    may_split = (f[VOL, :n] >= law[SPLIT_VOLUME]) & (f[GENERATION, :n] < 6.0)
    assert may_split.any() and not may_split.all()
    identity = np.array([1.0, 0.0, 0.0, 1.0])[:, None]
    np.testing.assert_array_equal(f[[FXX, FXY, FYX, FYY]][:, :n][:, ~may_split],
                                  np.broadcast_to(identity, (4, (~may_split).sum())))
    x, y, vx, vy = f[X, :n], f[Y, :n], f[VX, :n], f[VY, :n]
    ell, h, vol = f[ELL, :n], f[H, :n], f[VOL, :n]
    for i in np.flatnonzero(may_split)[::7]:
        dx = x[i] - x
        dy = y[i] - y
        r = np.hypot(dx, dy)
        pair = (r < SUPPORT * np.maximum(ell[i], ell)) & (np.arange(n) != i)
        g = (0.5 * (gradient_factor(r, ell[i]) + gradient_factor(r, ell)) * vol)[pair]
        du, dv = (vx - vx[i])[pair], (vy - vy[i])[pair]
        gradient = np.array([[np.sum(du * g * dx[pair]), np.sum(du * g * dy[pair])],
                             [np.sum(dv * g * dx[pair]), np.sum(dv * g * dy[pair])]]) / h[i]
        expected = np.eye(2) + dt * gradient
        expected /= math.sqrt(np.linalg.det(expected))
        got = np.array([[f[FXX, i], f[FXY, i]], [f[FYX, i], f[FYY, i]]])
        np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-10)
