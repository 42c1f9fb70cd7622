"""The node's SDO server and NMT slave as CiA 301 says, tried with raw frames (no CANopen library on
the client's side) on the virtual bus: each case an independent master found answered otherwise."""

import os
import struct
import time

import can
import pytest
from can_helpers import frames_for

from dbc.cia301 import SdoAbort
from module_fw.canopen.device import ModuleDevice

NODE = 33
RX, TX, HB = 0x600 + NODE, 0x580 + NODE, 0x700 + NODE


@pytest.fixture
def raw(tmp_path, request):
    channel = f"cia301-{request.node.name}"
    dev_bus = can.Bus(interface="virtual", channel=channel)
    client = can.Bus(interface="virtual", channel=channel)
    device = ModuleDevice(dev_bus, tmp_path / "store.json")
    device.start()
    time.sleep(0.3)
    while client.recv(0.05) is not None:  # the boot-up and the first heartbeats
        pass
    yield device, client
    device.stop()
    for b in (dev_bus, client):
        b.shutdown()


def _ask(client, data: bytes, timeout: float = 1.0) -> bytes:
    """Send an SDO request; the server's answer (8 bytes)."""
    client.send(can.Message(arbitration_id=RX, data=data.ljust(8, b"\0"), is_extended_id=False))
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        m = client.recv(0.05)
        if m is not None and m.arbitration_id == TX:
            return bytes(m.data)
    raise AssertionError(f"no answer to {data.hex()}")


def _abort(answer: bytes) -> tuple[int, int, int] | None:
    """(index, sub, code) of an abort frame, or None."""
    return struct.unpack_from("<HBL", answer, 1) if answer[0] == 0x80 else None


def _upload(client, index: int, sub: int) -> bytes:
    return _ask(client, struct.pack("<BHB", 0x40, index, sub))


def _download(client, index: int, sub: int, value: bytes) -> bytes:
    return _ask(client, struct.pack("<BHB", 0x23 | ((4 - len(value)) << 2), index, sub) + value)


def test_a_sub_index_an_object_does_not_have_is_refused(raw):
    _, client = raw
    assert _abort(_download(client, 0x1017, 3, struct.pack("<H", 20000))) == (0x1017, 3, SdoAbort.NO_SUBINDEX)
    assert _abort(_upload(client, 0x1017, 0)) is None
    assert struct.unpack_from("<H", _upload(client, 0x1017, 0), 4)[0] != 20000  # nothing was written
    assert _abort(_upload(client, 0x1000, 5)) == (0x1000, 5, SdoAbort.NO_SUBINDEX)
    inf = struct.pack("<f", float("inf"))
    assert _abort(_download(client, 0x2000, 243, inf)) == (0x2000, 243, SdoAbort.NO_SUBINDEX)
    for index, sub in ((0x1010, 2), (0x1010, 14), (0x1010, 41), (0x1011, 83), (0x1011, 205)):
        assert _abort(_download(client, index, sub, b"save")) == (index, sub, SdoAbort.NO_SUBINDEX)
    assert _abort(_upload(client, 0x5FFF, 0)) == (0x5FFF, 0, SdoAbort.NO_OBJECT)


def test_one_transfer_at_a_time_and_a_stray_segment_is_refused(raw):
    """An upload between a segmented download's initiate and its segment: the upload is answered
    from its own object, the segment refused (it wrote into the uploaded object before)."""
    _, client = raw
    before = _upload(client, 0x2002, 2)
    initiate = _ask(client, struct.pack("<BHBL", 0x21, 0x2003, 0, 2))
    assert initiate[0] == 0x60
    assert _upload(client, 0x2002, 2) == before  # the new request ends the download
    segment = _ask(client, bytes([0x00 | ((7 - 2) << 1) | 0x01]) + struct.pack("<H", 500))
    assert _abort(segment) == (0x2003, 0, SdoAbort.INVALID_COMMAND)
    assert _upload(client, 0x2002, 2) == before
    stray = _ask(client, bytes([0x60]))  # an upload segment with no upload in progress
    assert _abort(stray) is not None and _abort(stray)[2] == SdoAbort.INVALID_COMMAND


