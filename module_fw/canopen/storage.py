"""Store and restore the parameters: 0x1010 ("save") and 0x1011 ("load"); the device's own.

The stored set is a JSON file that survives a restart; "load" forgets it, so the
EDS defaults come back at the next reset (CiA 301: restore takes effect after reset).
Beside it (never restored to a default): the device's serial number, its boot counter, its
node-id as LSS stored it and its authentication key with the boots made under it (:class:`DeviceMemory`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import canopen

from module_fw.canopen.objects import STORED

COMMUNICATION_END = 0x2000  #: the communication profile area is 0x1000 to 0x1FFF


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


class DeviceMemory:
    """What the device keeps of its own beside ``path`` (the parameters' file): its serial number
    (made at the first power-up, a device's own from then on), its boot counter and the node-id
    LSS stored."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path).with_suffix(".device")

    def _read(self) -> dict:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return {}

    def serial(self) -> int:
        """The device's serial number (0x1018:4), drawn at the first call and kept."""
        mem = self._read()
        if "serial" not in mem:
            mem["serial"] = int.from_bytes(os.urandom(4), "little") or 1
            _write_atomically(self.path, json.dumps(mem))
        return int(mem["serial"])

    def count_boot(self) -> int:
        """One more boot in the boot counter (never restored to a default); returns this boot's
        number, 0 at the first power-up (as the batch simulation's module,
        :class:`module_fw.ecu.ModuleEcu`, counts it). The frames carry it modulo 8."""
        mem = self._read()
        mem["boots"] = int(mem.get("boots", -1)) + 1
        _write_atomically(self.path, json.dumps(mem))
        return mem["boots"]

    def store_key(self, key: bytes) -> None:
        """Keep ``key`` (the 0x200A write, or ``rotmod ecu --key``). A new key starts its boots from
        zero; the key already stored keeps its count, so that no freshness value repeats under it."""
        mem = self._read()
        if mem.get("key") != key.hex():
            mem.update(key=key.hex(), key_boots=-1)
            _write_atomically(self.path, json.dumps(mem))

    def count_key_boot(self) -> tuple[bytes, int] | None:
        """One more boot under the stored key: ``(key, boots before this one)``; None without a key."""
        mem = self._read()
        if "key" not in mem:
            return None
        mem["key_boots"] = int(mem.get("key_boots", -1)) + 1
        _write_atomically(self.path, json.dumps(mem))
        return bytes.fromhex(mem["key"]), mem["key_boots"]

    def set_serial(self, serial: int) -> None:
        _write_atomically(self.path, json.dumps({**self._read(), "serial": int(serial)}))

    def node_id(self) -> int | None:
        """The node-id LSS stored, or None."""
        value = self._read().get("node_id")
        return None if value is None else int(value)

    def store_node_id(self, node_id: int) -> bool:
        """LSS store configuration; False when it could not be written."""
        try:
            _write_atomically(self.path, json.dumps({**self._read(), "node_id": int(node_id)}))
        except OSError:
            return False
        return True


class ParameterStore:
    """The module's non-volatile parameter memory."""

    def __init__(self, path: str | Path, node: canopen.LocalNode) -> None:
        self.path = Path(path)
        self.node = node
        #: this build's defaults over the EDS's, ``(index, sub) -> value`` (a module made for a platform)
        self.defaults: dict[tuple[int, int], float] = {}
        #: values no reset changes, ``(index, sub) -> value`` (the device's serial number)
        self.fixed: dict[tuple[int, int], float] = {}

    def _set(self, index: int, sub: int, value: float) -> None:
        var = self.node.sdo[index][sub] if sub else self.node.sdo[index]
        self.node.set_data(var.index, var.subindex, var.od.encode_raw(value))

    def _variables(self):
        for index, subs in STORED.items():
            for sub in subs:
                yield self.node.sdo[index][sub] if sub else self.node.sdo[index]

    def save(self) -> None:
        """Write the present values (atomically: a crash leaves the old set or the new one)."""
        values = {f"{v.index:04X}.{v.subindex}": v.raw for v in self._variables()}
        _write_atomically(self.path, json.dumps(values))

    def forget(self) -> None:
        """Restore defaults: from the next reset on."""
        self.path.unlink(missing_ok=True)

    def load(self, communication_only: bool = False) -> None:
        """At a reset: the defaults (the EDS's, then this build's), then the stored values over them;
        ``communication_only`` (a reset communication): only the communication area's, 0x1000-0x1FFF."""
        def ours(index: int) -> bool:
            return not communication_only or index < COMMUNICATION_END

        for index in [i for i in self.node.data_store if ours(i)]:
            del self.node.data_store[index]
        for (index, sub), value in self.defaults.items():
            if ours(index):
                self._set(index, sub, value)
        if self.path.exists():
            for key, value in json.loads(self.path.read_text()).items():
                index, sub = (int(x, 16) if i == 0 else int(x) for i, x in enumerate(key.split(".")))
                if ours(index):
                    self._set(index, sub, value)
        for (index, sub), value in self.fixed.items():  # as the device's own, no write of anyone's
            self.node.data_store.setdefault(index, {})[sub] = self.node.sdo[index][sub].od.encode_raw(value)
