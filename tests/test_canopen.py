"""CANopen on the virtual bus: the module as device, the host as master."""

import time

import can
import numpy as np
import pytest
from can_helpers import frames_for

import dbc
from host_stack.canopen_master import ConfigError, ModuleMaster
from module_fw.canopen.device import ModuleDevice
from rotmod_cli.main import main


@pytest.fixture
def link(tmp_path, request):
    channel = f"co-{request.node.name}"
    dev_bus, host_bus = can.Bus(interface="virtual", channel=channel), can.Bus(interface="virtual",
                                                                               channel=channel)
    spy = can.Bus(interface="virtual", channel=channel)
    master = ModuleMaster(host_bus)
    device = ModuleDevice(dev_bus, tmp_path / "store.json")
    device.start()
    time.sleep(0.3)
    yield device, master, spy, channel, tmp_path
    device.stop()
    master.close()
    for b in (dev_bus, host_bus, spy):
        b.shutdown()


_frames = frames_for


def _close(device: ModuleDevice, master: ModuleMaster, *buses: can.BusABC) -> None:
    """Stop a test's device and master and shut its buses down."""
    device.network.notifier.stop()
    device.node.nmt.stop_heartbeat()
    master.close()
    for b in buses:
        b.shutdown()


def test_boot_up_heartbeat_and_application_frames_only_when_operational(link):
    _device, master, spy, *_ = link
    assert master.boots == 1
    frames = _frames(spy, 0.5)
    hb = [m for m in frames if m.arbitration_id == 0x700 + 33]
    assert sum(m.data[0] == 0 for m in hb) == 1  # the boot-up message
    beats = [m for m in hb if m.data[0] != 0]
    assert len(beats) >= 3 and all(m.data[0] == 127 for m in beats)  # pre-operational, 100 ms
    assert not [m for m in frames if 0x110 <= m.arbitration_id <= 0x124]
    master.nmt("start")
    frames = _frames(spy, 1.0)
    assert [m for m in frames if m.arbitration_id == 0x11F]  # status flows
    master.nmt("stop")
    frames = _frames(spy, 0.8)
    # frames already on their way when the stop came may still arrive: none after its first heartbeat
    stopped = next(i for i, m in enumerate(frames) if m.arbitration_id == 0x721 and m.data[0] == 4)
    after = frames[stopped:]
    assert not [m for m in after if 0x110 <= m.arbitration_id <= 0x124]
    assert all(m.data[0] == 4 for m in after if m.arbitration_id == 0x721)  # stopped
    master.nmt("start")
    assert [m for m in _frames(spy, 0.6) if m.arbitration_id == 0x11F]


def test_setpoint_drives_the_motor_and_the_index_period_follows(link):
    _device, master, spy, *_ = link
    master.nmt("start")
    master.set("Rotation rate setpoint", 4.8)
    time.sleep(1.5)  # the motor at 20 rad/s^2 from 4 to 4.8 rev/s: 0.25 s of slewing
    assert abs(master.get("Measured rotation rate") - 4.8) < 0.1
    while spy.recv(0) is not None:  # what came before
        pass
    pulses = [m for m in _frames(spy, 1.2) if m.arbitration_id == 0x110]
    db = dbc.database()
    periods = [db.decode_message(0x110, m.data)["Period"] for m in pulses]
    assert len(periods) >= 4 and all(abs(p - 1 / 4.8) < 0.01 for p in periods[1:])


@pytest.mark.parametrize("name,value,code", [
    ("Rotation rate setpoint", 20.0, 0x06090031), ("Rotation rate setpoint", 0.1, 0x06090032),
    ("Measured rotation rate", 1.0, 0x06010002), ("Stall timeout", 50, 0x06090032),
    ("Operating mode", 7, 0x06090031)])
def test_bad_writes_get_their_abort_code_and_leave_the_value(link, name, value, code):
    _device, master, *_ = link
    before = master.get(name)
    with pytest.raises(ConfigError, match=f"0x{code:08X}"):
        master.set(name, value)
    assert master.get(name) == before
    assert any(c == 0x6320 for c, _ in master.emcy) or code == 0x06010002


