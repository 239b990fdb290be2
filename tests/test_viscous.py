"""The Bingham in-plane stress (eq. 22) taken over each step in RKL1 stages (sph/viscous.py).

A shear mode u = U cos(pi y / W) across a long walled channel on a flat bed, Newtonian
(tau_y = 0): the depth-averaged momentum equation gives du/dt = nu u_yy - 3 nu u / h**2
(the in-plane stress and the basal shear of eq. 20), so the mode decays as
exp(-nu ((pi / W)**2 + 3 / h**2) t). Default particle spacing (half the node spacing).
"""
import math

import numpy as np
import pytest

from landlab_sphflow import Bingham, SPHRunout
from landlab_sphflow.particles import (
    ELL,
    ENERGY,
    PAIR_WORK,
    VOL,
    VX,
    VY,
    H,
    ParticleState,
    X,
    Y,
)
from landlab_sphflow.sph.evaluation import FLOW_ROWS, FLOW_ROWS_BY_CELL, find_pairs_and_depth
from landlab_sphflow.sph.neighbours import copy_rows_by_cell
from landlab_sphflow.sph.viscous import stage_count, stress_update

from .helpers import channel_grid
from .test_pair_forces import SIGMA, gradient_factor

WIDTH = 4.0
LENGTH = 30.0
DEPTH = 3.0
RHO = 1000.0
MU = 3000.0
U = 0.05
DURATION = 0.3


def shear_layer(in_plane_stress=True):
    grid = channel_grid(0.0, LENGTH, WIDTH, 0.25, left="wall", right="wall")
    mask = grid.status_at_node == 0
    sph = SPHRunout(grid, source_mask=mask, source_thickness=DEPTH, density=RHO,
                    rheology=Bingham(yield_stress=0.0, viscosity=MU,
                                     in_plane_stress=in_plane_stress))
    sim = sph._sim
    f = sim.state.fields
    n = sim.state.n
    f[VX, :n] = U * np.cos(math.pi * f[Y, :n] / WIDTH)
    sim._dt = sim._evaluate()
    return sph, sim


def mode_amplitude(sim):
    """Least-squares amplitude of v_x = A cos(pi y / W) over the middle third of the channel
    (the return flow at the end walls reaches it at the long-wave speed after ~1.8 s)."""
    f = sim.state.fields
    n = sim.state.n
    middle = np.abs(f[X, :n] - 0.5 * LENGTH) < LENGTH / 6.0
    shape = np.cos(math.pi * f[Y, :n][middle] / WIDTH)
    return float(np.dot(shape, f[VX, :n][middle]) / np.dot(shape, shape))


def decay_rate(in_plane_stress):
    """The mode's mean decay rate over ``DURATION`` (1/s) and the stages a step took."""
    sph, sim = shear_layer(in_plane_stress)
    a0 = mode_amplitude(sim)
    sph.run_one_step(dt=DURATION)
    bound = 0.125 * RHO * float(sim.state.row(ELL).min()) ** 2 / MU
    return -math.log(mode_amplitude(sim) / a0) / sim.time, stage_count(sim._dt / bound)


def test_shear_mode_decays_at_the_exact_rate():
    """Decay rate within 3 % of nu (k**2 + 3 / h**2), and the in-plane stress's share (the
    rate less that of a run without it, basal shear alone) within 10 % of nu k**2, in
    steps of several stages each."""
    nu = MU / RHO
    total, stages = decay_rate(True)
    basal, _ = decay_rate(False)
    in_plane = nu * (math.pi / WIDTH) ** 2
    exact = in_plane + 3.0 * nu / DEPTH ** 2
    print(f"decay rate {total:.4f} vs {exact:.4f} 1/s ({total / exact - 1:+.4f}); in-plane "
          f"{total - basal:.4f} vs {in_plane:.4f} ({(total - basal) / in_plane - 1:+.4f}); "
          f"{stages} stages a step")
    assert stages >= 3, "the step did not outgrow the explicit viscous bound"
    assert total == pytest.approx(exact, rel=0.03)
    assert total - basal == pytest.approx(in_plane, rel=0.10)


def kernel(r, ell):
    """The Wendland C2 kernel W(r, ell) (support 2 ell)."""
    q = r / ell
    return np.where(q < 2.0, SIGMA / ell**2 * (1.0 - 0.5 * q) ** 4 * (1.0 + 2.0 * q), 0.0)


