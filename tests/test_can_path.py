"""The CAN path end to end: module ECU -> frames -> host, against the core pipeline alone."""

import dataclasses
import time
import xml.etree.ElementTree as ET

import can
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dbc
from dbc import candump
from host_stack.assemble import IncrementAssembler
from host_stack.decode import FrameDecoder
from host_stack.pipeline import run_host
from host_stack.receive import Received, read_log
from module_fw import simulation
from rotmod import earth
from rotmod.mount import platform_mount
from rotmod.protocols.field_test import core_navigation
from rotmod.revolution.cuts import AxisGyroIndex, make_cuts, pulses_from_axis_gyro
from rotmod.revolution.demodulation import revolution_increments
from rotmod.revolution.stream import RevolutionStream
from rotmod.sim import rotation, scenario
from rotmod_cli.main import main

QUANTUM = 2 * np.pi / 2**18  # the angle grid the module reports cut angles on


@pytest.fixture(scope="module")
def wheel():
    sc = scenario.build("field", "wheel", seed=0)
    return sc, list(simulation.ecu_frames(sc))


def _received(frames):
    return [Received(m, f"frame {i}") for i, m in enumerate(frames)]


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
                                        ("field", "reoriented")])
def test_can_path_equals_core_pipeline_to_quantisation(kind, mount, wheel):
    sc, frames = wheel if (kind, mount) == ("field", "wheel") else \
        (lambda s: (s, list(simulation.ecu_frames(s))))(scenario.build(kind, mount, seed=1))
    run = run_host(_received(frames), sc.nav)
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
    run = run_host(_received(frames), cfg)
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
    run = run_host(_received(frames), sc.nav)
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


def _corrupt(frames, rng, kind, rate):
    out = []
    for m in frames:
        r = rng.random()
        if kind == "flip" and r < rate:
            data = bytearray(m.data)
            data[rng.integers(8)] ^= 1 << int(rng.integers(8))
            out.append(can.Message(arbitration_id=m.arbitration_id, data=data, timestamp=m.timestamp,
                                   is_extended_id=False))
            continue
        if kind == "drop" and r < rate:
            continue
        out.append(m)
        if kind == "dup" and r < rate:
            out.append(m)
    return out


def test_flipped_bits_are_rejected_exactly_as_lost_frames(wheel):
    sc, frames = wheel
    rng = np.random.default_rng(3)
    flipped = _corrupt(frames, rng, "flip", 0.02)
    kept = [m for m, f in zip(frames, flipped) if bytes(m.data) == bytes(f.data)]
    a = run_host(_received(flipped), sc.nav)
    b = run_host(_received(kept), sc.nav)
    assert a.report()["frames_rejected"]["crc"] == len(frames) - len(kept)
    pa = np.array([[r.state.lat, r.state.lon] for r in a.records])
    pb = np.array([[r.state.lat, r.state.lon] for r in b.records])
    assert np.array_equal(pa, pb)  # a corrupted frame is never used, only counted


@pytest.mark.parametrize("kind,rate", [("drop", 0.01), ("drop", 0.10), ("dup", 0.05)])
def test_loss_and_duplicates_are_detected_and_navigation_goes_on(wheel, kind, rate):
    sc, frames = wheel
    run = run_host(_received(_corrupt(frames, np.random.default_rng(5), kind, rate)), sc.nav)
    rep = run.report()
    assert run.navigated and rep["increments"] > 100
    if kind == "drop":
        assert rep["gaps"] > 0 and rep["lost_increments"] > 0
    else:
        assert rep["frames_rejected"]["counter_repeat"] > 0


def test_one_percent_frame_loss_grows_the_error_by_under_ten_percent(wheel):
    """The aided host (odometry, NHC, stops, GNSS for 30 s) with 1 % of the frames lost: the
    merged increments keep the motion (the totals span the gap), so the maximum error barely moves."""
    import dataclasses

    from host_stack.pipeline import Reference, score
    from rotmod.nav.policy import AIDING_MODES

    sc, frames = wheel
    ref = scenario.truth(sc)
    cfg = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
    fixes = scenario.gnss_fixes(sc)
    reference = Reference(ref.t, ref.lat, ref.lon, ref.alt)
    clean = score(run_host(_received(frames), cfg, fixes=fixes).records, reference)["max_horizontal_m"]
    worst = []
    for seed in range(3):
        lossy = _corrupt(frames, np.random.default_rng(100 + seed), "drop", 0.01)
        run = run_host(_received(lossy), cfg, fixes=fixes)
        worst.append(score(run.records, reference)["max_horizontal_m"])
    assert max(worst) <= 1.10 * clean + 0.5


