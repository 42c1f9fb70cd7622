"""Any recording a user brings: a wheel IMU file in another logger's layout navigates exactly as the
WID path does; a WID trial damaged in every way still runs every wheel, counts its defects by
reason, and its rear wheels end within a percentage point of the clean run."""

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from evaluation.wid.reader import WID_LAYOUT
from module_fw.recording_defects import DEFECT_REASONS
from module_fw.recording_layout import GYRO_UNITS, CsvLayout
from rotmod.earth import G0
from rotmod_cli.main import main

WID = Path(os.environ.get("ROTMOD_WID_DIR", Path(__file__).resolve().parents[2] / "shared" / "data" / "wid"))
pytestmark = pytest.mark.skipif(not (WID / "trial06").exists(),
                                reason=f"WID recordings not present in {WID} (set ROTMOD_WID_DIR)")

#: another logger's layout: its own column names, rad/s and g, the axle along -x, semicolons
LAYOUT = """time = "time_s"
gyro = ["rate_x", "rate_y", "rate_z"]
accel = ["acc_x", "acc_y", "acc_z"]
gyro_unit = "rad/s"
accel_unit = "g"
spin_axis = "-x"
rate_hz = 120.0
delimiter = ";"
gyro_range = 34.906585
accel_range = 16.0
"""


def _other_logger(wid_file: Path, out: Path) -> None:
    """``wid_file`` written as another logger would: seconds, rad/s, g, the axle along -x."""
    m = CsvLayout(time="t", gyro=("a", "b", "c"), accel=("d", "e", "f"), spin_axis="-x").spin_rows()
    with wid_file.open(newline="") as f, out.open("w", newline="") as g:
        f.readline()
        rows = csv.DictReader(f, skipinitialspace=True)
        w = csv.writer(g, delimiter=";")
        w.writerow(["time_s", "rate_x", "rate_y", "rate_z", "acc_x", "acc_y", "acc_z"])
        started = False
        for r in rows:
            gyro = np.array([float(r[k]) for k in WID_LAYOUT.gyro]) * GYRO_UNITS["deg/s"]
            accel = np.array([float(r[k]) for k in WID_LAYOUT.accel])
            started = started or bool(gyro.any() or accel.any())
            if started:  # this logger writes nothing before its sensor starts
                w.writerow([repr(float(x)) for x in (float(r["SampleTimeFine"]) * 1e-6, *(m.T @ gyro),
                                                     *(m.T @ accel / G0))])


def test_another_loggers_file_navigates_exactly_as_the_wid_path(tmp_path):
    wid_file = WID / "trial10" / "IMU2.csv"
    other = tmp_path / "drive.csv"
    _other_logger(wid_file, other)
    (tmp_path / "layout.toml").write_text(LAYOUT)
    assert main(["record", str(wid_file), "--format", "wid", "--out", str(tmp_path / "wid")]) == 0
    assert main(["record", str(other), "--layout", str(tmp_path / "layout.toml"),
                 "--out", str(tmp_path / "csv")]) == 0
    a, b = (tmp_path / d / "module.log" for d in ("wid", "csv"))
    assert len(a.read_text().splitlines()) > 4000
    assert a.read_bytes() == b.read_bytes()  # the same frames, bit for bit
    start = ["--lat", "32.77", "--lon", "35.02", "--aiding", "constrained"]
    for d in ("wid", "csv"):
        assert main(["navigate", str(tmp_path / d / "module.log"), *start, "--out", str(tmp_path / d / "nav")
                     ]) == 0
    nav_a, nav_b = (np.genfromtxt(tmp_path / d / "nav" / "nav.csv", delimiter=",", names=True)
                    for d in ("wid", "csv"))
    assert len(nav_a) > 250
    assert np.array_equal(nav_a["lat_deg"], nav_b["lat_deg"])
    assert np.array_equal(nav_a["lon_deg"], nav_b["lon_deg"])
    meta = json.loads((tmp_path / "csv" / "scenario.json").read_text())
    assert meta["host"]["mount"] == "wheel-right" and meta["host"]["index_sensor"] is False
    assert meta["recording"]["recording_defects"] == dict.fromkeys(DEFECT_REASONS, 0)


def test_record_says_what_it_needs_and_strict_exits_3_on_defects(tmp_path, capsys):
    assert main(["record", str(WID / "trial06" / "IMU1.csv"), "--out", str(tmp_path)]) == 2
    assert "--format csv needs --layout" in capsys.readouterr().err
    damaged = tmp_path / "IMU3.csv"
    lines = (WID / "trial10" / "IMU3.csv").read_text().splitlines(keepends=True)
    damaged.write_text("".join(lines))  # as recorded: two rows of NaN
    assert main(["record", str(damaged), "--format", "wid", "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "non_finite 2 (first" in err and err.count("\n") == 1
    assert main(["record", str(damaged), "--format", "wid", "--out", str(tmp_path / "b"), "--strict"]) == 3
    capsys.readouterr()
    (tmp_path / "junk.csv").write_bytes(os.urandom(3000))
    (tmp_path / "junk.toml").write_text(LAYOUT)
    assert main(["record", str(tmp_path / "junk.csv"), "--layout", str(tmp_path / "junk.toml"),
                 "--out", str(tmp_path / "c")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("rotmod record: ") and "junk.csv" in err and err.count("\n") == 1


@pytest.mark.evaluation
def test_a_damaged_trial_runs_every_wheel_and_its_rear_wheels_hold(tmp_path, capsys):
    from evaluation.wid.damage import damage_trial

    damaged = damage_trial(WID / "trial10", tmp_path / "trial10")
    (damaged / "IMU3.csv").write_bytes(os.urandom(5000))  # and one wheel's file beyond use
    assert main(["wid", str(WID / "trial10"), "--wheel", "all", "--out", str(tmp_path / "clean")]) == 0
    assert main(["wid", str(damaged), "--wheel", "all", "--out", str(tmp_path / "damaged")]) == 0
    assert main(["wid", str(damaged), "--wheel", "IMU1", "--strict", "--out", str(tmp_path / "s")]) == 3
    clean = json.loads((tmp_path / "clean" / "wheels.json").read_text())
    hurt = json.loads((tmp_path / "damaged" / "wheels.json").read_text())
    assert set(hurt["failed"]) == {"IMU3"} and "IMU3.csv" in hurt["failed"]["IMU3"]
    for wheel in ("IMU1", "IMU2", "IMU4"):
        rep = json.loads((tmp_path / "damaged" / wheel / "report.json").read_text())
        # one of each (IMU4 as recorded holds two rows of NaN besides)
        assert rep["recording_defects"] == {**dict.fromkeys(DEFECT_REASONS, 1),
                                            "non_finite": 3 if wheel == "IMU4" else 1}, wheel
        assert rep["recording_pieces"] == 3  # cut at the gap and at the rate change
    for wheel in clean["rear"]:
        assert hurt["figures"][wheel]["final_pct"] < clean["figures"][wheel]["final_pct"] + 1.0, wheel
