"""The node's SDO server and NMT slave as CiA 301 says, tried with raw frames (no CANopen library on
the client's side): each case an independent master found answered otherwise.

The cases run here on python-can's virtual bus and, imported by ``vcan_tests/test_cia301_socketcan.py``,
on SocketCAN vcan0; each takes a :class:`RawNode` from a fixture named ``raw``.
"""

from __future__ import annotations

import contextlib
import os
import struct
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import pytest
from can_helpers import frames_for

from dbc.cia301 import SdoAbort
from module_fw.canopen.device import ModuleDevice
from module_fw.canopen.emcy import EmcyCode
from rotmod.types import TWO_PI

NODE = 33
RX, TX, HB, EMCY = 0x600 + NODE, 0x580 + NODE, 0x700 + NODE, 0x80 + NODE


@dataclass
class RawNode:
    """The module's CANopen device and a raw client on one bus."""

    device: ModuleDevice
    client: can.BusABC
    slow: float = 1.0  #: wall-time windows stretched by this (an emulated guest runs Python slower)
    fuzz_frames: int = 3000

    def frames(self, seconds: float) -> list[can.Message]:
        """Every frame over ``seconds`` (stretched by :attr:`slow`)."""
        return frames_for(self.client, seconds * self.slow)

    def until(self, done: Callable[[], bool], seconds: float) -> bool:
        """Wait up to ``seconds`` (stretched) for ``done()``; whether it came."""
        t_end = time.monotonic() + seconds * self.slow
        while not done():
            if time.monotonic() > t_end:
                return False
            time.sleep(0.02)
        return True


@contextlib.contextmanager
def raw_node(store: Path, bus: Callable[[], can.BusABC], slow: float = 1.0, fuzz_frames: int = 3000,
             realtime: bool = True, defaults: dict | None = None) -> Iterator[RawNode]:
    """A started device (its boot-up and first heartbeats read away; ``defaults`` in place of the
    EDS's) and a raw client."""
    dev_bus, client = bus(), bus()
    device = ModuleDevice(dev_bus, store, realtime=realtime)
    device.storage.defaults.update(defaults or {})
    device.start()
    node = RawNode(device, client, slow, fuzz_frames)
    node.frames(0.3)
    try:
        yield node
    finally:
        device.stop()
        for b in (dev_bus, client):
            b.shutdown()


@pytest.fixture
def raw(tmp_path, request):
    channel = f"cia301-{request.node.name}"
    with raw_node(tmp_path / "store.json", lambda: can.Bus(interface="virtual", channel=channel)) as node:
        yield node


def _ask(node: RawNode, data: bytes, timeout: float = 1.0) -> bytes:
    """Send an SDO request; the server's answer (8 bytes)."""
    node.client.send(can.Message(arbitration_id=RX, data=data.ljust(8, b"\0"), is_extended_id=False))
    t_end = time.monotonic() + timeout * node.slow
    while time.monotonic() < t_end:
        m = node.client.recv(0.05)
        if m is not None and m.arbitration_id == TX:
            return bytes(m.data)
    raise AssertionError(f"no answer to {data.hex()}")


def _abort(answer: bytes) -> tuple[int, int, int] | None:
    """(index, sub, code) of an abort frame, or None."""
    return struct.unpack_from("<HBL", answer, 1) if answer[0] == 0x80 else None


def _upload(node: RawNode, index: int, sub: int) -> bytes:
    return _ask(node, struct.pack("<BHB", 0x40, index, sub))


def _download(node: RawNode, index: int, sub: int, value: bytes) -> bytes:
    return _ask(node, struct.pack("<BHB", 0x23 | ((4 - len(value)) << 2), index, sub) + value)


def _u16(node: RawNode, index: int) -> int:
    return struct.unpack_from("<H", _upload(node, index, 0), 4)[0]


def test_a_sub_index_an_object_does_not_have_is_refused(raw):
    assert _abort(_download(raw, 0x1017, 3, struct.pack("<H", 20000))) == (0x1017, 3, SdoAbort.NO_SUBINDEX)
    assert _abort(_upload(raw, 0x1017, 0)) is None
    assert struct.unpack_from("<H", _upload(raw, 0x1017, 0), 4)[0] != 20000  # nothing was written
    assert _abort(_upload(raw, 0x1000, 5)) == (0x1000, 5, SdoAbort.NO_SUBINDEX)
    inf = struct.pack("<f", float("inf"))
    assert _abort(_download(raw, 0x2000, 243, inf)) == (0x2000, 243, SdoAbort.NO_SUBINDEX)
    for index, sub in ((0x1010, 2), (0x1010, 14), (0x1010, 41), (0x1011, 83), (0x1011, 205)):
        assert _abort(_download(raw, index, sub, b"save")) == (index, sub, SdoAbort.NO_SUBINDEX)
    assert _abort(_upload(raw, 0x5FFF, 0)) == (0x5FFF, 0, SdoAbort.NO_OBJECT)