def random_cloud(n=400, seed=5):
    """Particles at random (a Poisson cloud: clumps and holes) with random velocities, a few
    with wide kernels (one-sided pairs: the reverse lists are used), binned as a step bins
    them; no walls."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 20.0, n)
    y = rng.uniform(0.0, 12.0, n)
    ell = np.full(n, 1.0)
    wide = rng.random(n) < 0.1
    ell[wide] = rng.uniform(1.0, 2.5, wide.sum())
    s = ParticleState(x, y, rng.uniform(0.5, 1.5, n), ell)
    f = s.fields
    (cell_start, grid), s.pair_lists = find_pairs_and_depth(s.arrays, n, n, s.pair_lists)
    assert s.reverse_start[n] > 0, "no reverse partner: the reverse part went untested"
    # the depth by summation, as the engine's (the stages' bound assumes it)
    r = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    f[H, :n] = (0.5 * (kernel(r, ell[:, None]) + kernel(r, ell[None, :]))) @ f[VOL, :n]
    f[VX, :n] = rng.normal(0.0, 1.0, n)
    f[VY, :n] = rng.normal(0.0, 1.0, n)
    copy_rows_by_cell(f, s.order, cell_start[-1], s.by_cell, FLOW_ROWS, FLOW_ROWS_BY_CELL)
    return s, grid, cell_start


def update(s, grid, cell_start, dt, stress=(0.0, MU, 0.0, 1.0)):
    n = s.n
    return stress_update(s.arrays, n, n, (cell_start, grid), s.pair_lists, np.array(stress),
                         RHO, dt)


def brute_force_stress_acceleration(f, n):
    """(1/(rho h)) div(h sigma) of a Newtonian layer, sigma = 2 mu d, from the formulas of
    sph/viscous.py summed over all pairs."""
    x, y, vx, vy, ell, h, vol = (f[r, :n] for r in (X, Y, VX, VY, ELL, H, VOL))
    grad = np.zeros((n, 4))
    g = []
    for i in range(n):
        dx, dy = x[i] - x, y[i] - y
        factor = 0.5 * (gradient_factor(np.hypot(dx, dy), ell[i])
                        + gradient_factor(np.hypot(dx, dy), ell))
        g.append((dx, dy, factor))
        w = vol * factor / h[i]
        du, dv = vx - vx[i], vy - vy[i]
        grad[i] = [np.sum(w * du * dx), np.sum(w * du * dy), np.sum(w * dv * dx),
                   np.sum(w * dv * dy)]
    sxx = 2.0 * MU * grad[:, 0]
    syy = 2.0 * MU * grad[:, 3]
    sxy = MU * (grad[:, 1] + grad[:, 2])
    ax = np.zeros(n)
    ay = np.zeros(n)
    for i in range(n):
        dx, dy, factor = g[i]
        axx = sxx[i] / h[i] + sxx / h
        axy = sxy[i] / h[i] + sxy / h
        ayy = syy[i] / h[i] + syy / h
        c = vol / RHO * factor
        ax[i] = np.sum(c * (axx * dx + axy * dy))
        ay[i] = np.sum(c * (axy * dx + ayy * dy))
    return ax, ay


def test_one_stage_matches_a_brute_force_sum_over_all_pairs():
    s, grid, cell_start = random_cloud()
    f = s.fields
    n = s.n
    ax, ay = brute_force_stress_acceleration(f, n)
    v0 = f[VX, :n].copy(), f[VY, :n].copy()
    dt = 1e-3 * 0.125 * RHO / MU  # well inside one stage's bound (ell >= 1)
    assert update(s, grid, cell_start, dt) == 1
    scale = np.abs(np.concatenate([ax, ay])).max()
    np.testing.assert_allclose((f[VX, :n] - v0[0]) / dt, ax, rtol=1e-8, atol=1e-10 * scale)
    np.testing.assert_allclose((f[VY, :n] - v0[1]) / dt, ay, rtol=1e-8, atol=1e-10 * scale)


def test_stages_conserve_momentum_dissipate_and_book_their_work():
    """Over a step of many stages: total momentum unchanged to rounding, kinetic energy
    lost (never gained), each particle's energy budget changed by its kinetic energy's
    change exactly (booked as pair work)."""
    s, grid, cell_start = random_cloud()
    f = s.fields
    n = s.n
    vol = f[VOL, :n]
    momentum = np.dot(vol, f[VX, :n]), np.dot(vol, f[VY, :n])
    kinetic = 0.5 * (f[VX, :n] ** 2 + f[VY, :n] ** 2)
    stages = update(s, grid, cell_start, 3.0)  # 72 explicit bounds
    assert stages == 12
    scale = np.dot(vol, np.abs(f[VX, :n]) + np.abs(f[VY, :n]))
    assert abs(np.dot(vol, f[VX, :n]) - momentum[0]) < 1e-12 * scale
    assert abs(np.dot(vol, f[VY, :n]) - momentum[1]) < 1e-12 * scale
    after = 0.5 * (f[VX, :n] ** 2 + f[VY, :n] ** 2)
    assert np.dot(vol, after) < 0.5 * np.dot(vol, kinetic), "the stress dissipated little"
    np.testing.assert_allclose(f[ENERGY, :n], after - kinetic, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f[PAIR_WORK, :n], after - kinetic, rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(f[VX, :n])) and np.abs(f[VX, :n]).max() < 5.0, "unstable"


@pytest.mark.parametrize("ratio, stages", [(0.5, 1), (1.0, 1), (1.01, 2), (3.0, 2),
                                           (3.5, 3), (10.0, 4), (10.5, 5)])
def test_stage_count_covers_the_step(ratio, stages):
    """RKL1 with s stages is stable to (s**2 + s) / 2 explicit steps: the fewest that do."""
    assert stage_count(ratio) == stages
