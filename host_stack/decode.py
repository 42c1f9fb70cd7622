"""Decode and check: identifier, DLC, E2E CRC and alive counter, then the DBC's signals.

Holds :class:`Decoded` (a checked frame: message name, raw and scaled signal
values, time) and :class:`FrameDecoder`. The signal layouts come from the DBC
through cantools; for speed each message gets a little-endian unpacker built from
those layouts once (start bit, length, sign, scale, offset), checked against
``cantools`` ``decode_message`` by the tests. The same decoder checks and decodes a
block of a log's frames at once (:meth:`FrameDecoder.decode_columns`, over
:class:`host_stack.columns.FrameColumns`: the CRC by a 256-entry table over the
block, the alive counters by differences per identifier, the signals by shifts
of each frame's 64 bits), with the same checks in the same order and the same
counts: the live path takes frames one by one, a log is read a block at a time.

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
import numpy as np
from numpy.typing import NDArray

import dbc
from dbc import layout
from host_stack.columns import FrameColumns


@dataclass(slots=True)
class Decoded:
    """A frame that passed every check."""

    name: str  #: the message's name in the one-module DBC (a module's frames: the template's)
    frame_id: int
    t: float  #: receive time stamp of the frame, s (log or bus time; not module time)
    raw: dict[str, int]
    where: str
    node: int | None = None  #: the module's node-id (None: not a module's frame)
    data: bytes | None = None  #: its data bytes, where the decoder keeps them (``keep_data``)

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
        self._table = _ColumnTables(self._fields, self._dlc)
        self._last_counter: dict[int, tuple[int, bytes]] = {}  #: per id: the last counter and data
        self.seen = 0
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.notes: Counter[str] = Counter()
        self.examples: dict[str, str] = {}
        self.keep_data = False  #: each frame's data bytes kept in its :class:`Decoded` (authentication)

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
        return Decoded(self._names[fid], fid, float(msg.timestamp or 0.0), raw, where, self._nodes[fid],
                       bytes(msg.data) if self.keep_data else None)

    def decode_columns(self, cols: FrameColumns) -> DecodedColumns:
        """A block of frames checked as :meth:`decode` checks each, in the same order, with the
        same counts and examples; the accepted rows' raw signal values, by message."""
        n = len(cols)
        self.seen += n
        tab = self._table
        known = ~cols.extended & (cols.can_id < len(tab.message))
        msg = np.where(known, tab.message[np.where(known, cols.can_id, 0)], -1)
        reason = np.full(n, -1)  # the index of the first check each row fails (-1: none)
        fails = [cols.error, cols.remote, cols.extended, msg < 0]
        fails.append((cols.size != tab.dlc[msg]) | (cols.dlc != tab.dlc[msg]))
        for k, failed in enumerate(fails):
            reason[(reason < 0) & failed] = k
        live = np.flatnonzero(reason < 0)
        crc = tab.crc(cols.data[live], cols.can_id[live], tab.dlc[msg[live]])
        reason[live[crc != cols.data[live, 0]]] = len(fails)
        live = np.flatnonzero(reason < 0)
        repeat, jump = self._counters(cols.can_id[live], cols.data[live], tab.dlc[msg[live]])
        reason[live[repeat]] = len(fails) + 1
        if jump.any():
            self.notes["counter_jump"] += int(jump.sum())
        rejected = np.flatnonzero(reason >= 0)
        for k in sorted(set(reason[rejected].tolist()), key=lambda k: rejected[reason[rejected] == k][0]):
            rows = rejected[reason[rejected] == k]
            self.rejected[CHECKS[k]] += len(rows)
            self.examples.setdefault(CHECKS[k], cols.where(int(rows[0])))
        accepted = np.flatnonzero(reason < 0)
        self.accepted += len(accepted)
        return DecodedColumns(self, cols, accepted, msg[accepted])

    def _counters(self, ids: NDArray, data: NDArray, size: NDArray) -> tuple[NDArray, NDArray]:
        """Which rows repeat the last accepted frame of their identifier (counter and data), and
        which accepted rows follow it with a step other than one; the last ones kept."""
        order = np.argsort(ids, kind="stable")
        ids_o, data_o, size_o = ids[order], data[order], size[order]
        counter = (data_o[:, 1] & 0x0F).astype(np.int64)
        same_id = np.zeros(len(order), dtype=bool)
        same_id[1:] = ids_o[1:] == ids_o[:-1]
        prev_counter = np.roll(counter, 1)
        prev_data = np.roll(data_o, 1, axis=0)
        has_prev = same_id.copy()
        firsts = np.flatnonzero(~same_id)
        for i in firsts:  # the first of each identifier in this block: the last one before it
            last = self._last_counter.get(int(ids_o[i]))
            if last is not None:
                has_prev[i] = True
                prev_counter[i] = last[0]
                prev_data[i] = np.frombuffer(last[1].ljust(8, b"\0"), dtype=np.uint8)
        step = (counter - prev_counter) % dbc.COUNTER_MODULO
        repeat_o = has_prev & (step == 0) & (data_o == prev_data).all(axis=1)
        jump_o = has_prev & ~repeat_o & (step != 1)
        ends = np.concatenate([firsts[1:], [len(order)]]) - 1
        for i in ends[ends >= 0] if len(order) else ():
            self._last_counter[int(ids_o[i])] = (int(counter[i]), bytes(data_o[i, :size_o[i]]))
        repeat, jump = np.empty_like(repeat_o), np.empty_like(jump_o)
        repeat[order], jump[order] = repeat_o, jump_o
        return repeat, jump


