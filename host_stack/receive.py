"""Frames in: from any python-can bus or from a recorded log.

Holds :class:`Received` (a frame with where it came from), :class:`Unreadable` (a
log line or record that could not be read, with file and line), :func:`read_log`
and :func:`from_bus`.

candump ``-L`` logs are read line by line here so that one bad line is reported
(file and line) and skipped rather than ending the read, which python-can's reader
does on the first malformed line; ``.asc`` and ``.blf`` go through
``can.LogReader``, and an error there ends the read with the position reached.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can


@dataclass
class Received:
    """A frame and its origin (``file:line`` for logs, the channel for buses)."""

    msg: can.Message
    where: str


@dataclass
class Unreadable:
    """A line or record that could not be read."""

    where: str
    reason: str


def _parse_candump(line: str) -> can.Message:
    parts = line.split()
    if len(parts) < 3 or not (parts[0].startswith("(") and parts[0].endswith(")")):
        raise ValueError("not '(time) channel ID#DATA'")
    ts = float(parts[0][1:-1])
    ident, sep, data = parts[2].partition("#")
    if not sep:
        raise ValueError("no '#' between identifier and data")
    if data.startswith("#"):
        raise ValueError("CAN FD frame on a classic CAN bus")
    if data[:1] in ("R", "r"):
        return can.Message(timestamp=ts, arbitration_id=int(ident, 16), is_remote_frame=True,
                           is_extended_id=len(ident) > 3, channel=parts[1])
    if len(data) % 2 or len(data) > 16:
        raise ValueError(f"data field of {len(data)} hex digits")
    if len(ident) not in (3, 8):
        raise ValueError(f"identifier {ident!r} is neither 3 nor 8 hex digits")
    can_id = int(ident, 16)
    return can.Message(timestamp=ts, arbitration_id=can_id & 0x1FFFFFFF, is_extended_id=len(ident) == 8,
                       data=bytes.fromhex(data), channel=parts[1], is_error_frame=bool(can_id & 0x20000000))


def read_log(path: str | Path) -> Iterator[Received | Unreadable]:
    """Frames of a log file, with every unreadable line reported in place."""
    path = Path(path)
    if path.suffix.lower() == ".log":
        try:
            f = path.open("r", errors="replace")
        except OSError as e:
            yield Unreadable(str(path), f"cannot open: {e.strerror}")
            return
        with f:
            for lineno, line in enumerate(f, start=1):
                text = line.strip()
                if not text or text.startswith("#"):
                    continue
                try:
                    yield Received(_parse_candump(text), f"{path}:{lineno}")
                except ValueError as e:
                    yield Unreadable(f"{path}:{lineno}", f"unreadable line ({e}): {text[:60]!r}")
        return
    n = 0
    try:
        for msg in can.LogReader(str(path)):
            n += 1
            yield Received(msg, f"{path}#{n}")
    except Exception as e:  # a broken record ends python-can's reader
        yield Unreadable(f"{path}#{n + 1}", f"unreadable record, reading stopped ({type(e).__name__}: {e})")


def from_bus(bus: can.BusABC, ids: list[int], timeout: float = 1.0,
             idle_stop: float | None = None) -> Iterator[Received]:
    """Frames from a live bus, filtered to ``ids`` (kernel filters where the bus has them).

    Stops after ``idle_stop`` s without a frame (None: never).
    """
    bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids])
    idle = 0.0
    while True:
        msg = bus.recv(timeout)
        if msg is None:
            idle += timeout
            if idle_stop is not None and idle >= idle_stop:
                return
            continue
        idle = 0.0
        yield Received(msg, str(msg.channel or bus.channel_info))