def test_an_abort_carries_the_requests_own_multiplexer(raw):
    _, client = raw
    assert _abort(_upload(client, 0x1017, 0)) is None  # a transfer of another object first
    too_high = _download(client, 0x2000, 0, struct.pack("<f", 1e6))
    assert _abort(too_high) == (0x2000, 0, SdoAbort.TOO_HIGH)
    assert _abort(_download(client, 0x1001, 0, b"\x01"))[:2] == (0x1001, 0)  # read-only: its own index
    block = _ask(client, struct.pack("<BHBB", 0xA0, 0x2002, 1, 127))  # a block upload: not served
    assert _abort(block) == (0x2002, 1, SdoAbort.INVALID_COMMAND)
    assert _abort(_ask(client, struct.pack("<BHB", 0xE0, 0x2003, 0))) == (0x2003, 0, SdoAbort.INVALID_COMMAND)


def test_an_expedited_download_without_a_size_takes_the_objects_own(raw):
    _, client = raw
    answer = _ask(client, struct.pack("<BHB", 0x22, 0x1017, 0) + struct.pack("<H", 250) + b"\0\0")
    assert answer[0] == 0x60, answer.hex()
    assert struct.unpack_from("<H", _upload(client, 0x1017, 0), 4)[0] == 250


def _nmt(client, command: int) -> None:
    client.send(can.Message(arbitration_id=0, data=[command, NODE], is_extended_id=False))


def _heartbeats(client, seconds: float) -> list[int]:
    out, t0 = [], time.monotonic()
    while time.monotonic() - t0 < seconds:
        m = client.recv(0.05)
        if m is not None and m.arbitration_id == HB:
            out.append(m.data[0])
    return out


def test_unknown_nmt_commands_are_ignored_and_a_reset_sends_one_boot_up(raw):
    _, client = raw
    for command in (0x50, 0x60, 0x03, 0xFF):
        _nmt(client, command)
    beats = _heartbeats(client, 0.4)
    assert beats and set(beats) == {127}  # still pre-operational
    assert _abort(_download(client, 0x1017, 0, struct.pack("<H", 50))) is None  # 50 ms
    for _ in range(4):
        _nmt(client, 0x82)  # reset communication
        beats = _heartbeats(client, 0.35)
        assert beats.count(0) == 1, beats  # exactly one boot-up frame
        assert set(beats[1:]) == {127}
    # the communication parameters at their power-on values: the EDS's 100 ms heartbeat, not 50
    assert struct.unpack_from("<H", _upload(client, 0x1017, 0), 4)[0] == 100
    assert 2 <= len(_heartbeats(client, 0.45)) <= 6


def test_the_highest_setpoint_is_what_the_imus_gyro_measures(raw):
    """The EDS's highest setpoint follows from the gyro ranges (a 2000 deg/s gyro measures 5.6 rev/s;
    0.9 of it is 5.0); the device holds the setpoint to the present IMU's and refuses an IMU that
    could not measure the setpoint."""
    from module_fw.canopen import limits, objects
    from rotmod.sim.imu_errors import preset

    eds_high = limits.eds_limits()[(objects.RATE_SETPOINT, 0)][1]
    assert eds_high == pytest.approx(max(limits.max_rotation_rate(p) for p in objects.IMU_PRESETS))
    assert limits.max_rotation_rate("mti1") * 360.0 < preset("mti1").gyro.range * 180.0 / 3.141592653589793
    _, client = raw
    rate = struct.Struct("<f")
    assert _abort(_download(client, 0x2000, 0, rate.pack(5.2))) == (0x2000, 0, SdoAbort.TOO_HIGH)
    lsm = objects.IMU_PRESETS.index("lsm9ds1")  # 500 deg/s: 1.25 rev/s
    at_4 = _download(client, 0x2006, 0, bytes([lsm]))  # at 4 rev/s
    assert _abort(at_4) == (0x2006, 0, SdoAbort.INCOMPATIBLE)
    assert _abort(_download(client, 0x2000, 0, rate.pack(1.0))) is None
    assert _abort(_download(client, 0x2006, 0, bytes([lsm]))) is None
    assert _abort(_download(client, 0x2000, 0, rate.pack(2.0))) == (0x2000, 0, SdoAbort.TOO_HIGH)
    assert rate.unpack_from(_upload(client, 0x2000, 0), 4)[0] == 1.0


def test_a_slow_platform_revolution_is_never_a_stall(raw):
    """At the lowest setpoint (0.5 rev/s, 2 s a revolution) the 500 ms stall timeout would cut every
    revolution as a stall, with an EMCY each time: the module holds the timeout to 1.5 revolutions."""
    device, client = raw
    _nmt(client, 0x01)
    assert _abort(_download(client, 0x2000, 0, struct.pack("<f", 0.5))) is None
    time.sleep(2.0)  # slewing from 4 to 0.5 rev/s at 20 rad/s^2: 1.1 s
    assert device.ecu.cfg.stall_timeout == pytest.approx(3.0)
    stalls = device.ecu.stalls
    emcy = [m for m in frames_for(client, 5.0) if m.arbitration_id == 0x80 + NODE]
    assert device.ecu.stalls == stalls and not emcy
    assert device.ecu.state == "rotating"


