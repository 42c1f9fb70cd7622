"""The module as a CANopen device wrapped round the running ECU: one loop, one bus.

Holds :class:`ModuleDevice`, a ``canopen.LocalNode`` built from
``dbc/rotmod_module.eds`` whose dictionary configures the :class:`module_fw.ecu.ModuleEcu`
it runs. Its loop advances the module clock (in real time, or as fast as it can),
draws the sample and pulse events that time brings from a live source
(:mod:`module_fw.sources`), runs them through the ECU and sends the ECU's frames on
the bus while the node is OPERATIONAL.

What the dictionary does to the running module (applied by the loop, between two
chunks of samples):

- 0x2000 rotation-rate setpoint: the platform motor slews towards it (a wheel or a
  replayed record has no motor: stored, no effect);
- 0x2001 operating mode (only outside OPERATIONAL, else 0x08000022): fixed, index
  sensor, or encoder-less (axis-gyro) index;
- 0x2002 output options (sensor-sum frames on/off, status period) and 0x2003 stall
  timeout: at once (on a platform at least ``STALL_REVOLUTIONS`` of the motor's revolution at
  the setpoint, so that a normal revolution is never a stall);
- 0x2005 wheel radius: the standstill threshold is a rolling speed
  (:data:`STANDSTILL_SPEED`), so the rate threshold is that speed over the radius;
- 0x2006 IMU preset: the simulated IMU's model (a live platform only);
- 0x2004 reorientation interval, 0x2007 sequence and 0x2008 auxiliary IMU use (only
  outside OPERATIONAL, else 0x08000022): the two-position mechanism's schedule
  (:mod:`rotmod.reorientation`), with an index sensor only; a new schedule restarts the
  module (a new boot count; on a live platform the servo homes and follows it, a
  replayed record keeps its own);
- 0x200A the authentication key (:mod:`dbc.secoc`; only in PRE-OPERATIONAL, write-only, stored at
  once beside the parameters, never restored to a default): the module restarts with it, its
  increments followed by their authenticators; 0x200B says whether it authenticates;
- 0x1017 heartbeat period (canopen's own handler); 0x1010/0x1011 store and restore.

What changes the navigation (0x2000, 0x2002, 0x2003, 0x2005, 0x2009:
:data:`objects.NOT_WHILE_DRIVING`) is refused in OPERATIONAL (0x08000022) unless the module stands
still (:attr:`ModuleDevice.standstill`): a wrong radius or rate written at speed would go straight
into the host's navigation.

Limits come from the EDS (:mod:`module_fw.canopen.limits`), the highest setpoint from the
IMU's gyro range; EMCY (:mod:`module_fw.canopen.emcy`) is sent when a stall, saturated or
corrupt samples begin and an error reset when they are over (0x1001 follows them), on a
rejected configuration, never two within the inhibit time (0x1015); a reset node reloads the
stored parameters (:mod:`module_fw.canopen.nmt`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import can
import canopen
import numpy as np
from canopen.sdo.exceptions import SdoAbortedError

import dbc
from dbc.cia301 import Lss, SdoAbort, Signature
from dbc.layout import TEMPLATE_NODE
from dbc.secoc import BOOT_LIMIT, KEY_BYTES
from module_fw.canopen import limits, objects
from module_fw.canopen.emcy import CLEAR_AFTER_S, EmcyCode, ErrorHistory
from module_fw.canopen.lss import LssSlave
from module_fw.canopen.nmt import NmtSlaveService
from module_fw.canopen.objects import AuthState, OperatingMode
from module_fw.canopen.sdo_server import Cia301SdoServer
from module_fw.canopen.storage import COMMUNICATION_END, DeviceMemory, ParameterStore
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.encoder import STATE
from module_fw.sources import LiveSource, PlatformSource, ReplaySource, schedule_key
from rotmod.earth import G0
from rotmod.mount import platform_mount
from rotmod.reorientation import Reorientation
from rotmod.sim.imu_errors import ImuErrorState, preset
from rotmod.sim.live import LivePlatform
from rotmod.sim.rotation import MotorProfile
from rotmod.sim.scenario import STALL_REVOLUTIONS, AxleScenario, Scenario
from rotmod.sim.trajectory import static
from rotmod.types import TWO_PI
from rotmod.vocabulary import UsageError

STANDSTILL_SPEED = 0.3 * TWO_PI / 360.0 * 0.3  #: m/s: 0.3 deg/s on a 0.3 m wheel
#: a platform's vehicle stands still: over the last increment no rotation (rad/s) and no acceleration
#: (m/s^2, the specific force's magnitude off gravity's) beyond these
STILL_RATE, STILL_ACCELERATION = np.deg2rad(1.0), 0.2
FAST_CHUNK_S = 1.0  #: module time per loop pass when running as fast as possible
DEFAULT_DAY = 24 * 3600.0  #: how long the default turntable runs, s


def default_source(rev_s: float = 4.0) -> PlatformSource:
    """A vertical platform at rest on the bench, MTi-1, turning at ``rev_s`` until stopped: the
    module alone (its motor the simulation's, open-ended)."""
    spec = preset("mti1")
    motor = MotorProfile(setpoints=[(0.0, TWO_PI * rev_s)], duration=float("inf"))
    live = LivePlatform(static(DEFAULT_DAY), platform_mount("vertical"), motor, ImuErrorState.draw(spec, 0),
                        spec.rate_hz)
    return PlatformSource(live, DEFAULT_DAY - 1.0, rate=rev_s, preset=spec.name)


class ModuleDevice:
    """The module: CANopen node ``node_id`` (the DBC's by default) running its ECU on ``bus``.

    ``store`` is the file of the stored parameters; ``source`` the live events (the
    default: :func:`default_source`); ``base`` the ECU settings the dictionary does
    not hold (sample rate, start angle, index angle); ``realtime`` paces the module
    clock by the wall clock, else it runs as fast as it can; ``self_start`` enters
    OPERATIONAL after boot without waiting for the master's NMT start; ``key`` a 128-bit key
    provisioned into the store before it boots (as 0x200A does).
    """

    def __init__(self, bus: can.BusABC, store: str | Path, node_id: int | None = None,
                 source: LiveSource | None = None, base: EcuConfig | None = None, realtime: bool = True,
                 self_start: bool = False, tick: float = 0.02, serial: int | None = None,
                 key: bytes | None = None) -> None:
        self.store = Path(store)
        self.memory = DeviceMemory(self.store)
        if key is not None:
            self.memory.store_key(key)
        self.auth_state = AuthState.NONE  #: 0x200B, set at each boot
        if serial is not None:
            self.memory.set_serial(serial)
        self.serial = self.memory.serial()  #: 0x1018:4, the device's own (its LSS address's last part)
        stored = self.memory.node_id()
        #: the active node-id: what LSS stored, else the one given (a build's default), else the DBC's;
        #: :data:`Lss.UNCONFIGURED` for none (LSS only, until one is configured)
        self.node_id = stored if stored is not None else (node_id or dbc.module_node_id())
        self.bus = bus
        self.network = canopen.Network(bus)  # the bus is given: its one Notifier is ours
        self.network.notifier = can.Notifier(bus, self.network.listeners, 0.05)
        self.limits = limits.eds_limits()
        self.self_start = self_start
        self.source = source or default_source()
        self.base = base or EcuConfig()
        self.realtime, self.tick = realtime, tick
        self._schedule = self.base.reorientation  #: the reorientation the next boot runs
        self.rejected = 0
        self.frames_sent = 0
        self.module_time = float("nan")  #: s, the module clock
        self._dirty = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._flags: dict[str, float] = {"saturation": 0, "corrupt": 0}
        self._renumber: int | None = None  #: a node-id LSS made pending, for the loop to take on
        self._attach(self.node_id)
        identity = self.node.object_dictionary[objects.IDENTITY]  # the EDS's: vendor, product, revision
        address = (int(identity[1].default), int(identity[2].default), int(identity[3].default), self.serial)
        self.lss = LssSlave(self.network, address, self.node_id, self.memory.store_node_id, self._activate)
        self.ecu = ModuleEcu(self.ecu_config())
        self._reboot = True  #: the next step boots the ECU (a new boot count)

    @property
    def configured(self) -> bool:
        """True when the device has a node-id (else it serves LSS only)."""
        return self.node_id != Lss.UNCONFIGURED

    def _attach(self, node_id: int) -> None:
        """The CANopen node ``node_id`` on the network: dictionary, SDO server, NMT, EMCY, storage;
        the application's values carried over from a node before it (a new node-id keeps them).
        Without a node-id the dictionary is there (the ECU runs on it) and only LSS is served."""
        old = getattr(self, "node", None)
        defaults = self.storage.defaults if old is not None else {}
        # the node takes NMT, its own SDO requests and LSS only: the kernel (or python-can) filters
        # the rest, so a flood of other traffic never queues up in the module's socket
        self.bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False}
                              for i in (0x000, 0x600 + node_id, Lss.MASTER_ID)])
        self.node = canopen.LocalNode(node_id if node_id != Lss.UNCONFIGURED else TEMPLATE_NODE,
                                      str(dbc.EDS_PATH))
        self.node.sdo = Cia301SdoServer(self.node)  # before the network subscribes its requests
        if old is not None:  # the application's values; the communication area starts again
            kept = {i: dict(v) for i, v in old.data_store.items() if i >= COMMUNICATION_END}
            self.node.data_store.update(kept)
        self.storage = ParameterStore(self.store, self.node)
        self.storage.defaults = defaults
        self.storage.fixed = {(objects.IDENTITY, 4): self.serial}
        self.errors = ErrorHistory(self.node)
        self.node.add_write_callback(self._on_write)
        # our checks before canopen's own 0x1017 handler, or a refused heartbeat period would
        # still take effect (canopen offers no other way to order its callbacks)
        self.node._write_callbacks.insert(0, self.node._write_callbacks.pop())
        self.node.add_read_callback(self._on_read)
        self.node_id = node_id
        if self.configured:
            self.network.add_node(self.node)
        self.nmt = NmtSlaveService(self.network if self.configured else None, self.node,
                                   self._reset_application, self._reset_communication, self.self_start)
        if not self.configured:
            return
        # no SDO in STOPPED (CiA 301: only NMT and the heartbeat there): requests are not answered
        self.network.unsubscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
        self.network.subscribe(self.node.sdo.rx_cobid, self._on_sdo_request)

    def _detach(self) -> None:
        """The node off the network (its heartbeat stopped, its requests no longer taken)."""
        self.node.nmt.stop_heartbeat()
        if self.configured:
            self.network.unsubscribe(self.node.sdo.rx_cobid, self._on_sdo_request)
            self.nmt.close()
            self.network.nodes.pop(self.node.id, None)

    def _activate(self, node_id: int) -> None:
        """LSS: ``node_id`` becomes active (the loop renumbers the node and boots it)."""
        self._renumber = node_id

    def _take_pending(self) -> bool:
        """At a reset: a node-id LSS made pending becomes active (True: the loop renumbers the node
        and boots it, :meth:`_take_node_id`)."""
        self._renumber = self.lss.take_pending()
        return self._renumber is not None

    def _reset_communication(self) -> bool:
        """NMT reset communication: the communication parameters' power-on values, or a new node-id
        (True, :meth:`_take_pending`)."""
        if self._take_pending():
            return True
        self.storage.load(communication_only=True)
        return False

    def _take_node_id(self) -> None:
        """The loop's half of a node-id change: the node renumbered, its boot-up sent, the ECU
        restarted (its frames under the new node's identifiers, :mod:`dbc.layout`)."""
        node_id, self._renumber = self._renumber, None
        self._detach()
        self._attach(node_id)
        if self.configured:
            self.nmt.boot(reset_application=False)
        self._reboot = True
        self._dirty = True

    # -- the dictionary ------------------------------------------------------------
    def _raw(self, index: int, sub: int = 0):
        return (self.node.sdo[index][sub] if sub else self.node.sdo[index]).raw

    def set_scenario_defaults(self, sc: Scenario) -> None:
        """This build's defaults for a simulated scenario: its rate, mode, stall timeout and sectors.

        They stand where the EDS's would, at every reset; stored parameters still win.
        """
        d = self.storage.defaults
        if sc.rotation_hz is not None:
            d[(objects.RATE_SETPOINT, 0)] = sc.rotation_hz
        d[(objects.OPERATING_MODE, 0)] = int(OperatingMode.INDEX_SENSOR if sc.mount.rotating
                                            else OperatingMode.FIXED)
        d[(objects.STALL_TIMEOUT_MS, 0)] = round(sc.stall_timeout * 1000)
        d[(objects.SECTORS, 0)] = sc.sectors
        if sc.spec.name in objects.IMU_PRESETS:  # the IMU the scenario simulates
            d[(objects.IMU_PRESET, 0)] = objects.IMU_PRESETS.index(sc.spec.name)
        if sc.reorientation is not None:  # the record's own: a replay cannot change it
            d[(objects.REORIENTATION_S, 0)] = round(sc.reorientation.dwell_s)
            sequence = objects.REORIENTATION_SEQUENCES.index(sc.reorientation.sequence)
            d[(objects.REORIENTATION_SEQUENCE, 0)] = sequence
            d[(objects.AUX_IMU, 0)] = int(sc.reorientation.use_aux)
        for (index, sub), value in d.items():
            limits.check(self.limits.get((index, sub), (float("-inf"), float("inf"))), value)

    def reorientation(self, start: float) -> Reorientation | None:
        """The two-position mechanism's schedule the dictionary asks for, from module time
        ``start`` (s); None without one (0x2004 zero, or not an index-sensor mode)."""
        dwell = float(self._raw(objects.REORIENTATION_S))
        if dwell <= 0.0 or OperatingMode(self._raw(objects.OPERATING_MODE)) != OperatingMode.INDEX_SENSOR:
            return None
        return Reorientation(dwell_s=dwell, start_s=start,
                             sequence=objects.REORIENTATION_SEQUENCES[int(self._raw(objects.REORIENTATION_SEQUENCE))],
                             use_aux=bool(self._raw(objects.AUX_IMU)))

    def ecu_config(self, **fixed: object) -> EcuConfig:
        """The ECU's configuration as the dictionary now holds it, over ``base`` (and ``fixed``);
        the reorientation schedule is the running ECU's (a new one takes a restart)."""
        mode = OperatingMode(self._raw(objects.OPERATING_MODE))
        radius = float(self._raw(objects.WHEEL_RADIUS_M))
        stall = self._raw(objects.STALL_TIMEOUT_MS) / 1000.0
        if isinstance(self.source, PlatformSource) and mode != OperatingMode.FIXED:
            # the motor's revolution is never a stall: at least STALL_REVOLUTIONS of it
            stall = max(stall, STALL_REVOLUTIONS / float(self._raw(objects.RATE_SETPOINT)))
        cfg = replace(self.base,
                      stall_timeout=stall,
                      status_period=self._raw(objects.OUTPUT_OPTIONS, objects.STATUS_PERIOD_MS) / 1000.0,
                      sensor_sums=bool(self._raw(objects.OUTPUT_OPTIONS, objects.SENSOR_SUMS_ON)),
                      rotating=mode != OperatingMode.FIXED,
                      index="axis_gyro" if mode == OperatingMode.AXIS_GYRO else "sensor",
                      standstill_rate=STANDSTILL_SPEED / radius,
                      reorientation=self._running_reorientation(),
                      sectors=int(self._raw(objects.SECTORS)),
                      node_id=self.node_id if self.configured else TEMPLATE_NODE)  # none: nothing sent
        return replace(cfg, **fixed)

    def _running_reorientation(self) -> Reorientation | None:
        """The running ECU's schedule (the base's before the first boot)."""
        return self.ecu.cfg.reorientation if hasattr(self, "ecu") else self.base.reorientation

    def _on_read(self, index: int, subindex: int, od, **kwargs):
        ecu = getattr(self, "ecu", None)
        if ecu is None:  # the dictionary read for the first ECU's configuration: its stored values
            return None
        if index == objects.MEASURED_RATE:
            return 0.0 if not ecu.pulse_period else 1.0 / ecu.pulse_period
        if index == objects.REVOLUTION_COUNT:
            return ecu.pulses
        if index == objects.MODULE_STATE:
            return self.state_code
        if index == objects.ERROR_REGISTER:
            return self.errors.register
        if index == objects.ERROR_COUNTERS and subindex:
            return {objects.SATURATIONS: ecu.saturations, objects.STALLS: ecu.stalls,
                    objects.REJECTED: self.rejected}.get(subindex)
        if index == objects.ERROR_HISTORY:
            return self.errors.read(subindex)
        if index == objects.AUTH_STATE:
            return int(self.auth_state)
        return None

    def _on_write(self, index: int, subindex: int, od, data: bytes, **kwargs) -> None:
        value = od.decode_raw(data)
        bounds = self.limits.get((index, subindex))
        try:
            if bounds is not None:
                limits.check(bounds, value)
            self._check_rate(index, value)
            if index in objects.NOT_WHILE_OPERATIONAL and self.nmt.operational:
                raise SdoAbortedError(SdoAbort.NOT_IN_THIS_STATE)
            if index in objects.NOT_WHILE_DRIVING and self.nmt.operational and not self.standstill:
                raise SdoAbortedError(SdoAbort.NOT_IN_THIS_STATE)
            if index == objects.AUTH_KEY and len(data) != KEY_BYTES:
                raise SdoAbortedError(SdoAbort.WRONG_LENGTH)
        except SdoAbortedError:
            self.rejected += 1
            self.errors.raise_error(EmcyCode.PARAMETER)
            raise
        if index == objects.ERROR_HISTORY and subindex == 0:
            self.errors.write(value)
        elif index == objects.STORE_PARAMETERS and subindex == 1:
            if value != Signature.SAVE:
                raise SdoAbortedError(SdoAbort.WRONG_SIGNATURE)
            self.storage.save()
        elif index == objects.RESTORE_DEFAULTS and subindex == 1:
            if value != Signature.LOAD:
                raise SdoAbortedError(SdoAbort.WRONG_SIGNATURE)
            self.storage.forget()
        elif index == objects.AUTH_KEY:
            self.memory.store_key(bytes(data))
            self._reboot = True  # the module starts again under the key (it sends nothing until started)
        # the value itself is stored by the LocalNode after this returns: the loop applies it
        self._dirty = True

    def _check_rate(self, index: int, value: float) -> None:
        """The setpoint within what the IMU's gyro measures (:func:`limits.max_rotation_rate`), and
        an IMU preset whose gyro measures the setpoint; else the SDO abort."""
        presets = objects.IMU_PRESETS
        if index == objects.RATE_SETPOINT:
            if value > limits.max_rotation_rate(presets[int(self._raw(objects.IMU_PRESET))]):
                raise SdoAbortedError(SdoAbort.TOO_HIGH)
        elif index == objects.IMU_PRESET and 0 <= value < len(presets) and \
                float(self._raw(objects.RATE_SETPOINT)) > limits.max_rotation_rate(presets[int(value)]):
            raise SdoAbortedError(SdoAbort.INCOMPATIBLE)

    def _on_sdo_request(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if self.node.nmt.state != "STOPPED":
            self.node.sdo.on_request(can_id, data, timestamp)

    # -- state -----------------------------------------------------------------------
    @property
    def standstill(self) -> bool:
        """The module stands still: it has sent nothing yet, or its last increment says stopped (a
        wheel that stopped turning); a motor-turned platform's when that increment shows its vehicle
        neither rotating nor accelerating (:data:`STILL_RATE`, :data:`STILL_ACCELERATION`: the
        modulation cancels the gyro biases over the revolution). A platform cruising on a perfectly
        smooth straight road cannot tell itself from one at rest."""
        last = self.ecu.last
        if last is None or self.ecu.state == "stopped":
            return True
        if not isinstance(self.source, PlatformSource) or last.duration <= 0.0:
            return False
        rotation = np.hypot(np.hypot(last.dtheta_m[0], last.dtheta_m[1]), last.dtheta_m[2] - last.turn)
        force = float(np.linalg.norm(last.dv_m)) / last.duration
        return rotation / last.duration < STILL_RATE and abs(force - G0) < STILL_ACCELERATION

    @property
    def state_code(self) -> int:
        """0x2102: the module state (``preoperational`` outside OPERATIONAL)."""
        return STATE["preoperational"] if not self.nmt.operational else STATE[self.ecu.state]

    def emergency(self, code: int) -> None:
        """Raise an emergency (EMCY frame, 0x1001, 0x1003)."""
        self.errors.raise_error(code)

    def _reset_application(self) -> bool:
        """NMT reset node: the stored parameters reloaded and the module rebooted: a new boot
        count, increment 0 with zero totals again (the host sees the restart in the frames). A
        node-id LSS made pending becomes active (True: the loop renumbers and boots the node)."""
        self.storage.load()
        self._reboot = True
        self._dirty = True
        return self._take_pending()

    def boot(self) -> None:
        """Power-up or reset node: stored parameters (or defaults), boot-up, pre-operational
        (operational at once for a self-starting device); without a node-id, the parameters only
        (no NMT: LSS is served)."""
        if self.configured:
            self.nmt.boot()
        else:
            self._reset_application()

    # -- the loop ------------------------------------------------------------------------
    def _apply(self) -> None:
        """Bring the running ECU and the source in line with the dictionary. A new reorientation
        schedule restarts the module (its servo homes to position 0, the host sees a new boot)."""
        with self._lock:
            self._dirty = False
            cfg = self.ecu_config()
            t = self.module_time if self.module_time == self.module_time else self._first_time()
            self.source.set_rate(t, float(self._raw(objects.RATE_SETPOINT)))
            self.source.set_preset(objects.IMU_PRESETS[int(self._raw(objects.IMU_PRESET))])
            schedule = self.reorientation(t)
            if schedule_key(schedule) != schedule_key(self.ecu.cfg.reorientation) and \
                    self.source.set_reorientation(schedule):
                self._reboot = True
                self._schedule = schedule
                return
        self.ecu.apply(cfg)

    def _supervise(self) -> None:
        """The conditions and their EMCY: a stall while the module is stalled, saturated or corrupt
        samples from the first one until :data:`CLEAR_AFTER_S` of module time passes without a
        new one; each raised once, and reset (the error-reset EMCY) when it is over. Without a
        node-id there is no EMCY to send (CiA 305: LSS only)."""
        if not self.configured:
            return
        ecu, f, t = self.ecu, self._flags, self.module_time
        if ecu.state == "stalled":
            self.errors.raise_error(EmcyCode.STALL)
        else:
            self.errors.clear_error(EmcyCode.STALL)
        for key, count, code in (("saturation", ecu.saturations, EmcyCode.SATURATION),
                                 ("corrupt", ecu.corrupt_samples, EmcyCode.SENSOR)):
            if count > f[key]:
                self.errors.raise_error(code)
                f[key + "_t"] = t
            elif t - f.get(key + "_t", float("inf")) > CLEAR_AFTER_S:
                self.errors.clear_error(code)
                del f[key + "_t"]
            f[key] = count
        self.errors.flush()

    def _restart(self) -> None:
        """A new ECU on the dictionary's configuration and the pending schedule: a new boot count."""
        self._reboot = False
        with self._lock:
            boot = self.memory.count_boot()
            keyed = self.memory.count_key_boot()
            key, key_boot = keyed if keyed is not None and keyed[1] < BOOT_LIMIT else (None, 0)
            self.auth_state = AuthState.NONE if keyed is None else \
                AuthState.AUTHENTICATED if key is not None else AuthState.USED_UP
            self.ecu = ModuleEcu(self.ecu_config(reorientation=self._schedule), boot, key, key_boot)
            self._flags.update(saturation=0, corrupt=0)  # the new ECU counts from zero

    def step(self, t: float) -> int:
        """Advance the module clock to ``t`` (s): events through the ECU, frames out; returns frames sent."""
        # before what the dictionary asks is applied: a start landing later in this step waits for
        # the next one, which applies what came with it (a new schedule) before it sends
        operational = self.nmt.operational
        if self._renumber is not None:
            self._take_node_id()
        if self._reboot:
            self._restart()
        if self._dirty:
            self._apply()
            if self._reboot:  # a new schedule: restarted before this step sends (a start may come with it)
                self._restart()
        self.module_time = t
        if operational and isinstance(self.source, ReplaySource):
            self.source.begin(t)  # a drive waiting for the start (once begun, it runs on)
        n = 0
        for msg in self.ecu.run(self.source.advance(t)):
            if operational and self.nmt.operational:  # and a stop is obeyed at once
                self.network.bus.send(msg)
                n += 1
        self.frames_sent += n
        self._supervise()
        return n

    def run(self) -> None:
        """The loop until the source ends or :meth:`stop`."""
        wall0 = time.monotonic()
        t0 = t = self._first_time()
        while not self._stop.is_set() and t < self.source.end:
            if self.realtime:
                time.sleep(self.tick)
                t = min(t0 + time.monotonic() - wall0, self.source.end)
            else:
                t = min(t + FAST_CHUNK_S, self.source.end)
            self.step(t)

    def _first_time(self) -> float:
        src = self.source
        return src.start if isinstance(src, PlatformSource) else 0.0

    def start(self) -> None:
        """Boot and run the loop in a thread."""
        self.boot()
        self._apply()
        self._thread = threading.Thread(target=self.run, daemon=True)
        self._thread.start()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the loop to end (the source exhausted); True when it has."""
        assert self._thread is not None
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.node.nmt.stop_heartbeat()
        self.network.notifier.stop()


def run_device(bus: can.BusABC, sc: Scenario, store: Path, node_id: int | None = None, realtime: bool = True,
               self_start: bool = True, progress: Callable[[str], None] | None = None,
               key: bytes | None = None) -> int:
    """The module live on ``bus`` until the scenario ends (or Ctrl-C): the CANopen node wrapped round
    the running ECU, a platform simulated as it runs (its motor following the setpoint), a wheel or
    chassis scenario replayed; returns the frames it sent. ``store`` holds what ``save`` stores;
    ``key`` is provisioned into it first (its increments then authenticated)."""
    from module_fw.sources import platform_source, replay_source

    if isinstance(sc, AxleScenario):
        raise UsageError("the rear-axle is two modules: one 'rotmod ecu' a wheel, --mount wheel-left "
                         f"--node-id {sc.nodes[0]} and --mount wheel --node-id {sc.nodes[1]}, one --seed")
    # a replayed drive waiting for NMT start begins with it: the car drives off when the module starts
    source = platform_source(sc) if sc.mount.rotating and not sc.mount.is_wheel else \
        replay_source(sc, wait=not self_start)
    store.parent.mkdir(parents=True, exist_ok=True)
    dev = ModuleDevice(bus, store, node_id=node_id, source=source, base=EcuConfig.for_scenario(sc),
                       realtime=realtime, self_start=self_start, key=key)
    dev.set_scenario_defaults(sc)
    if progress:
        node = f"CANopen node {dev.node_id}" if dev.configured else "no node-id yet (LSS gives one)"
        progress(f"ecu: {sc.name}, {node}, serial number {dev.serial:#010x}, on {bus.channel_info}"
                 + ("" if self_start else ", waiting for NMT start"))
    dev.start()
    try:
        dev.wait()
    except KeyboardInterrupt:
        if progress:
            progress("ecu: interrupted")
    finally:
        dev.stop()
    return dev.frames_sent
