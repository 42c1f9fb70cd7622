import numpy as np
import pytest

from rotmod import earth
from rotmod.sim import trajectory


def test_field_route_is_the_papers(field_lap):
    t = np.arange(0.0, field_lap.duration, 0.05)
    _, v, _ = field_lap.motion(t)
    assert 1900 < field_lap.path_length < 2100
    assert abs(v.max() - 50 / 3.6) < 1e-6 and v.min() < -1.0  # 50 km/h, and a reversing manoeuvre
    assert np.sum(np.abs(v) < 1e-6) * 0.05 > 20  # stops
    st = field_lap.state(np.array([0.0, field_lap.duration]))
    d = earth.lla_difference_ned(st.lat[1], st.lon[1], st.alt[1], st.lat[0], st.lon[0], st.alt[0])
    assert np.hypot(d[0], d[1]) < 0.1  # a closed loop: it can be driven again and again
    dpsi = st.heading[1] - st.heading[0]
    assert np.isclose(np.cos(dpsi), 1.0) and abs(np.sin(dpsi)) < 1e-9


def test_velocity_is_the_derivative_of_position(field_lap):
    t = np.array([31.0, 52.3, 140.7])
    h = 1e-3
    a, b = field_lap.state(t - h), field_lap.state(t + h)
    d = earth.lla_difference_ned(b.lat, b.lon, b.alt, a.lat, a.lon, a.alt) / (2 * h)
    assert np.allclose(d, field_lap.state(t).velocity_n, atol=1e-5)


def test_heading_rate_is_curvature_times_speed():
    c = trajectory.circle(radius=40.0, speed=8.0, laps=1.0)
    st = c.state(np.array([40.0]))
    assert np.isclose(st.heading_rate[0], 8.0 / 40.0)


def test_simple_trajectories_and_static():
    for traj in (trajectory.straight(), trajectory.circle(), trajectory.figure_eight()):
        assert traj.duration > 10 and traj.path_length > 100
    st = trajectory.static(10.0).state(np.array([0.0, 9.0]))
    assert np.all(st.velocity_n == 0) and st.lat[0] == st.lat[1]


def test_gnss_noise_and_rate(field_lap):
    g = trajectory.simulate_gnss(field_lap, rate_hz=5.0, sigma_h=0.5, seed=1)
    assert np.isclose(np.diff(g["t"]).mean(), 0.2)
    st = field_lap.state(g["t"])
    d = earth.lla_difference_ned(g["lat"], g["lon"], g["alt"], st.lat, st.lon, st.alt)
    assert abs(np.std(d[:, 0]) - 0.5) < 0.05 and abs(np.std(d[:, 1]) - 0.5) < 0.05


def test_the_weave_is_half_a_metre_at_half_a_hertz_and_half_a_g():
    """The weave route: 30 km/h, a sine 0.5 m to either side at 0.5 Hz (about 0.5 g at its peaks),
    from rest and back to rest, the road's heading the same after it as before."""
    w = trajectory.weave_route()
    t = np.arange(0.0, w.duration, 0.05)
    s, v, _ = w.motion(t)
    _, kappa, _ = w.geometry(s)
    assert np.isclose(v.max(), 30 / 3.6) and v[0] == 0.0 and v[-1] == 0.0
    assert 0.45 < np.abs(v**2 * kappa).max() / 9.81 < 0.55
    weaving = (s > 120.0) & (s < w.path_length - 120.0)  # past the lead-in and the half weave into it
    st = w.state(t[weaving])
    north = earth.lla_difference_ned(st.lat, st.lon, st.alt, st.lat[0], st.lon[0], st.alt[0])[:, 0]
    assert 0.45 < 0.5 * (north.max() - north.min()) < 0.55  # heading east: north is the lateral offset
    spectrum = np.abs(np.fft.rfft(north - north.mean()))
    assert np.isclose(np.fft.rfftfreq(len(north), 0.05)[np.argmax(spectrum)], 0.5, atol=0.02)
    ends = w.state(np.array([0.0, w.duration]))
    assert abs(ends.heading[1] - ends.heading[0]) < 1e-9
    assert trajectory.weave_route(2).path_length - w.path_length == pytest.approx(
        trajectory.WEAVES_PER_LAP * 30 / 3.6 / trajectory.WEAVE_HZ)


def test_the_wid_route_is_a_wid_trial_s_drive():
    """The WID-like route: about 190 m from rest to rest at up to 4 m/s, 10 s still at either end
    (the levelling's), turned right by a quarter, and open: its end far from its start, as the
    trials' (their end 143-149 m from a 184-191 m drive's start)."""
    w = trajectory.wid_route()
    assert 180.0 < w.path_length < 200.0 and 60.0 < w.duration < 130.0
    t = np.arange(0.0, w.duration, 0.05)
    _, v, _ = w.motion(t)
    assert np.isclose(v.max(), 4.0) and v.min() >= 0.0 and v[0] == 0.0 and v[-1] == 0.0
    assert np.all(v[t < 10.0] == 0.0) and np.all(v[t > w.duration - 10.0] == 0.0)
    ends = w.state(np.array([0.0, w.duration]))
    assert np.isclose(ends.heading[1] - ends.heading[0], np.pi / 2)
    d = earth.lla_difference_ned(ends.lat[1], ends.lon[1], ends.alt[1], ends.lat[0], ends.lon[0], ends.alt[0])
    assert np.hypot(d[0], d[1]) > 0.7 * w.path_length
    with pytest.raises(ValueError, match="one drive"):
        trajectory.wid_route(2)
