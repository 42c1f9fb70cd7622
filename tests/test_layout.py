"""Several modules on one bus: each module's identifiers from its node-id, one DBC per bus layout
generated from the one-module template (which is the shipped DBC, node 33), every layout clear of
CANopen's predefined identifiers, loading in cantools and canmatrix, its C code compiling; two
modules' traffic decoded frame by frame, within its share of the bus, and told apart by the host."""

from __future__ import annotations

import itertools
import shutil
import subprocess
import sys
from pathlib import Path

import cantools
import numpy as np
import pytest
from can_helpers import received

import dbc
from dbc import candump, layout
from dbc.bus import bus_load
from host_stack.pipeline import module_frame_ids, run_host
from module_fw import simulation
from rotmod.sim import scenario
from rotmod_cli.main import main

CANOPEN_FUNCTIONS = (0x080, 0x180, 0x200, 0x280, 0x300, 0x380, 0x400, 0x480, 0x500, 0x580, 0x600, 0x700)
CANOPEN_RESERVED = {0x000, 0x100, 0x7E4, 0x7E5} | {f + n for f in CANOPEN_FUNCTIONS for n in range(1, 128)}
LAYOUTS = [[33], [34], [33, 34], [34, 33], [35, 37], list(layout.MODULE_NODES)]


def test_the_shipped_dbc_is_what_the_generator_makes_for_node_33():
    assert layout.dbc_text([33]) == dbc.DBC_PATH.read_text()
    assert layout.module_base(33) == 0x110 and layout.frame_function(0x111) == (33, "ROTMOD_ROT_X")


@pytest.mark.parametrize("nodes", LAYOUTS, ids=lambda n: ",".join(map(str, n)))
def test_every_layout_is_clear_of_canopen_and_unique_in_identifiers_and_data_ids(nodes):
    db = cantools.database.load_string(layout.dbc_text(nodes), strict=True)
    ids = [m.frame_id for m in db.messages]
    data_ids = [int(m.dbc.attributes["E2EDataId"].value) for m in db.messages]
    assert len(set(ids)) == len(ids) == 16 * len(nodes) + 6
    assert len(set(data_ids)) == len(data_ids)
    assert not set(ids) & CANOPEN_RESERVED
    assert all(not m.is_extended_frame and m.length == 8 for m in db.messages)
    for m in db.messages:  # the generated file agrees with what both ends compute
        assert dbc.data_id(m.frame_id) == int(m.dbc.attributes["E2EDataId"].value)
    modules = {n.name: int(n.dbc.attributes["CANopenNodeId"].value) for n in db.nodes
               if n.name.startswith("ROTMOD")}
    assert sorted(modules.values()) == sorted(nodes)
    for m in db.messages:
        if m.senders[0].startswith("ROTMOD"):
            node, name = layout.frame_function(m.frame_id)
            assert modules[m.senders[0]] == node
            assert m.name == (name if len(nodes) == 1 else name.replace("ROTMOD_", f"ROTMOD{node}_"))


def test_no_two_modules_share_an_identifier_and_the_range_is_the_clis(tmp_path, capsys):
    blocks = {n: set(range(layout.module_base(n), layout.module_base(n) + layout.BLOCK))
              for n in layout.MODULE_NODES}
    host = set(range(layout.HOST_BASE, layout.HOST_BASE + layout.BLOCK))
    for a, b in itertools.combinations(blocks, 2):
        assert not blocks[a] & blocks[b]
    assert not host & set().union(*blocks.values())
    assert max(max(b) for b in blocks.values()) < 0x181  # below CANopen's first TPDO
    ends = [layout.MODULE_NODES[0], layout.MODULE_NODES[-1]]
    assert main(["dbc", "--nodes", ",".join(map(str, ends)), "--out", str(tmp_path / "ends.dbc")]) == 0
    assert (tmp_path / "ends.dbc").read_text() == layout.dbc_text(ends)
    for outside in (ends[0] - 1, ends[1] + 1):
        with pytest.raises(ValueError):
            layout.module_base(outside)
        with pytest.raises(SystemExit):
            main(["dbc", "--nodes", str(outside)])
        assert "out of range (from 33 to 38)" in capsys.readouterr().err


