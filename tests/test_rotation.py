import numpy as np

from rotmod.mount import wheel_mount
from rotmod.sim import rotation, trajectory


def test_index_pulses_fire_at_the_index_angle():
    prof = rotation.constant_rate(4.0, 10.0, ripple=0.05, jitter=0.01, seed=3)
    p = rotation.index_pulses(prof, 10.0, index_angle=0.3)
    assert len(p.t) > 35
    assert np.abs(prof.angle(p.t) - (0.3 + 2 * np.pi * p.turn)).max() < 1e-9
    assert np.all(p.direction == 1) and np.all(np.diff(p.turn) == 1)


def test_motor_slews_at_finite_acceleration_then_holds_setpoint():
    prof = rotation.MotorProfile(setpoints=[(0.5, 10.0), (5.0, 30.0)], duration=10.0, max_accel=20.0)
    assert abs(prof.rate(0.3)) < 1e-9  # at rest until the first setpoint
    assert abs(prof.rate(0.75) - 5.0) < 1e-3  # 20 rad/s^2 for 0.25 s
    assert abs(prof.rate(3.0) - 10.0) < 1e-6
    assert abs(prof.rate(5.5) - 20.0) < 1e-3
    assert abs(prof.rate(9.0) - 30.0) < 1e-6


def test_wheel_rolls_without_slip_and_mirrors():
    traj = trajectory.straight(200.0, 10.0)
    right = rotation.WheelProfile(traj, wheel_mount("right"), 0.3)
    left = rotation.WheelProfile(traj, wheel_mount("left"), 0.3)
    t = np.linspace(0, traj.duration, 50)
    s, _, _ = traj.motion(t)
    assert np.allclose(right.angle(t), -s / 0.3) and np.allclose(left.angle(t), s / 0.3)


def test_wheel_reversing_gives_pulses_of_both_directions(field_lap):
    prof = rotation.WheelProfile(field_lap, wheel_mount("right"), 0.3)
    p = rotation.index_pulses(prof, field_lap.duration)
    assert (p.direction > 0).sum() >= 5 and (p.direction < 0).sum() > 1000
    # revolutions: distance / circumference
    assert abs(len(p.t) - field_lap.path_length / (2 * np.pi * 0.3)) < 30


def test_pulse_jitter_is_applied():
    prof = rotation.constant_rate(1.0, 20.0)
    a = rotation.index_pulses(prof, 20.0)
    b = rotation.index_pulses(prof, 20.0, jitter_s=50e-6, seed=1)
    d = b.t - a.t
    assert 20e-6 < np.std(d) < 100e-6


def test_encoder_quantisation():
    prof = rotation.constant_rate(1.0, 2.0)
    t = np.linspace(0.5, 1.5, 40)
    e = rotation.encoder_angle(prof, t, 1024)
    err = prof.angle(t) - e
    assert np.all((err >= 0) & (err < 2 * np.pi / 1024))


def test_a_commanded_motor_slews_at_its_acceleration_and_keeps_its_past():
    """A new setpoint at t: the rate ramps at max_accel from the old one and holds the new; what
    the motor did before t is unchanged (the samples already sent stay true)."""
    m = rotation.MotorProfile(setpoints=[(0.0, 2.0)], duration=10.0, max_accel=4.0)
    t = np.array([0.5, 1.0, 2.0, 3.0, 4.0])
    before = m.angle(t[:2])
    m.command(1.0, 10.0)  # from 2 to 10 rad/s at 4 rad/s^2: 2 s of slewing
    # the grid (0.5 ms) rounds the kinks at the ramp's ends by a grid step's worth of acceleration
    assert np.allclose(m.rate(t), [2.0, 2.0, 6.0, 10.0, 10.0], atol=4.0 * m.grid_dt)
    # angle: 2 t to t = 1, then 2 + 2 tau + 2 tau^2, then linear at 10 rad/s
    assert np.allclose(m.angle(t), [1.0, 2.0, 2 + 2 + 2, 2 + 4 + 8, 14 + 10], atol=1e-6)
    assert np.array_equal(m.angle(t[:2]), before)
    m.command(3.5, 0.0)  # a later command replaces what follows it
    assert np.isclose(m.rate(7.0), 0.0) and np.isclose(m.angle(3.0), 14.0)


def test_an_open_ended_motor_equals_a_finite_one():
    """A motor running until stopped (its grid built in chunks as time is asked for) turns as one
    of a known duration; it keeps only the recent grid."""
    spin = [(0.0, 2 * np.pi * 4.0)]
    endless = rotation.MotorProfile(setpoints=spin, duration=np.inf, max_accel=25.0)
    finite = rotation.MotorProfile(setpoints=spin, duration=400.0, max_accel=25.0)
    t = np.arange(0.0, 390.0, 0.01)
    angle = np.concatenate([endless.angle(t[i:i + 1000]) for i in range(0, len(t), 1000)])
    assert np.abs(angle - finite.angle(t)).max() < 1e-6
    assert endless.grid_span[1] - endless.grid_span[0] < 250.0  # a bounded grid, however long it runs
