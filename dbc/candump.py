"""The candump ``-L`` log format: one frame a line, ``(seconds) channel ID#DATA``.

Holds :func:`format_line` and :func:`parse_line` (the two directions of one line),
:func:`write_log` (frames to a log, flushed line by line so that a crash leaves it
valid up to the last frame) and :func:`read_lines` (a log's lines with their
numbers, each parsed or its error given; :func:`parse_lines` the same of lines read
elsewhere). Written here rather than with python-can's reader and writer: its writer
appends a direction marker (`` R``/`` T``) that candump's own format does not have, and
its reader stops at the first malformed line, where the host must report the line and go on.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

import can


def format_line(msg: can.Message, channel: str) -> str:
    """One line of ``candump -L`` format, newline included."""
    ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    data = "R" if msg.is_remote_frame else bytes(msg.data).hex().upper()
    return f"({msg.timestamp:.6f}) {channel} {ident}#{data}\n"


def parse_line(line: str) -> can.Message:
    """The frame of one ``candump -L`` line; ``ValueError`` says what is wrong with it."""
    parts = line.split()
    if len(parts) < 3 or not (parts[0].startswith("(") and parts[0].endswith(")")):
        raise ValueError("not '(time) channel ID#DATA'")
    ts = float(parts[0][1:-1])
    ident, sep, data = parts[2].partition("#")
    if not sep:
        raise ValueError("no '#' between identifier and data")
    if data.startswith("#"):
        raise ValueError("CAN FD frame on a classic CAN bus")
    if len(ident) not in (3, 8):
        raise ValueError(f"identifier {ident!r} is neither 3 nor 8 hex digits")
    if data[:1] in ("R", "r"):
        return can.Message(timestamp=ts, arbitration_id=int(ident, 16), is_remote_frame=True,
                           is_extended_id=len(ident) == 8, channel=parts[1])
    if len(data) % 2 or len(data) > 16:
        raise ValueError(f"data field of {len(data)} hex digits")
    can_id = int(ident, 16)
    return can.Message(timestamp=ts, arbitration_id=can_id & 0x1FFFFFFF, is_extended_id=len(ident) == 8,
                       data=bytes.fromhex(data), channel=parts[1], is_error_frame=bool(can_id & 0x20000000))


def write_log(frames: Iterable[can.Message], path: str | Path, channel: str = "can0") -> int:
    """Write frames to a candump ``-L`` log (their timestamps as they are); returns the count."""
    n = 0
    with open(path, "w", buffering=1) as f:
        for msg in frames:
            f.write(format_line(msg, channel))
            n += 1
    return n


def read_lines(path: str | Path) -> Iterator[tuple[int, str, can.Message | ValueError]]:
    """``(line number, text, frame or the ValueError)`` for every non-blank, non-comment line.

    ``OSError`` from opening the file is the caller's to report.
    """
    with Path(path).open("r", errors="replace") as f:
        yield from parse_lines(enumerate(f, start=1))


def parse_lines(numbered: Iterable[tuple[int, str]]) -> Iterator[tuple[int, str, can.Message | ValueError]]:
    """:func:`read_lines` over lines already read, each with its line number."""
    for lineno, line in numbered:
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        try:
            yield lineno, text, parse_line(text)
        except ValueError as e:
            yield lineno, text, e
