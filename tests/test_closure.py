import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from evaluation import static_test
from rotmod.frames import rotation_z
from rotmod.mount import Mount, platform_mount, wheel_mount
from rotmod.nav.closure import ClosureCalibrator, within_turn_corrected
from rotmod.nav.config import NavConfig
from rotmod.nav.ekf import BG
from rotmod.nav.navigator import RevolutionNavigator, filter_settings
from rotmod.nav.policy import MountPolicy
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import compose, revolution_increments
from rotmod.sim import imu_errors as ie
from rotmod.sim import imu_sim, rotation, trajectory
from rotmod.types import Increment, NavState


def test_closure_recovers_scale_factor_and_bias_when_the_rate_varies():
    cal = ClosureCalibrator()
    s_true, b_true = 8e-4, np.deg2rad(0.1)
    rng = np.random.default_rng(0)
    for _ in range(400):
        T = rng.uniform(0.1, 1.0)  # a wheel at varying speed
        turn = -2 * np.pi
        meas = (1 + s_true) * turn + b_true * T + rng.normal(0, 1e-5)
        cal.update(meas, turn, T)
    assert abs(cal.scale - s_true) < 0.02 * s_true
    assert abs(cal.bias - b_true) < 0.02 * b_true
    assert abs(cal.correct((1 + s_true) * 2 * np.pi + b_true * 0.3, 0.3) - 2 * np.pi) < 1e-5


def test_closure_shrinks_the_rotation_axis_error_of_the_static_test():
    """Scale factor 0.1 % on a vertical turntable at 0.5 Hz: the paper's heading error."""
    st = static_test.StaticTestSettings(duration_s=120.0)
    spec = ie.preset("mti1")
    spec = dataclasses.replace(spec, gyro=dataclasses.replace(spec.gyro, scale_factor=1e-3))
    run = static_test.simulate_run("vertical", 3, st)
    dw_plain, _ = static_test.run_residuals(run, spec, "integral")
    dw_closure, _ = static_test.run_residuals(run, spec, "closure")
    assert abs(dw_plain[2]) > np.deg2rad(0.01)
    assert abs(dw_closure[2]) < abs(dw_plain[2]) / 20
    # the perpendicular axes are untouched
    assert np.allclose(dw_plain[:2], dw_closure[:2])


def test_the_navigators_correction_uses_only_earlier_revolutions():
    """Causal: the first revolution goes through uncorrected; later ones are corrected."""
    traj = trajectory.static(6.0)
    prof = rotation.constant_rate(2.0, 6.0, phi0=0.3)
    mount = platform_mount("vertical")
    s = imu_sim.simulate_imu(traj, mount, prof, imu_sim.sample_times(5.0, 100))
    s.dtheta[:, 2] *= 1.001  # axis scale factor
    inc = revolution_increments(s, make_cuts(s, rotation.index_pulses(prof, 5.0)))
    st0 = traj.state([0.0])
    start = NavState(0.0, st0.lat[0], st0.lon[0], st0.alt[0], np.zeros(3), st0.c_nb[0])
    policy = MountPolicy.for_mount(mount, stationary=True)
    nav = RevolutionNavigator(start, mount.c_bm, policy)
    corrected = []
    for x in inc:
        corrected.append(nav.closure.correct(x.dtheta_m[2], x.duration) - x.turn)
        nav.feed(x)
    plain = inc.dtheta_m[:, 2] - inc.turn
    assert np.isclose(corrected[0], plain[0])  # nothing learnt yet: the first goes through
    assert abs(corrected[-1]) < abs(plain[-1]) / 10


def test_policy_keeps_saturated_and_moving_vertical_increments_out_of_closure():
    inc = Increment(seq=1, t0=0.0, t1=0.25, turn=2 * np.pi, angle1=2 * np.pi, dtheta_m=np.zeros(3),
                    dv_m=np.zeros(3), full=True, end_pulse=True)
    wheel = MountPolicy.for_mount(Mount(kind="wheel-right"))
    vertical = MountPolicy.for_mount(Mount(kind="vertical"))
    assert wheel.may_calibrate(inc) and not vertical.may_calibrate(inc)
    assert MountPolicy.for_mount(Mount(kind="vertical"), stationary=True).may_calibrate(inc)
    assert wheel.may_calibrate(dataclasses.replace(inc, merged=2))  # exact sums across a loss
    assert not wheel.may_calibrate(dataclasses.replace(inc, saturated=True))
    assert not MountPolicy.for_mount(Mount(kind="chassis")).closure
    stopped = dataclasses.replace(inc, full=False, turn=0.0, stopped=True)
    assert wheel.holds(stopped) and not wheel.holds(inc) and not vertical.holds(stopped)


