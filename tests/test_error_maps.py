"""How a constant sensor-frame gyro error reaches an increment (``rotmod.nav.sector_path.ErrorMaps``),
against an exact composition of the samples: a rotating sensor with and without the error, the same
demodulation the module makes, the difference between the two; and what it changes at the start and
on the weave."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from evaluation import field_test
from evaluation.metrics import navigation_errors
from rotmod.nav.sector_path import error_maps, increment_maps, mean_wobble
from rotmod.revolution.demodulation import compose, demodulate
from rotmod.revolution.sectors import Sectors, compose_sectors
from rotmod.sim import imu_errors, scenario
from rotmod.sim.imu_sim import axis_point_truth

W = np.pi  #: rad/s, the paper's 0.5 rev/s
BIAS = np.array([3e-3, -2e-3, 0.0])  #: rad/s across the axis (0.17 and 0.11 deg/s)


@pytest.mark.parametrize(("angle0", "turn", "duration"), [(0.3, 2 * np.pi, 2.0), (1.0, 0.5, 0.1),
                                                            (2.0, 5e-5, 0.01), (0.0, -3.0, 1.0)])
def test_the_mean_wobble_is_the_double_integral_of_the_turning_frame(angle0, turn, duration):
    """``mean_wobble`` in closed form (and its small-turn form) against quadrature of
    ``(1/T) int_0^T int_0^t Rz(phi(s)) ds dt``."""
    def entry(i: int, j: int) -> float:
        def inner(t: float) -> float:
            def rz(s: float) -> float:
                return Rotation.from_rotvec([0, 0, angle0 + turn * s / duration]).as_matrix()[i, j]
            return quad(rz, 0.0, t)[0]
        return quad(inner, 0.0, duration)[0] / duration

    exact = np.array([[entry(i, j) for j in range(3)] for i in range(3)])
    np.testing.assert_allclose(mean_wobble(angle0, turn, duration), exact, atol=1e-9 * duration)


def _revolution(sectors: int, yaw: float, bias: np.ndarray, accel: float = 0.0, n: int = 8000,
                T: float = 2.0) -> Sectors:
    """One revolution from angle 0.7 at ``W``, the mount yawing ``yaw sin(2 pi t / T + 0.4)`` (a weave
    at the revolution's own frequency) and accelerating across by up to ``accel`` (m/s^2) with it, the
    sensor's gyros reading ``bias`` more: its :class:`Sectors` as the module demodulates them."""
    dt = T / n
    t = np.arange(n + 1) * dt
    phase = 2 * np.pi * t / T + 0.4
    att = Rotation.from_rotvec(np.outer(yaw * np.sin(phase) + 0.7 + W * t, [0, 0, 1]))  # sensor in NED
    tm = t[:-1] + 0.5 * dt
    mid = Rotation.from_rotvec(np.outer(yaw * np.sin(2 * np.pi * tm / T + 0.4) + 0.7 + W * tm, [0, 0, 1]))
    f_n = np.column_stack([accel * np.cos(2 * np.pi * tm / T + 0.4), np.zeros(n), np.full(n, -9.8)])
    f_s = mid.inv().apply(f_n)
    dtheta = (att[:-1].inv() * att[1:]).as_rotvec() + bias * dt
    angle = 0.7 + W * t
    edges = np.linspace(0, n, sectors + 1).astype(int)
    rows = []
    for a, b in zip(edges[:-1], edges[1:]):
        r_s, dv_s = compose(dtheta[a:b], f_s[a:b] * dt)
        th, dv = demodulate(angle[a], angle[b], r_s, dv_s)
        rows.append((t[a], t[b], angle[b] - angle[a], angle[b], th, dv))
    return Sectors(*[np.array(c) for c in zip(*rows)])


def test_a_whole_revolutions_maps_are_what_the_bias_does_to_it():
    """At rest, uniformly turned: the rotation error is the modulation's (zero over a turn) and the
    velocity change is tilted by the frame's mean wobble, ``b / W`` (here to 1e-4 of it)."""
    clean, biased = _revolution(1, 0.0, np.zeros(3)), _revolution(1, 0.0, BIAS)
    (th0, dv0), (th1, dv1) = compose_sectors(clean), compose_sectors(biased)
    maps = increment_maps(0.7, 2 * np.pi, 2.0, dv0)
    np.testing.assert_allclose((dv1 - dv0)[:2], (maps.velocity @ BIAS)[:2], rtol=1e-4)  # first order: the
    assert abs((dv1 - dv0)[2]) < 1e-4  # vertical change is the tilt's square
    assert np.abs(dv1 - dv0)[:2].max() > 0.02  # m/s a revolution: g T b / W
    np.testing.assert_allclose((th1 - th0)[:2], maps.rotation[:2] @ BIAS * 2.0, atol=1e-8)
    np.testing.assert_allclose(maps.velocity_turn, maps.velocity * W)  # an error per turn: W times a rate


def test_sectors_show_what_a_weave_at_the_revolutions_frequency_rectifies():
    """The mount weaving once a revolution: the bias no longer cancels from the rotation (the whole
    increment's map says it does) and the velocity change's error moves; from 8 sectors the maps
    follow both to 1 %."""
    clean, biased = _revolution(8, 0.2, np.zeros(3), 3.0), _revolution(8, 0.2, BIAS, 3.0)
    (th0, dv0), (th1, dv1) = compose_sectors(clean), compose_sectors(biased)
    maps = error_maps(clean)
    rotated, shifted = (th1 - th0)[:2], (dv1 - dv0)[:2]
    assert np.abs(rotated).max() > 5e-4  # rad a revolution, where the whole increment's map gives none
    whole = increment_maps(0.7, 2 * np.pi, 2.0, dv0)
    assert np.abs(whole.rotation[:2] @ BIAS * 2.0).max() < 1e-9
    assert np.abs(shifted - (whole.velocity @ BIAS)[:2]).max() > 4e-3  # m/s, what the weave moves
    np.testing.assert_allclose((maps.rotation @ BIAS * 2.0)[:2], rotated, rtol=0.01)
    np.testing.assert_allclose((maps.velocity @ BIAS)[:2], shifted, rtol=0.01)
    still = _revolution(8, 0.0, np.zeros(3))  # and without the weave, the whole increment's maps
    whole = increment_maps(0.7, 2 * np.pi, 2.0, compose_sectors(still)[1])
    np.testing.assert_allclose(error_maps(still).velocity, whole.velocity, atol=1e-9)


def test_a_turning_platform_levels_true_whatever_its_gyros_cross_axis_bias():
    """A vertical platform at 0.5 rev/s with gyro turn-on biases only: the velocity changes the
    levelling takes (less what the bias, from the levelling's own sensor sums, made of them) give the
    true tilt, where taken as they come they are off by the bias over the rate."""
    spec = imu_errors.preset("mti1").perfect()
    spec = dataclasses.replace(spec, gyro=dataclasses.replace(
        spec.gyro, bias_repeatability=imu_errors.preset("mti1").gyro.bias_repeatability))
    sc = scenario.build("field", "vertical", 3, route="weave", rotation_hz=0.5, spec=spec, drive_s=30.0)
    b = imu_errors.ImuErrorState.draw(spec, 3).gyro.bias
    nav = field_test.run_mount("vertical", "constrained", scenario=sc).nav
    tilt = navigation_errors(nav, axis_point_truth(sc.traj, sc.mount, nav.t))["euler_rad"][1, :2]
    assert np.hypot(*b[:2]) / W > 1e-3  # rad: what the levelling would be off by
    assert np.abs(tilt).max() < 2e-5
