"""The columnar log path: a log read in blocks of arrays, checked and decoded at once, must make
exactly what the frame-by-frame path makes of it (frames, unreadable lines, counts, increments)."""

import pickle

import e2e.p01
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dbc
from dbc import candump
from host_stack import columns
from host_stack.columns import FrameColumns, read_columns
from host_stack.decode import FrameDecoder
from host_stack.front_end import FrontEnd, LogFile
from host_stack.pipeline import run_host
from host_stack.receive import Unreadable, read_log
from module_fw import simulation

LINES = 3000  #: of the wheel drive's log: about a minute


@pytest.fixture(scope="module")
def lines(wheel) -> list[str]:
    """The first minute of the wheel drive as candump lines."""
    _sc, frames = wheel
    return [candump.format_line(m, "can0") for m in frames[:LINES]]


def _frames(path):
    """What the frame-by-frame reader yields: every frame with its place, every unreadable item."""
    frames, bad = [], []
    for item in read_log(path):
        if isinstance(item, Unreadable):
            bad.append((item.where, item.reason))
        else:
            m = item.msg
            frames.append((item.where, float(m.timestamp or 0.0), m.arbitration_id, m.is_extended_id,
                           m.is_remote_frame, m.is_error_frame, m.dlc, bytes(m.data)))
    return frames, bad


def _columns(path):
    frames, bad = [], []
    for cols, block_bad in read_columns(path):
        bad += [(u.where, u.reason) for u in block_bad]
        frames += [(cols.where(i), float(cols.t[i]), int(cols.can_id[i]), bool(cols.extended[i]),
                    bool(cols.remote[i]), bool(cols.error[i]), int(cols.dlc[i]),
                    bytes(cols.data[i, :cols.size[i]])) for i in range(len(cols))]
    return frames, bad


def _front_ends(path):
    """The frame-by-frame and the columnar front end over ``path``: counters and increments."""
    out = []
    for columnar in (False, True):
        fe = FrontEnd()
        batches = fe.log_batches(path) if columnar else fe.batches(read_log(path))
        incs = [(n, repr(inc), rx) for batch in batches for n, inc, rx in batch]
        out.append((pickle.dumps(fe.counters()), incs))  # pickled: the counters' order too
    return out


#: what is done to a line: kept, dropped, doubled, cut, one character changed, or something put before it
KINDS = ["keep", "drop", "double", "cut", "char", "blank", "comment", "crlf", "marker", "remote", "extended",
         "indent", "swap", "long-time"]
EDITS = st.lists(st.tuples(st.sampled_from(KINDS),
                           st.integers(0, 40), st.sampled_from("0123456789ABCDEFxz #().R\t\x00é")),
                 min_size=1, max_size=60)


def _damaged(lines: list[str], edits, seed: int) -> str:
    rng = np.random.default_rng(seed)
    out = list(lines[:400])
    for what, k, ch in edits:
        i = int(rng.integers(len(out)))
        ln = out[i]
        if what == "drop":
            del out[i]
        elif what == "double":
            out.insert(i, ln)
        elif what == "cut":
            out[i] = ln[:k] + "\n"
        elif what == "char":
            j = min(k, len(ln) - 2)
            out[i] = ln[:j] + ch + ln[j + 1:]
        elif what in ("blank", "comment", "remote", "extended"):
            out.insert(i, {"blank": "\n", "comment": "# note\n", "remote": "(1.000000) can0 111#R\n",
                           "extended": "(1.000000) can0 00000111#00\n"}[what])
        elif what == "crlf":
            out[i] = ln.rstrip("\n") + "\r\n"
        elif what == "marker":
            out[i] = ln.rstrip("\n") + " R\n"  # python-can's writer's direction
        elif what == "indent":
            out[i] = "  " + ln
        elif what == "swap" and i + 1 < len(out):
            out[i], out[i + 1] = out[i + 1], ln
        elif what == "long-time":
            out[i] = "(12345678901.5" + ln[ln.index(")"):]
    return "".join(out)


def test_a_clean_log_reads_as_the_same_frames_at_the_same_lines(tmp_path, lines):
    path = tmp_path / "module.log"
    path.write_text("".join(lines))
    assert _columns(path) == _frames(path)
    assert len(_frames(path)[0]) == LINES


@settings(max_examples=40, deadline=None)
@given(edits=EDITS, seed=st.integers(0, 2**16), tail=st.booleans())
def test_a_damaged_log_reads_and_counts_as_the_frame_by_frame_path_reads_it(tmp_path_factory, lines, edits,
                                                                            seed, tail):
    path = tmp_path_factory.mktemp("damaged") / "module.log"
    text = _damaged(lines, edits, seed)
    path.write_bytes((text.rstrip("\n") if tail else text).encode("utf-8", errors="surrogateescape"))
    assert _columns(path) == _frames(path)
    (counters, incs), (counters_c, incs_c) = _front_ends(path)
    assert counters_c == counters and incs_c == incs


