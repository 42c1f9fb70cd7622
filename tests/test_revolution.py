import dataclasses

import numpy as np
import pytest
from conftest import mount_to_body
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.frames import rotation_z
from rotmod.mount import platform_mount
from rotmod.revolution.comparison import modulation_angle, naive_increments
from rotmod.revolution.cuts import STANDSTILL_RATE, Cuts, is_standstill, make_cuts
from rotmod.revolution.demodulation import revolution_increments, single_increment, split_sample
from rotmod.revolution.encoderless_index import pulses_from_axis_gyro
from rotmod.sim import imu_errors as ie
from rotmod.sim import imu_sim, rotation, trajectory
from rotmod.types import ImuSamples, NavState


def _turntable(axis="vertical", hz=4.0, rate=100.0, duration=20.0, phi0=0.1, **kw):
    """A turntable at rest; ``phi0`` puts the index instants 4 ms before a sample boundary."""
    traj = trajectory.static(duration + 1.0)
    prof = rotation.constant_rate(hz, duration + 1.0, phi0=phi0, **kw)
    mount = platform_mount(axis)
    samples = imu_sim.simulate_imu(traj, mount, prof, imu_sim.sample_times(duration, rate))
    pulses = rotation.index_pulses(prof, duration)
    return samples, pulses, prof, mount


def _bias_only(samples, bias):
    dth = samples.dtheta + np.asarray(bias) * samples.dt[:, None]
    return ImuSamples(samples.t, dth, samples.dv, samples.saturated)


def test_split_sample_recomposes_exactly():
    th = np.array([0.01, -0.2, 0.25])
    dv = np.array([0.05, 0.1, -0.098])
    b_th, b_dv, a_th, a_dv = split_sample(th, dv, 0.37, np.array([0.01, 0.0, 0.05]))
    r = Rotation.from_rotvec(b_th) * Rotation.from_rotvec(a_th)
    assert (r * Rotation.from_rotvec(th).inv()).magnitude() < 1e-15
    assert np.allclose(b_dv + Rotation.from_rotvec(b_th).apply(a_dv), dv, atol=1e-16)


def test_demodulation_cancels_perpendicular_bias():
    """First order exactly; what remains is second order in bias / rotation rate."""
    samples, pulses, _, _ = _turntable()
    cuts = make_cuts(samples, pulses)
    truth = revolution_increments(samples, cuts)
    span = truth.t1[-1] - truth.t0[0]

    def residual(bias):
        meas = revolution_increments(_bias_only(samples, bias), cuts)
        return np.abs((meas.dtheta_m - truth.dtheta_m).sum(axis=0) / span).max(), meas

    bias = np.array([np.deg2rad(0.5), np.deg2rad(-0.3), 0.0])
    r1, meas = residual(bias)
    r2, _ = residual(2 * bias)
    r_small, _ = residual(1e-3 * bias)
    assert r1 < 1e-3 * np.abs(bias).max()  # 0.5 deg/s leaves < 0.0005 deg/s
    assert abs(r2 / r1 - 4.0) < 0.05  # quadratic: no first-order residual
    assert r_small < 1e-8 * np.abs(bias).max()
    # while the sensor-frame sums estimate the biases themselves
    est = (meas.sum_dtheta_s - truth.sum_dtheta_s) / meas.duration[:, None]
    assert np.allclose(est, bias, rtol=1e-9, atol=1e-11)


def test_axis_bias_passes_through_unchanged():
    samples, pulses, _, _ = _turntable()
    cuts = make_cuts(samples, pulses)
    bias = np.array([0.0, 0.0, np.deg2rad(0.2)])
    truth = revolution_increments(samples, cuts)
    meas = revolution_increments(_bias_only(samples, bias), cuts)
    dw = (meas.dtheta_m - truth.dtheta_m) / meas.duration[:, None]
    assert np.allclose(dw[:, 2], bias[2], rtol=1e-9)
    assert np.abs(dw[:, :2]).max() < 1e-9


