"""The CAN path equals the core: module frames through the host navigate as the samples through
the core alone, to the wire's quantisation; streaming equals batch; the worker process equals one."""

import dataclasses

import numpy as np
import pytest
from can_helpers import received

from dbc import candump
from evaluation.field_test import core_navigation
from host_stack.assemble import IncrementAssembler
from host_stack.decode import FrameDecoder
from host_stack.pipeline import run_host
from module_fw import simulation
from rotmod import earth
from rotmod.mount import platform_mount
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments
from rotmod.revolution.encoderless_index import AxisGyroIndex, pulses_from_axis_gyro
from rotmod.revolution.stream import RevolutionStream
from rotmod.sim import rotation, scenario

QUANTUM = 2 * np.pi / 2**18  # the angle grid the module reports cut angles on


def _position_errors(run, track):
    lat = np.array([r.state.lat for r in run.records])
    lon = np.array([r.state.lon for r in run.records])
    n = min(len(lat), len(track.lat) - 1)
    d = earth.lla_difference_ned(lat[:n], lon[:n], 0.0, track.lat[1:n + 1], track.lon[1:n + 1], 0.0)
    return np.hypot(d[:, 0], d[:, 1])


def _attitude_errors(run, track):
    from scipy.spatial.transform import Rotation

    n = min(len(run.records), len(track.t) - 1)
    q = Rotation.from_quat([r.state.c_nb.as_quat() for r in run.records[:n]])
    return np.rad2deg((q * track.c_nb[1:n + 1].inv()).magnitude())


@pytest.mark.parametrize("kind,mount", [("field", "wheel"), ("static", "vertical"), ("field", "chassis"),
                                        pytest.param("field", "reoriented", marks=pytest.mark.slow)])
def test_can_path_equals_core_pipeline_to_quantisation(kind, mount, wheel):
    sc, frames = wheel if (kind, mount) == ("field", "wheel") else \
        (lambda s: (s, list(simulation.ecu_frames(s))))(scenario.build(kind, mount, seed=1))
    run = run_host(received(frames), sc.nav)
    core = core_navigation(sc, QUANTUM)
    assert abs(len(run.records) - (len(core.t) - 1)) <= 1
    assert _position_errors(run, core).max() < 0.01  # metres
    assert _attitude_errors(run, core).max() < 0.001  # degrees
    assert run.report()["frames_rejected_total"] == 0


def test_can_path_equals_a_second_method_on_the_same_increments():
    """Host (closure off) against the inertial-frame batch solver on the core's increments.

    Independent of the navigator: the batch solver integrates in the inertial frame
    with its own gravitation model, from the host's first state after levelling. The
    longitudinal platform: its policy has no standstill hold, so with closure off the
    host integrates the increments as they are.
    """
    import dataclasses

    from conftest import mount_to_body

    from rotmod.nav.strapdown import integrate_batch
    from rotmod.types import NavState

    sc = scenario.build("field", "longitudinal", seed=1)
    frames = list(simulation.ecu_frames(sc))
    cfg = dataclasses.replace(sc.nav, closure=False)
    run = run_host(received(frames), cfg)
    cuts = make_cuts(sc.samples, sc.pulses, stall_timeout=sc.stall_timeout, angle_quantum=QUANTUM)
    inc = revolution_increments(sc.samples, cuts)
    k = int(np.searchsorted(inc.t1, inc.t0[0] + cfg.align_s - 1e-6)) + 1  # the levelling period
    r0 = run.records[k - 1]
    st0 = NavState(r0.t, r0.state.lat, r0.state.lon, r0.state.alt, r0.state.velocity_n, r0.state.c_nb)
    th, dv = mount_to_body(inc, sc.mount.c_bm)
    t_b = np.concatenate([inc.t0[k:k + 1], inc.t1[k:]])
    batch = integrate_batch(st0, t_b, th[k:], dv[k:], vertical="hold")
    lat = np.array([r.state.lat for r in run.records[k - 1:]])
    lon = np.array([r.state.lon for r in run.records[k - 1:]])
    n = min(len(lat), len(batch.lat))
    d = earth.lla_difference_ned(lat[:n], lon[:n], 0.0, batch.lat[:n], batch.lon[:n], 0.0)
    hz = np.hypot(d[:, 0], d[:, 1])
    truth = scenario.truth(sc)
    t = np.array([r.t for r in run.records[k - 1:]])[:n]
    dt = earth.lla_difference_ned(lat[:n], lon[:n], 0.0, np.interp(t, truth.t, truth.lat),
                                  np.interp(t, truth.t, truth.lon), 0.0)
    err = np.hypot(dt[:, 0], dt[:, 1])
    assert n > 1000 and err[-1] > 1000.0  # a long drive with a km-scale unaided error ...
    assert np.all(hz < 0.01 + 2e-3 * err)  # ... on which the two methods agree to a 500th of it