def test_unknown_object_wrong_length_and_state(link):
    _device, master, *_ = link
    with pytest.raises(ConfigError, match="0x06020000"):
        master._sdo(lambda: master.node.sdo.upload(0x2FFF, 0), "get 0x2FFF")
    with pytest.raises(ConfigError, match="0x06070010"):
        master._sdo(lambda: master.node.sdo.download(0x2003, 0, b"\x01"), "set stall timeout")
    master.nmt("start")
    time.sleep(0.1)
    with pytest.raises(ConfigError, match="0x08000022"):
        master.set("Operating mode", 2)


def test_save_survives_a_restart_and_restore_brings_defaults(link):
    device, master, _spy, channel, tmp_path = link
    master.set("Stall timeout", 800)
    master.save()
    master.nmt("reset")
    device.stop()
    dev_bus = can.Bus(interface="virtual", channel=channel)
    again = ModuleDevice(dev_bus, tmp_path / "store.json")
    again.start()
    time.sleep(0.3)
    try:
        assert master.get("Stall timeout") == 800
        master.restore()
        again.boot()  # the next reset
        time.sleep(0.2)
        assert master.get("Stall timeout") == 500
    finally:
        again.stop()
        dev_bus.shutdown()


def test_heartbeat_loss_is_declared_after_three_periods(link):
    """Missing means three periods since the last beat, on the master's clock (given here, so
    that the rule is checked without timing the machine); a stopped heartbeat sends no more."""
    device, master, *_ = link
    time.sleep(0.25)
    last = master.last_heartbeat()
    assert last is not None and not master.heartbeat_missing(0.1)
    assert not master.heartbeat_missing(0.1, now=last + 0.29)
    assert master.heartbeat_missing(0.1, now=last + 0.31)
    device.node.nmt.stop_heartbeat()
    time.sleep(0.3)
    stopped = master.last_heartbeat()
    time.sleep(0.5)
    assert master.last_heartbeat() == stopped and master.heartbeat_missing(0.1)


def test_emcy_on_saturation(link):
    device, master, *_ = link
    from module_fw.canopen.emcy import EmcyCode

    EMCY_SATURATION = EmcyCode.SATURATION
    device.emergency(EMCY_SATURATION)
    time.sleep(0.2)
    assert (EMCY_SATURATION, 0x81) in master.emcy
    assert master.get("Error register") == 0x81
    assert master.get("0x1003.1") == EMCY_SATURATION


def test_eds_and_dbc_agree():
    import canopen

    od = canopen.import_od(str(dbc.EDS_PATH), node_id=dbc.module_node_id())
    node = dbc.module_node_id()
    canopen_ids = {0x000, 0x80 + node, 0x580 + node, 0x600 + node, 0x700 + node}
    canopen_ids |= {base + node for base in (0x180, 0x200, 0x280, 0x300, 0x380, 0x400, 0x480, 0x500)}
    assert not canopen_ids & {m.frame_id for m in dbc.database().messages}
    assert od[0x1014].default == 0x80 + node
    assert od[0x1018][1].default == 0xFAB


def test_config_cli(link, capsys):
    *_, channel, _ = link
    args = ["--interface", "virtual", "--channel", channel]
    assert main(["config", "get", "stall timeout", *args]) == 0
    assert "Stall timeout (ms) = 500" in capsys.readouterr().out
    assert main(["config", "set", "rotation rate setpoint", "30", *args]) == 1
    assert "value too high" in capsys.readouterr().err
    assert main(["config", "set", "no such thing", "1", *args]) == 1
    assert "unknown parameter" in capsys.readouterr().err
    assert main(["config", "set", "rotation rate setpoint", "4.5", *args]) == 0
    assert main(["config", "get", "rotation rate setpoint", "--node-id", "5", "--timeout", "0.2", *args]) == 1
    assert "no answer" in capsys.readouterr().err


