"""The commands end to end: navigate's outputs and exit codes, the demo on the virtual bus, the
live ECU and host on a shared bus."""

import time
import xml.etree.ElementTree as ET

import numpy as np
from can_helpers import received

from host_stack.pipeline import run_host
from module_fw import simulation
from rotmod.sim import scenario
from rotmod_cli.main import main


def test_cli_navigate_exit_codes_and_outputs(tmp_path, wheel, capsys):
    sc, _frames = wheel
    paths = simulation.write(sc, tmp_path / "sim")
    assert main(["navigate", str(paths["log"]), "--out", str(tmp_path / "nav")]) == 0
    out = tmp_path / "nav"
    rows = (out / "nav.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,lat_deg") and len(rows) > 1000
    # yaw in -180..180 deg, as truth.csv gives it: the two read alike (within the solution's error)
    header = rows[0].split(",")
    nav = np.array([[float(x) for x in r.split(",")[:10]] for r in rows[1:]])
    truth_rows = (tmp_path / "sim" / "truth.csv").read_text().splitlines()
    truth = np.array([[float(x) for x in r.split(",")] for r in truth_rows[1:]])
    yaw, true_yaw = header.index("yaw_deg"), truth_rows[0].split(",").index("yaw_deg")
    assert np.all(np.abs(nav[:, yaw]) <= 180.0) and np.all(np.abs(truth[:, true_yaw]) <= 180.0)
    assert nav[:, yaw].min() < -90.0 < 90.0 < nav[:, yaw].max()  # the route turns through south
    at = np.interp(nav[:, 0], truth[:, 0], np.unwrap(np.deg2rad(truth[:, true_yaw])))
    off = (nav[:, yaw] - np.rad2deg(at) + 180.0) % 360.0 - 180.0
    assert np.median(np.abs(off)) < 2.0
    ET.parse(out / "track.gpx")
    import json

    rep = json.loads((out / "report.json").read_text())
    assert rep["errors"]["final_m"] >= 0 and rep["increments"] > 1000
    garbage = tmp_path / "garbage.log"
    garbage.write_text("nothing here\n(1.0) can0 123#00\n")
    assert main(["navigate", str(garbage), "--out", str(tmp_path / "g"), "--scenario-file",
                 str(paths["scenario"])]) == 1
    assert "no usable increment" in capsys.readouterr().err


def test_gpx_is_valid_xml_after_every_point(tmp_path, wheel):
    from host_stack.outputs import GpxWriter

    sc, frames = wheel
    run = run_host(received(frames[:3000]), sc.nav)
    g = GpxWriter(tmp_path / "t.gpx")
    assert len(run.records) >= 5  # else the loop below would check nothing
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


def test_strict_exits_3_when_any_input_was_rejected_or_unreadable(tmp_path, wheel, capsys):
    """A log that navigates with one unreadable line: exit 0 and a warning; with ``--strict``, 3;
    a clean log passes ``--strict`` with 0."""
    sc, _ = wheel
    paths = simulation.write(sc, tmp_path / "sim")
    assert main(["navigate", str(paths["log"]), "--out", str(tmp_path / "a"), "--strict"]) == 0
    damaged = tmp_path / "sim" / "damaged.log"
    damaged.write_text(paths["log"].read_text() + "not a frame\n")
    capsys.readouterr()
    assert main(["navigate", str(damaged), "--out", str(tmp_path / "b")]) == 0
    assert "warning:" in capsys.readouterr().err
    assert main(["navigate", str(damaged), "--out", str(tmp_path / "c"), "--strict"]) == 3
    assert "strict:" in capsys.readouterr().err


def test_simulate_takes_the_weave_route_and_a_platform_rate(tmp_path, capsys):
    """``rotmod simulate field --mount vertical --route weave --rotation-hz 0.5``: the module turns at
    the rate asked for (its increments two seconds long, navigated as they come), its
    scenario.json names the route; a rate for a mount no motor turns, a route for the turntable
    or a rate the module's EDS does not allow is a usage error naming it."""
    import json

    out = tmp_path / "sim"
    assert main(["simulate", "field", "--mount", "vertical", "--route", "weave", "--rotation-hz", "0.5",
                 "--duration", "60", "--out", str(out)]) == 0
    assert json.loads((out / "scenario.json").read_text())["name"] == "field-weave-vertical"
    assert main(["navigate", str(out / "module.log"), "--out", str(tmp_path / "nav")]) == 0
    rows = (tmp_path / "nav" / "nav.csv").read_text().splitlines()[1:]
    t = np.array([float(r.split(",")[0]) for r in rows])
    assert 20 < len(t) < 32 and np.isclose(np.median(np.diff(t)), 2.0, rtol=0.01)
    capsys.readouterr()
    for bad, says in ((["field", "--mount", "wheel", "--rotation-hz", "1"], "not the wheel mount's"),
                      (["static", "--mount", "vertical", "--route", "weave"], "a field scenario's"),
                      (["field", "--mount", "vertical", "--rotation-hz", "8"], "out of range (from 0.5")):
        try:
            code = main(["simulate", *bad, "--out", str(tmp_path / "bad")])
        except SystemExit as e:  # argparse's range check
            code = e.code
        assert code == 2 and says in capsys.readouterr().err, bad
