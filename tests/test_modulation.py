import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from rotmod import imu_errors as ie
from rotmod import imu_sim, modulation, revolution, rotation, static_test, trajectory


def test_remove_turn_only_touches_the_axis():
    d = np.array([[0.1, 0.2, 6.3], [0.0, -0.1, -6.2]])
    out = modulation.remove_turn(d, [2 * np.pi, -2 * np.pi])
    assert np.allclose(out[:, :2], d[:, :2]) and np.allclose(out[:, 2], d[:, 2] - [2 * np.pi, -2 * np.pi])


def test_mount_to_body_rotation_vector_maps_like_a_vector():
    c = Rotation.from_euler("xyz", [0.3, -1.0, 2.0])
    th = np.array([[0.01, -0.02, 0.03]])
    th_b, _ = modulation.mount_to_body(th, th, c)
    conjugated = c * Rotation.from_rotvec(th[0]) * c.inv()
    assert (Rotation.from_rotvec(th_b[0]) * conjugated.inv()).magnitude() < 1e-15


def test_closure_recovers_scale_factor_and_bias_when_the_rate_varies():
    cal = modulation.ClosureCalibrator()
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


def test_compensate_uses_only_earlier_revolutions():
    traj = trajectory.static(6.0)
    prof = rotation.constant_rate(2.0, 6.0, phi0=0.3)
    mount = rotation.platform_mount("vertical")
    s = imu_sim.simulate_imu(traj, mount, prof, imu_sim.sample_times(5.0, 100))
    s.dtheta[:, 2] *= 1.001  # axis scale factor
    inc = revolution.revolution_increments(s, revolution.make_cuts(s, rotation.index_pulses(prof, 5.0)))
    dth, _ = modulation.compensate(inc, mount.c_bm, modulation.ClosureCalibrator())
    plain, _ = modulation.compensate(inc, mount.c_bm)
    assert np.isclose(dth[0, 2], plain[0, 2])  # nothing learnt yet: the first goes through
    assert abs(dth[-1, 2]) < abs(plain[-1, 2]) / 10
