"""Real data: the WID wheel-mounted Xsens DOT recordings through the module ECU and the host."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from evaluation.wid.reader import read_wid
from host_stack.assemble import IncrementAssembler
from host_stack.decode import FrameDecoder
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.recording import recorded_samples

WID = Path(os.environ.get("ROTMOD_WID_DIR", Path(__file__).resolve().parents[2] / "shared" / "data" / "wid"))
pytestmark = pytest.mark.skipif(not (WID / "trial06").exists(),
                                reason=f"WID recordings not present in {WID} (set ROTMOD_WID_DIR)")


def test_corrupt_rows_are_detected_never_passed_on():
    """trial10 IMU3 holds two rows of NaN (PacketCounter 2903 and 11226): counted, with the first's
    line, and dropped; every sample the module gets is finite and the time steps forward."""
    rec = read_wid(WID / "trial10" / "IMU3.csv")
    assert rec.defects.counts["non_finite"] == 2 and rec.defects.first["non_finite"].endswith("IMU3.csv:2906")
    assert sum(rec.defects.counts.values()) == 2 and rec.pieces == [(0, len(rec.t))]
    samples = recorded_samples(rec)
    assert all(np.all(np.isfinite(s.dtheta)) and np.all(np.isfinite(s.dv)) for s in samples)
    assert all(s.t1 > s.t0 for s in samples)


def test_an_unreadable_cell_is_a_defect_named_by_file_and_line(tmp_path):
    bad = tmp_path / "IMU9.csv"
    lines = (WID / "trial06" / "IMU1.csv").read_text().splitlines()[:50]
    lines[20] = "1, 2, three, 4"
    bad.write_text("\n".join(lines) + "\n")
    rec = read_wid(bad)
    assert rec.defects.counts["non_finite"] == 1 and rec.defects.first["non_finite"] == f"{bad}:21"


def test_wheel_recording_through_the_encoder_less_module_and_the_host():
    rec = read_wid(WID / "trial06" / "IMU1.csv")
    # 120 Hz, no index sensor: the module indexes on the integrated axis gyro
    ecu = ModuleEcu(EcuConfig(sample_rate_hz=120.0, index="axis_gyro", stall_timeout=0.5))
    frames = list(ecu.run(recorded_samples(rec)))
    dec, asm = FrameDecoder(), IncrementAssembler()
    incs = [i for m in frames if (x := dec.decode(m)) for i in asm.add(x)]
    assert sum(dec.rejected.values()) == 0
    full = [i for i in incs if i.full]
    turns = abs(sum(s.dtheta[2] for s in recorded_samples(rec))) / (2 * np.pi)  # ~79 on trial06 IMU1
    pulses = sum(1 for m in frames if m.arbitration_id == 0x110)
    assert abs(pulses - turns) <= 6.0  # the integral also wanders across a mark at rest (no hysteresis yet)
    assert len(full) > 0.7 * turns  # the rest are cut by stalls at walking pace
    # IMU1 spins negatively about its z axis when driving forward
    assert np.median([i.turn for i in full]) < 0
    # the constant ~9 deg/s on Gyr_X (sensor z off the axle) is fixed in the sensor frame
    # and demodulates away: the vehicle's rotation in a revolution stays small
    vehicle = [np.linalg.norm(i.dtheta_m - [0, 0, i.turn]) for i in full]
    assert np.median(vehicle) < 0.1


def test_the_wheel_at_rest_is_seen_stopped_despite_its_gyro_bias():
    """The DOTs read 0.3 to 1.2 deg/s on the axle at rest, above the gyro-only threshold: the
    accelerometers' steady direction says standstill (the increments before the drive)."""
    from module_fw.recording import recorded_traffic, rest_period, wheel_side
    from rotmod.mount import Mount

    rec = read_wid(WID / "trial06" / "IMU2.csv")
    frames = recorded_traffic(rec, Mount(kind=wheel_side(rec)))
    dec, asm = FrameDecoder(), IncrementAssembler()
    incs = [i for m in frames if (x := dec.decode(m)) for i in asm.add(x)]
    rest = rest_period(rec)
    before = [i for i in incs if i.t1 < rest - 0.5]
    assert len(before) > 10 and all(i.stopped for i in before[1:])
    assert not any(i.stopped for i in incs if rest + 2.0 < i.t0 < rest + 6.0)  # driving away