def test_bursts_reordering_wrong_dlc_and_unknown_ids(wheel):
    sc, frames = wheel
    f = list(frames)
    del f[4000:4300]  # a burst: ~30 increments lost
    f[6000], f[6011] = f[6011], f[6000]  # reordered across increments
    short = can.Message(arbitration_id=f[7000].arbitration_id, data=bytes(f[7000].data[:6]),
                        is_extended_id=False)
    f.insert(7000, short)
    noise = [can.Message(arbitration_id=0x7A0 + (i % 16), data=bytes(8), is_extended_id=False)
             for i in range(8000)]
    mixed = [m for pair in zip(f, noise) for m in pair] + f[len(noise):]
    rep = run_host(_received(mixed), sc.nav).report()
    assert rep["frames_rejected"]["unknown_id"] == 8000
    assert rep["frames_rejected"]["bad_dlc"] == 1
    assert rep["gaps"] >= 1 and rep["lost_increments"] >= 25
    assert rep["navigation_records"] > 1000


def test_log_with_garbage_lines_and_truncation(tmp_path, wheel):
    sc, frames = wheel
    path = tmp_path / "drive.log"
    candump.write_log(frames[:9000], path)
    text = path.read_text().splitlines()
    text.insert(10, "this is not a candump line")
    text.insert(500, "(12.0) can0 11G#0011")
    text.append(text[-1][:20])  # truncated last line
    path.write_text("\n".join(text) + "\n")
    items = list(read_log(path))
    bad = [i for i in items if not isinstance(i, Received)]
    assert len(bad) == 3 and f"{path}:11" in bad[0].where
    run = run_host(items, sc.nav, tmp_path / "out")
    assert run.navigated and run.report()["frames_rejected"]["unreadable_line"] == 3


def test_cli_navigate_exit_codes_and_outputs(tmp_path, wheel, capsys):
    sc, _frames = wheel
    paths = simulation.write(sc, tmp_path / "sim")
    assert main(["navigate", str(paths["log"]), "--out", str(tmp_path / "nav")]) == 0
    out = tmp_path / "nav"
    rows = (out / "nav.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,lat_deg") and len(rows) > 1000
    ET.parse(out / "track.gpx")
    import json

    rep = json.loads((out / "report.json").read_text())
    assert rep["errors"]["final_horizontal_m"] >= 0 and rep["increments"] > 1000
    garbage = tmp_path / "garbage.log"
    garbage.write_text("nothing here\n(1.0) can0 123#00\n")
    assert main(["navigate", str(garbage), "--out", str(tmp_path / "g"), "--scenario-file",
                 str(paths["scenario"])]) == 1
    assert "no usable increment" in capsys.readouterr().err


def test_gpx_is_valid_xml_after_every_point(tmp_path, wheel):
    from host_stack.outputs import GpxWriter

    sc, frames = wheel
    run = run_host(_received(frames[:3000]), sc.nav)
    g = GpxWriter(tmp_path / "t.gpx")
    for r in run.records[:5]:
        g.write(r)
        ET.parse(tmp_path / "t.gpx")  # as a crash would leave it
    g.close()


def test_demo_runs_on_the_virtual_bus(tmp_path, capsys):
    assert main(["demo", "--scenario", "static", "--mount", "vertical", "--duration", "30",
                 "--out", str(tmp_path), "--channel", "test-demo"]) == 0
    out = capsys.readouterr().out
    assert "horizontal error" in out and (tmp_path / "host" / "nav.png").exists()


