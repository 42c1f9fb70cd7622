"""Frames in: from any python-can bus or from a recorded log.

Holds :class:`Received` (a frame with where it came from), :class:`Unreadable` (a
log line or record that could not be read, with file and line), :func:`read_log`
and :func:`from_bus`.

candump ``-L`` logs are read line by line (:mod:`dbc.candump`) so that one bad line
is reported (file and line) and skipped rather than ending the read; ``.asc`` and ``.blf`` go through
``can.LogReader``, and an error there ends the read with the position reached.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from dbc import candump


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


def read_log(path: str | Path) -> Iterator[Received | Unreadable]:
    """Frames of a log file, with every unreadable line reported in place."""
    path = Path(path)
    if path.suffix.lower() == ".log":
        try:
            for lineno, text, frame in candump.read_lines(path):
                if isinstance(frame, ValueError):
                    yield Unreadable(f"{path}:{lineno}", f"unreadable line ({frame}): {text[:60]!r}")
                else:
                    yield Received(frame, f"{path}:{lineno}")
        except OSError as e:
            yield Unreadable(str(path), f"cannot open: {e.strerror}")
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