def test_a_generated_layout_loads_in_canmatrix_and_its_c_code_compiles(tmp_path):
    import canmatrix.formats

    path = tmp_path / "two.dbc"
    path.write_text(layout.dbc_text([33, 34]))
    cm = canmatrix.formats.loadp_flat(str(path))
    assert {f.name for f in cm.frames} == {m.name for m in layout.layout([33, 34]).messages}
    assert {f.arbitration_id.id for f in cm.frames} == {m.frame_id for m in layout.layout([33, 34]).messages}
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    subprocess.run([sys.executable, "-m", "cantools", "generate_c_source", str(path), "-o", str(tmp_path)],
                   check=True, capture_output=True)
    source = tmp_path / "two.c"
    subprocess.run(["gcc", "-Wall", "-Wextra", "-Werror", "-std=c99", "-c", str(source), "-o",
                    str(tmp_path / "two.o")], check=True, capture_output=True)


def test_a_frame_copied_under_another_modules_identifier_fails_its_crc():
    enc = dbc.E2EEncoder(node=34)
    fid, data = enc.encode("ROTMOD_STATUS", {"State": 1, "RotationRate": 1.0, "Temperature": 25,
                                              "ErrorCount": 0, "StallCount": 0, "TxOverflow": 0})
    assert fid == layout.module_frame_id(34, 0x11F) == 0x13F and dbc.check(fid, data)
    assert not dbc.check(0x11F, data)  # node 33's status identifier


@pytest.fixture(scope="module")
def two_modules():
    """Two modules, each on a wheel's first 60 s (nodes 33 and 34, their sensors' errors drawn apart),
    their frames on one bus in time order."""
    sc = scenario.build("field", "wheel", seed=0)
    one = [m for m in simulation.ecu_frames(sc) if m.timestamp < 60.0]
    other = [m for m in simulation.ecu_frames(scenario.build("field", "wheel", seed=1), node_id=34)
             if m.timestamp < 60.0]
    both = sorted(one + other, key=lambda m: m.timestamp)
    return sc, one, other, both


def test_a_two_module_capture_decodes_with_cantools_decode_every_frame(tmp_path, two_modules):
    _, _, other, both = two_modules
    dbc_file, log = tmp_path / "two.dbc", tmp_path / "two.log"
    dbc_file.write_text(layout.dbc_text([33, 34]))
    candump.write_log(both, log)
    tool = Path(sys.executable).with_name("cantools")
    out = subprocess.run([str(tool), "decode", "--single-line", str(dbc_file)], input=log.read_text(),
                         capture_output=True, text=True, check=True).stdout
    decoded = [ln for ln in out.splitlines() if "::" in ln]
    assert len(decoded) == len(both) and "Unknown frame id" not in out
    assert sum(" ROTMOD34_" in ln for ln in decoded) == len(other)


def test_two_modules_on_a_wheel_at_50_kmh_take_at_most_6_percent_of_the_bus():
    sc = scenario.build("field", "wheel", seed=0)
    frames = list(simulation.ecu_frames(sc)) + list(simulation.ecu_frames(sc, node_id=34))
    t = np.array([m.timestamp for m in frames])
    fast = t[np.abs(sc.traj.motion(t)[1]) > 13.5]  # 50 km/h is 13.9 m/s
    assert len(fast)
    load = max(bus_load(frames, a, a + 1.0) for a in fast[::100])
    one = max(bus_load(frames[:len(frames) // 2], a, a + 1.0) for a in fast[::100])
    assert 1.8 * one < load <= 0.06


def test_the_host_hears_both_modules_and_navigates_the_one_asked_for(two_modules):
    sc, one, other, both = two_modules
    assert set(layout.frame_function(i)[0] for i in module_frame_ids()) == set(layout.MODULE_NODES)
    alone = run_host(received(other), sc.nav)
    first = run_host(received(both), sc.nav)
    second = run_host(received(both), sc.nav, node=34)
    rep = second.report()
    assert rep["modules"] == {"33": len(one), "34": len(other)} and rep["module_navigated"] == 34
    assert first.report()["module_navigated"] == 33
    assert rep["frames_rejected_total"] == 0 and rep["counter_jumps"] == 0
    assert [r.t for r in second.records] == [r.t for r in alone.records]
    def positions(run):
        return np.array([(r.state.lat, r.state.lon, r.state.alt) for r in run.records])

    assert np.array_equal(positions(second), positions(alone))
    assert not np.array_equal(positions(first), positions(alone))  # module 33's errors are others