def test_stream_equals_batch_revolution_processing(wheel):
    sc, _ = wheel
    start = (sc.samples.t[0], sc.start_angle)
    cuts = make_cuts(sc.samples, sc.pulses, stall_timeout=0.5, start=start)
    batch = revolution_increments(sc.samples, cuts)
    stream = RevolutionStream(0.01, stall_timeout=0.5, start=start)
    out, j, most = [], 0, 0
    for k in range(len(sc.samples)):
        while j < len(sc.pulses.t) and sc.pulses.t[j] < sc.samples.t[k + 1]:
            stream.add_pulse(sc.pulses.t[j], sc.pulses.direction[j])
            j += 1
        out += stream.add_sample(sc.samples.t[k], sc.samples.t[k + 1], sc.samples.dtheta[k],
                                 sc.samples.dv[k], sc.samples.saturated[k])
        most = max(most, stream.buffered_samples)
    assert len(out) == len(batch)
    assert np.abs(np.array([o.dtheta_m for o in out]) - batch.dtheta_m).max() < 1e-9
    assert np.array_equal([o.full for o in out], batch.full)
    assert most < 120  # bounded: one slow revolution or stall interval plus the look-ahead


def test_encoder_less_index_matches_the_batch_function():
    from rotmod.sim import imu_sim, trajectory

    traj = trajectory.static(12.0)
    prof = rotation.constant_rate(3.0, 12.0, phi0=0.2)
    s = imu_sim.simulate_imu(traj, platform_mount("vertical"), prof, imu_sim.sample_times(10, 100))
    batch = pulses_from_axis_gyro(s, phi0=0.2)
    idx = AxisGyroIndex(0.2)
    ev = [e for k in range(len(s)) for e in idx.add_sample(s.t[k], s.t[k + 1], s.dtheta[k, 2])]
    assert np.allclose([e[0] for e in ev], batch.t, atol=1e-12)


def test_a_bias_taken_back_at_a_stop_never_crosses_the_mark_back_silently():
    """A wheel at rest just above the mark, its axis gyro's bias drifting it across: one event
    down. The module takes the stop's drift back (bias, not rotation), but not across the mark:
    the cut schedule counts marks by the events' directions, and the next drift down would
    otherwise be a second event down, a full turn in the schedule. A real turn down still gives
    the next mark's event."""
    idx = AxisGyroIndex(1e-4)
    assert [d for _, d in idx.add_sample(0.0, 0.5, -2e-4)] == [-1]
    idx.take_back(-2e-4)  # what the axis gyro integrated over the stop
    assert idx.g < 0.0
    assert idx.add_sample(0.5, 1.0, -2e-4) == []  # still below the mark: no second event
    ev = idx.add_sample(1.0, 2.0, -2 * np.pi)  # the wheel rolls back a turn
    assert [d for _, d in ev] == [-1]
    # the simulated encoder-less wheel whose start angle lies just above the mark (seed 2): the
    # module's cuts hold one angle through the first stop (a turn of -2 pi in 0.03 s before)
    sc = scenario.build("field", "wheel-encoderless", 2)
    cuts = make_cuts(sc.samples, sc.pulses, sc.mount.index_angle, sc.stall_timeout,
                     start=(float(sc.samples.t[0]), sc.start_angle))
    at_rest = cuts.t < 9.0
    assert np.ptp(cuts.angle[at_rest]) < 0.01, cuts.angle[at_rest]


def test_totals_never_stray_more_than_one_lsb(wheel):
    sc, frames = wheel
    run = run_host(received(frames), sc.nav)
    a = IncrementAssembler()
    d = FrameDecoder()
    incs = [i for m in frames if (x := d.decode(m)) for i in a.add(x)]
    core = revolution_increments(
        sc.samples, make_cuts(sc.samples, sc.pulses, stall_timeout=0.5,
                                         start=(sc.samples.t[0], sc.start_angle),
                                         angle_quantum=2 * np.pi / 2**18))
    err = np.cumsum(np.array([i.dtheta_m for i in incs]) - core.dtheta_m[:len(incs)], axis=0)
    assert np.abs(err).max() <= 1e-8 + 1e-12  # one LSB of the rotation totals
    assert run.navigated


