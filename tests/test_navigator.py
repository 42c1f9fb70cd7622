import dataclasses

import numpy as np
import pytest

from rotmod.mount import platform_mount
from rotmod.nav import navigator
from rotmod.nav.config import NavConfig
from rotmod.nav.policy import MountPolicy
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments
from rotmod.sim import imu_errors as ie
from rotmod.sim import imu_sim
from rotmod.types import ImuSamples, NavState


def _navigate(rec, spec, closure, hold, axis_scale=0.0):
    s, mount = rec["samples"], rec["mount"]
    dth, dv, sat = ie.corrupt(ie.ImuErrorState.draw(spec, 0), s.dt, s.dtheta, s.dv)
    dth[:, 2] *= 1.0 + axis_scale
    meas = ImuSamples(s.t, dth, dv, sat)
    cuts = make_cuts(meas, rec["pulses"], stall_timeout=0.5)
    inc = revolution_increments(meas, cuts)
    tr = imu_sim.axis_point_truth(rec["traj"], mount, cuts.t)
    st0 = NavState(cuts.t[0], tr.lat[0], tr.lon[0], tr.alt[0], tr.velocity_n[0], tr.c_nb[0])
    policy = dataclasses.replace(MountPolicy.for_mount(mount, closure=closure), standstill_hold=hold)
    nav = navigator.navigate(st0, inc, mount.c_bm, policy, "hold")
    return nav, tr


def _final_pitch_error(nav, tr):
    return abs((tr.c_nb[-1].inv() * nav.c_nb[-1]).as_rotvec()[1])


def test_closure_shrinks_the_wheels_pitch_error(wheel_record):
    """The axle gyro's scale factor times the wheel rate is the paper's pitch (distance) error."""
    spec = ie.preset("mti1").perfect()
    plain = _final_pitch_error(*_navigate(wheel_record, spec, False, True, 5e-4))
    closed = _final_pitch_error(*_navigate(wheel_record, spec, True, True, 5e-4))
    assert plain > np.deg2rad(1.0)
    assert closed < plain / 20


def test_standstill_hold_removes_the_unmodulated_bias_at_stops(wheel_record):
    from rotmod import earth

    base = ie.preset("mti1").perfect()
    spec = dataclasses.replace(base, gyro=ie.SensorSpec(bias_repeatability=np.deg2rad(0.1)))
    spec = dataclasses.replace(base, gyro=ie.SensorSpec(bias_repeatability=np.deg2rad(0.3)))
    errors = []
    for hold in (False, True):
        nav, tr = _navigate(wheel_record, spec, True, hold)
        d = earth.lla_difference_ned(nav.lat, nav.lon, nav.alt, tr.lat, tr.lon, tr.alt)
        errors.append(np.hypot(d[-1, 0], d[-1, 1]))
    assert errors[1] < errors[0] / 1.2  # a quarter less on this lap (the filter does the rest: field-test)


def test_error_free_navigation_is_unchanged_by_closure(wheel_record):
    spec = ie.preset("mti1").perfect()
    a, tr = _navigate(wheel_record, spec, False, False)
    b, _ = _navigate(wheel_record, spec, True, True)
    from rotmod import earth

    for nav in (a, b):
        d = earth.lla_difference_ned(nav.lat, nav.lon, nav.alt, tr.lat, tr.lon, tr.alt)
        assert np.hypot(d[:, 0], d[:, 1]).max() < 0.5


def test_expected_axis_rotation_is_the_earth_rate_at_rest():
    from scipy.spatial.transform import Rotation

    st0 = NavState(0.0, 0.5, 0.0, 0.0, np.zeros(3), Rotation.identity())
    mount = platform_mount("vertical")
    nav = navigator.RevolutionNavigator(st0, mount.c_bm, MountPolicy.for_mount(mount))
    from rotmod import earth

    assert np.isclose(nav.expected_axis_rotation(2.0, np.zeros(3), 0.0), earth.rate_n(0.5)[2] * 2.0)


def test_an_unknown_lever_arm_widens_the_fixes_by_the_chord_of_the_turn():
    """With the antenna's lever arm unknown (``gnss_lever_sigma`` l), a fix after the vehicle turned
    by dpsi from its heading at the first fix is uncertain by ``2 l sin(dpsi / 2)`` more: 0 straight
    on, l sqrt(2) after a quarter turn, 2 l after a half turn (either way round); none when known."""
    from scipy.spatial.transform import Rotation

    from rotmod.mount import Mount

    st0 = NavState(0.0, 0.5, 0.0, 0.0, np.zeros(3), Rotation.from_euler("z", 0.3))
    mount = Mount(kind="chassis")
    for lever, want in ((1.5, (0.0, 1.5 * np.sqrt(2), 3.0, 1.5 * np.sqrt(2))), (0.0, (0.0,) * 4)):
        nav = navigator.RevolutionNavigator(st0, mount.c_bm, MountPolicy.for_mount(mount),
                                            cfg=NavConfig(mount="chassis", gnss_lever_sigma=lever))
        got = []
        for turn in (0.0, np.pi / 2, np.pi, -np.pi / 2):
            nav.sins.C = Rotation.from_euler("z", 0.3 + turn).as_matrix()
            got.append(nav.gnss.lever_uncertainty(nav.sins.C))
        assert np.allclose(got, want, atol=1e-12)


def test_the_configured_noise_reaches_the_filter():
    """``NavConfig.odometry_sigma`` replaces the odometry's noise, ``NavConfig.gyro_noise`` the
    attitude noise density; unset, the defaults stay."""
    default = navigator.DEFAULT_SETTINGS
    cfg = NavConfig(mount="wheel-right", updates=("nhc", "odometry"), odometry_sigma=0.02, gyro_noise=1e-4)
    s = navigator.filter_settings(cfg)
    assert (s.odometry, s.gyro_noise) == (0.02, 1e-4) and s.accel_noise == default.accel_noise
    plain = navigator.filter_settings(NavConfig())
    assert (plain.odometry, plain.gyro_noise) == (default.odometry, default.gyro_noise)
    with pytest.raises(ValueError, match="gyro noise"):
        NavConfig(gyro_noise=0.0)
    with pytest.raises(ValueError, match="odometry sigma"):
        NavConfig(odometry_sigma=-1.0)
