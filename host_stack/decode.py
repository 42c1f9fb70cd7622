"""Decode and check: identifier, DLC, E2E CRC and alive counter, then the DBC's signals.

Holds :class:`Decoded` (a checked frame: message name, raw and scaled signal
values, time) and :class:`FrameDecoder`. The signal layouts come from the DBC
through cantools; for speed each message gets a little-endian unpacker built from
those layouts once (start bit, length, sign, scale, offset), checked against
``cantools`` ``decode_message`` by the tests.

Rejections are counted by reason and never passed on: ``unknown_id``,
``extended_id``, ``remote_frame``, ``error_frame``, ``bad_dlc``, ``crc``,
``counter_repeat`` (the same alive counter again with the same data: a duplicate; the same
counter with new data is 15 lost frames, a counter jump). An alive-counter
jump (frames lost before this one) is accepted and counted as ``counter_jump``,
as production receivers do (opendbc tolerates them too).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import can

import dbc
from dbc import layout


@dataclass
class Decoded:
    """A frame that passed every check."""

    name: str  #: the message's name in the one-module DBC (a module's frames: the template's)
    frame_id: int
    t: float  #: receive time stamp of the frame, s (log or bus time; not module time)
    raw: dict[str, int]
    where: str
    node: int | None = None  #: the module's node-id (None: not a module's frame)

    def value(self, signal: str) -> float:
        """The scaled value of ``signal`` per the DBC."""
        scale, offset = _SCALES[self.frame_id][signal]
        return self.raw[signal] * scale + offset


_SCALES: dict[int, dict[str, tuple[float, float]]] = {}


def _unpacker(msg, frame_id: int) -> list[tuple[str, int, int, bool]]:
    fields = []
    for sig in msg.signals:
        if sig.byte_order != "little_endian":
            raise ValueError(f"{msg.name}.{sig.name}: only little-endian signals are unpacked here")
        fields.append((sig.name, sig.start, (1 << sig.length) - 1, sig.is_signed))
    _SCALES[frame_id] = {s.name: (float(s.scale), float(s.offset)) for s in msg.signals}
    return fields


class FrameDecoder:
    """Checks and decodes frames of the project's DBC, a module's from any node-id a module may take
    (:mod:`dbc.layout`); counts what it rejects."""

    def __init__(self, names: list[str] | None = None) -> None:
        ids: dict[int, tuple[object, int | None]] = {}  # identifier: (its message in the DBC, node)
        for m in dbc.database().messages:
            if names is None or m.name in names:
                ids[m.frame_id] = (m, None)
        for m in layout.template_messages():
            if m.frame_id in ids:
                ids.update({layout.module_frame_id(n, m.frame_id): (m, n) for n in layout.MODULE_NODES})
        self._fields = {fid: _unpacker(m, fid) for fid, (m, _) in ids.items()}
        self._names = {fid: m.name for fid, (m, _) in ids.items()}
        self._nodes = {fid: n for fid, (_, n) in ids.items()}
        self._dlc = {fid: m.length for fid, (m, _) in ids.items()}
        self._last_counter: dict[int, tuple[int, bytes]] = {}  #: per id: the last counter and data
        self.seen = 0
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.notes: Counter[str] = Counter()
        self.examples: dict[str, str] = {}

    def _reject(self, reason: str, where: str) -> None:
        self.rejected[reason] += 1
        self.examples.setdefault(reason, where)

    def decode(self, msg: can.Message, where: str = "") -> Decoded | None:
        """The checked frame, or None (and the reason counted)."""
        self.seen += 1
        if msg.is_error_frame:
            self._reject("error_frame", where)
            return None
        if msg.is_remote_frame:
            self._reject("remote_frame", where)
            return None
        if msg.is_extended_id:
            self._reject("extended_id", where)
            return None
        fid = msg.arbitration_id
        fields = self._fields.get(fid)
        if fields is None:
            self._reject("unknown_id", where)
            return None
        data = bytes(msg.data)
        if len(data) != self._dlc[fid] or msg.dlc != self._dlc[fid]:
            self._reject("bad_dlc", where)
            return None
        if not dbc.check(fid, data):
            self._reject("crc", where)
            return None
        counter = data[1] & 0x0F
        last = self._last_counter.get(fid)
        if last is not None:
            step = (counter - last[0]) % dbc.COUNTER_MODULO
            if step == 0 and data == last[1]:  # the same frame again
                self._reject("counter_repeat", where)
                return None
            if step != 1:  # frames lost (a multiple of the counter's modulo when step is 0)
                self.notes["counter_jump"] += 1
        self._last_counter[fid] = (counter, data)
        v = int.from_bytes(data, "little")
        raw = {}
        for name, start, mask, signed in fields:
            x = (v >> start) & mask
            if signed and x > (mask >> 1):
                x -= mask + 1
            raw[name] = x
        self.accepted += 1
        return Decoded(self._names[fid], fid, float(msg.timestamp or 0.0), raw, where, self._nodes[fid])
