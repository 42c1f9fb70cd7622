"""Store and restore the parameters: 0x1010 ("save") and 0x1011 ("load").

The stored set is a JSON file that survives a restart; "load" forgets it, so the
EDS defaults come back at the next reset (CiA 301: restore takes effect after reset).
"""

from __future__ import annotations

import json
from pathlib import Path

import canopen

from module_fw.canopen.objects import STORED

COMMUNICATION_END = 0x2000  #: the communication profile area is 0x1000 to 0x1FFF


class ParameterStore:
    """The module's non-volatile parameter memory."""

    def __init__(self, path: str | Path, node: canopen.LocalNode) -> None:
        self.path = Path(path)
        self.node = node
        #: this build's defaults over the EDS's, ``(index, sub) -> value`` (a module made for a platform)
        self.defaults: dict[tuple[int, int], float] = {}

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
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(values))
        tmp.replace(self.path)

    def count_boot(self) -> int:
        """One more boot in the non-volatile boot counter (beside the parameters, never
        restored to a default); returns this boot's number, 0 at the first power-up (as the batch
        simulation's module, :class:`module_fw.ecu.ModuleEcu`, counts it). The frames carry it
        modulo 8."""
        path = self.path.with_suffix(".boots")
        try:
            boots = int(path.read_text()) + 1
        except (OSError, ValueError):
            boots = 0
        tmp = path.with_suffix(".boots.tmp")
        tmp.write_text(str(boots))
        tmp.replace(path)
        return boots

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
        if not self.path.exists():
            return
        for key, value in json.loads(self.path.read_text()).items():
            index, sub = (int(x, 16) if i == 0 else int(x) for i, x in enumerate(key.split(".")))
            if ours(index):
                self._set(index, sub, value)