def test_can_path_equals_core_with_the_aiding_filter():
    """The filter on, GNSS for 30 s: the host through CAN equals the core pipeline, accuracy included."""
    from rotmod.nav.policy import AIDING_MODES

    sc = scenario.build("field", "wheel", seed=2, updates=AIDING_MODES["aided"], gnss_until=30.0)
    frames = list(simulation.ecu_frames(sc))
    run = run_host(received(frames), sc.nav, fixes=scenario.gnss_fixes(sc))
    core = core_navigation(sc, QUANTUM)
    assert abs(len(run.records) - (len(core.t) - 1)) <= 1
    assert _position_errors(run, core).max() < 0.01
    assert _attitude_errors(run, core).max() < 0.001
    sig_host = run.records[-1].state.sigma_h
    sig_core = np.sqrt(np.trace(core.p_horizontal[len(run.records)]))
    assert np.isfinite(sig_host) and abs(sig_host - sig_core) < 1e-3 * sig_core
    assert {r.aiding for r in run.records} == {"gnss", "odometry"}


def test_a_log_read_in_a_worker_process_navigates_exactly_as_in_one(tmp_path, wheel):
    """The front end in a worker process (a LogFile on two cores) hands over the same increments:
    the track and every counter of the report equal the in-process run's, damaged lines included."""
    from host_stack.front_end import LogFile
    from rotmod.nav.policy import AIDING_MODES

    sc, frames = wheel
    path = tmp_path / "drive.log"
    candump.write_log(frames[:9000], path)
    lines = path.read_text().splitlines(keepends=True)
    lines[500] = "garbage\n"
    lines[4000] = lines[4000].replace("#", "#FF", 1)  # a data field of the wrong length
    path.write_text("".join(lines))
    cfg = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
    fixes = scenario.gnss_fixes(sc)
    a = run_host(LogFile(path), cfg, tmp_path / "a", fixes=fixes, workers=1)
    b = run_host(LogFile(path), cfg, tmp_path / "b", fixes=fixes, workers=2)
    assert a.report()["frames_rejected"]["unreadable_line"] == a.front.unreadable_count == 2
    assert a.report() == b.report() and len(a.track) > 100
    for x, y in zip(a.track.arrays(), b.track.arrays()):
        assert np.array_equal(x, y)
    assert (tmp_path / "a" / "nav.csv").read_text() == (tmp_path / "b" / "nav.csv").read_text()


def test_the_worker_may_read_a_megabyte_ahead_where_the_kernel_allows():
    """The pipe from the front-end worker is widened (Linux: up to /proc/sys/fs/pipe-max-size), so
    that the worker is not held a block behind the navigation; elsewhere it keeps its default."""
    import multiprocessing
    from pathlib import Path

    from host_stack import front_end

    fcntl = pytest.importorskip("fcntl")
    if not hasattr(fcntl, "F_GETPIPE_SZ"):
        pytest.skip("no pipe sizes on this system")
    limit = int(Path("/proc/sys/fs/pipe-max-size").read_text())
    parent, child = multiprocessing.Pipe(duplex=False)
    try:
        before = fcntl.fcntl(parent.fileno(), fcntl.F_GETPIPE_SZ)
        front_end._widen(parent)
        after = fcntl.fcntl(child.fileno(), fcntl.F_GETPIPE_SZ)  # one pipe: either end says it
    finally:
        parent.close()
        child.close()
    assert after == (front_end.PIPE_BYTES if limit >= front_end.PIPE_BYTES else before)


def test_a_failure_in_the_worker_process_is_raised_with_its_cause(tmp_path, wheel, monkeypatch):
    from host_stack import front_end

    sc, frames = wheel
    path = tmp_path / "drive.log"
    candump.write_log(frames[:500], path)

    def broken(_path):
        yield from ()
        raise MemoryError("no room")  # what the front end cannot report as a bad line

    monkeypatch.setattr(front_end, "read_columns", broken)  # the forked worker has it too
    with pytest.raises(RuntimeError, match="MemoryError: no room"):
        run_host(front_end.LogFile(path), sc.nav, workers=2)
