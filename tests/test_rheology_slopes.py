"""Rheologies on inclined planes against the infinite-landslide balances (issue: speed-dependent
stresses as the peers define them).

A uniform layer of slope-normal thickness h_n on a long plane of angle theta, between walls;
the speed is read from ``runout__flow_speed`` (along the surface) over the middle of the
layer, away from its front and tail. Default particle spacing (half the node spacing).
Physics validation: marked ``slow`` (CI runs it).
"""
import math

import numpy as np
import pytest

from landlab_sphflow import Bingham, Frictional, SPHRunout, Voellmy

from .helpers import channel_grid

pytestmark = pytest.mark.slow

G = 9.81
SPACING = 5.0
WIDTH = 20.0


def incline(theta_deg, layer_length, run_length):
    """A walled channel down a plane of ``theta_deg`` and a layer of given horizontal length
    at its upper end; returns ``(grid, mask, x0, x1)`` with the layer over [x0, x1]."""
    slope = math.tan(math.radians(theta_deg))
    x_max = layer_length + run_length
    grid = channel_grid(0.0, x_max, WIDTH, SPACING, left="wall", right="open",
                        elevation=lambda x: (x_max - x) * slope)
    x0, x1 = SPACING, SPACING + layer_length
    mask = (grid.x_of_node >= x0) & (grid.x_of_node <= x1) & (grid.status_at_node == 0)
    return grid, mask, x0, x1


def middle_speed(sph, grid, fraction=0.2):
    """Mean of ``runout__flow_speed`` over the nodes within ``fraction`` of the layer's
    horizontal extent around its volume centre (the uniform middle)."""
    p = sph.particles
    x = p["x"].values
    centre = float(np.average(x, weights=p["volume"].values))
    half = fraction * 0.5 * (x.max() - x.min())
    near = (np.abs(grid.x_of_node - centre) <= half) & (grid.status_at_node == 0)
    speed = grid.at_node["runout__flow_speed"][near]
    return float(speed.mean()), float(speed.std())


def run_layer(rheology, theta_deg, h_normal, duration, layer_length=300.0, density=1000.0,
              fluid_density=1000.0):
    run_length = 40.0 + 1.2 * duration * duration * G * math.sin(math.radians(theta_deg))
    grid, mask, _, _ = incline(theta_deg, layer_length, min(run_length, 1200.0))
    thickness = h_normal / math.cos(math.radians(theta_deg))  # vertical
    sph = SPHRunout(grid, source_mask=mask, source_thickness=thickness, rheology=rheology,
                    density=density, fluid_density=fluid_density, max_duration=10 * duration)
    return grid, sph


VOELLMY_PAIRS = [(0.1, 200.0), (0.05, 500.0)]


def voellmy_terminal(mu, xi, h_normal, theta):
    return math.sqrt(xi * h_normal * (math.sin(theta) - mu * math.cos(theta)))


@pytest.mark.parametrize("mu, xi", VOELLMY_PAIRS)
@pytest.mark.parametrize("theta_deg", [10, 20, 30, 40, 50])
def test_voellmy_terminal_speed(theta_deg, mu, xi):
    """Terminal speed along the surface within 2 % of sqrt(xi h_n (sin - mu cos))."""
    h_normal = 1.0
    theta = math.radians(theta_deg)
    exact = voellmy_terminal(mu, xi, h_normal, theta)
    accel = G * (math.sin(theta) - mu * math.cos(theta))
    # u = u_T tanh(a t / u_T) from rest: 5 time constants leave 1e-4
    duration = 5.0 * exact / accel
    grid, sph = run_layer(Voellmy(mu=mu, xi=xi), theta_deg, h_normal, duration,
                          layer_length=max(300.0, 12.0 * math.sqrt(G * h_normal) * duration))
    sph.run_one_step(dt=duration)
    speed, spread = middle_speed(sph, grid)
    print(f"Voellmy {theta_deg} deg mu {mu} xi {xi}: {speed:.4f} vs {exact:.4f} m/s "
          f"({speed / exact - 1:+.4f}), spread {spread:.4f}, steps {sph.n_steps}")
    assert speed == pytest.approx(exact, rel=0.02)


def bingham_steady_speed(tau_y, mu, rho, h_normal, theta, quadratic=False):
    """Depth-averaged speed of the infinite Bingham landslide: the basal shear balances the
    driving stress, tau_B = rho g h_n sin(theta), and eq. (20) (cubic) or the P2 closure
    (quadratic) gives the speed from tau_B."""
    tau_b = rho * G * h_normal * math.sin(theta)
    eta = tau_y / tau_b
    if quadratic:
        a = (1.5 * eta * eta - 57.0 / 16.0 * eta + 65.0 / 32.0) / eta
        return a * h_normal * tau_y / (6.0 * mu)
    return tau_b * h_normal / (6.0 * mu) * (1.0 - eta) ** 2 * (2.0 + eta)


BINGHAM = dict(yield_stress=500.0, viscosity=200.0)


@pytest.mark.parametrize("theta_deg", [5, 15, 30])
def test_bingham_infinite_landslide(theta_deg):
    """Steady uniform speed within 2 % of eq. (20)'s, closure "cubic"."""
    theta = math.radians(theta_deg)
    h_normal = 1.0
    exact = bingham_steady_speed(BINGHAM["yield_stress"], BINGHAM["viscosity"], 1000.0,
                                 h_normal, theta)
    duration = 12.0
    grid, sph = run_layer(Bingham(**BINGHAM), theta_deg, h_normal, duration)
    sph.run_one_step(dt=duration)
    speed, spread = middle_speed(sph, grid)
    print(f"Bingham {theta_deg} deg: {speed:.4f} vs {exact:.4f} m/s ({speed / exact - 1:+.4f})"
          f", spread {spread:.4f}, steps {sph.n_steps}")
    assert speed == pytest.approx(exact, rel=0.02)