def test_sub_sample_interpolation_of_the_index_instant_matters():
    # horizontal axis: gravity turns in the rotation plane; 100 Hz, 4 rev/s = 25 samples a turn
    samples, pulses, _prof, mount = _turntable("longitudinal")
    cuts = make_cuts(samples, pulses)
    inc = revolution_increments(samples, cuts)
    # at rest dv_m is the specific force -g (up) times T in mount axes, less the Earth's
    # turn within the revolution (g W_ie T^2 / 2 ~ 2e-5 m/s)
    site = trajectory.DEFAULT_SITE
    g_m = mount.c_bm.inv().apply([0.0, 0.0, -float(earth.gravity(site[0], site[2]))])
    err = np.abs(inc.dv_m - g_m * inc.duration[:, None]).max()
    assert err < 1e-4
    # the same cuts moved to the nearest sample boundary (no interpolation) misplace
    # the start frame by up to half a sample of rotation
    k = np.round((cuts.t - samples.t[0]) * 100.0)
    snapped = Cuts(samples.t[0] + k / 100.0, cuts.angle, cuts.is_pulse)
    bad = revolution_increments(samples, snapped)
    err_bad = np.abs(bad.dv_m - g_m * bad.duration[:, None]).max()
    assert err_bad > 0.1  # m/s in one revolution of 0.25 s: a tenth of the whole increment
    assert err_bad > 1000 * err


def test_streaming_form_equals_batch_form(wheel_record):
    s, cuts = wheel_record["samples"], wheel_record["cuts"]
    batch = revolution_increments(s, cuts)
    for j in (5, 300, 700):
        one = single_increment(s, cuts.t[j], cuts.t[j + 1], cuts.angle[j], cuts.angle[j + 1])
        assert np.allclose(one.dtheta_m, batch.dtheta_m[j], atol=1e-12)
        assert np.allclose(one.dv_m, batch.dv_m[j], atol=1e-12)


def test_composition_in_mount_frame_telescopes(wheel_record):
    """Second method: compose sample by sample in the mount frame with exact encoder angles."""
    s, cuts, prof = wheel_record["samples"], wheel_record["cuts"], wheel_record["profile"]
    inc = revolution_increments(s, cuts)
    j = np.nonzero(inc.full)[0][400]
    k0 = np.searchsorted(s.t, cuts.t[j]) + 1
    k1 = np.searchsorted(s.t, cuts.t[j + 1]) - 1
    phi = prof.angle(s.t)
    r = Rotation.identity()
    for k in range(k0, k1):
        r = r * rotation_z(phi[k]) * Rotation.from_rotvec(s.dtheta[k]) * rotation_z(-phi[k + 1])
    # the whole-sample product telescopes to Rz(phi_k0) R_S Rz(-phi_k1)
    r_s = Rotation.identity()
    for k in range(k0, k1):
        r_s = r_s * Rotation.from_rotvec(s.dtheta[k])
    r2 = rotation_z(phi[k0]) * r_s * rotation_z(-phi[k1])
    assert (r * r2.inv()).magnitude() < 1e-12


def test_per_revolution_increments_reproduce_truth_where_naive_sums_fail(wheel_record):
    from rotmod import earth
    from rotmod.nav import strapdown
    from rotmod.sim.imu_sim import axis_point_truth

    s, cuts, mount = wheel_record["samples"], wheel_record["cuts"], wheel_record["mount"]
    traj = wheel_record["traj"]
    tb = cuts.t
    truth = axis_point_truth(traj, mount, tb)
    st0 = NavState(tb[0], truth.lat[0], truth.lon[0], truth.alt[0], truth.velocity_n[0],
                             truth.c_nb[0])

    def final_error(inc):
        dth, dv = mount_to_body(inc, mount.c_bm)
        nav = strapdown.integrate_batch(st0, tb, dth, dv, vertical="hold")
        d = earth.lla_difference_ned(nav.lat, nav.lon, nav.alt, truth.lat, truth.lon, truth.alt)
        return np.hypot(d[:, 0], d[:, 1]).max()

    exact = final_error(revolution_increments(s, cuts))
    phi = modulation_angle(s, cuts, "encoder", wheel_record["encoder"])
    naive = final_error(naive_increments(s, cuts, phi))
    assert exact < 0.05
    assert naive > 100.0


def test_pulses_from_axis_gyro_match_true_pulses():
    samples, pulses, prof, _ = _turntable(hz=2.0, duration=10.0)
    g = pulses_from_axis_gyro(samples, phi0=float(prof.angle(samples.t[0])))
    n = min(len(g.t), len(pulses.t))
    # the gyro also sees the Earth's rate about the axis: 4e-5 rad/s over 2 rad/s-ish
    assert np.abs(g.t[:n] - pulses.t[:n]).max() < 2e-4
    assert np.array_equal(g.turn[:n], pulses.turn[:n])


