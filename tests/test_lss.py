"""Node-ids over the bus (CiA 305 LSS, canopen's ``LssMaster`` as the master): two modules out of
the box told apart by their serial numbers and configured, each storing its node-id; a module with
a node-id renumbered at its reset communication, its frames under the new node's identifiers."""

from __future__ import annotations

import struct
import time

import can
import pytest
from can_helpers import frames_for

import dbc
from dbc import layout
from dbc.cia301 import Lss
from host_stack.canopen_master import ModuleMaster
from host_stack.lss_master import LssRequestError, assign, find_unconfigured, module_address
from module_fw.canopen.device import ModuleDevice

SERIALS = (0x00C0FFEE, 0x00BADA55)


@pytest.fixture
def bus_pair(tmp_path, request):
    """Two modules with no node-id, the LSS master's network and a bus to watch, on one virtual bus."""
    channel = f"lss-{request.node.name}"
    buses = [can.Bus(interface="virtual", channel=channel) for _ in range(4)]
    devices = [ModuleDevice(b, tmp_path / f"module{k}.json", node_id=Lss.UNCONFIGURED, serial=s,
                            self_start=True) for k, (b, s) in enumerate(zip(buses, SERIALS, strict=False))]
    for d in devices:
        d.start()
    network = _network(buses[2])
    yield devices, network, buses[3], tmp_path, channel
    network.notifier.stop()
    for d in devices:
        d.stop()
    for b in buses:
        b.shutdown()


def _network(bus):
    import canopen

    network = canopen.Network(bus)
    network.notifier = can.Notifier(bus, network.listeners, 0.05)
    return network


def _module_frames(frames, node):
    return [m for m in frames if (layout.frame_function(m.arbitration_id) or (None,))[0] == node]


def test_modules_without_a_node_id_are_silent_and_found_one_by_one(bus_pair):
    devices, network, bus, *_ = bus_pair
    assert not frames_for(bus, 0.5)  # no boot-up, no heartbeat, no module frame
    found = find_unconfigured(network)
    eds = str(dbc.EDS_PATH)
    assert sorted(found) == sorted(module_address(s, eds) for s in SERIALS)
    t_end = time.monotonic() + 2.0
    while any(d.lss.state for d in devices) and time.monotonic() < t_end:
        time.sleep(0.02)
    assert all(d.lss.state == 0 for d in devices)  # back in the waiting state
    assert not [m for m in frames_for(bus, 0.3) if m.arbitration_id not in (Lss.MASTER_ID, Lss.SLAVE_ID)]


def test_two_modules_out_of_the_box_get_their_node_ids_and_keep_them(bus_pair):
    devices, network, bus, store, channel = bus_pair
    eds = str(dbc.EDS_PATH)
    for serial, node in zip(SERIALS, (33, 34), strict=False):
        assert assign(network, module_address(serial, eds), node) == Lss.UNCONFIGURED
    frames = frames_for(bus, 1.0)
    boot_ups = [m.arbitration_id for m in frames if m.arbitration_id in (0x721, 0x722) and m.data[0] == 0]
    assert sorted(boot_ups) == [0x721, 0x722]  # one each, under its new node-id
    assert [d.node_id for d in devices] == [33, 34]
    assert _module_frames(frames, 33) and _module_frames(frames, 34)  # self-starting: each its own frames
    assert not find_unconfigured(network)
    for node in (33, 34):  # each answers SDO at its own node-id
        with can.Bus(interface="virtual", channel=channel) as own:
            master = ModuleMaster(own, node, timeout=1.0)
            try:
                assert master.get("Identity object.Serial number") == SERIALS[node - 33]
            finally:
                master.close()
    for k, d in enumerate(devices):  # stored: the same store boots at the node-id LSS gave it
        d.stop()
        again = ModuleDevice(can.Bus(interface="virtual", channel="lss-again"), store / f"module{k}.json",
                             serial=SERIALS[k])
        assert again.node_id == 33 + k and again.serial == SERIALS[k]
        again.network.notifier.stop()
        again.bus.shutdown()


