"""The two-position mechanism: schedule, servo, the main IMU into the rotating frame, the estimates."""

import dataclasses

import numpy as np
import pytest

from dbc.increment_codec import IncrementCodec
from evaluation import static_test
from module_fw.ecu import EcuConfig
from rotmod.reorientation import QUARTER, Reorientation, along_axis, position_matrix, position_rotation
from rotmod.revolution.reoriented import SensorBiasEstimator, rotor_samples
from rotmod.sim.imu_errors import ImuErrorState, SensorSpec, corrupt, preset
from rotmod.sim.servo import Servo
from rotmod.types import ImuSamples, Increment


def test_schedule_steps_positions_and_turns():
    s = Reorientation(dwell_s=10.0, turn_s=0.5, sequence="four", startup_s=2.0)
    starts = [float(s.step_start(k)) for k in range(7)]
    assert starts == [0.0, 2.5, 5.0, 7.5, 10.0, 20.5, 31.0]
    assert list(s.step(np.array(starts) + 0.1)) == list(range(7))
    assert list(s.position(np.array(starts) + 0.1)) == [0, 1, 2, 3, 0, 1, 2]
    a, b = s.turn_window(np.arange(5))
    assert np.allclose(b, starts[1:6]) and np.allclose(b - a, 0.5)
    assert s.in_transit(9.6, 9.7) and s.in_transit(10.0, 10.04) and not s.in_transit(12.0, 12.01)
    assert not s.in_transit(9.46, 9.47, guard=False) and s.in_transit(9.46, 9.47)  # the guard
    two = Reorientation(dwell_s=10.0, sequence="two", startup_s=0.0)
    assert list(two.position([1.0, 11.0, 22.0, 33.0])) == [0, 1, 0, 1]
    for bad in ({"sequence": "three"}, {"dwell_s": 0.0}, {"turn_s": -1.0}, {"startup_s": -1.0}):
        with pytest.raises(ValueError):
            Reorientation(**bad)


def test_position_maps_are_exact_rotations_and_name_the_axis_sensor():
    for q in range(4):
        m = position_matrix(q)
        assert np.array_equal(m @ m.T, np.eye(3)) and np.linalg.det(m) == 1.0
        assert np.allclose(m, position_rotation(q).as_matrix(), atol=1e-15)
    assert [along_axis(q) for q in range(4)] == [(2, 1.0), (1, 1.0), (2, -1.0), (1, -1.0)]


def test_servo_sits_on_its_positions_and_moves_between():
    s = Reorientation(dwell_s=5.0, turn_s=0.5, sequence="four", startup_s=0.0)
    servo = Servo(s, seed=1)
    hold = np.array([1.0, 6.5, 12.0, 17.5])  # well inside each stay
    assert np.allclose(np.mod(servo.angle(hold), 2 * np.pi), QUARTER * np.arange(4), atol=1e-12)
    mid = servo.angle(np.array([5.25]))[0]
    assert 0.2 < mid < QUARTER - 0.2
    assert np.allclose(servo.sensor_turn(hold[1:2]).as_matrix()[0], position_matrix(1), atol=1e-12)


@pytest.fixture(scope="module")
def run():
    st = static_test.StaticTestSettings(duration_s=80.0, reorientation_s=15.0)
    return static_test.simulate_run("reoriented", 3, st)


def _with_errors(run, spec, seed, exact):
    return ImuSamples(exact.t, *corrupt(ImuErrorState.draw(spec, seed), exact.dt, exact.dtheta, exact.dv))


def test_zero_error_sensors_give_the_rotating_frame_exactly(run):
    """Error-free IMUs: the main IMU mapped for each position and the auxiliary IMU over the
    turns reproduce the rotating frame's exact samples; without the auxiliary IMU, the main one
    mapped through the servo's angle (here its commanded one, a servo without timing errors)."""
    rotor, tags = rotor_samples(run.main_exact, run.exact, run.pulse_t, run.schedule, correct=False)
    assert np.abs(rotor.dtheta - run.exact.dtheta).max() < 1e-12
    assert np.abs(rotor.dv - run.exact.dv).max() < 1e-12
    assert tags.aux.any() and np.array_equal(tags.aux, tags.standin)
    schedule = dataclasses.replace(run.schedule, use_aux=False)
    from rotmod.sim.imu_sim import simulate_imu
    from rotmod.sim.scenario import turntable
    from rotmod.sim.trajectory import static

    st = static_test.StaticTestSettings()
    mount, prof = turntable("horizontal", 81.0, 3, st.rotation_hz, st.ripple, st.rate_jitter)
    exact_servo = Servo(schedule, 0, timing_sigma=0.0, duration_sigma=0.0)
    main = simulate_imu(static(81.0, heading=np.deg2rad(st.heading_deg)), mount, prof, run.exact.t,
                        exact_servo.sensor_turn)
    rotor, tags = rotor_samples(main, None, run.pulse_t, schedule, correct=False)
    assert not tags.aux.any() and tags.standin.any()
    assert np.abs(rotor.dtheta - run.exact.dtheta).max() < 1e-9
    assert np.abs(rotor.dv - run.exact.dv).max() < 1e-9