# -- property tests -----------------------------------------------------------
_IDS = [m.frame_id for m in dbc.database().messages]


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(st.sampled_from(_IDS + [0x7FF, 0x000]), st.binary(min_size=0, max_size=8), st.booleans())
def test_decoder_never_raises_and_only_passes_valid_crcs(fid, data, fix_crc):
    d = FrameDecoder()
    data = bytearray(data)
    if fix_crc and len(data) == 8 and fid in _IDS:
        dbc.protect(fid, data, data[1] & 0x0F)
    x = d.decode(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
    if x is not None:
        assert dbc.check(fid, data) and len(data) == 8
        ref = dbc.database().decode_message(fid, bytes(data), scaling=False, decode_choices=False)
        assert all(ref[k] == x.raw[k] for k in ref)
    else:
        assert sum(d.rejected.values()) == 1


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
          deadline=None)
@given(st.lists(st.integers(0, 2000), min_size=1, max_size=300), st.randoms(use_true_random=False))
def test_assembler_survives_any_order_and_never_emits_implausible_increments(wheel, picks, rnd):
    _sc, frames = wheel
    d = FrameDecoder()
    decoded = [x for x in (d.decode(m) for m in frames[3000:5000]) if x is not None]
    a = IncrementAssembler()
    for i in picks:
        for inc in a.add(decoded[i % len(decoded)]):
            vehicle = inc.dtheta_m - np.array([0, 0, inc.turn])
            assert np.linalg.norm(vehicle) <= a.limit_rotation * inc.merged
            assert 0 < inc.duration <= a.limit_duration * inc.merged


def test_candump_line_format():
    m = can.Message(arbitration_id=0x11A, data=bytes(range(8)), timestamp=1.5, is_extended_id=False)
    assert candump.format_line(m, "vcan0") == "(1.500000) vcan0 11A#0001020304050607\n"
    first = next(iter(read_log_from_text("(1.500000) vcan0 11A#0001020304050607\n")))
    assert first.msg.data == bytes(range(8))


def read_log_from_text(text):
    import tempfile
    from pathlib import Path

    p = Path(tempfile.mkdtemp()) / "x.log"
    p.write_text(text)
    return read_log(p)