def test_blocks_of_a_few_lines_change_nothing(tmp_path, lines, monkeypatch):
    """A block boundary between any two lines: the alive counters, line numbers and increments
    go on across it."""
    text = _damaged(lines, [("double", 0, "0"), ("drop", 0, "0"), ("char", 12, "x"), ("crlf", 0, "0")] * 5, 3)
    path = tmp_path / "module.log"
    path.write_text(text)
    whole = _front_ends(path)
    monkeypatch.setattr(columns, "BLOCK_BYTES", 333)
    assert len(list(read_columns(path))) > 10
    assert _columns(path) == _frames(path)
    assert _front_ends(path) == whole


def test_a_lone_cr_ends_a_line_as_text_mode_reads_it(tmp_path, lines):
    path = tmp_path / "module.log"
    path.write_bytes("".join(lines[:50]).replace("\n", "\r", 3).encode())
    assert _columns(path) == _frames(path)
    assert len(_frames(path)[0]) == 50  # a CR is a line's end there too


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".csv"])
def test_other_formats_are_gathered_into_blocks_with_their_record_numbers(tmp_path, wheel, suffix):
    _sc, frames = wheel
    path = tmp_path / f"module{suffix}"
    simulation.write_frames(frames[:2000], path)
    assert _columns(path) == _frames(path)
    (counters, incs), (counters_c, incs_c) = _front_ends(path)
    assert counters_c == counters and incs_c == incs and len(incs) > 50


def test_the_tables_crc_is_e2e_profile_1s_for_every_data_id():
    """The vectorised CRC against the autosar-e2e library's, over random frames of every identifier."""
    decoder = FrameDecoder()
    tab = decoder._table
    rng = np.random.default_rng(1)
    ids = rng.choice(tab.ids, 3000)
    data = rng.integers(0, 256, (3000, 8), dtype=np.uint8)
    for row, fid in zip(data, ids):
        buf = bytearray(row.tobytes())
        e2e.p01.e2e_p01_protect(buf, dbc.data_id(int(fid)), increment_counter=False)
        row[:] = np.frombuffer(bytes(buf), dtype=np.uint8)
    assert np.array_equal(tab.crc(data, ids, np.full(3000, 8)), data[:, 0])
    data[:, 3] ^= 1  # one bit changed: the CRC no longer matches
    assert not np.any(tab.crc(data, ids, np.full(3000, 8)) == data[:, 0])


def test_the_signals_decoded_in_numpy_are_cantools_own(wheel, tmp_path):
    """Every module message's raw values, from the DBC's layouts in numpy, against cantools'
    ``decode_message`` (unscaled) on the same frames."""
    _sc, frames = wheel
    path = tmp_path / "module.log"
    candump.write_log(frames[:5000], path)
    db = dbc.database()
    decoder = FrameDecoder()
    cols = FrameColumns.concat([block for block, _ in read_columns(path)])
    decoded = decoder.decode_columns(cols)
    assert len(decoded) == 5000
    seen = set()
    for frame, row in zip(decoded.frames(), decoded.rows):
        ours = frame.raw
        theirs = db.decode_message(int(cols.can_id[row]), bytes(cols.data[row]), scaling=False,
                                   decode_choices=False)
        assert ours == theirs
        seen.add(frame.name)
    assert len(seen) >= 10


def test_navigate_reads_logs_by_columns_and_its_report_is_the_frame_by_frame_one(tmp_path, wheel):
    sc, frames = wheel
    path = tmp_path / "module.log"
    text = "".join(candump.format_line(m, "can0") for m in frames[:20000])
    path.write_text(text.replace("can0 114#", "can0 114#Z", 3))  # three unreadable lines
    by_frames = run_host(read_log(path), sc.nav, tmp_path / "a")
    by_columns = run_host(LogFile(path), sc.nav, tmp_path / "b", workers=1)
    assert by_columns.report() == by_frames.report() and by_frames.report()["frames_rejected"]
    assert (tmp_path / "a" / "nav.csv").read_bytes() == (tmp_path / "b" / "nav.csv").read_bytes()


def test_error_frames_in_a_log_are_rejected_by_reason(tmp_path):
    path = tmp_path / "module.log"
    path.write_text("(1.000000) can0 20000080#0000000000000000\n(1.100000) can0 111#00\n")
    decoder = FrameDecoder()
    for cols, _bad in read_columns(path):
        decoder.decode_columns(cols)
    assert dict(decoder.rejected) == {"error_frame": 1, "bad_dlc": 1}
    assert decoder.examples == {"error_frame": f"{path}:1", "bad_dlc": f"{path}:2"}