def test_the_object_dictionary_configures_the_ecu(link):
    from module_fw.ecu import ModuleEcu
    from module_fw.sources import simulated
    from rotmod.sim import scenario

    device, master, *_ = link
    master.set("Stall timeout", 400)
    master.set("Output options.Sensor sums on", 0)
    master.set("Output options.Status period", 200)
    cfg = device.ecu_config(sample_rate_hz=100.0)
    assert (cfg.stall_timeout, cfg.status_period, cfg.sensor_sums) == (0.4, 0.2, False)
    sc = scenario.build("static", "vertical", seed=0, duration=20.0)
    frames = list(ModuleEcu(cfg).run(simulated(sc.samples, sc.pulses)))
    ids = {m.arbitration_id for m in frames}
    assert 0x117 not in ids and 0x118 not in ids and 0x111 in ids  # no sum frames, totals still
    status_t = [m.timestamp for m in frames if m.arbitration_id == 0x11F]
    assert abs(np.median(np.diff(status_t)) - 0.2) < 1e-6


def test_rotmod_config_changes_the_running_ecus_index_period(tmp_path):
    """``rotmod ecu`` (node 33) and ``rotmod config set`` in one process: the host sees the new period."""
    import threading

    from host_stack.decode import FrameDecoder

    channel = "ecu-config-live"
    spy = can.Bus(interface="virtual", channel=channel)
    args = ["--interface", "virtual", "--channel", channel]
    rc = {}
    ecu = threading.Thread(target=lambda: rc.setdefault("ecu", main(
        ["ecu", "field", "--mount", "vertical", "--store", str(tmp_path / "p.json"), *args])), daemon=True)
    ecu.start()
    decoder = FrameDecoder()

    def periods(seconds):
        out, t0 = [], time.monotonic()
        while time.monotonic() - t0 < seconds:
            m = spy.recv(0.05)
            x = decoder.decode(m) if m is not None else None
            if x is not None and x.name == "ROTMOD_INDEX_PULSE" and x.raw["PeriodValid"]:
                out.append(x.value("Period"))
        return out

    try:
        deadline = time.monotonic() + 20.0  # the ECU builds its scenario first
        while not periods(0.3) and time.monotonic() < deadline:
            pass
        assert periods(0.5), "no index pulse from rotmod ecu"
        before = periods(1.5)
        assert len(before) >= 4 and abs(np.median(before) - 0.25) < 0.01  # the field platform: 4 rev/s
        assert main(["config", "set", "Rotation rate setpoint", "4.8", *args]) == 0
        periods(1.0)  # 0.25 s of slewing at the motor's 20 rad/s^2
        after = periods(1.5)
        assert len(after) >= 5 and abs(np.median(after) - 1 / 4.8) < 0.005
        assert main(["config", "get", "Measured rotation rate", *args]) == 0
    finally:
        main(["config", "nmt", "stop", *args])
        spy.shutdown()


def test_a_refused_heartbeat_period_changes_nothing(link):
    """0x1017 beyond its EDS limit: aborted with 0x06090031, and the heartbeat keeps its 100 ms
    (canopen's own 0x1017 handler, run first, would switch to the refused period)."""
    _device, master, spy, *_ = link
    with pytest.raises(ConfigError, match="0x06090031"):
        master.set("Producer heartbeat time", 20000)
    assert master.get("Producer heartbeat time") == 100
    while spy.recv(0) is not None:
        pass
    beats = [m.timestamp for m in _frames(spy, 0.65) if m.arbitration_id == 0x721]
    assert len(beats) >= 5  # still every 100 ms, not every 20 s


def test_no_sdo_answer_in_stopped(link):
    """CiA 301: in STOPPED a node takes NMT only; SDO requests go unanswered (a timeout)."""
    _device, master, *_ = link
    master.nmt("stop")
    time.sleep(0.1)
    with pytest.raises(ConfigError, match="no answer"):
        master.get("Stall timeout")
    master.nmt("preop")
    time.sleep(0.1)
    assert master.get("Stall timeout") == 500


