"""Two wheels, one car, live on vcan0: two ``rotmod ecu`` processes (the rear axle's left and right
modules, out of the box without a node-id), configured over LSS and SDO with ``rotmod config``,
started with NMT, and one ``rotmod host`` fusing them; a candump capture of the same bus navigated
offline gives the same navigation.

The drive is the rear axle's first 40 s (10 s standing, 30 s driving), begun by one NMT start for
both; the modules run in real time, each on its own clock since its own boot, so the host aligns
two clocks that differ.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from conftest import CHANNEL

from module_fw.canopen.storage import DeviceMemory
from rotmod.sim.scenario import AxleScenario, build_axle, write_scenario_file

SEED, DRIVE_S = 3, 40.0
SERIALS = {"wheel-left": (0x0000A034, 34), "wheel": (0x0000B033, 33)}  # the module's serial, its node-id
ROTMOD = [sys.executable, "-m", "rotmod_cli.main"]
BUS = ["--interface", "socketcan", "--channel", CHANNEL]


def _config(*args: str, answer: float = 2.0) -> str:
    """``rotmod config ARGS`` on vcan0, waiting ``answer`` s for each answer; its output."""
    done = subprocess.run([*ROTMOD, "config", *args, *BUS, "--timeout", str(answer)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, (args, done.stdout, done.stderr)
    return done.stdout


def _rows(path: Path) -> np.ndarray:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert rows, path
    return np.array([[float(r[k]) for k in ("t_s", "lat_deg", "lon_deg", "yaw_deg")] for r in rows]), rows


def test_two_ecu_processes_and_one_host_fuse_the_axle_live_as_offline(tmp_path):
    scenario_file = write_scenario_file(AxleScenario(*build_axle(SEED, drive_s=DRIVE_S)),
                                        tmp_path / "scenario.json", 0)
    capture = (tmp_path / "capture.log").open("w")
    candump = subprocess.Popen(["candump", "-L", CHANNEL], stdout=capture)
    host = subprocess.Popen([*ROTMOD, "host", *BUS, "--scenario-file", str(scenario_file), "--idle-stop", "8",
                             "--out", str(tmp_path / "live")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    ecus = []
    try:
        for mount, (serial, _) in SERIALS.items():
            store = tmp_path / mount / "parameters.json"
            store.parent.mkdir()
            DeviceMemory(store).set_serial(serial)  # identical modules but for the serial number
            ecus.append(subprocess.Popen([*ROTMOD, "ecu", "field", "--mount", mount, "--seed", str(SEED),
                                          "--duration", str(DRIVE_S), "--node-id", "255", "--wait-for-nmt",
                                          "--store", str(store), *BUS], stderr=subprocess.PIPE, text=True))
        for e in ecus:  # its scenario built, its node about to serve LSS
            assert "waiting for NMT start" in e.stderr.readline()
        time.sleep(2.0)
        for _ in range(5):  # a fastscan's every step waits for answers: short, and again if one was missed
            listed = _config("lss", answer=0.5)
            if all(f"{s:#010x}" in listed for s, _ in SERIALS.values()):
                break
        for serial, node in SERIALS.values():
            assert f"node-id {node} (was none)" in _config("lss", f"{serial:#x}", str(node))
        for _, node in SERIALS.values():
            time.sleep(2.0)  # its boot-up under the new node-id (slow under emulation)
            _config("set", "Stall timeout", "500", "--node-id", str(node))  # a wheel's, as the drive has it
            assert "500" in _config("get", "Stall timeout", "--node-id", str(node))
        _config("nmt", "start", "all")  # one frame: the car drives off, each module on its clock since boot
        for e in ecus:
            e.wait(timeout=600)
        _, err = host.communicate(timeout=300)
    finally:
        for p in (*ecus, host):
            if p.poll() is None:
                p.kill()
        time.sleep(0.5)
        candump.terminate()
        candump.wait(10)
        capture.close()
    assert host.returncode == 0, err
    rep = json.loads((tmp_path / "live" / "report.json").read_text())
    assert rep["frames_rejected_total"] == 0 and set(rep["modules"]) == {"33", "34"}, rep
    fusion = rep["fusion"]
    assert fusion["left"] == 34 and fusion["axle_constraints"] > 100, fusion
    assert abs(fusion["clock_shift_s"]["34"]) > 0.0  # two clocks: two processes booted apart
    offline = subprocess.run([*ROTMOD, "navigate", str(tmp_path / "capture.log"), "--scenario-file",
                              str(scenario_file), "--out", str(tmp_path / "offline")], capture_output=True,
                             text=True, timeout=600)
    assert offline.returncode == 0, offline.stderr
    live, live_rows = _rows(tmp_path / "live" / "nav.csv")
    off, off_rows = _rows(tmp_path / "offline" / "nav.csv")
    assert live.shape == off.shape
    # the same navigation: the kernel stamped each frame once, for the host and for candump (to the us)
    apart = np.abs(live - off).max(axis=0)
    assert apart[0] < 1e-5 and apart[1:3].max() < 1e-8 and apart[3] < 2e-4, apart  # s; deg (1 mm); deg
    assert [r["modules"] for r in live_rows] == [r["modules"] for r in off_rows]
    assert "34+33" in {r["modules"] for r in live_rows}
    again = json.loads((tmp_path / "offline" / "report.json").read_text())["fusion"]
    assert again["records"] == fusion["records"] and again["clock_shift_s"] == fusion["clock_shift_s"]
