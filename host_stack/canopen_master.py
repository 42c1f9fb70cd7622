"""The host as CANopen master of the module: configuration, NMT, heartbeat supervision.

Holds :class:`ConfigError` (a message for the user) and :class:`ModuleMaster`: a
``canopen.RemoteNode`` on the module's EDS; parameters are named as in the EDS
(case-insensitive; an object's name, or ``object.sub-entry``) and given and shown in
its units; ``save``/``restore`` write the CiA 301 signatures; ``nmt`` sends the
commands; :meth:`ModuleMaster.watch_heartbeat` reports when the heartbeat has been
missing for three periods (neither python-can nor canopen does this).
"""

from __future__ import annotations

import threading
import time
from collections import deque

import can
import canopen
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

import dbc
from dbc.bus import open_bus
from dbc.cia301 import NmtState, SdoAbort, Signature

NMT = {"start": "OPERATIONAL", "stop": "STOPPED", "preop": "PRE-OPERATIONAL", "reset": "RESET"}


class ConfigError(ValueError):
    """A configuration request that failed, with the reason for the user."""


class ModuleMaster:
    """CANopen master for one module on ``bus``."""

    def __init__(self, bus: can.BusABC, node_id: int | None = None, timeout: float = 0.5) -> None:
        self.node_id = node_id or dbc.module_node_id()
        self.network = canopen.Network(bus)
        self.network.notifier = can.Notifier(bus, self.network.listeners, 0.05)
        self.node = canopen.RemoteNode(self.node_id, str(dbc.EDS_PATH))
        self.node.sdo.RESPONSE_TIMEOUT = timeout
        self.network.add_node(self.node)
        #: the latest heartbeat times (bounded: a live master runs for hours)
        self._beats: deque[float] = deque(maxlen=64)
        self.boots = 0
        self.emcy: list[tuple[int, int]] = []
        self.network.subscribe(0x700 + self.node_id, self._on_heartbeat)
        self.network.subscribe(0x80 + self.node_id, self._on_emcy)
        self._lock = threading.Lock()

    def close(self) -> None:
        self.network.notifier.stop()

    def _on_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        with self._lock:
            self._beats.append(time.monotonic())
            if data and data[0] == NmtState.INITIALISING:  # the boot-up message
                self.boots += 1

    def _on_emcy(self, can_id: int, data: bytes, timestamp: float) -> None:
        code = int.from_bytes(data[:2], "little")
        self.emcy.append((code, data[2] if len(data) > 2 else 0))

    def variable(self, name: str):
        """The EDS variable called ``name`` (``'Stall timeout (ms)'``, ``'stall timeout'``,
        ``'Output options.Status period (ms)'``, or ``0x2003``)."""
        od = self.node.object_dictionary
        key = name.strip().lower()
        if key.startswith("0x"):
            index, _, sub = key.partition(".")
            try:
                var = self.node.sdo[int(index, 16)]
                var = var[int(sub, 0)] if sub else var
            except (KeyError, ValueError, TypeError):  # TypeError: a sub-entry of a plain variable
                raise ConfigError(f"no object {name} in the module's EDS") from None
            if not isinstance(var.od, canopen.objectdictionary.ODVariable):
                entries = ", ".join(f"{name}.{e.subindex} {e.name!r}" for e in var.od.subindices.values())
                raise ConfigError(f"{name} ({var.od.name!r}) has entries: {entries}")
            return var
        head, _, tail = key.partition(".")
        for obj in od.values():
            base = obj.name.lower()
            if base == head or base.split(" (")[0] == head:
                if tail:
                    for sub in getattr(obj, "subindices", {}).values():
                        if sub.name.lower() == tail or sub.name.lower().split(" (")[0] == tail:
                            return self.node.sdo[obj.index][sub.subindex]
                    raise ConfigError(f"{obj.name!r} has no entry {tail!r}")
                if isinstance(obj, canopen.objectdictionary.ODVariable):
                    return self.node.sdo[obj.index]
                raise ConfigError(f"{obj.name!r} has entries: "
                                  + ", ".join(s.name for s in obj.subindices.values()))
        names = sorted(o.name for o in od.values())
        raise ConfigError(f"unknown parameter {name!r}; the EDS has: {', '.join(names)}")

    def _sdo(self, fn, what: str):
        try:
            return fn()
        except SdoAbortedError as e:
            meaning = SdoAbort(e.code).meaning if e.code in SdoAbort._value2member_map_ else "abort"
            raise ConfigError(f"{what}: refused by the module, {meaning} "
                              f"(SDO abort 0x{e.code:08X})") from None
        except SdoCommunicationError as e:
            raise ConfigError(f"{what}: no answer from node {self.node_id} ({e})") from None

    def get(self, name: str):
        var = self.variable(name)
        return self._sdo(lambda: var.raw, f"get {var.name!r}")

    def set(self, name: str, value: str | float) -> None:
        var = self.variable(name)
        value = value.strip() if isinstance(value, str) else value
        try:
            is_float = var.od.data_type in canopen.objectdictionary.FLOAT_TYPES
            v = float(value) if is_float else int(str(value), 0)
        except ValueError:
            raise ConfigError(f"set {var.name!r}: {value!r} is not a number") from None

        def write() -> None:
            var.raw = v

        self._sdo(write, f"set {var.name!r} to {value}")

    def provision_key(self, key: bytes) -> None:
        """Write the 128-bit authentication key (0x200A; the module takes it in PRE-OPERATIONAL only,
        stores it and never gives it back)."""
        var = self.variable("Authentication key")
        self._sdo(lambda: self.node.sdo.download(var.index, var.subindex, bytes(key)), "provision the key")

    def save(self) -> None:
        self._sdo(lambda: setattr(self.node.sdo[0x1010][1], "raw", Signature.SAVE), "save")

    def restore(self) -> None:
        self._sdo(lambda: setattr(self.node.sdo[0x1011][1], "raw", Signature.LOAD), "restore")

    def nmt(self, command: str, everyone: bool = False) -> None:
        """An NMT command to the node, or with ``everyone`` to every node at once (node-id 0)."""
        if command not in NMT:
            raise ConfigError(f"nmt command must be one of {', '.join(NMT)}, not {command!r}")
        (self.network.nmt if everyone else self.node.nmt).state = NMT[command]

    def scan(self, wait: float = 0.5) -> list[int]:
        """Node-ids that answer an SDO upload of the device type (the canopen scanner)."""
        self.network.scanner.search()
        time.sleep(wait)
        return sorted(self.network.scanner.nodes)

    def last_heartbeat(self) -> float | None:
        """When the last heartbeat came (``time.monotonic`` s), None before the first."""
        with self._lock:
            return self._beats[-1] if self._beats else None

    def heartbeat_missing(self, period: float, now: float | None = None) -> bool:
        """True when no heartbeat came for three periods (s) before ``now`` (default: now)."""
        last = self.last_heartbeat()
        return last is None or (time.monotonic() if now is None else now) - last > 3.0 * period

    def watch_heartbeat(self, duration: float, period: float | None = None) -> list[tuple[float, str]]:
        """Supervise the heartbeat for ``duration`` s; returns ``(time, event)`` transitions.

        The first beat is waited for up to three periods before anything is called missing
        (a watch that starts between beats is no loss); a producer heartbeat time of 0 means
        the node sends none: ``ConfigError``, nothing to supervise.
        """
        if period is None:
            period = self.get("Producer heartbeat time") / 1000.0
        if period <= 0.0:
            raise ConfigError("the module's heartbeat is disabled (Producer heartbeat time 0): "
                              "nothing to supervise")
        events, missing, t0 = [], False, time.monotonic()
        while time.monotonic() - t0 < min(3.0 * period, duration) and self.heartbeat_missing(period):
            time.sleep(period / 4)  # until the first beat since the watch began, within three periods
        while time.monotonic() - t0 < duration:
            now_missing = self.heartbeat_missing(period)
            if now_missing != missing:
                events.append((time.monotonic() - t0, "missing" if now_missing else "back"))
                missing = now_missing
            time.sleep(period / 4)
        return events


