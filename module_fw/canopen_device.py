"""The module as a CANopen device (CiA 301) on the same bus as its application frames.

Holds :class:`Turntable` (the platform motor, live: it slews towards the setpoint
at a finite acceleration and makes the index pulses) and :class:`ModuleDevice`, a
``canopen.LocalNode`` built from ``dbc/rotmod_module.eds`` that

- boots (boot-up message), goes pre-operational and produces its heartbeat at the
  period of 0x1017; application frames flow only in OPERATIONAL;
- enforces the EDS limits (canopen's LocalNode does not): out of range 0x06090030,
  above 0x06090031, below 0x06090032; unknown object 0x06020000, read-only
  0x06010002 and wrong length 0x06070010 come from the LocalNode; a change of the
  operating mode while operational is refused with 0x08000022;
- sends EMCY and updates 0x1001/0x1003 on faults (saturation, stall, sensor fault,
  rejected configuration);
- stores its parameters on "save" to 0x1010 (a JSON file that survives a restart)
  and, on "load" to 0x1011, restores the defaults at the next reset.

The device runs its own loop (:meth:`ModuleDevice.run`) in a thread: motor, pulses,
status frames. It owns one canopen ``Network`` (one python-can Notifier per bus).
"""

from __future__ import annotations

import configparser
import json
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import can
import canopen
from canopen.sdo.exceptions import SdoAbortedError

import dbc
from module_fw.ecu import EcuConfig
from module_fw.encoder import FrameEncoder

SAVE = 0x65766173  # "save" as CiA 301 writes it
LOAD = 0x64616F6C  # "load"
EMCY_SATURATION = 0xFF01
EMCY_STALL = 0xFF02
EMCY_SENSOR = 0x5000
EMCY_PARAMETER = 0x6320
CONFIG_OBJECTS = {0x1017: 0, 0x2000: 0, 0x2001: 0, 0x2002: (1, 2), 0x2003: 0, 0x2004: 0, 0x2005: 0,
                  0x2006: 0}


def eds_limits(path: Path = dbc.EDS_PATH) -> dict[tuple[int, int], tuple[float, float]]:
    """``(index, subindex) -> (low, high)`` from the EDS's LowLimit/HighLimit, any data type."""
    cp = configparser.ConfigParser()
    cp.optionxform = str
    cp.read(path)
    out = {}
    for sec in cp.sections():
        if "LowLimit" not in cp[sec] and "HighLimit" not in cp[sec]:
            continue
        idx, _, sub = sec.partition("sub")
        key = (int(idx, 16), int(sub) if sub else 0)
        out[key] = (float(cp[sec].get("LowLimit", "-inf")), float(cp[sec].get("HighLimit", "inf")))
    return out


@dataclass
class Turntable:
    """A platform motor: rate slews towards the setpoint at ``max_accel`` (rev/s^2)."""

    rate: float = 0.0  #: rev/s
    setpoint: float = 4.0
    max_accel: float = 4.0
    angle: float = 0.0  #: turns

    def step(self, dt: float) -> list[float]:
        """Advance ``dt`` s; returns the fractions of ``dt`` at which index pulses fell."""
        r0 = self.rate
        d = self.setpoint - r0
        self.rate = r0 + max(-self.max_accel * dt, min(self.max_accel * dt, d))
        a0 = self.angle
        self.angle += 0.5 * (r0 + self.rate) * dt
        pulses = []
        for k in range(int(a0) + 1, int(self.angle) + 1):
            pulses.append((k - a0) / (self.angle - a0))
        return pulses


