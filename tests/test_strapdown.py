"""SINS against closed forms (docs/design.md, Evaluation), zero-error invariants and a second method."""

import numpy as np
import pytest
from conftest import body_increments, mount_to_body

from rotmod import earth
from rotmod.frames import attitude_from_euler
from rotmod.mount import fixed_mount, wheel_mount
from rotmod.nav import strapdown
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments
from rotmod.sim import imu_sim, rotation, trajectory
from rotmod.sim.imu_sim import axis_point_truth
from rotmod.types import NavState

DURATION = 1800.0  # the first 30 minutes
RATE = 2.0  # Hz: any step length works; 2 Hz keeps the 3600-step runs quick


@pytest.fixture(scope="module")
def stationary():
    traj = trajectory.static(DURATION + 1.0, heading=0.0)
    t = imu_sim.sample_times(DURATION, RATE)
    s = imu_sim.simulate_imu(traj, fixed_mount(), rotation.FixedProfile(), t)
    st0 = NavState(0.0, traj.lat0, traj.lon0, traj.alt0, np.zeros(3),
                             attitude_from_euler(0.0, 0.0, 0.0))
    return traj, t, s, st0


def _north_error(traj, nav):
    return earth.lla_difference_ned(nav.lat, nav.lon, nav.alt, traj.lat0, traj.lon0, traj.alt0)


def _within_2_percent(sim, formula):
    return np.abs(sim - formula).max() <= 0.02 * np.abs(formula).max()


def test_zero_error_sensors_give_zero_drift(stationary):
    traj, t, s, st0 = stationary
    nav = strapdown.integrate(st0, t, s.dtheta, s.dv, vertical="hold")
    d = _north_error(traj, nav)
    assert np.abs(d).max() < 1e-3  # 30 min of 0.5 s steps: discretisation only
    assert np.abs(nav.velocity_n).max() < 1e-6


def test_north_accelerometer_bias_schuler(stationary):
    traj, t, s, st0 = stationary
    b = 1e-3 * 9.81  # 1 mg
    dv = s.dv + np.array([b, 0.0, 0.0]) * np.diff(t)[:, None]
    nav = strapdown.integrate(st0, t, s.dtheta, dv, vertical="hold")
    ws = earth.schuler_rate(traj.lat0, traj.alt0)
    formula = b / ws**2 * (1 - np.cos(ws * t))
    assert _within_2_percent(_north_error(traj, nav)[:, 0], formula)


def test_east_gyro_bias_schuler(stationary):
    traj, t, s, st0 = stationary
    eps = np.deg2rad(1.0) / 3600.0  # 1 deg/h
    dth = s.dtheta + np.array([0.0, eps, 0.0]) * np.diff(t)[:, None]
    nav = strapdown.integrate(st0, t, dth, s.dv, vertical="hold")
    ws = earth.schuler_rate(traj.lat0, traj.alt0)
    rn, re = earth.principal_radii(traj.lat0, traj.alt0)
    # a positive rate about east tilts the nose up, so the north acceleration (and the
    # north error) is negative: the formula's magnitude with that sign
    formula = -np.sqrt(rn * re) * eps * (t - np.sin(ws * t) / ws)
    assert _within_2_percent(_north_error(traj, nav)[:, 0], formula)


def test_initial_tilt_schuler(stationary):
    traj, t, s, _st0 = stationary
    tilt = 1e-3  # rad, believed nose up: gravity leaks into north as -g tilt
    st = NavState(0.0, traj.lat0, traj.lon0, traj.alt0, np.zeros(3),
                            attitude_from_euler(0.0, tilt, 0.0))
    nav = strapdown.integrate(st, t, s.dtheta, s.dv, vertical="hold")
    ws = earth.schuler_rate(traj.lat0, traj.alt0)
    rn, re = earth.principal_radii(traj.lat0, traj.alt0)
    formula = -np.sqrt(rn * re) * tilt * (1 - np.cos(ws * t))
    assert _within_2_percent(_north_error(traj, nav)[:, 0], formula)