@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_asc_and_blf_logs_navigate_like_the_candump_log(tmp_path, wheel, suffix):
    sc, frames = wheel
    part = frames[:6000]
    path = tmp_path / f"drive{suffix}"
    with can.Logger(str(path)) as writer:
        for m in part:
            writer.on_message_received(m)
    a = run_host(read_log(path), sc.nav)
    b = run_host(_received(part), sc.nav)
    assert a.report()["frames_rejected_total"] == 0 and len(a.records) == len(b.records) > 100
    pa = np.array([[r.state.lat, r.state.lon] for r in a.records])
    pb = np.array([[r.state.lat, r.state.lon] for r in b.records])
    assert np.abs(pa - pb).max() < 1e-12


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_truncated_or_damaged_asc_and_blf_are_reported_not_dropped(tmp_path, wheel, suffix):
    """python-can's readers pass over a cut ASC line and a BLF cut short without a word: the host
    names the line (ASC) or the size the header promised (BLF), counts it, and the CLI fails."""
    from rotmod_cli.main import main

    sc, frames = wheel
    path = tmp_path / f"drive{suffix}"
    with can.Logger(str(path)) as writer:
        for m in frames[:3000]:
            writer.on_message_received(m)
    raw = path.read_bytes()
    if suffix == ".asc":
        lines = raw.decode().splitlines(keepends=True)
        k = next(i for i, ln in enumerate(lines) if " Rx " in ln) + 100
        lines[k] = lines[k][: len(lines[k]) // 2] + "\n"  # a line cut in half
        path.write_text("".join(lines))
        where = f"{path}:{k + 1}"
    else:
        path.write_bytes(raw[: len(raw) * 2 // 3])  # the file cut short
        where = str(path)
    run = run_host(read_log(path), sc.nav)
    rep = run.report()
    assert rep["frames_rejected"].get("unreadable_line") == 1
    assert rep["unreadable_lines"][0].startswith(where)
    assert main(["navigate", str(path), "--out", str(tmp_path / "o"), "--scenario-file",
                 str(_scenario_json(tmp_path, sc))]) == 1


def _scenario_json(tmp_path, sc):
    from rotmod.sim.scenario import write_scenario_file

    return write_scenario_file(sc, tmp_path / "scenario.json", 0)


def test_live_ecu_and_host_commands_on_a_shared_bus(tmp_path, capsys):
    import threading

    paths = simulation.write(scenario.build("static", "vertical", seed=2, duration=30.0), tmp_path / "sim")
    host_rc = {}

    def host() -> None:
        host_rc["rc"] = main(["host", "--interface", "virtual", "--channel", "live-test", "--scenario-file",
                              str(paths["scenario"]), "--idle-stop", "1.5", "--publish", "--out",
                              str(tmp_path / "host")])

    t = threading.Thread(target=host)
    t.start()
    time.sleep(0.5)
    assert main(["ecu", "static", "--mount", "vertical", "--seed", "2", "--duration", "30", "--fast",
                 "--interface", "virtual", "--channel", "live-test"]) == 0
    t.join(30)
    assert host_rc["rc"] == 0
    out = capsys.readouterr().out
    assert "sent " in out and "navigation records" in out
    assert (tmp_path / "host" / "nav.csv").read_text().count("\n") > 10


def test_can_path_equals_core_with_the_aiding_filter():
    """The filter on, GNSS for 30 s: the host through CAN equals the core pipeline, accuracy included."""
    from rotmod.nav.policy import AIDING_MODES

    sc = scenario.build("field", "wheel", seed=2, updates=AIDING_MODES["aided"], gnss_until=30.0)
    frames = list(simulation.ecu_frames(sc))
    run = run_host(_received(frames), sc.nav, fixes=scenario.gnss_fixes(sc))
    core = core_navigation(sc, QUANTUM)
    assert abs(len(run.records) - (len(core.t) - 1)) <= 1
    assert _position_errors(run, core).max() < 0.01
    assert _attitude_errors(run, core).max() < 0.001
    sig_host = run.records[-1].state.sigma_h
    sig_core = np.sqrt(np.trace(core.p_horizontal[len(run.records)]))
    assert np.isfinite(sig_host) and abs(sig_host - sig_core) < 1e-3 * sig_core
    assert {r.aiding for r in run.records} == {"gnss", "odometry"}


def test_a_gnss_jump_is_rejected_counted_and_changes_nothing(wheel):
    """One fix 50 m off (a multipath jump) inside the GNSS window: the innovation test keeps it out,
    the report counts it, and the navigation is that of the run without it."""
    import dataclasses

    from host_stack.pipeline import Reference, score
    from rotmod.nav.policy import AIDING_MODES

    sc, frames = wheel
    cfg = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
    fixes = scenario.gnss_fixes(sc)
    k = next(i for i, f in enumerate(fixes) if f.t > 20.0)
    jumped = list(fixes)
    jumped[k] = dataclasses.replace(fixes[k], lat=fixes[k].lat + 50.0 / 6.37e6)
    ref = scenario.truth(sc)
    reference = Reference(ref.t, ref.lat, ref.lon, ref.alt)
    run = run_host(_received(frames), cfg, fixes=jumped)
    without = run_host(_received(frames), cfg, fixes=fixes[:k] + fixes[k + 1:])
    in_window = sum(f.t <= 30.0 for f in fixes)
    assert run.report()["gnss_fixes"] == {"given": len(fixes), "used": in_window - 1, "rejected": 1,
                                          "stale": 0}
    a = score(run.records, reference)["max_horizontal_m"]
    b = score(without.records, reference)["max_horizontal_m"]
    assert abs(a - b) < 1e-6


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


def test_a_failure_in_the_worker_process_is_raised_with_its_cause(tmp_path, wheel, monkeypatch):
    from host_stack import front_end

    sc, frames = wheel
    path = tmp_path / "drive.log"
    candump.write_log(frames[:500], path)

    def broken(_path):
        yield from ()
        raise MemoryError("no room")  # what the front end cannot report as a bad line

    monkeypatch.setattr(front_end, "read_log", broken)  # the forked worker has it too
    with pytest.raises(RuntimeError, match="MemoryError: no room"):
        run_host(front_end.LogFile(path), sc.nav, workers=2)