def test_a_nan_setpoint_is_an_invalid_value(link):
    _device, master, *_ = link
    with pytest.raises(ConfigError, match="0x06090030"):
        master.set("Rotation rate setpoint", "nan")


def test_watching_starts_clean_and_refuses_a_disabled_heartbeat(link):
    _device, master, *_ = link
    assert master.watch_heartbeat(0.5) == []  # no false "missing" at the start
    master.set("Producer heartbeat time", 0)
    with pytest.raises(ConfigError, match="disabled"):
        master.watch_heartbeat(0.5)


@pytest.mark.parametrize("within_step", [False, True], ids=["between-steps", "within-a-step"])
def test_a_start_arriving_with_a_new_schedule_sends_no_frame_of_the_old_boot(tmp_path, within_step):
    """The schedule's SDO and the NMT start both land between two steps of the module's loop, or
    while one runs (the loop thread late on a loaded machine; that step then sends nothing): the
    next step restarts the module before it sends, so every frame is boot 1's."""
    channel = f"co-start-with-schedule-{within_step}"
    dev_bus, host_bus, spy = (can.Bus(interface="virtual", channel=channel) for _ in range(3))
    master = ModuleMaster(host_bus)
    device = ModuleDevice(dev_bus, tmp_path / "store.json", realtime=False)  # stepped here, no loop
    advance = device.source.advance

    def start() -> None:
        master.set("Reorientation interval", 2)
        master.nmt("start")
        time.sleep(0.3)  # NMT is unconfirmed: the device's notifier takes it

    def late(t: float):  # the ECU's work of this step, with the master's traffic landing meanwhile
        if not device.nmt.operational:
            start()
        return advance(t)

    try:
        device.boot()
        device.step(0.5)  # boot 0, pre-operational
        if within_step:
            device.source.advance = late
            assert device.step(0.75) == 0
        else:
            start()
        assert device.nmt.operational
        for t in np.arange(1.0, 4.0, 0.5):
            device.step(float(t))
        state = dbc.database().get_message_by_name("ROTMOD_REV_STATE")
        boots = [state.decode(m.data)["BootCount"] for m in _frames(spy, 0.3)
                 if m.arbitration_id == state.frame_id]
        assert boots and set(boots) == {1}
    finally:
        _close(device, master, dev_bus, host_bus, spy)


@pytest.mark.slow
def test_reorientation_is_configured_over_canopen_and_the_frames_say_where_the_imu_is(link):
    """0x2004/0x2007/0x2008 set before start: the module restarts (a new boot count) and turns
    its main IMU through the four positions; the frames carry the position and the turn flags.
    In OPERATIONAL the schedule cannot change (0x08000022)."""
    device, master, spy, *_ = link
    master.set("Reorientation interval", 2)
    master.set("Reorientation sequence", 1)
    master.set("Auxiliary IMU over turns", 1)
    master.nmt("start")
    db = dbc.database()
    rot_y, state = db.get_message_by_name("ROTMOD_ROT_Y"), db.get_message_by_name("ROTMOD_REV_STATE")
    frames: list = []
    deadline = time.monotonic() + 40.0  # a loaded machine runs the real-time module late, never wrong
    while time.monotonic() < deadline:
        frames += _frames(spy, 1.0)
        positions = {rot_y.decode(m.data)["Position"] for m in frames if m.arbitration_id == rot_y.frame_id}
        if len(positions) == 4:
            break
    flags = [state.decode(m.data, decode_choices=False) for m in frames if m.arbitration_id == state.frame_id]
    assert positions == {0, 1, 2, 3}
    assert any(f["Reorientation"] and f["AuxImu"] for f in flags)
    assert sum(f["Reorientation"] for f in flags) < 0.5 * len(flags)
    assert device.ecu.cfg.reorientation is not None and device.ecu.cfg.reorientation.dwell_s == 2.0
    assert device.ecu.aux_samples > 0
    boots = {f["BootCount"] for f in flags}  # one restart per change the loop saw: 1 to 3 of them
    assert len(boots) == 1 and 0 not in boots  # booted (boot 0) at start, restarted by the new schedule
    with pytest.raises(ConfigError, match="0x08000022"):
        master.set("Reorientation interval", 10)
    assert master.get("Reorientation interval") == 2