def test_one_transfer_at_a_time_and_a_stray_segment_is_refused(raw):
    """An upload between a segmented download's initiate and its segment: the upload is answered
    from its own object, the segment refused (it wrote into the uploaded object before)."""
    before = _upload(raw, 0x2002, 2)
    initiate = _ask(raw, struct.pack("<BHBL", 0x21, 0x2003, 0, 2))
    assert initiate[0] == 0x60
    assert _upload(raw, 0x2002, 2) == before  # the new request ends the download
    segment = _ask(raw, bytes([0x00 | ((7 - 2) << 1) | 0x01]) + struct.pack("<H", 500))
    assert _abort(segment) == (0x2003, 0, SdoAbort.INVALID_COMMAND)
    assert _upload(raw, 0x2002, 2) == before
    stray = _ask(raw, bytes([0x60]))  # an upload segment with no upload in progress
    assert _abort(stray) is not None and _abort(stray)[2] == SdoAbort.INVALID_COMMAND


def test_an_abort_carries_the_requests_own_multiplexer(raw):
    assert _abort(_upload(raw, 0x1017, 0)) is None  # a transfer of another object first
    too_high = _download(raw, 0x2000, 0, struct.pack("<f", 1e6))
    assert _abort(too_high) == (0x2000, 0, SdoAbort.TOO_HIGH)
    assert _abort(_download(raw, 0x1001, 0, b"\x01"))[:2] == (0x1001, 0)  # read-only: its own index
    block = _ask(raw, struct.pack("<BHBB", 0xA0, 0x2002, 1, 127))  # a block upload: not served
    assert _abort(block) == (0x2002, 1, SdoAbort.INVALID_COMMAND)
    assert _abort(_ask(raw, struct.pack("<BHB", 0xE0, 0x2003, 0))) == (0x2003, 0, SdoAbort.INVALID_COMMAND)


def test_an_expedited_download_without_a_size_takes_the_objects_own(raw):
    answer = _ask(raw, struct.pack("<BHB", 0x22, 0x1017, 0) + struct.pack("<H", 250) + b"\0\0")
    assert answer[0] == 0x60, answer.hex()
    assert _u16(raw, 0x1017) == 250


def _nmt(node: RawNode, command: int, target: int = NODE) -> None:
    node.client.send(can.Message(arbitration_id=0, data=[command, target], is_extended_id=False))


def _heartbeats(node: RawNode, seconds: float) -> list[tuple[float, int]]:
    """(receive time, state) of the heartbeats over ``seconds`` (stretched)."""
    return [(m.timestamp, m.data[0]) for m in node.frames(seconds) if m.arbitration_id == HB]