ACTIONS = ("scan", "get", "set", "save", "restore", "nmt", "watch", "lss", "key")  #: ``rotmod config``'s
#: what ``get`` shows when no parameter is named
DEFAULT_GET = ("Rotation rate setpoint", "Operating mode", "Stall timeout", "Producer heartbeat time",
               "Measured rotation rate", "Revolution count", "Module state")


def run_action(master: ModuleMaster, action: str, names: list[str], duration: float = 5.0
               ) -> tuple[list[str], bool]:
    """One configuration action (:data:`ACTIONS`) on ``master``: the lines it answers with, and
    whether it succeeded; :class:`ConfigError` for a request that fails."""
    if action == "scan":
        found = master.scan()
        return ["nodes: " + (", ".join(str(n) for n in found) if found else "none answered")], bool(found)
    if action == "get":
        return [f"{master.variable(n).name} = {master.get(n)}" for n in (names or DEFAULT_GET)], True
    if action == "set":
        if len(names) != 2:
            raise ConfigError("set needs a parameter name and a value")
        master.set(names[0], names[1])
        return [f"{master.variable(names[0]).name} = {master.get(names[0])}"], True
    if action in ("save", "restore"):
        getattr(master, action)()
        return [f"{action}: done" + (" (defaults at the next reset)" if action == "restore" else "")], True
    if action == "nmt":
        everyone = names[1:] == ["all"]
        if len(names) > 1 + everyone:
            raise ConfigError("nmt takes a command and, for every node at once, 'all'")
        master.nmt(names[0] if names else "", everyone)
        return [f"nmt {names[0]}{' (every node)' if everyone else ''}: sent"], True
    if action == "watch":
        period = master.get("Producer heartbeat time") / 1000.0
        return [f"{t:7.2f} s heartbeat {ev}" + (f" (over {3 * period:.2f} s)" if ev == "missing" else "")
                for t, ev in master.watch_heartbeat(duration, period)], True
    if action == "key":
        from dbc.secoc import load_key

        if len(names) != 1:
            raise ConfigError("key needs the key file (32 hex digits)")
        try:
            key = load_key(names[0])
        except (OSError, ValueError) as e:
            raise ConfigError(str(e)) from None
        master.provision_key(key)
        return [f"key provisioned; Authentication state = {master.get('Authentication state')} "
                "(1: authenticated from the next start)"], True
    if action == "lss":
        from host_stack.lss_master import LssRequestError, lss_action

        try:
            return lss_action(master.network, names, master.node.sdo.RESPONSE_TIMEOUT)
        except LssRequestError as e:
            raise ConfigError(str(e)) from None
    raise ConfigError(f"unknown action {action!r}; choose one of {', '.join(ACTIONS)}")


def configure(interface: str, channel: str, node_id: int | None, timeout: float, action: str,
              names: list[str], duration: float = 5.0) -> tuple[list[str], bool]:
    """:func:`run_action` on a python-can bus of its own: the lines to show and whether it succeeded;
    :class:`ConfigError` for a request that fails."""
    bus = open_bus(interface, channel)
    master = ModuleMaster(bus, node_id, timeout=timeout)
    try:
        return run_action(master, action, names, duration)
    finally:
        master.close()
        bus.shutdown()