def _along_axis_residual(run, spec, schedule):
    """Mean error of the rotating frame's axis component (rad/s, m/s^2) once every sensor has
    lain across the axis both ways (after the first pass), and the estimator."""
    main = _with_errors(run, spec, 7, run.main_exact)
    est = SensorBiasEstimator(balanced=schedule.sequence == "four")
    rotor, tags = rotor_samples(main, run.exact, run.pulse_t, schedule, estimator=est)
    keep = (rotor.t[:-1] > float(schedule.step_start(4))) & ~tags.standin
    dt = rotor.dt[keep].sum()
    return ((rotor.dtheta - run.exact.dtheta)[keep, 2].sum() / dt,
            (rotor.dv - run.exact.dv)[keep, 2].sum() / dt, est)


def test_the_accelerometer_along_the_axis_loses_its_bias_the_gyro_keeps_it_for_closure(run):
    """Turn-on biases only: along the axis the accelerometer's error is that of the estimate from
    its revolution sums while it lay across, a few per cent of the bias (without: all of it). The
    gyro's is estimated as well but left for the host's closure, which sees its whole error."""
    m = preset("mti1")
    spec = dataclasses.replace(m, gyro=SensorSpec(bias_repeatability=m.gyro.bias_repeatability),
                               accel=SensorSpec(bias_repeatability=m.accel.bias_repeatability))
    bias = ImuErrorState.draw(spec, 7)
    _g, a, est = _along_axis_residual(run, spec, run.schedule)
    assert abs(a) < 0.05 * np.abs(bias.accel.bias[1:]).min()
    # left as it is: position 0 holds sensor z's bias
    main = _with_errors(run, spec, 7, run.main_exact)
    rotor, tags = rotor_samples(main, run.exact, run.pulse_t, run.schedule)
    held = (tags.position == 0) & ~tags.standin & (rotor.t[:-1] > float(run.schedule.step_start(4)))
    in_0 = (rotor.dtheta - run.exact.dtheta)[held, 2].sum() / rotor.dt[held].sum()
    assert abs(in_0 - bias.gyro.bias[2]) < 0.02 * abs(bias.gyro.bias[2])
    for j in (1, 2):
        assert abs(est.along(j)[0] - bias.gyro.bias[j]) < 0.03 * abs(bias.gyro.bias[j])
        assert abs(est.along(j)[1] - bias.accel.bias[j]) < 0.05 * abs(bias.accel.bias[j])
    main = _with_errors(run, spec, 7, run.main_exact)
    raw, tags = rotor_samples(main, run.exact, run.pulse_t, run.schedule, correct=False)
    keep = ~tags.standin
    dt = raw.dt[keep].sum()
    assert abs((raw.dv - run.exact.dv)[keep, 2].sum() / dt) > 0.3 * np.abs(bias.accel.bias[1:]).min()


def test_four_positions_cancel_the_misalignment_coupling_two_do_not(run):
    """Gyro misalignment only: across the axis a sensor reads m W of the modulation rate, which
    the two-position sequence takes for bias; with the axis along +z and -z it averages out."""
    m = preset("mti1")
    spec = dataclasses.replace(m, gyro=SensorSpec(misalignment=m.gyro.misalignment), accel=SensorSpec())
    _, _, four = _along_axis_residual(run, spec, run.schedule)
    two_run = static_test.simulate_run("reoriented", 3, static_test.StaticTestSettings(
        duration_s=80.0, reorientation_s=15.0, sequence="two"))
    _, _, two = _along_axis_residual(two_run, spec, two_run.schedule)
    coupling = m.gyro.misalignment * 2 * np.pi * 0.5  # m W at 0.5 rev/s, one sigma
    for j in (1, 2):  # the true bias is zero: what the estimate holds is the coupling
        assert abs(four.along(j)[0]) < 0.05 * coupling
    assert max(abs(two.along(j)[0]) for j in (1, 2)) > 0.3 * coupling