def test_stall_cuts_keep_increments_flowing_and_hold_the_angle_at_standstill(wheel_record):
    cuts = wheel_record["cuts"]
    gaps = np.diff(cuts.t)
    assert gaps.max() <= 0.5 + 0.03
    partial = ~cuts.is_pulse
    assert partial.sum() > 40  # the stops and the slow phases
    inc = revolution_increments(wheel_record["samples"], cuts)
    stopped = (~inc.full) & (inc.turn == 0)
    assert stopped.sum() > 25  # the 10 s start, the junction, the halts, the end
    speed = np.abs(wheel_record["traj"].motion(0.5 * (inc.t0 + inc.t1))[1])
    assert np.all(speed[stopped] < 0.05)


def test_a_wheel_at_rest_holds_its_angle_through_a_dot_class_axle_bias():
    """A parked wheel (gravity steady across the axle) whose axle gyro reads 4.5 deg/s, three sigma
    of a DOT's turn-on bias, before any stop has taught the module that bias: every stall cut holds
    the start angle, and the force's evidence of the stillness is what lets it."""
    n, dt = 1000, 0.01  # 10 s at 100 Hz
    bias = np.deg2rad(4.5)
    g = np.array([0.6, 0.8, 0.0]) * 9.81  # gravity across a horizontal axle (sensor z)
    s = ImuSamples(np.arange(n + 1) * dt, np.tile([0.0, 0.0, bias * dt], (n, 1)), np.tile(g * dt, (n, 1)),
                   np.zeros(n, bool))
    cuts = make_cuts(s, None, stall_timeout=0.5, start=(0.0, 1.0))
    assert len(cuts) > 15 and np.all(cuts.angle == 1.0)
    no_force = ImuSamples(s.t, s.dtheta, np.zeros_like(s.dv), s.saturated)  # the gyro alone: it turned
    assert make_cuts(no_force, None, stall_timeout=0.5, start=(0.0, 1.0)).angle[-1] > 1.0 + 0.5 * bias * 9


def test_the_standstill_rule_before_and_after_the_bias_is_known():
    """Before a stop has shown the axle gyro's bias, the steady force decides for a reading within
    three sigma of a DOT's turn-on bias, never for what a stopping wheel turns while its released
    deceleration turns the force back (twice the limit, as after a gap in a WID trial); once the
    bias is known, the compensated gyro must be still as well."""
    T = 0.5
    assert is_standstill(np.deg2rad(4.5) * T, T, STANDSTILL_RATE, force_turn=0.005)
    assert not is_standstill(np.deg2rad(9.0) * T, T, STANDSTILL_RATE, force_turn=0.018)
    assert not is_standstill(np.deg2rad(4.5) * T, T, STANDSTILL_RATE, force_turn=0.005, axis_bias=0.0)
    assert is_standstill(np.deg2rad(4.5) * T, T, STANDSTILL_RATE, force_turn=0.005, axis_bias=np.deg2rad(4.4))
    assert not is_standstill(np.deg2rad(0.1) * T, T, STANDSTILL_RATE, force_turn=0.05)  # the force turned


def test_gyro_angle_source_with_encoder_cross_check(wheel_record):
    s, cuts = wheel_record["samples"], wheel_record["cuts"]
    phi_g = modulation_angle(s, cuts, "gyro")
    phi_e = modulation_angle(s, cuts, "encoder", wheel_record["encoder"])
    inside = (s.t > cuts.t[0]) & (s.t < cuts.t[-1])
    assert np.abs(phi_g - phi_e)[inside].max() < 0.01


def test_bad_cut_is_refused():
    samples, _pulses, _, _ = _turntable(duration=2.0)
    with pytest.raises(ValueError, match="outside"):
        revolution_increments(samples, Cuts(np.array([0.5, 9.0]), np.zeros(2),
                                                                  np.ones(2, bool)))


def test_saturation_flag_reaches_the_revolution():
    samples, pulses, _, _ = _turntable(duration=3.0)
    spec = dataclasses.replace(ie.preset("mti1").perfect(), gyro=ie.SensorSpec(range=np.deg2rad(2000)))
    st = ie.ImuErrorState.draw(spec, 0)
    dth, dv, sat = ie.corrupt(st, samples.dt, samples.dtheta * 1.0, samples.dv)
    sat[150] = True
    meas = ImuSamples(samples.t, dth, dv, sat)
    inc = revolution_increments(meas, make_cuts(meas, pulses))
    assert inc.saturated.sum() == 1
