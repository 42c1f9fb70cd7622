"""One vocabulary: the names the commands share match the library's, every command takes the same
mount names, and the defaults use the best aiding the inputs allow."""

import dataclasses
import json
import math
import subprocess
import sys

import pytest

from rotmod.mount import MOUNT_AXES
from rotmod.nav.config import NavConfig, config_from_json, config_to_json
from rotmod.reorientation import SEQUENCES
from rotmod.sim.imu_errors import PRESETS
from rotmod.vocabulary import (
    AIDING_MODES,
    FIELD_MOUNTS,
    IMU_PRESETS,
    MAX_SECTORS,
    MOUNTS,
    PLATFORM_RATE_RANGE,
    REORIENTATION_SEQUENCES,
    STATIC_MOUNTS,
    best_aiding,
)
from rotmod_cli.main import main


def test_the_light_names_are_the_librarys():
    assert set(IMU_PRESETS) == set(PRESETS)
    assert set(REORIENTATION_SEQUENCES) == set(SEQUENCES)
    assert all(m.kind in MOUNT_AXES for m in MOUNTS.values())
    assert set(FIELD_MOUNTS) | set(STATIC_MOUNTS) <= set(MOUNTS)


def test_the_platform_rates_allowed_are_the_edss():
    """``--rotation-hz`` takes what the module's rate setpoint (0x2000) takes: the EDS's limits."""
    import configparser

    import dbc
    from module_fw.canopen import objects

    eds = configparser.ConfigParser()
    eds.read(dbc.EDS_PATH)
    setpoint = eds[f"{objects.RATE_SETPOINT:04X}"]
    assert (float(setpoint["LowLimit"]), float(setpoint["HighLimit"])) == PLATFORM_RATE_RANGE


def test_help_needs_no_numerical_library():
    """``rotmod --help`` answers at once: the parser imports neither numpy nor scipy."""
    code = ("import sys; from rotmod_cli.main import main\n"
            "try:\n    main(['navigate', '--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'can', 'cantools') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
    assert all(name in out for name in MOUNTS)  # every mount listed


@pytest.mark.parametrize("name", sorted(MOUNTS))
def test_navigate_takes_every_mount_name(tmp_path, name):
    from host_stack.host_config import host_config

    cfg, _, _ = host_config(mount=name, lat_deg=32.0, lon_deg=35.0)
    assert cfg.mount == MOUNTS[name].kind and cfg.index_sensor == MOUNTS[name].index_sensor
    assert math.isclose(cfg.lat, math.radians(32.0))


@pytest.mark.parametrize("argv", [["simulate", "field", "--mount", "bogus"],
                                  ["navigate", "x.log", "--mount", "bogus", "--lat", "1", "--lon", "2"],
                                  ["demo", "--mount", "bogus"]])
def test_an_unknown_mount_is_a_usage_error_everywhere(tmp_path, argv, capsys):
    with pytest.raises(SystemExit) as e:
        main([*argv, "--out", str(tmp_path)])
    assert e.value.code == 2 and "bogus" in capsys.readouterr().err


def test_a_mount_the_scenario_has_not_is_a_usage_error(tmp_path, capsys):
    assert main(["simulate", "static", "--mount", "wheel", "--out", str(tmp_path)]) == 2
    assert "static mounts" in capsys.readouterr().err


def test_the_default_aiding_is_the_best_the_inputs_allow():
    assert best_aiding(has_gnss=False) == AIDING_MODES["constrained"]
    assert best_aiding(has_gnss=True) == AIDING_MODES["aided"]
    cfg = NavConfig(mount="wheel-right", updates=AIDING_MODES["constrained"])
    assert cfg.policy.updates == {"zupt", "nhc", "odometry"}  # a wheel takes all three
    assert NavConfig(mount="vertical", updates=AIDING_MODES["constrained"]).policy.updates == {"nhc"}


def test_scenario_json_is_strict_in_degrees_and_round_trips():
    cfg = NavConfig(mount="wheel-left", lat=0.5, lon=-1.2, heading=2.0, gyro_noise=1e-3, updates=("zupt",))
    text = json.dumps(config_to_json(cfg), allow_nan=False)  # no Infinity: gnss_until is null
    data = json.loads(text)
    assert data["gnss_until"] is None and math.isclose(data["lat_deg"], math.degrees(0.5))
    back = config_from_json(data)
    for k in ("lat", "lon", "heading", "gyro_noise"):  # degrees and back: to rounding
        assert math.isclose(getattr(back, k), getattr(cfg, k), rel_tol=1e-15)
    same = dict(lat=cfg.lat, lon=cfg.lon, heading=cfg.heading, gyro_noise=cfg.gyro_noise)
    assert dataclasses.replace(back, **same) == cfg
    assert back.gnss_until == math.inf and back.updates == ("zupt",)
    with pytest.raises(ValueError, match="lat"):
        config_from_json({"lat": 0.5})  # radians under the old name: refused, not misread


def test_the_hosts_imu_presets_name_the_simulators_and_set_the_filter():
    from rotmod.nav.ekf import FilterSettings
    from rotmod.nav.imu_presets import HOST_PRESETS
    from rotmod.nav.navigator import filter_settings

    assert set(HOST_PRESETS) == set(IMU_PRESETS)
    fields = {f.name for f in dataclasses.fields(FilterSettings)}
    assert all(set(p) <= fields for p in HOST_PRESETS.values())
    base = filter_settings(NavConfig())
    lsm = filter_settings(NavConfig(imu="lsm9ds1"))
    assert math.isclose(lsm.gyro_bias, math.radians(10.0)) and lsm.gyro_bias > base.gyro_bias
    assert filter_settings(NavConfig(imu="mti1")) == base
    dot = NavConfig(imu="xsens-dot")
    assert math.isclose(filter_settings(dot).gyro_noise, math.radians(0.1))
    own = dataclasses.replace(dot, gyro_noise=1e-3)  # a configuration's own noise wins
    assert math.isclose(filter_settings(own).gyro_noise, 1e-3)
    with pytest.raises(ValueError, match="unknown IMU 'bmi'"):
        NavConfig(imu="bmi")


def test_the_sectors_allowed_are_the_edss_and_the_frames():
    """``--sectors`` takes what object 0x2009 takes (the EDS's limits), and the frames' sector number
    and count hold every one of them."""
    import configparser

    import dbc
    from module_fw.canopen import objects

    eds = configparser.ConfigParser()
    eds.read(dbc.EDS_PATH)
    entry = eds[f"{objects.SECTORS:04X}"]
    assert (int(entry["LowLimit"]), int(entry["HighLimit"])) == (1, MAX_SECTORS)
    time = dbc.database().get_message_by_name("ROTMOD_SECTOR_TIME")
    count, number = time.get_signal_by_name("Sectors"), time.get_signal_by_name("Sector")
    assert (count.minimum, count.maximum) == (1, MAX_SECTORS) and number.maximum == MAX_SECTORS - 1
