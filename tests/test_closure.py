import dataclasses

import numpy as np

from evaluation import static_test
from rotmod.mount import Mount, platform_mount
from rotmod.nav.closure import ClosureCalibrator
from rotmod.nav.navigator import RevolutionNavigator
from rotmod.nav.policy import MountPolicy
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments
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