def test_initial_velocity_error_schuler(stationary):
    traj, t, s, st0 = stationary
    dv0 = 0.1
    st = NavState(0.0, traj.lat0, traj.lon0, traj.alt0, np.array([dv0, 0.0, 0.0]), st0.c_nb)
    nav = strapdown.integrate(st, t, s.dtheta, s.dv, vertical="hold")
    ws = earth.schuler_rate(traj.lat0, traj.alt0)
    formula = dv0 * np.sin(ws * t) / ws
    assert _within_2_percent(_north_error(traj, nav)[:, 0], formula)


def test_batch_inertial_solver_agrees_with_ned_mechanisation(stationary):
    traj, t, s, st0 = stationary
    eps = np.deg2rad(1.0) / 3600.0
    dth = s.dtheta + np.array([0.0, eps, 0.0]) * np.diff(t)[:, None]
    a = strapdown.integrate(st0, t, dth, s.dv, vertical="hold")
    b = strapdown.integrate_batch(st0, t, dth, s.dv, vertical="hold")
    da = _north_error(traj, a)
    db = _north_error(traj, b)
    assert np.abs(da - db).max() < 0.01 * np.abs(da).max()


def _wheel_drive(laps: int):
    traj = trajectory.field_route(laps)
    mount = wheel_mount("right")
    prof = rotation.WheelProfile(traj, mount, 0.3)
    t = imu_sim.sample_times(traj.duration - 0.5, 100.0)
    s = imu_sim.simulate_imu(traj, mount, prof, t)
    return traj, mount, prof, t, s


def _horizontal_error(nav, truth):
    d = earth.lla_difference_ned(nav.lat, nav.lon, nav.alt, truth.lat, truth.lon, truth.alt)
    return np.hypot(d[:, 0], d[:, 1])


def test_error_free_field_route_at_100hz_both_mechanisations(wheel_record):
    traj, mount, prof, s = (wheel_record[k] for k in ("traj", "mount", "profile", "samples"))
    dth, dv = body_increments(s, mount, prof)
    truth = axis_point_truth(traj, mount, s.t)
    st0 = NavState(s.t[0], truth.lat[0], truth.lon[0], truth.alt[0], truth.velocity_n[0],
                             truth.c_nb[0])
    for solver in (strapdown.integrate, strapdown.integrate_batch):
        nav = solver(st0, s.t, dth, dv, vertical="free")
        assert _horizontal_error(nav, truth).max() < 1.0
        assert (nav.c_nb * truth.c_nb.inv()).magnitude().max() < 1e-6


@pytest.mark.slow
def test_error_free_30_minute_drive_at_100hz_and_per_revolution():
    traj, mount, prof, t, s = _wheel_drive(7)
    assert traj.duration > 1800.0
    # 100 Hz samples
    dth, dv = body_increments(s, mount, prof)
    truth = axis_point_truth(traj, mount, t)
    st0 = NavState(t[0], truth.lat[0], truth.lon[0], truth.alt[0], truth.velocity_n[0],
                             truth.c_nb[0])
    nav = strapdown.integrate_batch(st0, t, dth, dv, vertical="hold")
    assert _horizontal_error(nav, truth)[-1] < 1.0
    # per-revolution steps, through the streaming NED mechanisation
    pulses = rotation.index_pulses(prof, t[-1])
    cuts = make_cuts(s, pulses, stall_timeout=0.5)
    inc = revolution_increments(s, cuts)
    dth_b, dv_b = mount_to_body(inc, mount.c_bm)
    truth = axis_point_truth(traj, mount, cuts.t)
    st0 = NavState(cuts.t[0], truth.lat[0], truth.lon[0], truth.alt[0], truth.velocity_n[0],
                             truth.c_nb[0])
    nav = strapdown.integrate(st0, cuts.t, dth_b, dv_b, vertical="hold")
    assert _horizontal_error(nav, truth)[-1] < 1.0
    assert np.median(np.diff(cuts.t)) > 0.1  # these really are per-revolution steps


def test_vertical_channel_options():
    with pytest.raises(ValueError, match="vertical"):
        strapdown.Strapdown(NavState(0, 0, 0, 0, np.zeros(3), attitude_from_euler(0, 0, 0)),
                            vertical="damped")