def test_nmt_to_every_node_starts_two_modules_in_one_frame_and_their_drives_with_it(tmp_path):
    """``config nmt start all``: one NMT frame to node-id 0 starts both modules; a replayed drive
    waiting for the start (``--wait-for-nmt``) begins with it, on the module's clock since boot."""
    from module_fw.sources import replay_source
    from rotmod.sim import scenario

    channel = "co-nmt-all"
    sc = scenario.build("field", "wheel", seed=0, drive_s=12.0)
    buses = [can.Bus(interface="virtual", channel=channel) for _ in range(2)]
    devices = [ModuleDevice(b, tmp_path / f"m{n}.json", node_id=n, source=replay_source(sc, wait=True),
                            self_start=False) for b, n in zip(buses, (33, 34), strict=True)]
    for d in devices:
        d.start()
    spy = can.Bus(interface="virtual", channel=channel)
    try:
        time.sleep(0.5)
        assert not [m for m in _frames(spy, 0.3) if 0x110 <= m.arbitration_id <= 0x17F]
        assert all(d.source.end == float("inf") for d in devices)  # waiting: no drive yet
        started = time.monotonic()
        main(["config", "nmt", "start", "all", "--interface", "virtual", "--channel", channel])
        nmt = [m for m in _frames(spy, 1.0) if m.arbitration_id == 0]
        assert [bytes(m.data) for m in nmt] == [b"\x01\x00"]  # start, every node
        for d in devices:  # each drive begun at its module's time of the start, half a second after its boot
            begun = d.source.end - float(sc.samples.t[-1])
            assert d.nmt.operational and 0.4 < begun < 0.5 + time.monotonic() - started + 1.0
    finally:
        for d in devices:
            d.stop()
        for b in (*buses, spy):
            b.shutdown()


def test_sectors_per_revolution_are_configured_over_canopen_and_change_at_the_next_revolution(link, capsys):
    """0x2009 by SDO: the ECU cuts each revolution into that many sectors, each sent as three frames
    (0x11B-0x11D) as it ends, its last one completed by the increment; a change takes effect from
    the next revolution; 17 is beyond the EDS's limit."""
    from dataclasses import replace

    from module_fw.ecu import ModuleEcu
    from module_fw.sources import simulated
    from rotmod.sim import scenario

    device, master, *_, channel, _ = link
    master.set("Sectors per revolution", 8)
    master.set("Stall timeout", 5000)  # the turntable's 2 s revolutions are no stall
    cfg = device.ecu_config(sample_rate_hz=100.0)
    assert cfg.sectors == 8
    sc = scenario.build("static", "vertical", seed=0, duration=20.0)
    ecu = ModuleEcu(cfg)
    events = list(simulated(sc.samples, sc.pulses))
    half = len(events) // 2
    first = list(ecu.run(events[:half]))
    ecu.apply(replace(cfg, sectors=4))
    frames = first + list(ecu.run(events[half:])) + list(ecu.finish())
    t_change = first[-1].timestamp

    def sectors_per_increment(part):
        counts, n = [], 0
        for m in part:
            if m.arbitration_id == 0x11D:
                n += 1
            elif m.arbitration_id == 0x11A:  # ROTMOD_REV_STATE: the increment's last frame
                counts.append(n)
                n = 0
        return counts

    before = sectors_per_increment(first)
    after = sectors_per_increment([m for m in frames if m.timestamp > t_change + 2.5])  # a revolution on
    assert before[2:] and set(before[2:]) == {7}
    assert after[1:-1] and set(after[1:-1]) == {3}  # whole increments: the first is seen in part
    args = ["--interface", "virtual", "--channel", channel]
    assert main(["config", "set", "sectors per revolution", "17", *args]) == 1
    assert "value too high" in capsys.readouterr().err


