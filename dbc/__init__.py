"""The network description: the DBC of every frame and the CANopen EDS of the module.

These files are the single source of truth; code encodes and decodes through them.
This package finds and loads them, holds what both ends of the link need to read
and write the same bytes (the increment codec, the log format, the CiA 301 codes),
and applies the AUTOSAR E2E protection the DBC declares (profile 1, Data ID per
message in the ``E2EDataId`` attribute, CRC in
byte 0, alive counter in the low nibble of byte 1).

- :func:`database` the cantools database (``strict=True``), loaded once: the one-module layout
- :mod:`dbc.layout` several modules on one bus: each module's frames from its node-id, a DBC per layout
- :func:`data_id` a frame's E2E Data ID (any module's)
- :func:`protect`, :func:`check` E2E profile 1 through the ``autosar-e2e`` package
- :data:`DBC_PATH`, :data:`EDS_PATH`
- :mod:`dbc.increment_codec` the increment frames both ends use (totals, wraps, differences)
- :mod:`dbc.candump` the candump ``-L`` log format, read and written
- :mod:`dbc.cia301` the CiA 301 codes both ends of the CANopen link name
"""

from __future__ import annotations

from functools import cache, lru_cache
from pathlib import Path

import cantools
import e2e.p01

DBC_PATH = Path(__file__).with_name("rotmod.dbc")
EDS_PATH = Path(__file__).with_name("rotmod_module.eds")
COUNTER_MODULO = 15  #: E2E profile 1 alive counter runs 0..14


@lru_cache(maxsize=1)
def database() -> cantools.database.can.Database:
    """The project's DBC, loaded strictly."""
    return cantools.database.load_file(str(DBC_PATH), strict=True)


@cache
def data_id(frame_id: int) -> int:
    """E2E Data ID of the frame ``frame_id`` (the DBC's ``E2EDataId``; any module's, per its node)."""
    from dbc import layout

    sent = layout.frame_function(frame_id)
    if sent is not None:
        node, name = sent
        return layout.module_data_id(node, database().get_message_by_name(name).frame_id)
    msg = database().get_message_by_frame_id(frame_id)
    return int(msg.dbc.attributes["E2EDataId"].value)


def module_node_id() -> int:
    """The module's CANopen node-id as the DBC states it (``CANopenNodeId`` of ROTMOD)."""
    node = next(n for n in database().nodes if n.name == "ROTMOD")
    return int(node.dbc.attributes["CANopenNodeId"].value)


def protect(frame_id: int, data: bytearray, counter: int) -> bytearray:
    """Write the alive ``counter`` (mod 15) and the CRC into ``data`` in place; returns it."""
    data[1] = (data[1] & 0xF0) | (counter % COUNTER_MODULO)
    e2e.p01.e2e_p01_protect(data, data_id(frame_id), increment_counter=False)
    return data


def check(frame_id: int, data: bytes | bytearray) -> bool:
    """True when the CRC of ``data`` is right for ``frame_id``'s Data ID."""
    return bool(e2e.p01.e2e_p01_check(bytearray(data), data_id(frame_id)))


class E2EEncoder:
    """Encodes messages of the DBC with their E2E protection; keeps an alive counter per message.

    A module's messages go out under module ``node``'s identifiers (:mod:`dbc.layout`).
    Scaled values are clamped into the DBC's signal ranges (a value beyond a field's
    range saturates rather than wrapping).
    """

    def __init__(self, node: int | None = None) -> None:
        from dbc import layout

        self._msg = {m.name: m for m in database().messages}
        self._id = {m.name: m.frame_id for m in database().messages}
        if node is not None:
            self._id.update({m.name: layout.module_frame_id(node, m.frame_id)
                             for m in layout.template_messages()})
        self._counter: dict[int, int] = {}

    def frame_id(self, name: str) -> int:
        """The identifier message ``name`` goes out under."""
        return self._id[name]

    def encode(self, name: str, values: dict, scaling: bool = True) -> tuple[int, bytearray]:
        """``(frame_id, data)`` of message ``name`` with the next alive counter and its CRC."""
        msg, frame_id = self._msg[name], self._id[name]
        if scaling:
            for sig in msg.signals:
                if sig.name in values and sig.minimum is not None and sig.maximum is not None:
                    values[sig.name] = min(max(values[sig.name], sig.minimum), sig.maximum)
        data = bytearray(msg.encode({"CRC": 0, "Counter": 0, **values}, scaling=scaling))
        c = (self._counter.get(frame_id, -1) + 1) % COUNTER_MODULO
        self._counter[frame_id] = c
        protect(frame_id, data, c)
        return frame_id, data