def test_a_module_with_a_node_id_takes_a_new_one_at_its_reset_communication(tmp_path):
    channel = "lss-renumber"
    buses = dev_bus, bus, lss_bus, sdo_bus, sdo35_bus = [can.Bus(interface="virtual", channel=channel)
                                                         for _ in range(5)]
    device = ModuleDevice(dev_bus, tmp_path / "m.json", serial=SERIALS[0], self_start=True)
    device.start()
    network = _network(lss_bus)
    master = ModuleMaster(sdo_bus, 33, timeout=1.0)
    try:
        master.set("Stall timeout", 900)
        assert _module_frames(frames_for(bus, 0.5), 33)
        old = assign(network, module_address(SERIALS[0], str(dbc.EDS_PATH)), 35)
        assert old == 33
        frames = frames_for(bus, 1.0)
        assert [m.data[0] for m in frames if m.arbitration_id == 0x723][:1] == [0]  # 35's boot-up
        assert device.node_id == 35 and device.ecu.cfg.node_id == 35
        late = [m for m in frames if m.timestamp > frames[-1].timestamp - 0.5]
        assert _module_frames(late, 35) and not _module_frames(late, 33)
        assert not [m for m in late if m.arbitration_id in (0x721, 0x5A1)]  # node 33 is gone
        at35 = ModuleMaster(sdo35_bus, 35, timeout=1.0)
        try:
            assert at35.get("Stall timeout") == 900  # the application's values kept
        finally:
            at35.close()
    finally:
        network.notifier.stop()
        master.close()
        device.stop()
        for b in buses:
            b.shutdown()


def test_what_lss_refuses_and_what_it_answers(bus_pair):
    devices, network, bus, *_ = bus_pair
    eds = str(dbc.EDS_PATH)
    with pytest.raises(LssRequestError, match="no module with serial number 0x00000007"):
        assign(network, module_address(7, eds), 34, timeout=0.2)
    with pytest.raises(LssRequestError, match="node-id 40 refused"):
        assign(network, module_address(SERIALS[0], eds), 40)
    assert devices[0].node_id == Lss.UNCONFIGURED
    lss = network.lss
    lss.RESPONSE_TIMEOUT = 0.5
    assert lss.send_switch_state_selective(*module_address(SERIALS[1], eds))
    assert lss.inquire_lss_address(Lss.INQUIRE_SERIAL) == SERIALS[1]
    assert lss.inquire_node_id() == Lss.UNCONFIGURED
    lss.configure_bit_timing(2)  # 500 kbit/s: the bus's
    with pytest.raises(Exception, match="LSS Error: 1"):
        lss.configure_bit_timing(4)  # 125 kbit/s
    lss.send_switch_state_global(lss.WAITING_STATE)
    frames_for(bus, 0.2)  # what came before
    # identify remote slave: the one whose serial lies in the range answers
    v, p, r, _ = module_address(0, eds)
    for cs, value in ((Lss.IDENTIFY_VENDOR, v), (Lss.IDENTIFY_PRODUCT, p), (Lss.IDENTIFY_REVISION_LOW, r),
                      (Lss.IDENTIFY_REVISION_HIGH, r), (Lss.IDENTIFY_SERIAL_LOW, SERIALS[1] - 1),
                      (Lss.IDENTIFY_SERIAL_HIGH, SERIALS[1])):
        bus.send(can.Message(arbitration_id=Lss.MASTER_ID, data=struct.pack("<BI", cs, value).ljust(8, b"\0"),
                             is_extended_id=False))
    answers = [m for m in frames_for(bus, 0.3) if m.arbitration_id == Lss.SLAVE_ID]
    assert [m.data[0] for m in answers] == [Lss.IDENTIFIED]


def test_rotmod_config_lss_lists_and_assigns(bus_pair, capsys):
    from rotmod_cli.main import main

    devices, *_, channel = bus_pair
    args = ["--interface", "virtual", "--channel", channel, "--timeout", "0.2"]
    assert main(["config", "lss", *args]) == 0
    out = capsys.readouterr().out
    assert all(f"serial number {s:#010x}" in out for s in SERIALS), out
    assert main(["config", "lss", f"{SERIALS[1]:#x}", "34", *args]) == 0
    assert f"module {SERIALS[1]:#010x}: node-id 34 (was none), stored" in capsys.readouterr().out
    assert main(["config", "lss", f"{SERIALS[0]:#x}", "39", *args]) == 1
    assert "node-id 39 refused" in capsys.readouterr().err
    assert main(["config", "lss", "12", *args]) == 1
    assert "a serial number and a node-id" in capsys.readouterr().err
    time.sleep(0.3)
    assert [d.node_id for d in devices] == [Lss.UNCONFIGURED, 34]
    assert main(["config", "get", "Identity object.Serial number", "--node-id", "34", *args]) == 0
    assert str(SERIALS[1]) in capsys.readouterr().out