def _period(beats: list[tuple[float, int]]) -> float:
    """The median interval between heartbeats (s)."""
    t = sorted(b[0] for b in beats)
    gaps = sorted(b - a for a, b in zip(t, t[1:], strict=False))
    return gaps[len(gaps) // 2]


def test_unknown_nmt_commands_are_ignored_and_a_reset_sends_one_boot_up(raw):
    for command in (0x50, 0x60, 0x03, 0xFF):
        _nmt(raw, command)
    beats = _heartbeats(raw, 0.4)
    assert beats and {s for _, s in beats} == {127}  # still pre-operational
    assert _abort(_download(raw, 0x1017, 0, struct.pack("<H", 50))) is None  # 50 ms
    assert _period(_heartbeats(raw, 0.5)) == pytest.approx(0.05, abs=0.02)
    for _ in range(4):
        _nmt(raw, 0x82)  # reset communication
        states = [s for _, s in _heartbeats(raw, 0.35)]
        assert states.count(0) == 1, states  # exactly one boot-up frame
        assert set(states[states.index(0) + 1:]) == {127}
    # the communication parameters at their power-on values: the EDS's 100 ms heartbeat, not 50
    assert _u16(raw, 0x1017) == 100
    assert _period(_heartbeats(raw, 0.6)) == pytest.approx(0.1, abs=0.03)


def test_the_highest_setpoint_is_what_the_imus_gyro_measures(raw):
    """The EDS's highest setpoint follows from the gyro ranges (a 2000 deg/s gyro measures 5.6 rev/s;
    0.9 of it is 5.0); the device holds the setpoint to the present IMU's and refuses an IMU that
    could not measure the setpoint."""
    from module_fw.canopen import limits, objects
    from rotmod.sim.imu_errors import preset

    eds_high = limits.eds_limits()[(objects.RATE_SETPOINT, 0)][1]
    assert eds_high == pytest.approx(max(limits.max_rotation_rate(p) for p in objects.IMU_PRESETS))
    assert limits.max_rotation_rate("mti1") * 360.0 < preset("mti1").gyro.range * 180.0 / 3.141592653589793
    rate = struct.Struct("<f")
    assert _abort(_download(raw, 0x2000, 0, rate.pack(5.2))) == (0x2000, 0, SdoAbort.TOO_HIGH)
    lsm = objects.IMU_PRESETS.index("lsm9ds1")  # 500 deg/s: 1.25 rev/s
    at_4 = _download(raw, 0x2006, 0, bytes([lsm]))  # at 4 rev/s
    assert _abort(at_4) == (0x2006, 0, SdoAbort.INCOMPATIBLE)
    assert _abort(_download(raw, 0x2000, 0, rate.pack(1.0))) is None
    assert _abort(_download(raw, 0x2006, 0, bytes([lsm]))) is None
    assert _abort(_download(raw, 0x2000, 0, rate.pack(2.0))) == (0x2000, 0, SdoAbort.TOO_HIGH)
    assert rate.unpack_from(_upload(raw, 0x2000, 0), 4)[0] == 1.0


def test_a_slow_platform_revolution_is_never_a_stall(raw):
    """At the lowest setpoint (0.5 rev/s, 2 s a revolution) the 500 ms stall timeout would cut every
    revolution as a stall, with an EMCY each time: the module holds the timeout to 1.5 revolutions."""
    device = raw.device
    _nmt(raw, 0x01)
    assert _abort(_download(raw, 0x2000, 0, struct.pack("<f", 0.5))) is None
    assert raw.until(lambda: device.ecu.cfg.stall_timeout == pytest.approx(3.0), 1.0)
    t_slewed = device.module_time + 2.0  # slewing from 4 to 0.5 rev/s at 20 rad/s^2: 1.1 s
    assert raw.until(lambda: device.module_time > t_slewed, 3.0)
    raw.frames(0.0)  # what came before
    stalls, t_seen = device.ecu.stalls, device.module_time
    emcy = [m for m in raw.frames(5.0) if m.arbitration_id == EMCY]
    assert device.module_time - t_seen > 4.0  # two revolutions and more of the platform's own time
    assert device.ecu.stalls == stalls and not emcy
    assert device.ecu.state == "rotating"


def _emcy(node: RawNode, seconds: float) -> list[tuple[float, int, int]]:
    """(receive time, code, error register) of the EMCY frames over ``seconds`` (stretched)."""
    return [(m.timestamp, *struct.unpack_from("<HB", m.data)) for m in node.frames(seconds)
            if m.arbitration_id == EMCY]


def test_an_emcy_per_condition_its_reset_and_the_inhibit_time(raw):
    """Saturated samples for a while: one EMCY (0xFF01, error register 0x81) however many there are,
    then, a second without one, the error reset (code 0, register 0); three rejected writes at once
    go out 100 ms apart (0x1015 = 1000 x 100 us)."""
    device = raw.device
    _nmt(raw, 0x01)
    raw.frames(3.0)  # the motor spins up (its first revolutions are stalls, and their resets)
    assert _u16(raw, 0x1015) == 1000
    for _ in range(5):
        t = device.module_time
        device.ecu.saturations += 3  # what the ECU counts as saturated samples come
        assert raw.until(lambda t=t: device.module_time > t + 0.1, 1.0)
    assert device.errors.register == 0x81  # 0x1001 (read over SDO below, once it is over)
    frames = _emcy(raw, 2.0)
    assert [(c, r) for _, c, r in frames] == [(0xFF01, 0x81), (0x0000, 0x00)]
    assert struct.unpack_from("<B", _upload(raw, 0x1001, 0), 4)[0] == 0
    for _ in range(3):  # each a rejected configuration: an event, sent every time
        request = struct.pack("<BHB", 0x23, 0x2000, 0) + struct.pack("<f", 9.0)
        raw.client.send(can.Message(arbitration_id=RX, data=request, is_extended_id=False))
        time.sleep(0.01)
    frames = _emcy(raw, 0.6)
    assert [c for _, c, _ in frames] == [0x6320] * 3
    gaps = [b[0] - a[0] for a, b in zip(frames, frames[1:], strict=False)]
    assert min(gaps) > 0.08, gaps


def test_the_node_survives_a_fuzz_of_sdo_and_nmt_frames_and_answers_normally(raw, capsys):
    """Random SDO requests (any command byte, any multiplexer, any data, any length), one at a time:
    the node answers every one CiA 301 has answered (all but an abort), an initiate request with its
    own multiplexer, floods no EMCY (the inhibit time holds them); then 50 random NMT frames; and
    afterwards it answers a plain upload and download as before."""
    import numpy as np

    seed = int.from_bytes(os.urandom(4), "little")
    rng = np.random.default_rng(seed)
    mux = [(0x1000, 0), (0x1001, 0), (0x1003, 1), (0x1010, 1), (0x1011, 1), (0x1015, 0), (0x1017, 0),
           (0x2000, 0), (0x2002, 2), (0x2003, 0), (0x2006, 0), (0x2103, 3)]
    t0, answered, expected, latency, emcy = time.monotonic(), 0, 0, 0.0, 0
    for k in range(raw.fuzz_frames):
        data = bytearray(rng.integers(0, 256, int(rng.integers(1, 9)), dtype=np.uint8).tobytes())
        if k % 2 and len(data) >= 4:  # half of them aimed at real objects
            data[1:4] = struct.pack("<HB", *mux[int(rng.integers(len(mux)))])
        sent = time.monotonic()
        raw.client.send(can.Message(arbitration_id=RX, data=data, is_extended_id=False))
        if data[0] & 0xE0 == 0x80:  # an abort request: no answer
            continue
        expected += 1
        while (m := raw.client.recv(1.0 * raw.slow)) is not None and m.arbitration_id != TX:
            emcy += m.arbitration_id == EMCY
        assert m is not None, f"seed {seed}: no answer to request {k} ({bytes(data).hex()})"
        answered += 1
        latency = max(latency, time.monotonic() - sent)
        if data[0] & 0xE0 in (0x20, 0x40) and len(data) >= 4:
            assert bytes(m.data[1:4]) == bytes(data[1:4]), f"seed {seed}: request {k} ({bytes(data).hex()})"
    emcy += sum(m.arbitration_id == EMCY for m in raw.frames(1.0))
    elapsed = time.monotonic() - t0
    with capsys.disabled():
        print(f"\nSDO fuzz seed {seed}: {raw.fuzz_frames} frames, {answered} answered of {expected} "
              f"(the longest {latency * 1e3:.0f} ms), {emcy} EMCY in {elapsed:.1f} s")
    assert emcy <= elapsed / 0.1 + 10, (emcy, elapsed)  # never above the inhibit time's rate
    for _ in range(50):
        command = int(rng.choice([0x01, 0x02, 0x80, 0x81, 0x82, int(rng.integers(256))]))
        _nmt(raw, command, int(rng.choice([0, NODE, int(rng.integers(128))])))
        time.sleep(0.01)
    _nmt(raw, 0x82)  # reset communication: the fuzz's heartbeat and inhibit writes back to power-on
    assert raw.until(lambda: any(m.arbitration_id == HB and m.data[0] == 127 for m in raw.frames(0.2)), 3.0)
    raw.frames(0.2)
    assert _abort(_download(raw, 0x2003, 0, struct.pack("<H", 700))) is None
    assert _u16(raw, 0x2003) == 700
    assert _u16(raw, 0x1017) == 100


def _allowed_rates() -> tuple[float, ...]:
    from module_fw.canopen import limits, objects

    low, high = limits.eds_limits()[(objects.RATE_SETPOINT, 0)]
    return low, 1.0, 2.5, 4.0, high


@pytest.mark.parametrize("rate", _allowed_rates())
def test_at_every_allowed_rate_normal_turning_has_no_stall_and_no_saturation(tmp_path, rate):
    """From the EDS's lowest setpoint (rev/s) to its highest, once the motor has spun up: no stall,
    no saturated sample (the gyro measures the highest rate), the error register clear and no
    saturation EMCY at all; the module's clock run as fast as it goes."""
    from module_fw.canopen import objects

    with raw_node(tmp_path / "store.json", lambda: can.Bus(interface="virtual", channel=f"rates-{rate}"),
                  realtime=False, defaults={(objects.RATE_SETPOINT, 0): rate}) as node:
        device = node.device
        spun = 1.0 + TWO_PI * rate / 20.0 + 2.0 / rate  # spin-up at 20 rad/s^2, and two revolutions
        assert node.until(lambda: device.module_time > spun, 30.0)
        stalls, t_spun = device.ecu.stalls, device.module_time
        assert node.until(lambda: device.module_time > t_spun + 10.0 / rate + 2.0, 60.0)  # ten revolutions
        assert device.ecu.stalls == stalls
        assert device.ecu.saturations == 0
        assert device.ecu.rotation_rate == pytest.approx(TWO_PI * rate, rel=0.05)
        assert device.errors.register == 0
        emcy = [struct.unpack_from("<H", m.data)[0] for m in node.frames(0.2) if m.arbitration_id == EMCY]
        assert EmcyCode.SATURATION not in emcy, emcy