@pytest.mark.evaluation
def test_wid_command_aligns_the_clocks_reports_and_finds_the_rear_wheels(tmp_path, capsys):
    from rotmod_cli.main import main

    assert main(["wid", str(WID / "trial06"), "--wheel", "all", "--out", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "IMU2" / "report.json").read_text())
    for key in ("distance_m", "final_m", "max_m", "rms_m", "final_pct", "max_pct"):
        assert np.isfinite(rep[key])
    # the road's length: the fixes summed one to the next (the dataset README's 184 m) count its jumps
    assert 140.0 < rep["distance_m"] < 150.0
    assert abs(rep["imu_to_gnss_offset_s"]) < 2.0 and rep["gnss_until_s"] > rep["motion_start_s"]
    assert rep["mount"] == "wheel-right"  # IMU1/IMU2 turn negatively about z driving forward
    # what the filter learnt: the axle gyro reads low (gravity turning about the axle says so over
    # the whole drive), the radius stays within its 1 % of the car's 0.288 m
    assert -0.006 < rep["axis_gyro_scale"] < -0.001
    assert abs(rep["rolling_radius_m"] / 0.288 - 1.0) < 2.0 * rep["rolling_radius_sigma"] < 0.03
    # the position NEES after the window against the GNSS track (2 when consistent; docs/results.md has
    # the figure): present, and neither the zero of an error left out nor the hundreds of a lost covariance
    assert 0.05 < rep["position_nees"] < 50.0
    # the reference's own sigma, against the wheel: trial06's receiver is decimetres off, not the RTK's 5 cm
    assert 0.15 < rep["reference_sigma_m"] < 0.5
    assert (tmp_path / "IMU2" / "map.png").stat().st_size > 10000
    assert (tmp_path / "IMU2" / "module.log").exists()
    wheels = json.loads((tmp_path / "wheels.json").read_text())
    # the rear pair turns with the chassis IMU; the steered pair departs from it by the steering angle
    assert wheels["rear"] == ["IMU2", "IMU4"]
    dep = wheels["steering_departure_deg"]
    assert max(dep["IMU2"], dep["IMU4"]) * 1.5 < min(dep["IMU1"], dep["IMU3"])
    # encoder-less, GNSS for five seconds of driving: the rear wheels within 2 % of the distance; the
    # steered front ones within 5 %: their heading runs through the steering angle as well, so their
    # gyros' scale errors act on larger rotations than the attitude noise, sized for a non-steering
    # wheel, allows for
    pct = {w: f["final_pct"] for w, f in wheels["figures"].items()}
    assert max(pct["IMU1"], pct["IMU3"]) < 5.0 and max(pct["IMU2"], pct["IMU4"]) < 2.0, wheels
    assert "rear (non-steering) wheels, from the data: IMU2, IMU4" in capsys.readouterr().out


@pytest.mark.evaluation
def test_trial10_rear_wheels_end_within_two_percent(tmp_path):
    """trial10 (189 m, turns of 100, 60 and 30 deg, GNSS for 11 s of driving): the rear wheels end
    within 2 % of the distance, with the same configuration as trial06."""
    from rotmod_cli.main import main

    if not (WID / "trial10").exists():
        pytest.skip(f"no WID trial10 under {WID}")
    for wheel in ("IMU2", "IMU4"):
        assert main(["wid", str(WID / "trial10"), "--wheel", wheel, "--out", str(tmp_path / wheel)]) == 0
        rep = json.loads((tmp_path / wheel / "report.json").read_text())
        assert 185.0 < rep["distance_m"] < 195.0
        assert rep["final_pct"] < 2.0, (wheel, rep["final_pct"])


@pytest.mark.evaluation
def test_clock_alignment_choices(tmp_path):
    """The fit moves trial06's clock offset later than the threshold crossing (the receiver's wander
    at rest dated the motion early); a known offset is taken as given."""
    from rotmod_cli.main import main

    offsets = {}
    for option in (["--clock-align", "threshold"], ["--clock-align", "fit"], ["--clock-offset", "0.125"]):
        out = tmp_path / option[1]
        assert main(["wid", str(WID / "trial06"), "--wheel", "IMU4", "--out", str(out), *option]) == 0
        offsets[option[1]] = json.loads((out / "report.json").read_text())["imu_to_gnss_offset_s"]
    assert 0.15 < offsets["fit"] - offsets["threshold"] < 0.45, offsets
    assert offsets["0.125"] == 0.125


def test_two_wheels_clock_offset_is_found_from_their_spin_rates():
    """One wheel's record against itself with its clock moved by a known amount, rows dropped so
    that no sample lines up: the offset comes back to a millisecond, either sign."""
    import dataclasses

    from evaluation.wid.reference import wheel_clock_offset

    rec = read_wid(WID / "trial06" / "IMU2.csv")
    for moved in (0.2375, -0.4125):
        keep = np.arange(len(rec.t)) % 3 != 1
        other = dataclasses.replace(rec, t=rec.t[keep] + moved, gyro=rec.gyro[keep], accel=rec.accel[keep],
                                    saturated=rec.saturated[keep], pieces=[])
        assert wheel_clock_offset(rec, other) == pytest.approx(moved, abs=1e-3)


@pytest.mark.evaluation
def test_the_rear_pair_as_two_modules_on_one_bus_fused(tmp_path):
    """``rotmod wid TRIAL --wheel rear-pair``: the rear pair found from the data, as two encoder-less
    modules (34 left, 33 right) on one log, the host fusing them: report.json has a single wheel's
    fields, the fusion's, and the left wheel's clock found on the right's; the log and its scenario
    file navigate the same by ``rotmod navigate`` alone (the axle named in the file)."""
    from rotmod_cli.main import main

    assert main(["wid", str(WID / "trial10"), "--wheel", "rear-pair", "--out", str(tmp_path)]) == 0
    pair = tmp_path / "rear-pair"
    rep = json.loads((pair / "report.json").read_text())
    single = json.loads((tmp_path / "IMU2" / "report.json").read_text())
    assert set(single) - {"steering_departure_deg"} <= set(rep)
    assert rep["wheels"] == ["IMU4", "IMU2"] and rep["mount"] == "rear-axle"
    fusion = rep["fusion"]
    assert fusion["clock_shift_s"]["34"] == pytest.approx(rep["wheel_clock_offset_s"], abs=0.01)
    assert fusion["axle_constraints"] > 0.9 * sum(fusion["records"].values())
    # fused, the pair ends nearer than either rear wheel alone (docs/results.md has the figures)
    alone = [json.loads((tmp_path / w / "report.json").read_text()) for w in rep["wheels"]]
    assert rep["final_pct"] < min(a["final_pct"] for a in alone)
    assert rep["max_pct"] < min(a["max_pct"] for a in alone)
    log = (pair / "module.log").read_text().splitlines()
    assert {line.split()[2][:2] for line in log} == {"11", "13"}  # 33's block at 0x110, 34's at 0x130
