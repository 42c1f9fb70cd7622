"""The aiding filter against second methods: closed forms, finite differences, a second SINS run."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.frames import rotation_z
from rotmod.nav import aiding
from rotmod.nav.ekf import (
    ATT,
    BA,
    BG,
    PINNED,
    POS,
    RADIUS,
    SCALE,
    SPIN,
    VEL,
    ErrorStateFilter,
    FilterSettings,
    N,
    bias_map,
    skew,
)
from rotmod.nav.strapdown import Strapdown
from rotmod.types import NavState

S = FilterSettings()


@pytest.mark.parametrize("a0,turn", [(0.3, 0.0), (0.3, 1.0), (-2.0, -4.5), (1.0, 2 * np.pi),
                                     (0.5, -2 * np.pi)])
def test_bias_map_is_the_mean_rotation_of_the_turn(a0, turn):
    phi = a0 + np.linspace(0.0, turn, 20001)
    mean = rotation_z(phi).as_matrix()[:, :2, :2].mean(axis=0)  # a second method: the average itself
    assert np.allclose(bias_map(a0, turn), mean, atol=1e-4)
    if abs(abs(turn) - 2 * np.pi) < 1e-12:
        assert np.allclose(bias_map(a0, turn), 0.0, atol=1e-12)  # a full revolution cancels it


def _perturbed(c, v, dv, phi):
    """An estimated attitude and velocity with errors ``phi`` and ``dv`` (the filter's convention)."""
    c_est = Rotation.from_rotvec(-phi).as_matrix() @ c  # C_est = (I - [phi x]) C, exactly to first order
    return c_est, v + dv


def test_body_velocity_jacobians_by_finite_differences():
    rng = np.random.default_rng(3)
    c = Rotation.from_euler("zyx", [1.1, 0.05, -0.03]).as_matrix()
    v = np.array([8.0, -5.0, 0.2])
    for _ in range(5):
        dv, phi = rng.normal(0, 1e-4, 3), rng.normal(0, 1e-5, 3)  # small: second order below 1e-8
        c_est, v_est = _perturbed(c, v, dv, phi)
        dx = np.zeros(N)
        dx[VEL], dx[ATT] = dv, phi
        r_true, _, _ = aiding.nhc(c, v, S)
        r_est, H, _ = aiding.nhc(c_est, v_est, S)
        assert np.allclose(r_est - r_true, H @ dx, rtol=1e-3, atol=1e-8)
        speed = (c.T @ v)[0]  # the wheel rolls at the true speed; radius scale error 1e-4
        r_odo, Ho, _ = aiding.odometry(c_est, v_est, speed, 1e-4, S)
        dx[RADIUS] = 1e-4
        assert np.allclose(r_odo, Ho @ dx, rtol=1e-3, atol=1e-8)


def test_encoderless_odometry_takes_the_axis_gyros_scale_off_the_turn():
    """Without an index sensor the turn is the axis gyro's, ``1 + s`` times the true one: with the
    true radius scale ``k`` and gyro scale ``s`` the residual is zero, and an error in either is
    what ``H`` says (finite differences, second order below 1e-9)."""
    c = Rotation.from_euler("zyx", [0.4, 0.02, 0.01]).as_matrix()
    v = c @ np.array([6.0, 0.0, 0.0])
    k, s_true = 0.012, -0.008
    gyro_speed = 6.0 / (1.0 + k) * (1.0 + s_true)  # nominal radius times the gyro's turn rate
    r0, _, _ = aiding.odometry(c, v, gyro_speed, k, S, axis_scale=s_true)
    assert abs(r0[0]) < 1e-12
    for dk, ds in ((1e-5, 0.0), (0.0, 1e-5), (-2e-5, 3e-5)):
        r, H, _ = aiding.odometry(c, v, gyro_speed, k + dk, S, axis_scale=s_true + ds)
        dx = np.zeros(N)
        dx[RADIUS], dx[SCALE] = dk, ds
        assert np.isclose(r[0], H[0] @ dx, rtol=1e-3, atol=1e-9)
    # an index sensor's turn is exact: no scale term
    assert aiding.odometry(c, v, gyro_speed, k, S)[1][0, SCALE] == 0.0


@pytest.mark.parametrize("pitch", [0.05, 1.3, -2.9])
def test_vehicle_frame_from_the_axle_by_finite_differences(pitch):
    """Built from the axle and gravity, the vehicle frame ignores the body's turn about the
    axle (an encoder-less wheel's drifting angle), and its rows of H are the derivatives."""
    rng = np.random.default_rng(5)
    axle = np.array([0.0, 1.0, 0.0])
    level = Rotation.from_euler("ZX", [0.8, 0.04]).as_matrix()  # heading and roll: forward is level
    c = level @ Rotation.from_rotvec(pitch * axle).as_matrix()  # the body turned about the axle
    v = np.array([6.0, 5.0, 0.3])
    v_v, _ = aiding.vehicle_velocity(c, v, axle)
    assert np.allclose(v_v, level.T @ v, atol=1e-12)  # the pitch about the axle is gone
    assert np.allclose(aiding.vehicle_velocity(c, v)[0], c.T @ v)  # without an axle: the body frame
    for _ in range(5):
        dv, phi = rng.normal(0, 1e-4, 3), rng.normal(0, 1e-5, 3)
        c_est, v_est = _perturbed(c, v, dv, phi)
        dx = np.zeros(N)
        dx[VEL], dx[ATT] = dv, phi
        est, H = aiding.vehicle_velocity(c_est, v_est, axle)
        assert np.allclose(est - v_v, H @ dx, rtol=1e-3, atol=1e-8)


def test_gnss_lever_arm_jacobian():
    c = Rotation.from_euler("z", 0.7).as_matrix()
    lever = np.array([0.0, -0.75, -1.2])
    phi = np.array([1e-5, -2e-5, 5e-5])
    c_est = Rotation.from_rotvec(-phi).as_matrix() @ c
    predicted_minus_true = c_est @ lever - c @ lever  # no position error, only the attitude's
    r, H, _ = aiding.position_fix(predicted_minus_true, c_est, lever, 0.5, 1.0)
    dx = np.zeros(N)
    dx[ATT] = phi
    assert np.allclose(r, H @ dx, rtol=1e-3, atol=1e-10)


def test_the_velocity_error_of_a_tilt_is_what_the_filter_predicts():
    """Two strapdown runs, one tilted: the velocity difference is F's [dv_n x] phi."""
    c = Rotation.from_euler("zyx", [0.4, 0.0, 0.0])
    phi = np.array([2e-3, -1e-3, 0.0])
    true = Strapdown(NavState(0.0, 0.6, 0.1, 0.0, np.zeros(3), c), "free")
    tilted = Strapdown(NavState(0.0, 0.6, 0.1, 0.0, np.zeros(3), Rotation.from_rotvec(-phi) * c), "free")
    dv_b = c.inv().apply([0.5, 0.2, -earth.gravity(0.6, 0.0) * 0.5])  # 0.5 s, accelerating
    for sd in (true, tilted):
        sd.step(0.5, np.zeros(3), dv_b)
    quiet = FilterSettings(gyro_noise=0.0, accel_noise=0.0, gyro_bias_walk=0.0, accel_bias_walk=0.0,
                           axis_scale_walk=0.0, radius_walk=0.0)
    kf = ErrorStateFilter(quiet, hold=False)
    kf.P[:] = 0.0
    kf.P[ATT, ATT] = np.outer(phi, phi)  # a known error, propagated as a covariance of rank one
    kf.predict(0.5, c.apply(dv_b), c.as_matrix(), np.eye(3), np.eye(3), 0.0, False)
    predicted = kf.P[VEL, ATT] @ phi / (phi @ phi)
    actual = tilted.v - true.v
    assert np.allclose(predicted, actual, atol=3e-3 * np.linalg.norm(actual))  # the SINS own small terms
    assert np.allclose(predicted, skew(c.apply(dv_b)) @ phi, atol=1e-7)


def test_a_stop_makes_the_cross_axis_gyro_bias_observable():
    """ZARU at one held angle observes both cross-axis components of the sensor-frame bias."""
    kf = ErrorStateFilter()
    b = np.deg2rad([0.8, -1.5])
    angle = 2.2
    M = bias_map(angle, 0.0)
    h = np.eye(3)
    h[:2, :2] = M
    est = np.zeros(3)
    for _ in range(40):  # 40 half-second increments at rest
        measured = M @ (b - est[:2]) * 0.5
        dx = kf.update(*aiding.zaru(measured, h, 0.5, S))
        est -= dx[BG]
    assert np.allclose(est[:2], b, atol=np.deg2rad(0.01))
    assert np.all(np.sqrt(np.diag(kf.P)[BG][:2]) < np.deg2rad(0.1))  # 0.33 deg/s per update, 40 updates


def test_an_update_with_nothing_to_correct_changes_nothing():
    kf = ErrorStateFilter()
    dx = kf.update(*aiding.zupt(np.zeros(3), S))
    assert np.all(dx == 0.0)
    P = kf.P.copy()
    kf.update(*aiding.zupt(np.zeros(3), dataclasses.replace(S, zupt=1e6)))  # no information
    assert np.allclose(kf.P, P, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("hold", [True, False])
@pytest.mark.parametrize("held", [True, False])
def test_the_prediction_is_the_error_dynamics_of_the_module_docstring(hold, held):
    """``P+ = F P F^T + Q T`` with ``F`` written out from :mod:`rotmod.nav.ekf`'s dynamics, the
    pinned rows and columns zero on a level road, against :meth:`ErrorStateFilter.predict`."""
    rng = np.random.default_rng(7)
    kf = ErrorStateFilter(S, hold=hold)
    A = rng.normal(size=(N, N))
    kf.P = A @ A.T * 1e-4
    kf.pin()
    P0 = kf.P.copy()
    T, turn = 0.23, 1.4
    dv_n = rng.normal(size=3)
    c_nm = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    accel_h = np.eye(3)
    accel_h[:2, :2] = bias_map(0.7, turn)
    gyro_h = accel_h.copy()
    if held:
        gyro_h[:2] = 0.0
    for _ in range(2):  # twice: what one prediction leaves in the transition must not reach the next
        kf.predict(T, dv_n, c_nm, gyro_h, accel_h, turn, True)
    F = np.eye(N)
    F[POS, VEL] = np.eye(3) * T
    F[VEL, ATT] = skew(dv_n)
    F[VEL, BA] = -c_nm @ accel_h * T
    F[ATT, BG] = c_nm @ gyro_h * T
    F[ATT, SCALE] = c_nm[:, 2] * turn
    F[ATT, SPIN] = (c_nm @ gyro_h)[:, :2] * turn
    q = np.zeros(N)
    q[VEL], q[ATT] = S.accel_noise**2, S.gyro_noise**2
    q[BG], q[BA] = S.gyro_bias_walk**2, S.accel_bias_walk**2
    q[SCALE], q[RADIUS] = S.axis_scale_walk**2, S.radius_walk**2
    want = P0
    for _ in range(2):
        want = F @ want @ F.T + np.diag(q * T)
        if hold:
            want[PINNED] = 0.0
            want[:, PINNED] = 0.0
    assert np.allclose(kf.P, want, rtol=1e-12, atol=1e-18)
    assert not hold or (not kf.P[PINNED].any() and not kf.P[:, PINNED].any())