#: the checks of :meth:`FrameDecoder.decode_columns`, in the order :meth:`FrameDecoder.decode` makes them
CHECKS = ("error_frame", "remote_frame", "extended_id", "unknown_id", "bad_dlc", "crc", "counter_repeat")


class _ColumnTables:
    """The decoder's identifiers as lookup arrays, and the E2E CRC over a block (a 256-entry table)."""

    def __init__(self, fields: dict[int, list], dlc: dict[int, int]) -> None:
        ids = sorted(fields)
        self.ids = ids
        self.message = np.full(0x800, -1)
        self.message[ids] = np.arange(len(ids))
        self.dlc = np.append(np.array([dlc[i] for i in ids]), -1)  #: by message; [-1]: an unknown one
        data_ids = np.array([dbc.data_id(i) for i in ids])
        self.data_id = np.zeros(0x800, dtype=np.int64)
        self.data_id[ids] = data_ids
        self.fields = [fields[i] for i in ids]
        self.crc_table = _crc8_table(0x1D)

    def crc(self, data: NDArray[np.uint8], ids: NDArray, size: NDArray) -> NDArray[np.uint8]:
        """E2E profile 1's CRC (CRC-8 SAE J1850 over the Data ID's low and high bytes, then the data
        after the CRC byte) of each row."""
        t = self.crc_table
        did = self.data_id[ids]
        c = t[(did & 0xFF).astype(np.uint8)]
        c = t[c ^ ((did >> 8) & 0xFF).astype(np.uint8)]
        for j in range(1, 8):
            c = np.where(size > j, t[c ^ data[:, j]], c)
        return c


def _crc8_table(poly: int) -> NDArray[np.uint8]:
    table = np.zeros(256, dtype=np.uint8)
    for i in range(256):
        c = i
        for _ in range(8):
            c = ((c << 1) ^ poly) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table[i] = c
    return table


class DecodedColumns:
    """The accepted frames of a block: their rows, messages and raw signal values."""

    def __init__(self, decoder: FrameDecoder, cols: FrameColumns, rows: NDArray, msg: NDArray) -> None:
        self.cols, self.rows = cols, rows
        tab = decoder._table
        self._decoder = decoder
        v = np.ascontiguousarray(cols.data[rows]).view("<u8")[:, 0]  # each frame's 8 bytes, little-endian
        #: per message index: (its rows among the accepted, {signal: raw values})
        self.signals: dict[int, tuple[NDArray, dict[str, NDArray]]] = {}
        for k in np.unique(msg):
            sel = np.flatnonzero(msg == k)
            x = v[sel]
            raw = {}
            for name, start, mask, signed in tab.fields[k]:
                val = ((x >> np.uint64(start)) & np.uint64(mask)).astype(np.int64)
                if signed:
                    val = np.where(val > (mask >> 1), val - (mask + 1), val)
                raw[name] = val
            self.signals[int(k)] = (sel, raw)

    def __len__(self) -> int:
        return len(self.rows)

    def frames(self) -> list[Decoded]:
        """The accepted frames as :meth:`FrameDecoder.decode` returns them, in order."""
        dec, tab = self._decoder, self._decoder._table
        out: list[Decoded | None] = [None] * len(self.rows)
        cols = self.cols
        t, numbers = cols.t[self.rows].tolist(), cols.number[self.rows].tolist()
        data = cols.data[self.rows].tobytes() if dec.keep_data else None  # 8 bytes a row, zeros past its size
        for k, (sel, raw) in self.signals.items():
            fid = tab.ids[k]
            name, node = dec._names[fid], dec._nodes[fid]
            names = list(raw)
            values = zip(*(raw[s].tolist() for s in names))
            for i, vals in zip(sel.tolist(), values):
                out[i] = Decoded(name, fid, t[i], dict(zip(names, vals)), f"{cols.origin}{numbers[i]}", node,
                                 None if data is None else data[8 * i:8 * i + 8])
        return out  # type: ignore[return-value]
