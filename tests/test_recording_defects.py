"""A recording's defects, by reason: each one alone in an otherwise clean record is counted once, at
its line, and no row of it reaches the module; the pieces a gap or a rate change leaves."""

import math

import numpy as np
import pytest

from module_fw.recording import Recording, recorded_samples
from module_fw.recording_defects import DEFECT_REASONS, GAP_PERIODS, screen
from module_fw.recording_layout import CsvLayout, read_layout

RATE = 100.0


def _clean(n: int = 400):
    t = np.arange(n) / RATE
    values = np.column_stack([0.1 * np.sin(t), 0.2 * np.cos(t), np.full(n, -5.0),
                              np.full(n, 0.3), np.full(n, -9.8), np.full(n, 0.1)])
    return t, values, np.arange(n) + 2  # line 1 the header


def _screen(t, values, lines, ranges=(None, None)):
    return screen("f.csv", t, values, lines, RATE, ranges)


def test_a_clean_record_has_no_defect_and_is_one_piece():
    sc = _screen(*_clean())
    assert sum(sc.defects.counts.values()) == 0 and sc.pieces == [(0, 400)] and len(sc.keep) == 400


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e-39, 3e38])
def test_a_non_finite_or_garbage_value_drops_its_row(bad):
    t, v, lines = _clean()
    v[100, 4] = bad
    sc = _screen(t, v, lines)
    assert sc.defects.counts == {**dict.fromkeys(DEFECT_REASONS, 0), "non_finite": 1}
    assert sc.defects.first["non_finite"] == "f.csv:102" and 100 not in sc.keep and len(sc.pieces) == 1


def test_a_repeated_and_a_backward_time_stamp_drop_their_rows():
    t, v, lines = _clean()
    t[51] = t[50]  # the same stamp twice
    t[200] = t[197]  # back by three samples
    t[300] = t[300] + 50.0  # a lone stamp far ahead of its neighbours
    sc = _screen(t, v, lines)
    c = sc.defects.counts
    assert c["repeated_time"] == 1 and c["time_backwards"] == 2 and c["gap"] == 0
    assert sc.defects.first["repeated_time"] == "f.csv:53"
    assert sc.defects.first["time_backwards"] == "f.csv:202"
    assert not {51, 200, 300} & set(sc.keep) and np.all(np.diff(t[sc.keep]) > 0)


def test_a_gap_cuts_the_record_into_two_pieces_that_share_nothing():
    t, v, lines = _clean()
    t[150:] += 1.58
    sc = _screen(t, v, lines)
    assert sc.defects.counts["gap"] == 1 and sc.defects.first["gap"] == "f.csv:152"
    assert sc.pieces == [(0, 150), (150, 400)]
    t2 = t.copy()
    t2[150:] -= 1.58 - (GAP_PERIODS - 1.5) / RATE  # an interval half a period under it: bridged
    assert _screen(t2, v, lines).pieces == [(0, 400)]


def test_a_changed_rate_cuts_the_record_at_the_change_and_the_pieces_share_its_row():
    t, v, lines = _clean()
    t[200:] = t[199] + np.arange(1, 201) * 2.0 / RATE  # half the rate from row 200 on
    sc = _screen(t, v, lines)
    assert sc.defects.counts["rate_change"] == 1 and sc.defects.counts["gap"] == 0
    (a0, b0), (a1, b1) = sc.pieces
    assert (a0, b1) == (0, 400) and b0 == a1 + 1 and abs(a1 - 199) <= 1
    rec = Recording("f.csv", t[sc.keep], v[sc.keep, :3], v[sc.keep, 3:], sc.saturated, RATE, sc.pieces)
    assert rec.piece_rate(a0, b0) == RATE and np.isclose(rec.piece_rate(a1, b1), RATE / 2)


def test_a_saturated_sample_is_dropped_and_the_interval_spanning_it_flagged():
    t, v, lines = _clean()
    v[120, 2] = -34.9  # at a 2000 deg/s gyro's range
    sc = _screen(t, v, lines, ranges=(34.9, 16 * 9.80665))
    assert sc.defects.counts["saturated"] == 1 and 120 not in sc.keep
    rec = Recording("f.csv", t[sc.keep], v[sc.keep, :3], v[sc.keep, 3:], sc.saturated, RATE, sc.pieces)
    flagged = [s for s in recorded_samples(rec) if s.saturated]
    assert len(flagged) == 1 and np.isclose(flagged[0].t0, t[119]) and np.isclose(flagged[0].t1, t[121])


def test_nothing_usable_is_one_error_naming_the_file():
    t, v, lines = _clean(10)
    v[:, 0] = math.nan
    with pytest.raises(ValueError, match=r"f\.csv: no usable samples .*non_finite 10 \(first f\.csv:2\)"):
        _screen(t, v, lines)


def test_a_layout_reads_any_columns_units_and_spin_axis(tmp_path):
    """rad/s and g, the axle along -x: the module sees deg-free SI rates with the axle on +z, a
    right-handed frame (the signed permutation has determinant +1)."""
    lay = CsvLayout(time="ms", gyro=("gx", "gy", "gz"), accel=("ax", "ay", "az"), time_unit="ms",
                    gyro_unit="deg/s", accel_unit="g", spin_axis="-x", rate_hz=RATE)
    m = lay.spin_rows()
    assert np.isclose(np.linalg.det(m), 1.0) and np.allclose(m @ [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    rows = ["ms;gx;gy;gz;ax;ay;az"] + [f"{10 * k};{-90.0};0;0;0;1;0" for k in range(50)]
    rows[10] = "90;x;0;0;0;1;0"
    path = tmp_path / "log.csv"
    path.write_text("\n".join(rows) + "\n")
    rec = read_layout(path, CsvLayout(**{**lay.__dict__, "delimiter": ";"}))
    assert rec.defects.counts["non_finite"] == 1 and rec.defects.first["non_finite"] == f"{path}:11"
    assert np.allclose(rec.gyro, [0.0, 0.0, math.pi / 2])
    assert np.allclose(np.linalg.norm(rec.accel, axis=1), 9.80665)
    assert np.isclose(rec.t[-1], 0.49)


def test_a_layout_file_names_its_bad_key_and_a_missing_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('time = "t"\ngyro = ["a", "b", "c"]\naccel = ["d", "e", "f"]\nspin = "+x"\n')
    with pytest.raises(ValueError, match=r"bad\.toml: unknown key\(s\) spin"):
        CsvLayout.from_toml(bad)
    bad.write_text('time = "t"\ngyro = ["a", "b", "c"]\naccel = ["d", "e", "f"]\nspin_axis = "x"\n')
    with pytest.raises(ValueError, match=r"spin_axis 'x': one of \+x"):
        CsvLayout.from_toml(bad)
    data = tmp_path / "d.csv"
    data.write_text("t,a,b,c,d,e\n0,1,2,3,4,5\n")
    with pytest.raises(ValueError, match=r"d\.csv:1: no column\(s\) f"):
        read_layout(data, CsvLayout(time="t", gyro=("a", "b", "c"), accel=("d", "e", "f")))
