"""The DBC: loads strictly in cantools and in canmatrix, E2E on every frame, no CANopen
identifier collisions, and the C code cantools generates compiles cleanly."""

import shutil
import subprocess
import sys

import cantools
import pytest

import dbc

CANOPEN_FUNCTIONS = (0x080, 0x180, 0x200, 0x280, 0x300, 0x380, 0x400, 0x480, 0x500, 0x580, 0x600, 0x700)


def test_loads_strictly_in_cantools_and_in_canmatrix():
    db = cantools.database.load_file(str(dbc.DBC_PATH), strict=True)
    assert len(db.messages) == 22
    import canmatrix.formats

    cm = canmatrix.formats.loadp_flat(str(dbc.DBC_PATH))
    assert {f.name for f in cm.frames} == {m.name for m in db.messages}


def test_every_frame_is_e2e_protected_classic_can_with_11_bit_ids():
    for m in dbc.database().messages:
        assert not m.is_extended_frame and m.length == 8 and m.frame_id < 0x800
        crc, counter = m.get_signal_by_name("CRC"), m.get_signal_by_name("Counter")
        assert (crc.start, crc.length, counter.start, counter.length) == (0, 8, 8, 4)
        assert dbc.data_id(m.frame_id) > 0
        assert m.senders and all(s.receivers for s in m.signals)
    ids = [dbc.data_id(m.frame_id) for m in dbc.database().messages]
    assert len(set(ids)) == len(ids)


def test_no_identifier_meets_canopen_predefined_identifiers_for_any_node_id():
    used = {m.frame_id for m in dbc.database().messages}
    reserved = {0x000, 0x100, 0x7E4, 0x7E5}
    for node in range(1, 128):
        reserved |= {f + node for f in CANOPEN_FUNCTIONS}
    assert not used & reserved
    assert dbc.module_node_id() == 33


def test_e2e_detects_corruption_and_masquerading():
    enc = dbc.E2EEncoder()
    fid, data = enc.encode("ROTMOD_STATUS", {"State": 1, "RotationRate": 1.0, "Temperature": 25,
                                              "ErrorCount": 0, "StallCount": 0, "TxOverflow": 0})
    assert dbc.check(fid, data)
    other = dbc.database().get_message_by_name("HOST_NAV_STATUS").frame_id
    assert not dbc.check(other, data)  # the same bytes under another identifier
    for bit in range(64):
        bad = bytearray(data)
        bad[bit // 8] ^= 1 << (bit % 8)
        assert not dbc.check(fid, bad)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_generated_c_source_compiles_with_warnings_as_errors(tmp_path):
    subprocess.run([sys.executable, "-m", "cantools", "generate_c_source", str(dbc.DBC_PATH), "-o",
                    str(tmp_path)], check=True,
                   capture_output=True, env=None)
    sources = list(tmp_path.glob("*.c"))
    assert sources
    subprocess.run(["gcc", "-Wall", "-Wextra", "-Werror", "-std=c99", "-c", str(sources[0]), "-o",
                    str(tmp_path / "rotmod.o")], check=True, capture_output=True)