def _emcy(client, seconds: float) -> list[tuple[float, int, int]]:
    """(receive time, code, error register) of the EMCY frames over ``seconds``."""
    return [(m.timestamp, *struct.unpack_from("<HB", m.data)) for m in frames_for(client, seconds)
            if m.arbitration_id == 0x80 + NODE]


def test_an_emcy_per_condition_its_reset_and_the_inhibit_time(raw):
    """Saturated samples for a while: one EMCY (0xFF01, error register 0x81) however many there are,
    then, a second without one, the error reset (code 0, register 0); three rejected writes at once
    go out 100 ms apart (0x1015 = 1000 x 100 us)."""
    device, client = raw
    _nmt(client, 0x01)
    frames_for(client, 3.0)  # the motor spins up (its first revolutions are stalls, and their resets)
    assert struct.unpack_from("<H", _upload(client, 0x1015, 0), 4)[0] == 1000
    for _ in range(5):
        device.ecu.saturations += 3  # what the ECU counts as saturated samples come
        time.sleep(0.1)
    assert device.errors.register == 0x81  # 0x1001 (read over SDO below, once it is over)
    frames = _emcy(client, 2.0)
    assert [(c, r) for _, c, r in frames] == [(0xFF01, 0x81), (0x0000, 0x00)]
    assert struct.unpack_from("<B", _upload(client, 0x1001, 0), 4)[0] == 0
    for _ in range(3):  # each a rejected configuration: an event, sent every time
        request = struct.pack("<BHB", 0x23, 0x2000, 0) + struct.pack("<f", 9.0)
        client.send(can.Message(arbitration_id=RX, data=request, is_extended_id=False))
        time.sleep(0.01)
    frames = _emcy(client, 0.6)
    assert [c for _, c, _ in frames] == [0x6320] * 3
    gaps = [b[0] - a[0] for a, b in zip(frames, frames[1:], strict=False)]
    assert min(gaps) > 0.08, gaps


def test_the_node_survives_a_fuzz_of_sdo_frames_and_answers_normally(raw, capsys):
    """3,000 random SDO requests (any command byte, any multiplexer, any data, any length): the node
    answers each one it takes, floods no EMCY (the inhibit time holds them), and afterwards answers
    a plain upload and download as before."""
    import numpy as np

    _, client = raw
    seed = int.from_bytes(os.urandom(4), "little")
    with capsys.disabled():
        print(f"\nSDO fuzz seed {seed}")
    rng = np.random.default_rng(seed)
    mux = [(0x1000, 0), (0x1001, 0), (0x1003, 1), (0x1010, 1), (0x1011, 1), (0x1015, 0), (0x1017, 0),
           (0x2000, 0), (0x2002, 2), (0x2003, 0), (0x2006, 0), (0x2103, 3)]
    t0, answers, emcy = time.monotonic(), 0, 0
    for k in range(3000):
        data = bytearray(rng.integers(0, 256, int(rng.integers(1, 9)), dtype=np.uint8).tobytes())
        if k % 2 and len(data) >= 4:  # half of them aimed at real objects
            index, sub = mux[int(rng.integers(len(mux)))]
            data[1:4] = struct.pack("<HB", index, sub)
        client.send(can.Message(arbitration_id=RX, data=data, is_extended_id=False))
        while (m := client.recv(0.0 if k % 50 else 0.02)) is not None:
            answers += m.arbitration_id == TX
            emcy += m.arbitration_id == 0x80 + NODE
    for m in frames_for(client, 1.0):
        answers += m.arbitration_id == TX
        emcy += m.arbitration_id == 0x80 + NODE
    elapsed = time.monotonic() - t0
    assert answers > 1000, answers
    assert emcy <= elapsed / 0.1 + 10, (emcy, elapsed)  # never above the inhibit time's rate
    _nmt(client, 0x82)  # reset communication: the fuzz's heartbeat and inhibit writes back to power-on
    time.sleep(0.3)
    frames_for(client, 0.2)
    assert _abort(_download(client, 0x2003, 0, struct.pack("<H", 700))) is None
    assert struct.unpack_from("<H", _upload(client, 0x2003, 0), 4)[0] == 700
    assert struct.unpack_from("<H", _upload(client, 0x1017, 0), 4)[0] == 100
