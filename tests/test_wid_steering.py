"""Which wheels steer: a wheel's heading against the chassis IMU's yaw, on synthetic drives."""

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.wid.reference import (
    axle_heading,
    chassis_yaw,
    clean_track,
    path_length,
    rear_pair,
    steering_departure,
)
from host_stack.navigate import NavRecord
from rotmod.types import NavState

T = np.arange(0.0, 60.0, 0.1)
YAW = 0.4 * np.sin(T / 9.0)  # the chassis's heading, rad


def _records(heading: np.ndarray, spin: np.ndarray) -> list[NavRecord]:
    """A wheel's records: heading about down, the body turned about its axle (y) by ``spin``."""
    c = Rotation.from_euler("ZY", np.c_[heading, spin])
    return [NavRecord(float(t), NavState(float(t), 0.0, 0.0, 0.0, np.zeros(3), c[k]), "navigating", 1, k)
            for k, t in enumerate(T)]


def test_the_axle_heading_ignores_the_wheel_turning_about_its_axle():
    spin = 7.0 * T  # many turns: the body frame's pitch is anything
    assert np.allclose(axle_heading(_records(YAW, spin)), YAW, atol=1e-9)


def test_the_chassis_yaw_integrates_the_rate_about_down():
    down = np.array([0.3, -0.2, 0.93])
    down /= np.linalg.norm(down)
    t = np.arange(0.0, 60.0, 0.005)
    rate = 0.4 / 9.0 * np.cos(t / 9.0)  # of YAW's
    corrupt = np.zeros(len(t), bool)
    corrupt[5000] = True  # a corrupt row counts as no rotation, never as its garbage
    gyro = np.outer(rate, down)
    gyro[5000] = 1e30
    accel = np.tile(-9.81 * down, (len(t), 1))  # specific force at rest: up
    yaw = chassis_yaw(t, gyro, accel, corrupt)
    assert np.allclose(yaw, 0.4 * np.sin(t / 9.0), atol=1e-3)


def test_steered_wheels_depart_from_the_chassis_and_rear_ones_do_not():
    steer = 0.15 * np.sin(T / 3.0)  # a steering angle of up to 8.6 deg
    drift = 0.002 * T  # a gyro bias difference: taken off as the trend
    rear = _records(YAW + drift, 5.0 * T)
    front = _records(YAW + steer, 5.0 * T)
    d_rear = steering_departure(rear, T, YAW, 5.0)
    d_front = steering_departure(front, T, YAW, 5.0)
    assert d_rear < 1e-6
    assert abs(d_front - np.std(steer[T > 5.0])) < 0.02
    assert rear_pair({"IMU1": d_front, "IMU2": d_rear, "IMU3": d_front, "IMU4": d_rear},
                     {"IMU1": "wheel-right", "IMU2": "wheel-right", "IMU3": "wheel-left",
                      "IMU4": "wheel-left"}) == ["IMU2", "IMU4"]


def test_the_reference_path_is_the_roads_not_the_receivers_jitter():
    """A straight 100 m road and a 20 m radius quarter circle, fixes at 0.5 m spacing with 0.2 m
    jitter and a few jumps of 3 m: summed fix to fix the path is far longer; cleaned and counted in
    10 m steps it is the road's to 1 % and half a metre (closed forms: 100 m, 10 pi m)."""
    rng = np.random.default_rng(1)
    s = np.arange(0.0, 100.0, 0.5)
    for north, east, length in ((s, 0.0 * s, 100.0),
                                (20.0 * np.sin(s[s <= 10 * np.pi] / 20.0),
                                 20.0 * (1 - np.cos(s[s <= 10 * np.pi] / 20.0)), 10 * np.pi)):
        n = north + rng.normal(0.0, 0.2, len(north))
        e = east + rng.normal(0.0, 0.2, len(north))
        n[[15, 40, 41]] += 3.0
        raw = np.sum(np.hypot(np.diff(n), np.diff(e)))
        nc, ec = clean_track(n, e)
        # the jumps are gone (3 m before; a pair of them shifts the median by a fix spacing)
        assert np.max(np.abs(nc - north)[[15, 40, 41]]) < 1.5
        got = path_length(nc, ec)
        assert np.all(np.diff(got) >= 0.0)
        assert raw > 1.15 * length
        assert abs(got[-1] - length) < 0.01 * length + 0.5, (got[-1], length)
