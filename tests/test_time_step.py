"""The stable step of one particle (``sph.integrator.particle_time_step``) and the pair
signal speed behind its CFL limit (``sph.rates.signal_speed``), against the limits as
``docs/physics.md`` ("The time step") states them."""
import math

import numpy as np
import pytest

from landlab_sphflow.layout import CFL, G
from landlab_sphflow.particles import (
    AX,
    AY,
    CS,
    ELL,
    GN,
    N_FIELDS,
    PRESSURE_ACCEL,
    SIGNAL,
    VX,
    ZX,
)
from landlab_sphflow.sph.integrator import MAX_CELLS_PER_STEP, particle_time_step
from landlab_sphflow.sph.rates import signal_speed

CELL = 5.0
ELL_0 = 3.25


def one_particle(speed, g_n, slope, pressure=(0.0, 0.0), viscosity=(0.0, 0.0), signal=0.0,
                 wave_speed=3.0):
    """A particle moving along x at ``speed`` on a surface of gradient (``slope``, 0), its
    slope gravity -g_n grad Z plus the pair accelerations ``pressure`` and ``viscosity``
    stored as its driving acceleration, as the pair pass leaves them."""
    fields = np.zeros((N_FIELDS, 1))
    fields[ELL, 0] = ELL_0
    fields[VX, 0] = speed
    fields[ZX, 0] = slope
    fields[GN, 0] = g_n
    fields[AX, 0] = -g_n * slope + pressure[0] + viscosity[0]
    fields[AY, 0] = pressure[1] + viscosity[1]
    fields[PRESSURE_ACCEL, 0] = math.hypot(*pressure)
    fields[SIGNAL, 0] = signal
    fields[CS, 0] = wave_speed
    physics = np.zeros(10)
    physics[G] = 9.81
    physics[CFL] = 0.3
    return fields, physics


def cfl_limit(signal, wave_speed):
    return 0.3 * ELL_0 / (0.5 * max(signal, 2.0 * wave_speed))


def drift_limit(speed, accel):
    reach = MAX_CELLS_PER_STEP * CELL
    return 2.0 * reach / (math.sqrt(speed * speed + 2.0 * accel * reach) + speed)


def test_the_slope_gravity_of_a_fast_turn_does_not_set_the_force_limit():
    # 45 m/s through a gully: g_n = 6 g, slope 1, so 59 m/s^2 of slope gravity, which
    # would give sqrt(ell / a) / 4 = 0.059 s; the particles push each other at 0.5 m/s^2
    speed, g_n, slope = 45.0, 6.0 * 9.81, 1.0
    fields, physics = one_particle(speed, g_n, slope, pressure=(0.5, 0.0), signal=20.0)
    accel = math.hypot(fields[AX, 0], fields[AY, 0])
    assert 0.25 * math.sqrt(ELL_0 / accel) < drift_limit(speed, accel)  # it would bind
    expected = min(cfl_limit(20.0, 3.0), 0.25 * math.sqrt(ELL_0 / 0.5),
                   drift_limit(speed, accel))
    assert particle_time_step(fields, 0, physics, CELL) == pytest.approx(expected, rel=1e-12)
    assert expected > 1.3 * 0.25 * math.sqrt(ELL_0 / accel)


def test_the_pressure_acceleration_sets_the_force_limit():
    fields, physics = one_particle(2.0, 9.81, 0.2, pressure=(30.0, -40.0), signal=8.0)
    expected = 0.25 * math.sqrt(ELL_0 / 50.0)
    assert expected < cfl_limit(8.0, 3.0)
    assert particle_time_step(fields, 0, physics, CELL) == pytest.approx(expected, rel=1e-12)


def test_the_viscous_drag_of_a_collision_is_left_to_the_cfl_limit():
    # a pair closing at 18 m/s: its quadratic viscosity decelerates the particle at
    # ~100 m/s^2, which would give sqrt(ell / a) / 4 = 0.045 s; the approach speed is in
    # the signal speed, 6 + 18 m/s
    fields, physics = one_particle(2.0, 9.81, 0.2, pressure=(1.0, 0.0),
                                   viscosity=(-100.0, 0.0), signal=24.0)
    accel = math.hypot(fields[AX, 0], fields[AY, 0])
    assert 0.25 * math.sqrt(ELL_0 / accel) < cfl_limit(24.0, 3.0)  # it would bind
    expected = min(cfl_limit(24.0, 3.0), 0.25 * math.sqrt(ELL_0 / 1.0),
                   drift_limit(2.0, accel))
    assert expected == pytest.approx(cfl_limit(24.0, 3.0), rel=1e-12)
    assert particle_time_step(fields, 0, physics, CELL) == pytest.approx(expected, rel=1e-12)


def test_the_drift_limit_takes_the_whole_acceleration():
    # slow pair forces, a large slope gravity: the particle still moves at most 0.9 cells
    speed, g_n, slope = 60.0, 6.0 * 9.81, 1.2
    fields, physics = one_particle(speed, g_n, slope, signal=6.0, wave_speed=1.0)
    accel = g_n * slope
    dt = particle_time_step(fields, 0, physics, CELL)
    assert dt == pytest.approx(drift_limit(speed, accel), rel=1e-12)
    assert speed * dt + 0.5 * accel * dt * dt == pytest.approx(MAX_CELLS_PER_STEP * CELL,
                                                               rel=1e-12)


@pytest.mark.parametrize("vr, r, ell, expected", [
    (-12.0, 2.0, 2.5, 3.0 + 4.0 + 6.0),  # approaching at 6 m/s within ell: counted once
    (-12.0, 2.0, 2.0, 3.0 + 4.0 + 6.0),  # at ell
    (-12.0, 2.0, 1.0, 3.0 + 4.0 + 3.0),  # at 2 ell: by ell / r, half
    (12.0, 2.0, 1.0, 3.0 + 4.0),  # receding: the wave speeds alone
    (0.0, 0.0, 1.0, 3.0 + 4.0),  # coincident particles, 1/r finite
])
def test_signal_speed_is_both_wave_speeds_plus_the_approach_speed(vr, r, ell, expected):
    inv_r = 1.0 / r if r > 0.0 else 1.0
    assert signal_speed(3.0, 4.0, vr, inv_r, ell) == pytest.approx(expected, rel=1e-15)
