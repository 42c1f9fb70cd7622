"""Frames in: from any python-can bus or from a recorded log.

Holds :class:`Received` (a frame with where it came from), :class:`Unreadable` (a
log line or record that could not be read, with file and line), :func:`read_log`
and :func:`from_bus`.

candump ``-L`` logs are read line by line (:mod:`dbc.candump`) so that one bad line
is reported (file and line) and skipped rather than ending the read; every other format of
:data:`LOG_FORMATS` (Vector ASC and BLF, ASAM MDF4 through asammdf, PEAK TRC, python-can's CSV)
goes through ``can.LogReader``, and an error there ends the read with the position reached. What
that reader would pass over without a word is reported too: ASC frame lines it cannot take
(checked line by line as it reads), an ASC file without its header, a BLF file shorter than its
header says; a binary file given as a candump log is named as one, never echoed.
"""

from __future__ import annotations

import contextlib
import re
import socket
import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from dbc import candump
from rotmod import vocabulary

LOG_FORMATS = tuple(f".{f}" for f in vocabulary.LOG_FORMATS)  #: the log files the host reads, by suffix
SNIFF_BYTES = 4096  #: how much of a candump log is looked at to tell it is text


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


def unreadable_line(path: str | Path, lineno: int, text: str, error: ValueError) -> Unreadable:
    """A candump line that is no frame, named by its file and line, quoted (its first 60 characters)."""
    return Unreadable(f"{path}:{lineno}", f"unreadable line ({error}): {text[:60]!r}")


def read_log(path: str | Path) -> Iterator[Received | Unreadable]:
    """Frames of a log file, with every unreadable line reported in place."""
    path = Path(path)
    if path.suffix.lower() == ".log":
        if looks_binary(path):
            yield Unreadable(str(path), "not a candump log: binary data (a BLF or MF4 log needs its suffix)")
            return
        try:
            for lineno, text, frame in candump.read_lines(path):
                if isinstance(frame, ValueError):
                    yield unreadable_line(path, lineno, text, frame)
                else:
                    yield Received(frame, f"{path}:{lineno}")
        except OSError as e:
            yield Unreadable(str(path), f"cannot open: {e.strerror}")
        return
    bad: list[Unreadable] = []
    n = 0
    reader = None
    # ASC through a line filter: python-can's reader stops at a frame line it cannot take
    asc = _AscLines(path, bad) if path.suffix.lower() == ".asc" else None
    try:
        reader = can.ASCReader(asc) if asc is not None else can.LogReader(str(path))
        for msg in reader:
            while bad:
                yield bad.pop(0)
            n += 1
            yield Received(msg, f"{path}#{n}")
    except Exception as e:  # a broken record ends python-can's reader
        yield Unreadable(f"{path}#{n + 1}", f"unreadable record, reading stopped ({type(e).__name__}: {e})")
        return
    yield from bad
    if asc is not None and not n and not asc.header_seen:
        yield Unreadable(f"{path}:1", "not an ASC log: no 'date' or 'base' header line")
    if isinstance(reader, can.BLFReader):
        yield from _blf_check(path, reader, n)


def looks_binary(path: Path) -> bool:
    """True when the start of ``path`` is not text (a NUL byte, or not UTF-8)."""
    try:
        with path.open("rb") as f:
            head = f.read(SNIFF_BYTES)
    except OSError:
        return False  # the reader names what is wrong
    if b"\0" in head:
        return True
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        return e.start < len(head) - 4  # not a character cut at the end of the sniff
    return False


#: an ASC line that starts as a classic CAN frame does: time, channel number, identifier
_ASC_FRAME_START = re.compile(r"^\s*\d+\.\d+\s+\d+\s+[0-9A-Fa-f]+x?\s+(Rx|Tx)\b")
_ASC_FRAME = re.compile(r"^\s*\d+\.\d+\s+\d+\s+[0-9A-Fa-f]+x?\s+(Rx|Tx)\s+(d\s+(?P<dlc>[0-9A-Fa-f])"
                        r"(?P<data>(\s+[0-9A-Fa-f]{2})*)|r(\s+[0-9A-Fa-f])?)(\s+.*)?$")