QUADRATIC_DIFFERENCE = 0.043
"""Documented bound (docs/physics.md) on the relative difference of the quadratic closure's
steady speed from the cubic's while tau_y / tau_B <= 0.6 (the three planes here: 0.59,
0.20, 0.10)."""


@pytest.mark.parametrize("theta_deg", [5, 15, 30])
def test_bingham_quadratic_closure(theta_deg):
    """The quadratic closure reaches its own steady speed within 2 %, which differs from the
    cubic's by less than the documented bound."""
    theta = math.radians(theta_deg)
    h_normal = 1.0
    cubic = bingham_steady_speed(BINGHAM["yield_stress"], BINGHAM["viscosity"], 1000.0,
                                 h_normal, theta)
    exact = bingham_steady_speed(BINGHAM["yield_stress"], BINGHAM["viscosity"], 1000.0,
                                 h_normal, theta, quadratic=True)
    duration = 12.0
    grid, sph = run_layer(Bingham(**BINGHAM, closure="quadratic"), theta_deg, h_normal,
                          duration)
    sph.run_one_step(dt=duration)
    speed, _ = middle_speed(sph, grid)
    print(f"Bingham P2 {theta_deg} deg: {speed:.4f} vs {exact:.4f} m/s (cubic {cubic:.4f})")
    assert speed == pytest.approx(exact, rel=0.02)
    assert abs(exact / cubic - 1.0) < QUADRATIC_DIFFERENCE


@pytest.mark.parametrize("theta_deg", [20, 40])
def test_frictional_pore_pressure_held(theta_deg):
    """While P1 is held (b_fact 0, pw_rel 0.5) the layer accelerates along the surface at
    g (sin - tan_phi (1 - rho_w h_w / (rho h) - P1 / (rho g h_n cos)) cos) within 1 %.

    The saturated layer is half the depth (hw_rel 0.5): a dry layer (hw_rel 0) carries no
    pore pressure in this model (P1 = 0), so hw_rel 0 would only test the dry law.
    """
    theta = math.radians(theta_deg)
    tan_phi, pw_rel, hw_rel = 0.5, 0.5, 0.5
    rho, rho_w = 2000.0, 1000.0
    h_normal = 1.0
    sigma_n = rho * G * h_normal * math.cos(theta)
    hydrostatic = rho_w * hw_rel / rho * sigma_n
    p1 = pw_rel * (sigma_n - hydrostatic)
    exact = G * math.sin(theta) - tan_phi * (sigma_n - hydrostatic - p1) / (rho * h_normal)
    grid, sph = run_layer(Frictional(tan_phi=tan_phi, pw_rel=pw_rel, hw_rel=hw_rel),
                          theta_deg, h_normal, 6.0, density=rho, fluid_density=rho_w)
    x = sph.particles["x"].values
    middle = np.abs(x - np.median(x)) < 50.0
    assert np.allclose(sph.particles["basal_pore_pressure"].values[middle], p1, rtol=0.02)
    sph.run_one_step(dt=2.0)
    u1, _ = middle_speed(sph, grid)
    sph.run_one_step(dt=4.0)
    u2, _ = middle_speed(sph, grid)
    accel = (u2 - u1) / 4.0
    print(f"Frictional P1 held {theta_deg} deg: {accel:.4f} vs {exact:.4f} m/s2")
    assert accel == pytest.approx(exact, rel=0.01)


def test_frictional_pore_pressure_decay():
    """With b_fact > 0 each particle's P1 decays as eq. (51), P1 = P1(0) exp(-B t / h_w**2),
    and the layer's speed is the integral of the acceleration that P1 gives."""
    theta_deg = 30.0
    theta = math.radians(theta_deg)
    tan_phi, pw_rel, hw_rel, b_fact = 0.7, 1.0, 0.5, 0.02
    rho, rho_w = 2000.0, 1000.0
    h_normal = 1.0
    grid, sph = run_layer(Frictional(tan_phi=tan_phi, pw_rel=pw_rel, hw_rel=hw_rel,
                                     b_fact=b_fact), theta_deg, h_normal, 6.0, density=rho,
                          fluid_density=rho_w)
    p0 = sph.particles["basal_pore_pressure"].values.copy()
    h = sph.particles["flow_depth"].values
    x = sph.particles["x"].values
    middle = np.abs(x - np.median(x)) < 50.0
    duration = 6.0
    sph.run_one_step(dt=duration)
    p = sph.particles
    hw = hw_rel * h  # the middle of the layer keeps its depth
    expected = p0 * np.exp(-b_fact * duration / (hw * hw))
    assert np.allclose(p["basal_pore_pressure"].values[middle], expected[middle], rtol=0.01)
    # speed: integral of g (sin - tan_phi sigma' / (rho g h_n) ), sigma' with P1(t)
    t = np.linspace(0.0, duration, 2001)
    hw_mid = float(np.median(hw[middle]))
    p_mid = float(np.median(p0[middle])) * np.exp(-b_fact * t / (hw_mid * hw_mid))
    sigma_n = rho * G * h_normal * math.cos(theta)
    sigma_eff = np.maximum(sigma_n - rho_w * G * math.cos(theta) * hw_rel * h_normal - p_mid,
                           0.0)
    accel = G * math.sin(theta) - tan_phi * sigma_eff / (rho * h_normal)
    exact = float(np.sum(0.5 * (accel[1:] + accel[:-1]) * np.diff(t)))
    speed, _ = middle_speed(sph, grid)
    print(f"Frictional P1 decay: speed {speed:.4f} vs {exact:.4f} m/s")
    assert speed == pytest.approx(exact, rel=0.01)
