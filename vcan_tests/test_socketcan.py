"""The module and the host on a real kernel CAN stack: SocketCAN vcan0 and can-utils.

Run through ``vcan_tests/guest.py`` (natively where the kernel has vcan, else in a QEMU
guest with Debian's kernel); ``make test`` does. Without vcan0 every test fails, saying
so, unless ``ROTMOD_SKIP_VCAN=1`` (then they are skipped, with that reason).

The traffic is the first 40 s of the simulated wheel drive, each revolution cut into
:data:`SECTORS` sectors (about 3,100 frames, 500 of them the sectors'), the drive simulated only
that far (and 5 s on, so that no cut before 40 s sees its end): the rest of the drive says nothing
more about the bus, and Python runs 12 to 50 times slower under emulation.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import numpy as np
import pytest

from dbc import candump
from host_stack.pipeline import module_frame_ids, run_host
from host_stack.receive import Received, from_bus, read_log
from module_fw.ecu import EcuConfig, ModuleEcu, send_on_bus
from module_fw.sources import Pulse, simulated
from rotmod.sim import scenario

CHANNEL = "vcan0"
SPAN_S = 40.0
SECTORS = 2  #: a revolution's sectors in the drive: their frames (0x11B-0x11D) cross the bus too
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def drive():
    sc = scenario.build("field", "wheel", seed=0, drive_s=SPAN_S + 5.0, sectors=SECTORS)
    frames = [m for m in ModuleEcu(EcuConfig.for_scenario(sc)).run(simulated(sc.samples, sc.pulses))
              if m.timestamp < SPAN_S]
    return sc, frames


def _bus() -> can.BusABC:
    return can.Bus(interface="socketcan", channel=CHANNEL)


def _offline(frames, cfg):
    return run_host([Received(m, f"frame {i}") for i, m in enumerate(frames)], cfg)


class Host:
    """The host reading vcan0 in a thread until the bus has been idle for ``idle`` s."""

    def __init__(self, cfg, idle: float = 3.0, key: bytes | None = None) -> None:
        self.bus = _bus()
        self.live: dict = {}
        self.run = None
        items = from_bus(self.bus, module_frame_ids(), timeout=0.2, idle_stop=idle, stats=self.live,
                         wait_first=120.0)
        def navigate() -> None:
            self.run = run_host(items, cfg, live=self.live, key=key)

        self._thread = threading.Thread(target=navigate)
        self._thread.start()
        time.sleep(0.5)  # the socket bound and filtered before anything is sent

    def result(self):
        self._thread.join(300)
        self.bus.shutdown()
        assert self.run is not None
        return self.run


def _positions(run) -> np.ndarray:
    return np.array([[r.state.lat, r.state.lon] for r in run.records])


def test_live_ecu_to_live_host_equals_offline_navigation(drive):
    """The ECU's frames as fast as the bus takes them: nothing lost (the kernel's drop count is
    read and is zero with the host's 8 MB buffer), and the navigation is the offline one's."""
    sc, frames = drive
    host = Host(sc.nav)
    with _bus() as ecu_bus:
        send_on_bus(frames, ecu_bus)
    run = host.result()
    rep = run.report()
    assert rep["frames_accepted"] == len(frames) and rep["frames_rejected_total"] == 0
    assert rep["kernel_drops"] == 0
    assert np.array_equal(_positions(run), _positions(_offline(frames, sc.nav)))


def test_live_ecu_paced_in_real_time_equals_offline_navigation(drive):
    """The ECU paced by its own clock (the first 12 s of the drive: the rest and pulling away):
    the live host's navigation is the offline one's of the same frames."""
    sc, frames = drive
    part = [m for m in frames if m.timestamp < 12.0]
    host = Host(sc.nav, idle=2.0)
    with _bus() as ecu_bus:
        send_on_bus(part, ecu_bus, realtime=True)
    run = host.result()
    assert run.report()["frames_accepted"] == len(part) and run.report()["kernel_drops"] == 0
    assert len(run.records) > 20
    assert np.array_equal(_positions(run), _positions(_offline(part, sc.nav)))


def test_a_candump_capture_decodes_with_cantools_every_frame(drive):
    _, frames = drive
    capture = Path(os.environ.get("TMPDIR", "/tmp")) / "capture.log"
    dump = subprocess.Popen(["candump", "-L", CHANNEL], stdout=capture.open("w"))
    time.sleep(0.5)
    with _bus() as bus:
        send_on_bus(frames, bus)
    time.sleep(1.0)
    dump.send_signal(signal.SIGINT)
    dump.wait(10)
    lines = capture.read_text().splitlines()
    assert len(lines) == len(frames)
    cantools = Path(sys.executable).with_name("cantools")
    out = subprocess.run([str(cantools), "decode", str(REPO / "dbc" / "rotmod.dbc")], input="\n".join(lines),
                         capture_output=True, text=True, check=True).stdout
    decoded = [ln for ln in out.splitlines() if "::" in ln]
    assert len(decoded) == len(frames) and "Unknown frame id" not in out
    names = [ln.rstrip("(") for ln in out.splitlines() if ln.endswith("(")]  # each frame's message name
    assert len(names) == len(frames) and sum(n.startswith("ROTMOD_SECTOR_") for n in names) > 400


def test_a_canplayer_replay_navigates_as_the_log_does(drive):
    """canplayer paces a log by its time stamps (with -t it floods, and loses most frames at its
    own socket: the kernel's transmit queue is full): the log's time runs ten times fast here,
    the frames carry their module time, so the navigation is the log's."""
    import copy

    sc, frames = drive
    log = Path(os.environ.get("TMPDIR", "/tmp")) / "drive.log"
    fast = []
    for m in frames:
        m = copy.copy(m)
        m.timestamp /= 10.0
        fast.append(m)
    candump.write_log(fast, log, channel=CHANNEL)
    host = Host(sc.nav)
    subprocess.run(["canplayer", "-I", str(log)], check=True, timeout=600)
    run = host.result()
    offline = run_host(read_log(log), sc.nav)
    assert run.report()["frames_accepted"] == len(frames)
    assert np.array_equal(_positions(run), _positions(offline))


def test_injected_frames_are_rejected_by_reason_and_the_kernel_filter_keeps_others_out(drive):
    sc, frames = drive
    host = Host(sc.nav, idle=2.0)
    with _bus() as bus:
        send_on_bus(frames[:200], bus)
    for frame in ("111#0000000000000000",  # ROT_X with a wrong CRC
                  "111#00",  # wrong DLC
                  "111#R",  # remote frame
                  "300#1122334455667788",  # an identifier that is not ours
                  "12345678#1122334455667788"):  # an extended frame
        subprocess.run(["cansend", CHANNEL, frame], check=True)
    run = host.result()
    rej = run.report()["frames_rejected"]
    assert rej.get("crc") == 1 and rej.get("bad_dlc") == 1 and rej.get("remote_frame") == 1
    assert "unknown_id" not in rej and "extended_id" not in rej  # never reach the host: the kernel filter
    assert run.report()["frames_accepted"] == 200


def test_every_module_frame_arrives_while_cangen_floods_the_bus(drive):
    sc, frames = drive
    host = Host(sc.nav)
    flood = subprocess.Popen(["cangen", CHANNEL, "-I", "7E0", "-L", "8", "-D", "i", "-g", "0"],
                             stderr=subprocess.DEVNULL)
    try:
        with _bus() as bus:
            send_on_bus(frames, bus)
        time.sleep(0.5)
    finally:
        flood.terminate()
        flood.wait(10)
    run = host.result()
    rep = run.report()
    assert rep["kernel_drops"] == 0, rep
    assert rep["frames_accepted"] == len(frames), rep


def test_a_spoofing_node_and_a_replay_do_not_move_the_authenticated_navigation():
    """The module authenticates its increments (a key); a second python-can node on vcan0 sends
    another drive's frames under the module's identifiers (E2E valid, no key), each of its bursts
    just before the module's, so that every sequence number collides; then canplayer sends the
    module's first 10 s again. The live host with the key navigates what it navigates from the
    module's frames alone, and counts every spoofed frame unauthenticated and every replayed one
    stale: nothing of either is navigated, nor taken as a restart."""
    from collections import Counter

    import dbc

    key = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
    span = 20.0
    sc = scenario.build("field", "wheel", seed=0, drive_s=span + 5.0, sectors=SECTORS)
    other = scenario.build("field", "wheel", seed=1, drive_s=span + 5.0, sectors=SECTORS)
    clean = [m for m in ModuleEcu(EcuConfig.for_scenario(sc), key=key).run(simulated(sc.samples, sc.pulses))
             if m.timestamp < span]
    spoof = [m for m in ModuleEcu(EcuConfig.for_scenario(other)).run(simulated(other.samples, other.pulses))
             if m.timestamp < span]
    names = {m.frame_id: m.name for m in dbc.database().messages}
    authenticated = [n for n in names.values() if n not in ("ROTMOD_STATUS", "ROTMOD_INDEX_PULSE")]
    traffic = sorted([(m.timestamp, 1, m) for m in clean] + [(m.timestamp - 0.002, 0, m) for m in spoof],
                     key=lambda x: x[:2])
    replay = [m for m in clean if m.timestamp < 10.0]
    log = Path(os.environ.get("TMPDIR", "/tmp")) / "replay.log"
    fast = [can.Message(arbitration_id=m.arbitration_id, data=m.data, timestamp=m.timestamp / 10.0,
                        is_extended_id=False) for m in replay]
    candump.write_log(fast, log, channel=CHANNEL)

    host = Host(sc.nav, idle=3.0, key=key)
    with _bus() as module, _bus() as spoofer:
        for _, own, m in traffic:
            (module if own else spoofer).send(m)
    time.sleep(0.5)
    subprocess.run(["canplayer", "-I", str(log)], check=True, timeout=600)
    run = host.result()
    rep = run.report()
    assert rep["kernel_drops"] == 0, rep
    offline = run_host([Received(m, f"frame {i}") for i, m in enumerate(clean)], sc.nav, key=key)
    clean_rejected = offline.report()["authentication"]["frames_rejected"]
    assert clean_rejected == {"unauthenticated": 0, "stale_freshness": 0}
    assert len(run.records) > 50 and np.array_equal(_positions(run), _positions(offline))
    assert rep["module_restarts"] == 0 and rep["increments"] == offline.report()["increments"]

    def kind(frames) -> int:
        return sum(names[m.arbitration_id] in authenticated for m in frames)

    last: dict[int, bytes] = {}
    repeats = Counter()  # a frame bit for bit the one before it of its identifier: a repeat
    for _, _, m in traffic:
        repeats[names[m.arbitration_id] in authenticated] += last.get(m.arbitration_id) == bytes(m.data)
        last[m.arbitration_id] = bytes(m.data)
    rejected = rep["authentication"]["frames_rejected"]
    assert rejected["unauthenticated"] == kind(spoof) - repeats[True] > 500
    assert rejected["stale_freshness"] == kind(replay) > 150


def test_canopen_over_vcan(tmp_path):
    """rotmod config against the module's CANopen node 33: scan, get, set with limits and abort
    codes (the sectors per revolution among them), save and restore, NMT, heartbeat supervision."""
    from host_stack.canopen_master import ConfigError, ModuleMaster
    from module_fw.canopen.device import ModuleDevice

    dev_bus, host_bus = _bus(), _bus()
    device = ModuleDevice(dev_bus, tmp_path / "store.json")
    device.start()
    master = ModuleMaster(host_bus, timeout=2.0)
    try:
        time.sleep(1.0)
        assert 33 in master.scan(1.0)
        assert master.get("Stall timeout") == 500
        master.set("Stall timeout", 800)
        assert master.get("Stall timeout") == 800
        with pytest.raises(ConfigError, match="0x06090031"):
            master.set("Rotation rate setpoint", 20.0)
        master.set("Sectors per revolution", 8)
        assert master.get("Sectors per revolution") == 8 and device.ecu_config().sectors == 8
        with pytest.raises(ConfigError, match="0x06090031"):
            master.set("Sectors per revolution", 17)
        master.save()
        master.restore()
        master.nmt("start")
        time.sleep(0.5)
        assert not master.heartbeat_missing(0.1 * 5)  # beats every 100 ms (slow guest: 5 periods)
        master.nmt("stop")
        time.sleep(0.3)
        with pytest.raises(ConfigError, match="no answer"):
            master.get("Stall timeout")  # no SDO in STOPPED
    finally:
        device.stop()
        master.close()
        dev_bus.shutdown()
        host_bus.shutdown()


def test_the_ecu_killed_and_restarted_mid_drive(drive):
    """The ECU stops at 20 s and a new one boots at 24 s, its clock from zero: the host sees the
    new boot count, maps the clock, coasts across and navigates on."""
    sc, _ = drive
    events = [e for e in simulated(sc.samples, sc.pulses) if (e.t if isinstance(e, Pulse) else e.t0) < SPAN_S]
    first = [m for m in ModuleEcu(EcuConfig.for_scenario(sc)).run(events) if m.timestamp < 20.0]

    def shifted(e):
        import dataclasses
        return dataclasses.replace(e, t=e.t - 24.0) if isinstance(e, Pulse) else \
            dataclasses.replace(e, t0=e.t0 - 24.0, t1=e.t1 - 24.0)

    later = [shifted(e) for e in events if (e.t if isinstance(e, Pulse) else e.t0) >= 24.0]
    second = list(ModuleEcu(EcuConfig.for_scenario(sc, start_angle=None), boot=1).run(later))
    host = Host(sc.nav, idle=3.0)
    with _bus() as bus:
        send_on_bus(first, bus)
        time.sleep(1.0)  # the module is down
        send_on_bus(second, bus)
    run = host.result()
    rep = run.report()
    assert rep["module_restarts"] == 1
    t = np.array([r.t for r in run.records])
    assert np.all(np.diff(t) > 0) and t[-1] > 30.0  # one timeline, on to the second module's end


def test_two_modules_out_of_the_box_get_node_ids_over_lss_on_vcan(tmp_path):
    """Two modules with no node-id on vcan0, told apart by their serial numbers: canopen's
    LssMaster finds both (fastscan), gives them 33 and 34; each boots and sends its frames under
    its own node's identifiers, which the host's decoder tells apart."""
    import canopen

    from dbc import layout
    from dbc.cia301 import Lss
    from host_stack.decode import FrameDecoder
    from host_stack.lss_master import assign, find_unconfigured
    from module_fw.canopen.device import ModuleDevice

    serials = (0x0000A001, 0x0000B002)
    buses = [_bus() for _ in range(3)]
    devices = [ModuleDevice(b, tmp_path / f"m{k}.json", node_id=Lss.UNCONFIGURED, serial=s, self_start=True)
               for k, (b, s) in enumerate(zip(buses, serials, strict=False))]
    for d in devices:
        d.start()
    network = canopen.Network(buses[2])
    network.notifier = can.Notifier(buses[2], network.listeners, 0.05)
    try:
        found = find_unconfigured(network, timeout=0.3, settle=0.1)  # an emulated guest: generous times
        assert sorted(a[3] for a in found) == sorted(serials)
        for address in sorted(found, key=lambda a: a[3]):
            assign(network, address, 33 + serials.index(address[3]), timeout=2.0)
        with _bus() as watch:
            time.sleep(1.0)
            frames = [m for m in (watch.recv(0.1) for _ in range(400)) if m is not None]
        assert [d.node_id for d in devices] == [33, 34]
        dec = FrameDecoder()
        nodes = {f.node for f in (dec.decode(m) for m in frames) if f is not None}
        assert nodes == {33, 34}, (nodes, dec.rejected)
        assert {layout.frame_function(m.arbitration_id)[0] for m in frames
                if layout.frame_function(m.arbitration_id)} == {33, 34}
    finally:
        network.notifier.stop()
        for d in devices:
            d.stop()
        for b in buses:
            b.shutdown()
