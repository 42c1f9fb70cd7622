"""Two wheels, one car, live on vcan0: two ``rotmod ecu`` processes (the rear axle's left and right
modules, out of the box without a node-id), given their node-ids over LSS by serial number and a
parameter over SDO by the master ``rotmod config`` uses (in this process: every ``rotmod``
process costs many seconds under emulation), started with one NMT frame, and one ``rotmod host``
fusing them; a candump capture of the same bus navigated offline gives the same navigation. (The
fastscan that finds modules without a node-id is ``test_socketcan.py``'s.)

The drive is the rear axle's first 20 s (10 s standing, 10 s driving), begun by one NMT start for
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
import pytest
from conftest import CHANNEL

from module_fw.canopen.storage import DeviceMemory
from rotmod.sim.scenario import AxleScenario, build_axle, write_scenario_file

SEED, DRIVE_S = 3, 20.0
SERIALS = {"wheel-left": (0x0000A034, 34), "wheel": (0x0000B033, 33)}  # the module's serial, its node-id
ROTMOD = [sys.executable, "-m", "rotmod_cli.main"]
BUS = ["--interface", "socketcan", "--channel", CHANNEL]


def _configure_over_lss_and_sdo() -> None:
    """Each module its node-id over LSS (selected by its serial number, stored), a wheel's stall
    timeout over SDO, read back; then NMT start to every node in one frame."""
    import can

    import dbc
    from dbc.cia301 import Lss
    from host_stack.canopen_master import ModuleMaster
    from host_stack.lss_master import assign, module_address

    buses = [can.Bus(interface="socketcan", channel=CHANNEL) for _ in SERIALS]
    masters = {node: ModuleMaster(b, node, timeout=2.0) for b, (_, node) in zip(buses, SERIALS.values())}
    first = next(iter(masters.values()))
    try:
        for serial, node in SERIALS.values():
            address = module_address(serial, str(dbc.EDS_PATH))
            assert assign(first.network, address, node, 2.0) == Lss.UNCONFIGURED
        time.sleep(2.0)  # their boot-ups under the new node-ids (slow under emulation)
        for m in masters.values():
            m.set("Stall timeout", 500)  # a wheel's, as the drive has it
            assert m.get("Stall timeout") == 500
        first.nmt("start", everyone=True)  # one frame: the car drives off, each module on its own clock
    finally:
        for m in masters.values():
            m.close()
        for b in buses:
            b.shutdown()


def _rows(path: Path) -> np.ndarray:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert rows, path
    return np.array([[float(r[k]) for k in ("t_s", "lat_deg", "lon_deg", "yaw_deg")] for r in rows]), rows


def test_two_ecu_processes_and_one_host_fuse_the_axle_live_as_offline(tmp_path):
    # the host's configurations: the scenario's start, the same whatever the length simulated
    scenario_file = write_scenario_file(AxleScenario(*build_axle(SEED, drive_s=12.0)),
                                        tmp_path / "scenario.json", 0)
    capture = (tmp_path / "capture.log").open("w")
    candump = subprocess.Popen(["candump", "-L", CHANNEL], stdout=capture)
    host = subprocess.Popen([*ROTMOD, "host", *BUS, "--scenario-file", str(scenario_file), "--idle-stop", "5",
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
        _configure_over_lss_and_sdo()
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
    assert fusion["left"] == 34 and fusion["axle_constraints"] > 30, fusion
    assert abs(fusion["clock_shift_s"]["34"]) > 0.0  # two clocks: two processes booted apart
    from rotmod_cli.main import main  # the command line in this process: its libraries are loaded

    assert main(["navigate", str(tmp_path / "capture.log"), "--scenario-file", str(scenario_file), "--out",
                 str(tmp_path / "offline")]) == 0
    live, live_rows = _rows(tmp_path / "live" / "nav.csv")
    off, off_rows = _rows(tmp_path / "offline" / "nav.csv")
    assert live.shape == off.shape
    # the same navigation: the kernel stamped each frame once, for the host and for candump (to the us)
    apart = np.abs(live - off).max(axis=0)
    assert apart[0] < 1e-5 and apart[1:3].max() < 1e-8 and apart[3] < 2e-4, apart  # s; deg (1 mm); deg
    assert [r["modules"] for r in live_rows] == [r["modules"] for r in off_rows]
    assert "34+33" in {r["modules"] for r in live_rows}
    again = json.loads((tmp_path / "offline" / "report.json").read_text())["fusion"]
    assert again["records"] == fusion["records"]
    assert again["clock_shift_s"]["34"] == pytest.approx(fusion["clock_shift_s"]["34"], abs=1e-5)  # us stamps
