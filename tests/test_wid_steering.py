"""Which wheels steer: a wheel's heading against the chassis IMU's yaw, on synthetic drives; and
the GNSS track's own length and sigma."""

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.wid.reference import (
    axle_heading,
    chassis_yaw,
    clean_track,
    path_length,
    rear_pair,
    steering_departure,
    track_sigma,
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


def test_a_tracks_sigma_is_what_it_disagrees_with_the_wheel_by():
    """Points at 5 Hz along a road driven at 3 m/s, after 10 s at rest, each off by a normal error of
    0.05 or 0.3 m on north and east: measured against the distance the wheel rolled, the track's sigma
    comes back to 10 % (the steps at rest left out: there the wheel's distance says nothing)."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 130.0, 0.2)
    rolled = 3.0 * np.clip(t - 10.0, 0.0, None)
    heading = 0.3 * np.sin(t / 15.0)  # a winding road: the along-track direction changes
    north = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1]) * np.diff(rolled))])
    east = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1]) * np.diff(rolled))])
    for sigma in (0.05, 0.3):
        got = track_sigma(t, north + rng.normal(0.0, sigma, len(t)), east + rng.normal(0.0, sigma, len(t)),
                          t, rolled)
        assert abs(got / sigma - 1.0) < 0.1, (got, sigma)
    assert track_sigma(t[:40], north[:40], east[:40], t[:40], rolled[:40]) is None  # at rest throughout


def test_the_nees_allows_for_the_antenna_turning_about_the_hub():
    """After the window the navigated hub sits where the fixes put the antenna; as the car turns by
    ``a`` the antenna moves from there by ``2 L sin(a/2)`` in a direction not known. With the
    navigation's own error nil, each record's NEES against the antenna is then 2 exactly (the two
    degrees of freedom), whichever way the lever arm points: the scorer puts half the square on
    north and half on east."""
    from evaluation.scoring import Reference
    from evaluation.wid.reference import WidReference
    from evaluation.wid.run import NeesLog
    from rotmod import earth

    lat0, lon0, lever, after = 0.5, 0.6, 1.5, 10.0
    t = np.arange(0.0, 60.0, 0.5)
    yaw = np.where(t > after, 0.05 * (t - after), 0.0)  # the car turns 2.5 rad after the window
    rn, re = earth.principal_radii(lat0)
    for direction in np.linspace(0.0, 2 * np.pi, 7)[:-1]:
        arm = lever * np.c_[np.cos(yaw + direction), np.sin(yaw + direction)]  # antenna from hub, N/E
        error = arm[0] - arm  # the hub navigated at the antenna's place of the window's end
        log = NeesLog()
        for k, tk in enumerate(t):
            lat, lon = lat0 + error[k, 0] / rn, lon0 + error[k, 1] / (re * np.cos(lat0))
            state = NavState(float(tk), lat, lon, 0.0, np.zeros(3), Rotation.from_euler("Z", yaw[k]),
                             p_horizontal=np.eye(2) * 1e-8)
            log.add(NavRecord(float(tk), state, "navigating", 1, k))
        track = Reference(t, np.full(len(t), lat0), np.full(len(t), lon0), np.zeros(len(t)))
        ref = WidReference([], track, np.zeros(len(t)), 0.0, 0.0, after, 1e-3, lat0, lon0, 0.0, 0.0)
        assert abs(log.mean(ref, after, lever) - 2.0) < 0.02