class ModuleDevice:
    """The module's CANopen face and its live turntable loop."""

    def __init__(self, bus: can.BusABC, store: str | Path, node_id: int | None = None,
                 tick: float = 0.005) -> None:
        self.node_id = node_id or dbc.module_node_id()
        self.network = canopen.Network(bus)  # the bus is given: its one Notifier is ours
        self.network.notifier = can.Notifier(bus, self.network.listeners, 0.05)
        self.node = canopen.LocalNode(self.node_id, str(dbc.EDS_PATH))
        self.network.add_node(self.node)
        self.limits = eds_limits()
        self.store = Path(store)
        self.node.add_write_callback(self._on_write)
        self.node.add_read_callback(self._on_read)
        self.turntable = Turntable()
        self.encoder = FrameEncoder()
        self.tick = tick
        self.revolutions = 0
        self.saturations = 0
        self.stalls = 0
        self.rejected = 0
        self.last_pulse: float | None = None
        self.period: float | None = None
        self.errors: list[int] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames_sent = 0

    # -- object dictionary ------------------------------------------------------
    def _on_read(self, index: int, subindex: int, od, **kwargs):
        live = {0x2100: self.measured_rate, 0x2101: self.revolutions, 0x2102: self.state_code,
                0x1001: self._error_register()}
        if index in live and subindex == 0:
            return live[index]
        if index == 0x2103:
            return {1: self.saturations, 2: self.stalls, 3: self.rejected}.get(subindex)
        if index == 0x1003 and 1 <= subindex <= 8:
            return self.errors[-subindex] if subindex <= len(self.errors) else 0
        if index == 0x1003 and subindex == 0:
            return len(self.errors[-8:])
        return None

    def _on_write(self, index: int, subindex: int, od, data: bytes, **kwargs) -> None:
        limits = self.limits.get((index, subindex))
        if limits is not None:
            value = od.decode_raw(data)
            lo, hi = limits
            if not lo <= value <= hi:
                self.rejected += 1
                self.emergency(EMCY_PARAMETER)
                raise SdoAbortedError(0x06090031 if value > hi else 0x06090032)
        if index == 0x2001 and self.node.nmt.state == "OPERATIONAL":
            self.rejected += 1
            raise SdoAbortedError(0x08000022)
        if index == 0x1003 and subindex == 0:
            if od.decode_raw(data) != 0:
                raise SdoAbortedError(0x06090030)
            self.errors.clear()
        if index == 0x1010 and subindex == 1:
            if struct.unpack("<I", data)[0] != SAVE:
                raise SdoAbortedError(0x08000020)
            self._save()
        if index == 0x1011 and subindex == 1:
            if struct.unpack("<I", data)[0] != LOAD:
                raise SdoAbortedError(0x08000020)
            self._forget()
        if index == 0x2000:
            self.turntable.setpoint = od.decode_raw(data)

    def _config(self) -> dict[str, float]:
        out = {}
        for index, subs in CONFIG_OBJECTS.items():
            for sub in (subs if isinstance(subs, tuple) else (0,)):
                var = self.node.sdo[index][sub] if sub else self.node.sdo[index]
                out[f"{index:04X}.{sub}"] = var.raw
        return out

    def _save(self) -> None:
        tmp = self.store.with_suffix(".tmp")
        tmp.write_text(json.dumps(self._config()))
        tmp.replace(self.store)

    def _forget(self) -> None:
        self.store.unlink(missing_ok=True)  # defaults come back at the next reset

    def _load(self) -> None:
        self.node.data_store.clear()
        if self.store.exists():
            for key, value in json.loads(self.store.read_text()).items():
                index, sub = key.split(".")
                var = self.node.sdo[int(index, 16)]
                var = var[int(sub)] if int(sub) else var
                self.node.set_data(var.index, var.subindex, var.od.encode_raw(value))
        self.turntable.setpoint = self.node.sdo[0x2000].raw

    def ecu_config(self, **fixed) -> EcuConfig:
        """The module ECU's configuration as the object dictionary now holds it.

        Stall timeout (0x2003), status period and sensor sums (0x2002) come from the
        dictionary; ``fixed`` gives what it does not hold (sample rate, start angle, ...).
        """
        sdo = self.node.sdo
        return EcuConfig(stall_timeout=sdo[0x2003].raw / 1000.0, status_period=sdo[0x2002][2].raw / 1000.0,
                         sensor_sums=bool(sdo[0x2002][1].raw), **fixed)

    # -- state ------------------------------------------------------------------
    @property
    def measured_rate(self) -> float:
        return 0.0 if self.period is None else 1.0 / self.period

    @property
    def state_code(self) -> int:
        if self.node.nmt.state != "OPERATIONAL":
            return 5
        return 1 if self.turntable.rate > 0.05 else 3

    def _error_register(self) -> int:
        return 0x81 if self.errors else 0

    def emergency(self, code: int) -> None:
        self.errors.append(code)
        self.node.emcy.send(code, self._error_register())

    def boot(self) -> None:
        """Power-up or reset: stored parameters (or defaults), boot-up, pre-operational."""
        self._load()
        self.node.nmt.send_command(0x81)  # reset node: INITIALISING, sends the boot-up message
        self.node.nmt.send_command(0x80)  # pre-operational, heartbeat from 0x1017 starts

    # -- the loop ----------------------------------------------------------------
    def _send(self, msg: can.Message) -> None:
        if self.node.nmt.state == "OPERATIONAL":
            self.network.bus.send(msg)
            self.frames_sent += 1

    def run(self) -> None:
        t0 = time.monotonic()
        t = 0.0
        next_status = 0.1
        while not self._stop.is_set():
            time.sleep(self.tick)
            now = time.monotonic() - t0
            dt, t = now - t, now
            pulses = self.turntable.step(dt)  # the motor turns in every state; frames only flow
            for frac in pulses if self.node.nmt.state == "OPERATIONAL" else []:  # when operational
                tp = t - dt + frac * dt
                self.period = None if self.last_pulse is None else tp - self.last_pulse
                self.last_pulse = tp
                self.revolutions += 1
                self._send(self.encoder.pulse(tp, 1, self.period, False))
            period_s = self.node.sdo[0x2002][2].raw / 1000.0
            if t >= next_status:
                self._send(self.encoder.status(t, "rotating" if self.turntable.rate > 0.05 else "stopped",
                                               self.measured_rate * 6.283185307179586, self.saturations,
                                               self.stalls))
                next_status = t + period_s

    def start(self) -> None:
        self.boot()
        self._thread = threading.Thread(target=self.run, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.node.nmt.stop_heartbeat()
        self.network.notifier.stop()
