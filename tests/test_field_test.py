import json

import numpy as np

from rotmod.protocols import field_test
from rotmod.sim import imu_errors, scenario
from rotmod_cli.main import main


def test_error_free_sensors_navigate_every_mount_to_centimetres():
    imu_errors.PRESETS.setdefault("perfect-test", imu_errors.preset("mti1").perfect())
    for name in scenario.FIELD_MOUNTS:
        r = field_test.run_mount(name, 1, "perfect-test", 0, closure=False)
        assert r.figures["final_horizontal_m"] < 0.5, name


def test_rotation_and_closure_beat_the_chassis_imu():
    chassis = field_test.run_mount("chassis", 1, "mti1", 0).figures["final_horizontal_m"]
    for name in ("vertical", "longitudinal", "wheel"):
        plain = field_test.run_mount(name, 1, "mti1", 0, closure=False).figures["final_horizontal_m"]
        closed = field_test.run_mount(name, 1, "mti1", 0, closure=True).figures["final_horizontal_m"]
        assert closed * 5 < chassis, name
        if name in ("longitudinal", "wheel"):  # the axis gyro's scale factor dominates without closure
            assert closed * 10 < plain, name
        else:  # a powered vertical platform never reports a stop: the host's closure cannot learn
            assert closed == plain, name


def test_the_mti1_range_saturates_on_a_wheel_at_50_kmh():
    r = field_test.run_mount("wheel", 1, "mti1", 0, wheel_range=False)
    assert r.figures["saturated_samples"] > 1000
    ok = field_test.run_mount("wheel", 1, "mti1", 0)
    assert ok.figures["saturated_samples"] == 0


def test_field_test_cli_outputs(tmp_path, capsys):
    assert main(["field-test", "--out", str(tmp_path), "--quiet"]) == 0
    data = json.loads((tmp_path / "field_test.json").read_text())
    assert set(data["mounts"]) >= {"chassis", "wheel", "wheel+closure"}
    auto = data["mounts"]["chassis"]["autonomy_s"]
    assert auto["10m"] is not None and auto["10m"] < auto["50m"]
    assert np.isfinite(data["mounts"]["wheel"]["final_share_pct"])
    for name in ("field_map.png", "field_error.png"):
        assert (tmp_path / name).stat().st_size > 10000
    assert "autonomy" not in capsys.readouterr().err