@pytest.mark.parametrize("scale, bias_deg", [(0.014, 0.0), (-0.0095, -3.8), (0.0, 2.5)])
def test_the_velocity_change_is_turned_back_by_half_the_axis_gyros_error(scale, bias_deg):
    """One revolution at a uniform rate, a constant specific force in the mount frame: the samples'
    force turns in the sensor frame, and composing them through the axis gyro's own angle (scale
    and bias off) turns the sum by about half the angle's error at the end. Turned back by
    :func:`within_turn_corrected`, it is the exact gyro's sum to second order in that error."""
    n, period = 400, 0.25
    dt, rate = period / n, 2 * np.pi / period
    t = (np.arange(n) + 0.5) * dt
    force_m = np.array([1.5, -9.81, 0.2])
    f_sensor = rotation_z(-rate * t).apply(force_m)  # the force in the turning sensor frame
    exact, gyro = np.zeros((n, 3)), np.zeros((n, 3))
    exact[:, 2] = rate * dt
    gyro[:, 2] = ((1 + scale) * rate + np.deg2rad(bias_deg)) * dt
    _, dv = compose(gyro, f_sensor * dt)
    _, truth = compose(exact, f_sensor * dt)  # the same composition with an exact gyro
    error = gyro[:, 2].sum() - 2 * np.pi
    before = np.linalg.norm(dv - truth)
    after = np.linalg.norm(within_turn_corrected(dv, error) - truth)
    assert before > 0.3 * abs(error) * np.linalg.norm(truth)  # turned by about error / 2
    assert after < 0.05 * before


def test_closures_prior_is_the_parts_scale_factor():
    """A DOT's axis gyro 1.4 % off (its class's 0.7 % twice), a car pulling away (revolutions of 3,
    1.5 and 1 s). With the MTi-1's 0.1 % prior closure gives the first revolution's error to the
    bias and is still 7 % of the scale off after the third; with the DOT preset's 1 % it has the
    scale to a per cent of itself after the second (``y = s turn + b T``: the two split by their
    priors until the pace changes)."""
    dot = filter_settings(NavConfig(imu="xsens-dot")).closure_scale
    assert dot == 0.01 and filter_settings(NavConfig()).closure_scale == 1e-3
    s_true = -0.014
    off = {}
    for prior in (1e-3, dot):
        cal = ClosureCalibrator(sigma_scale=prior)
        off[prior] = []
        for T in (3.0, 1.5, 1.0):
            cal.update((1 + s_true) * 2 * np.pi, 2 * np.pi, T)
            off[prior].append(abs(cal.scale - s_true) / abs(s_true))
    assert off[1e-3][0] > 0.9 and off[1e-3][2] > 0.05
    assert off[dot][0] < 0.5 and off[dot][1] < 0.01


def test_a_wheels_axle_bias_is_the_parts_until_closure_has_measured():
    """Before closure's first revolution the filter holds a wheel's axle-gyro bias as uncertain as
    the part's turn-on bias (to learn it at the first rest); a platform's stays closure's."""
    st0 = NavState(0.0, 0.5, 0.0, 0.0, np.zeros(3), Rotation.identity())
    for mount, cfg, want in ((wheel_mount("right"), NavConfig(mount="wheel-right", updates=("zupt",)),
                              "gyro_bias"),
                             (platform_mount("vertical"), NavConfig(mount="vertical", updates=("nhc",)),
                              "axis_gyro_bias")):
        nav = RevolutionNavigator(st0, mount.c_bm, MountPolicy.for_mount(mount, updates=cfg.updates), cfg=cfg)
        assert nav.filter is not None and nav.closure is not None
        k = BG.start + 2
        assert np.isclose(np.sqrt(nav.filter.P[k, k]), getattr(nav.settings, want))