def test_estimator_takes_off_what_a_changing_vehicle_motion_leaves():
    """A sensor across the axis while the mount-frame force ramps: the plain sums hold
    B (f_end - f_start) / W; the estimate with it taken off is the bias."""
    w, T, n = 2 * np.pi / 0.25, 0.25, 80
    bias = np.array([0.01, -0.02, 0.0])
    est = SensorBiasEstimator(index_angle=0.3)
    dt = 1e-4
    for r in range(n):
        tau = np.arange(0.0, T, dt) + 0.5 * dt
        t = r * T + tau
        f = np.stack([0.5 * t / (n * T), 0.0 * t], axis=1)  # x ramps by 0.5 m/s^2 over the stay
        phi = 0.3 + w * tau
        s = np.stack([np.cos(phi) * f[:, 0] + np.sin(phi) * f[:, 1],
                      -np.sin(phi) * f[:, 0] + np.cos(phi) * f[:, 1]], axis=1)
        sums = np.concatenate([np.zeros(3), [*(s.sum(axis=0) * dt), 0.0] + bias * T])
        est.add_revolution(0, 0, T, sums, np.array([0.0, 0.0, f[:, 0].mean(), 0.0]), w)
    got = est.across(0, 0)[1], est.across(0, 1)[1]
    plain = est._dwell[0].sums[3:5] / est._dwell[0].time
    assert np.abs(plain - bias[:2]).max() > 7e-4  # 0.5 m/s^2 / W over the 20 s stay
    assert np.abs(np.array(got) - bias[:2]).max() < 1e-4


def test_position_and_turn_flags_go_through_the_frames():
    codec = IncrementCodec()
    inc = Increment(seq=5, t0=1.0, t1=1.25, turn=2 * np.pi, angle1=2 * np.pi, dtheta_m=np.zeros(3),
                    dv_m=np.zeros(3), sum_dtheta_s=np.zeros(3), sum_dv_s=np.zeros(3), position=3,
                    reoriented=True, aux=True, full=True, end_pulse=True)
    frames = codec.encode(inc, np.zeros(3), np.zeros(3))
    from dbc import database

    db = database()
    raw = {}
    for name, values, scaled in frames:
        msg = db.get_message_by_name(name)
        full = {s.name: 0 for s in msg.signals} | values
        data = msg.encode(full, scaling=scaled)
        raw[name] = msg.decode(data, decode_choices=False, scaling=False)
    tot = codec.read(raw)
    assert tot.position == 3 and tot.flags["Reorientation"] == 1 and tot.flags["AuxImu"] == 1


def test_reorientation_needs_an_index_sensor():
    with pytest.raises(ValueError, match="index sensor"):
        EcuConfig(index="axis_gyro", reorientation=Reorientation())
    with pytest.raises(ValueError, match="index sensor"):
        EcuConfig(rotating=False, reorientation=Reorientation())


def test_a_live_reoriented_platform_module_turns_its_imu_and_the_host_navigates(tmp_path):
    """The module on a live platform (``rotmod ecu field --mount reoriented``): its servo follows
    the module's schedule, the auxiliary IMU reads along, every position and the turn flags go
    out, and the host takes every frame and navigates them."""
    import can

    from host_stack.pipeline import run_host
    from host_stack.receive import Received
    from module_fw.canopen.device import ModuleDevice
    from module_fw.sources import platform_source
    from rotmod.sim import scenario

    sc = scenario.build("field", "reoriented", seed=0)
    channel = "live-reoriented"
    dev_bus, spy = (can.Bus(interface="virtual", channel=channel) for _ in range(2))
    device = ModuleDevice(dev_bus, tmp_path / "store.json", source=platform_source(sc),
                          base=EcuConfig.for_scenario(sc), realtime=False, self_start=True)
    device.set_scenario_defaults(sc)
    try:
        device.boot()
        for t in np.arange(1.0, 41.0):
            device.step(float(t))
        frames = []
        while (m := spy.recv(0)) is not None:
            frames.append(m)
    finally:
        device.network.notifier.stop()
        device.node.nmt.stop_heartbeat()
        dev_bus.shutdown()
        spy.shutdown()
    from dbc import database

    rot_y = database().get_message_by_name("ROTMOD_ROT_Y")
    positions = {rot_y.decode(m.data)["Position"] for m in frames if m.arbitration_id == rot_y.frame_id}
    assert positions == {0, 1, 2, 3} and device.ecu.aux_samples > 0
    module = [m for m in frames if 0x110 <= m.arbitration_id <= 0x11F]
    run = run_host([Received(m, f"frame {i}") for i, m in enumerate(module)], sc.nav)
    rep = run.report()
    assert rep["frames_rejected_total"] == 0 and rep["increments"] > 100
    assert np.isfinite(run.records[-1].state.lat)