class _AscLines:
    """An ASC file's lines for ``can.ASCReader``, a frame line it cannot take blanked and reported."""

    def __init__(self, path: Path, bad: list[Unreadable]) -> None:
        self.path, self.bad = path, bad
        self.header_seen = False  #: a ``date`` or ``base`` line: the file is an ASC log
        self._f = path.open(errors="replace")
        self._lineno = 0  # kept here: the reader iterates twice (its header, then the frames)

    def __iter__(self) -> Iterator[str]:
        for text in self._f:
            self._lineno += 1
            lineno = self._lineno
            self.header_seen |= text.lstrip().lower().startswith(("date ", "base "))
            if _ASC_FRAME_START.match(text):
                m = _ASC_FRAME.match(text.rstrip("\n"))
                if m is None or (m.group("dlc") is not None
                                 and len(m.group("data").split()) < int(m.group("dlc"), 16)):
                    self.bad.append(Unreadable(f"{self.path}:{lineno}",
                                               f"unreadable frame line: {text.strip()[:60]!r}"))
                    yield "\n"
                    continue
            yield text

    def close(self) -> None:
        self._f.close()


def _blf_check(path: Path, reader: can.BLFReader, n: int) -> Iterator[Unreadable]:
    """A BLF file shorter than its header says, or with bytes left unparsed: truncated."""
    size = path.stat().st_size
    tail = len(getattr(reader, "_tail", b"") or b"")
    if size < reader.file_size or tail:
        yield Unreadable(f"{path}#{n + 1}", f"truncated: the header says {reader.file_size} bytes, the file "
                         f"has {size}; {tail} bytes of an unfinished record left after frame {n}")


RCVBUF_BYTES = 8 << 20  #: the socket receive buffer asked for: bursts of the module's frames at full speed
SO_MEMINFO = 55  #: Linux socket option: the socket's memory counters, the ninth its drop count
SO_RCVBUFFORCE = 33  #: Linux socket option: a receive buffer beyond net.core.rmem_max
DROPS_EVERY = 256  #: frames between two readings of the kernel's drop count (and at every idle wait)


def kernel_drops(bus: can.BusABC) -> int | None:
    """Frames the kernel dropped for this bus's socket (its receive buffer full), or None where the
    bus has no socket (virtual, vendor interfaces)."""
    sock = getattr(bus, "socket", None)
    if sock is None:
        return None
    try:
        raw = sock.getsockopt(socket.SOL_SOCKET, SO_MEMINFO, 9 * 4)
    except OSError:
        return None
    return struct.unpack("9I", raw)[8]


def from_bus(bus: can.BusABC, ids: list[int], timeout: float = 1.0, idle_stop: float | None = None,
             stats: dict | None = None, wait_first: float | None = None) -> Iterator[Received]:
    """Frames from a live bus, filtered to ``ids`` (kernel filters where the bus has them).

    Stops after ``idle_stop`` s without a frame, counted from the last frame (a host started
    before the module waits for its first, up to ``wait_first`` s if given; None: never). On a
    socket bus the receive buffer is enlarged to :data:`RCVBUF_BYTES` and ``stats["kernel_drops"]``
    kept up to date (every :data:`DROPS_EVERY` frames, at every idle wait and at the end) with
    the frames the kernel dropped for it (they never reach the host: a gap it cannot see otherwise).
    """
    bus.set_filters([{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in ids])
    sock = getattr(bus, "socket", None)
    if sock is not None:
        try:  # beyond net.core.rmem_max only with the force option (root, CAP_NET_ADMIN)
            sock.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, RCVBUF_BYTES)
        except OSError:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        if stats is not None:
            stats["receive_buffer_bytes"] = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    base = kernel_drops(bus) or 0
    counting = stats is not None and sock is not None

    def count_drops() -> None:
        if counting:
            stats["kernel_drops"] = (kernel_drops(bus) or 0) - base

    count_drops()
    start, last = time.monotonic(), None  # monotonic times of the start and of the last frame
    frames = 0
    try:
        while True:
            msg = bus.recv(timeout)
            if msg is None:
                count_drops()
                if idle_stop is not None and last is not None and time.monotonic() - last >= idle_stop:
                    return
                if last is None and wait_first is not None and time.monotonic() - start >= wait_first:
                    return
                continue
            last = time.monotonic()
            frames += 1
            if frames % DROPS_EVERY == 0:  # a system call: not for every frame
                count_drops()
            yield Received(msg, f"{msg.channel or bus.channel_info} at {msg.timestamp:.6f}")
    finally:
        count_drops()