def test_the_key_is_provisioned_in_pre_operational_only_never_read_back_and_authenticates(tmp_path):
    """0x200A in PRE-OPERATIONAL: stored, write-only (0x06010001 on a read), refused once
    OPERATIONAL (0x08000022); the module then restarts under it, its increments authenticated (the
    host's verifier takes every one); the same key stored again keeps its boots (fresh values)."""
    from dbc.secoc import load_key
    from host_stack.front_end import FrontEnd
    from host_stack.receive import Received

    channel = "co-key"
    dev_bus, host_bus, spy = (can.Bus(interface="virtual", channel=channel) for _ in range(3))
    master = ModuleMaster(host_bus)
    device = ModuleDevice(dev_bus, tmp_path / "store.json", realtime=False)  # stepped here, no loop
    key_file = tmp_path / "module.key"
    key_file.write_text("000102030405060708090a0b0c0d0e0f\n")
    try:
        device.boot()
        device.step(0.5)
        assert master.get("Authentication state") == 0
        assert main(["config", "key", str(key_file), "--interface", "virtual", "--channel", channel]) == 0
        with pytest.raises(ConfigError, match="0x06010001"):
            master.get("Authentication key")
        master.nmt("start")
        time.sleep(0.3)
        for t in np.arange(1.0, 12.0, 0.5):
            device.step(float(t))
        assert master.get("Authentication state") == 1
        with pytest.raises(ConfigError, match="0x08000022"):
            master.provision_key(bytes(16))
        front = FrontEnd(key=load_key(key_file))
        incs = [i for m in _frames(spy, 0.3) for i in front.take(Received(m, "spy"))]
        assert len(incs) >= 3 and front.counts["unauthenticated"] == 0
        assert front.verifiers[33].last.boot == 0
    finally:
        _close(device, master, dev_bus, host_bus, spy)
    again = ModuleDevice(can.Bus(interface="virtual", channel="co-key-2"), tmp_path / "store.json",
                         realtime=False, key=load_key(key_file))
    try:
        again.boot()
        again.step(0.5)
        assert again.ecu.encoder.key_boot == 1 and again.auth_state == 1  # one boot on: never a repeat
    finally:
        again.network.notifier.stop()
        again.node.nmt.stop_heartbeat()
        again.bus.shutdown()


def test_what_changes_the_navigation_is_refused_while_the_wheel_turns(tmp_path):
    """A wheel's module replaying its drive, OPERATIONAL: the radius is taken while the car stands
    before it drives off; the radius, the sectors, the stall timeout and the output options are
    refused while the wheel turns (0x08000022)."""
    from module_fw.sources import replay_source
    from rotmod.sim import scenario

    sc = scenario.build_named("field", "wheel", seed=0, duration=60.0)
    channel = "co-driving"
    dev_bus, host_bus = (can.Bus(interface="virtual", channel=channel) for _ in range(2))
    master = ModuleMaster(host_bus)
    device = ModuleDevice(dev_bus, tmp_path / "store.json", source=replay_source(sc), realtime=False,
                          self_start=True)
    try:
        device.boot()
        t = 0.5
        while device.ecu.state != "stopped":  # standing before the drive
            device.step(t)
            t += 0.5
        assert device.nmt.operational and device.standstill
        master.set("Wheel radius", 0.31)
        assert abs(master.get("Wheel radius") - 0.31) < 1e-6
        while device.ecu.state != "rotating" and t < 60.0:
            device.step(t)
            t += 0.5
        assert not device.standstill
        for name, value in (("Wheel radius", 0.4), ("Sectors per revolution", 4), ("Stall timeout", 800),
                            ("Output options.Sensor sums on", 0)):
            with pytest.raises(ConfigError, match="0x08000022"):
                master.set(name, value)
        assert abs(master.get("Wheel radius") - 0.31) < 1e-6
        master.set("Producer heartbeat time", 200)  # what does not change the navigation goes on
    finally:
        _close(device, master, dev_bus, host_bus)
