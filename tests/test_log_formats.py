"""Log files: candump lines, ASC and BLF navigate as the candump log does; garbage, cut lines
and truncated files are reported with their place, never dropped silently."""


import can
import numpy as np
import pytest
from can_helpers import received, scenario_json

from dbc import candump
from host_stack.pipeline import run_host
from host_stack.receive import Received, read_log
from rotmod_cli.main import main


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


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_asc_and_blf_logs_navigate_like_the_candump_log(tmp_path, wheel, suffix):
    sc, frames = wheel
    part = frames[:6000]
    path = tmp_path / f"drive{suffix}"
    with can.Logger(str(path)) as writer:
        for m in part:
            writer.on_message_received(m)
    a = run_host(read_log(path), sc.nav)
    b = run_host(received(part), sc.nav)
    assert a.report()["frames_rejected_total"] == 0 and len(a.records) == len(b.records) > 100
    pa = np.array([[r.state.lat, r.state.lon] for r in a.records])
    pb = np.array([[r.state.lat, r.state.lon] for r in b.records])
    assert np.abs(pa - pb).max() < 1e-12


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_truncated_or_damaged_asc_and_blf_are_reported_not_dropped(tmp_path, capsys, wheel, suffix):
    """python-can's readers pass over a cut ASC line and a BLF cut short without a word: the host
    names the line (ASC) or the size the header promised (BLF) and counts it; the CLI navigates
    round it (exit 0) and warns, naming the place."""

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
    capsys.readouterr()
    assert main(["navigate", str(path), "--out", str(tmp_path / "o"), "--scenario-file",
                 str(scenario_json(tmp_path, sc))]) == 0
    assert f"warning: {path}: 1 unreadable" in capsys.readouterr().err and where in rep["unreadable_lines"][0]


@pytest.mark.parametrize("suffix", [".mf4", ".trc", ".csv"])
def test_logs_written_by_python_cans_writers_navigate_exactly_as_the_candump_log(tmp_path, wheel, suffix):
    """A drive written by python-can's own MF4 (asammdf), TRC and CSV writers: the same track, to the
    last bit, as its candump log's."""
    from host_stack.front_end import LogFile

    sc, frames = wheel
    candump_log, other = tmp_path / "drive.log", tmp_path / f"drive{suffix}"
    candump.write_log(frames, candump_log)
    with can.Logger(str(other)) as writer:
        for m in frames:
            writer.on_message_received(m)
    a = run_host(LogFile(candump_log), sc.nav, keep_records=False, workers=1)
    b = run_host(LogFile(other), sc.nav, keep_records=False, workers=1)
    assert b.report()["frames_rejected_total"] == 0 and b.report()["frames_seen"] == len(frames)
    for x, y in zip(a.track.arrays(), b.track.arrays()):
        assert np.array_equal(x, y)


def test_the_simulators_mf4_reads_back_with_asammdf(tmp_path):
    """``rotmod simulate --log-format mf4``: asammdf itself reads the module's frames back, every
    identifier and data byte in order."""
    import asammdf

    from module_fw import simulation
    from rotmod.sim import scenario

    sc = scenario.build("static", "vertical", seed=0, duration=20.0)
    frames = list(simulation.ecu_frames(sc))
    paths = simulation.write(sc, tmp_path, log_format="mf4")
    assert paths["log"].name == "module.mf4"
    with asammdf.MDF(paths["log"]) as mdf:
        ids = mdf.get("CAN_DataFrame.ID").samples.astype(int)
        data = mdf.get("CAN_DataFrame.DataBytes").samples
    assert list(ids) == [m.arbitration_id for m in frames]
    assert all(bytes(d[:m.dlc]) == bytes(m.data) for d, m in zip(data, frames))


def test_a_log_format_the_host_cannot_read_is_named(tmp_path):
    from host_stack.front_end import LogFile

    path = tmp_path / "drive.pcap"
    path.write_bytes(b"\xd4\xc3\xb2\xa1")
    with pytest.raises(ValueError, match=r"drive\.pcap: not a log format this host reads \(\.log, \.asc"):
        LogFile(path)
