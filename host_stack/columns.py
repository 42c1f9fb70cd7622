"""A log file as columns: blocks of frames as arrays, for the offline host (``docs/batch.md``).

Holds :class:`FrameColumns` (a block of frames: receive time, identifier, flags, DLC, data as a
uint8 matrix, and where each came from) and :func:`read_columns` (a log file as such blocks, with
its unreadable lines in order). A candump ``-L`` log is parsed in NumPy a few megabytes at a time:
a line of the regular form (``(seconds.fraction) channel ID#DATA``) is split at its delimiters
and its fields converted over the whole block at once; any other line (a remote frame, a comment,
a damaged line) goes through :func:`dbc.candump.parse_line` as the frame-by-frame reader takes
it, so both readers yield the same frames and the same unreadable lines, in the same places.
The other formats go through :func:`host_stack.receive.read_log` (python-can's readers) and are
gathered into blocks.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
from numpy.typing import NDArray

from dbc import candump
from host_stack.receive import Unreadable, looks_binary, read_log, unreadable_line

BLOCK_BYTES = 256 << 10  #: a candump log is read this many bytes at a time (memory flat, a worker streams)
FIRST_BLOCK_BYTES = 16 << 10  #: ... after a first block this small, doubling: the first frames come at once
BLOCK_FRAMES = 65536  #: frames of another format gathered into one block
_HEX = np.full(256, 255, dtype=np.uint8)  #: the value of each byte as a hex digit (255: not one)
for _i, _c in enumerate(b"0123456789abcdef"):
    _HEX[_c] = _i
    _HEX[ord(chr(_c).upper())] = _i
_DIGIT = np.full(256, 255, dtype=np.uint8)
_DIGIT[48:58] = np.arange(10)
MAX_INT_DIGITS, MAX_FRAC_DIGITS = 10, 6  #: the longest time stamp of the fast path: ``s{10}.f{6}``


@dataclass
class FrameColumns:
    """A block of frames, row ``i`` one frame: ``t`` receive time (s), ``can_id`` the identifier
    (29 or 11 bits), ``extended``/``remote``/``error`` its flags, ``dlc`` its DLC, ``size`` the data
    bytes it carries, ``data`` those bytes (zero beyond ``size``), ``number`` its line number
    (text logs) or record number; ``where(i)`` names it as the frame-by-frame reader does."""

    t: NDArray[np.float64]
    can_id: NDArray[np.int64]
    extended: NDArray[np.bool_]
    remote: NDArray[np.bool_]
    error: NDArray[np.bool_]
    dlc: NDArray[np.int64]
    size: NDArray[np.int64]
    data: NDArray[np.uint8]  #: (n, 8)
    number: NDArray[np.int64]
    origin: str  #: ``path:`` (line numbers) or ``path#`` (record numbers)

    def __len__(self) -> int:
        return len(self.t)

    def where(self, i: int) -> str:
        return f"{self.origin}{int(self.number[i])}"

    @classmethod
    def from_messages(cls, msgs: list[can.Message], numbers: list[int], origin: str) -> FrameColumns:
        """A block of python-can messages (each with its line or record number)."""
        n = len(msgs)
        data = np.zeros((n, 8), dtype=np.uint8)
        size = np.zeros(n, dtype=np.int64)
        for i, m in enumerate(msgs):
            raw = bytes(m.data)[:8]  # a longer one is a bad DLC whatever its bytes
            size[i] = len(m.data)
            data[i, :len(raw)] = np.frombuffer(raw, dtype=np.uint8)
        return cls(t=np.array([float(m.timestamp or 0.0) for m in msgs], dtype=float),
                   can_id=np.array([m.arbitration_id for m in msgs], dtype=np.int64),
                   extended=np.array([m.is_extended_id for m in msgs], dtype=bool),
                   remote=np.array([m.is_remote_frame for m in msgs], dtype=bool),
                   error=np.array([m.is_error_frame for m in msgs], dtype=bool),
                   dlc=np.array([m.dlc for m in msgs], dtype=np.int64), size=size, data=data,
                   number=np.array(numbers, dtype=np.int64), origin=origin)

    @classmethod
    def concat(cls, parts: list[FrameColumns]) -> FrameColumns:
        """Blocks of one origin as one, in order."""
        joined = {f: np.concatenate([getattr(p, f) for p in parts]) for f in COLUMNS}
        return cls(**joined, origin=parts[0].origin)

    def take(self, rows: NDArray) -> FrameColumns:
        """The rows ``rows`` (an index or a mask), in their order."""
        return FrameColumns(**{f: getattr(self, f)[rows] for f in COLUMNS}, origin=self.origin)


COLUMNS = ("t", "can_id", "extended", "remote", "error", "dlc", "size", "data", "number")


Block = tuple[FrameColumns, list[Unreadable]]


def read_columns(path: str | Path) -> Iterator[Block]:
    """The frames of a log file as blocks of columns, each with the unreadable lines or records met
    in it; the frames and the unreadable items are those of :func:`host_stack.receive.read_log`."""
    path = Path(path)
    if path.suffix.lower() != ".log" or looks_binary(path):
        yield from _gathered(path)
        return
    try:
        f = path.open("rb")
    except OSError:
        yield from _gathered(path)  # the frame-by-frame reader names the problem
        return
    with f:
        first_line, carry, size = 1, b"", min(FIRST_BLOCK_BYTES, BLOCK_BYTES)
        while True:
            chunk = f.read(size)
            size = min(2 * size, BLOCK_BYTES)
            if not chunk:  # the end: a last line without its newline is a line
                if carry:
                    yield _candump_block(path, carry + b"\n", first_line)[:2]
                return
            data = carry + chunk
            cut = data.rfind(b"\n") + 1
            carry = data[cut:]
            if cut:
                cols, bad, lines = _candump_block(path, data[:cut], first_line)
                first_line += lines
                yield cols, bad


def _gathered(path: Path) -> Iterator[Block]:
    """Another format (or a candump log that is not text): :func:`read_log`'s items in blocks."""
    msgs: list[can.Message] = []
    numbers: list[int] = []
    bad: list[Unreadable] = []
    for item in read_log(path):
        if isinstance(item, Unreadable):
            bad.append(item)
            continue
        msgs.append(item.msg)
        numbers.append(int(item.where.rpartition("#")[2]))  # "path#n", the record's number
        if len(msgs) >= BLOCK_FRAMES:
            yield FrameColumns.from_messages(msgs, numbers, f"{path}#"), bad
            msgs, numbers, bad = [], [], []
    yield FrameColumns.from_messages(msgs, numbers, f"{path}#"), bad


def _lines_one_by_one(path: Path, lines: Iterator[tuple[int, str]]) -> tuple[FrameColumns, list[Unreadable]]:
    """Lines as :func:`read_log` takes them (:func:`dbc.candump.parse_lines`): blank and comment
    lines skipped, the others parsed or reported."""
    msgs, numbers, bad = [], [], []
    for lineno, text, frame in candump.parse_lines(lines):
        if isinstance(frame, ValueError):
            bad.append(unreadable_line(path, lineno, text, frame))
        else:
            msgs.append(frame)
            numbers.append(lineno)
    return FrameColumns.from_messages(msgs, numbers, f"{path}:"), bad


def _candump_block(path: Path, block: bytes, first_line: int) -> tuple[FrameColumns, list[Unreadable], int]:
    """One block of whole lines of a candump log (each ending in a newline): its frames, its
    unreadable lines and the number of lines it held."""
    if b"\r" in block.replace(b"\r\n", b""):  # a lone CR ends a line in text mode, as there
        lines = list(io.StringIO(block.decode("utf-8", errors="replace"), newline=None))
        cols, bad = _lines_one_by_one(path, enumerate(lines, start=first_line))
        return cols, bad, len(lines)
    buf = np.frombuffer(block, dtype=np.uint8)
    ok, cols, starts, ends = _parse_regular(buf)
    cols.number = first_line + np.flatnonzero(ok)
    cols.origin = f"{path}:"
    if ok.all():
        return cols, [], len(ends)
    rest = ((first_line + int(i), block[starts[i]:ends[i]].decode("utf-8", errors="replace"))
            for i in np.flatnonzero(~ok))
    other, bad = _lines_one_by_one(path, rest)
    both = FrameColumns.concat([cols, other])
    return both.take(np.argsort(both.number, kind="stable")), bad, len(ends)


def _number(buf: NDArray[np.uint8], start: NDArray, length: NDArray, table: NDArray, base: int
            ) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """The digits ``buf[start:start + length]`` of each row as a number in ``base`` (``table`` their
    values, 255: not a digit), and whether each row's were all digits."""
    value = np.zeros(len(start), dtype=np.int64)
    ok = np.ones(len(start), dtype=bool)
    for n in np.flatnonzero(np.bincount(length, minlength=1)):  # a few widths a block: each a plain gather
        rows = np.flatnonzero(length == n)
        digits = table[buf[start[rows, None] + np.arange(n)]]
        acc = np.zeros(len(rows), dtype=np.int64)
        for j in range(n):
            acc = acc * base + digits[:, j]
        value[rows] = acc
        ok[rows] = (digits != 255).all(axis=1)
    return value, ok


def _bytes(buf: NDArray[np.uint8], start: NDArray, size: NDArray) -> tuple[NDArray, NDArray[np.bool_]]:
    """The hex pairs from ``buf[start]`` on as ``size`` bytes a row (an (n, 8) matrix, zero beyond
    them), and whether each row's were all hex digits."""
    data = np.zeros((len(start), 8), dtype=np.uint8)
    ok = np.ones(len(start), dtype=bool)
    for n in np.flatnonzero(np.bincount(size, minlength=1)[1:]) + 1:
        rows = np.flatnonzero(size == n)
        nibbles = _HEX[buf[start[rows, None] + np.arange(2 * n)]]
        data[rows, :n] = nibbles[:, 0::2] << 4 | nibbles[:, 1::2]
        ok[rows] = (nibbles != 255).all(axis=1)
    return data, ok


#: the delimiters of a regular line by kind, ( . ) space space #; 6 another byte not printable, 7 newline
_KIND = np.zeros(256, dtype=np.uint8)
_KIND[:0x21] = _KIND[0x7F:] = 6
NEWLINE = 7
_KIND[10] = NEWLINE
for _k, _c in enumerate(b"(.) #", start=1):
    _KIND[_c] = _k
_PATTERN = np.array([1, 2, 3, 4, 4, 5], dtype=np.uint8)


def _parse_regular(buf: NDArray[np.uint8]) -> tuple[NDArray, FrameColumns, NDArray, NDArray]:
    """The lines of ``buf`` (each ending in a newline, no lone CR): which are regular, their frames,
    and every line's start and end (its newline, or the CR of a CR LF). Regular: ``(digits.digits)
    CHANNEL ID#DATA`` in printable ASCII with no other of those delimiters, an identifier of 3 or
    8 hex digits and whole bytes of data, 8 at most (lines :func:`dbc.candump.parse_line` reads
    the same way)."""
    pos = np.flatnonzero(_KIND[buf])  # every delimiter, odd byte and newline, in order
    kind = _KIND[buf[pos]]
    newline = kind == NEWLINE
    ends = pos[newline]
    n = len(ends)
    starts = np.concatenate([[0], ends[:-1] + 1])
    cr = np.flatnonzero(newline[1:] & (buf[pos[:-1]] == 13) & (pos[:-1] + 1 == pos[1:]))
    lines_before = np.cumsum(newline)  # the line each delimiter lies on
    ends[lines_before[cr]] -= 1  # a CR LF: the line ends at the CR
    keep = ~newline
    keep[cr] = False
    line = lines_before[keep]
    pos, kind = pos[keep], kind[keep]
    count = np.bincount(line, minlength=n)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    ok = count == len(_PATTERN)
    rows = np.flatnonzero(ok)
    each = first[rows, None] + np.arange(len(_PATTERN))
    marks = pos[each]  # ( . ) space space #
    shaped = (kind[each] == _PATTERN).all(axis=1) & (marks[:, 0] == starts[rows])
    ok[rows] = shaped
    rows, marks = rows[shaped], marks[shaped]
    opening, dot, close, sp1, sp2, hsh = marks.T
    end = ends[rows]
    n_int, n_frac, n_id, n_hex = dot - opening - 1, close - dot - 1, hsh - sp2 - 1, end - hsh - 1
    good = (n_int >= 1) & (n_int <= MAX_INT_DIGITS) & (n_frac >= 1) & (n_frac <= MAX_FRAC_DIGITS)
    good &= (close + 1 == sp1) & (sp2 > sp1 + 1) & ((n_id == 3) | (n_id == 8))
    good &= (n_hex % 2 == 0) & (n_hex <= 16)
    ints, ok_i = _number(buf, opening + 1, np.where(good, n_int, 0), _DIGIT, 10)
    fracs, ok_f = _number(buf, dot + 1, np.where(good, n_frac, 0), _DIGIT, 10)
    raw_id, ok_id = _number(buf, sp2 + 1, np.where(good, n_id, 0), _HEX, 16)
    data, ok_d = _bytes(buf, hsh + 1, np.where(good, n_hex // 2, 0))
    scale = 10 ** n_frac
    numerator = ints * scale + fracs
    good &= ok_i & ok_f & ok_id & ok_d & (numerator < 2**53)
    ok[rows[~good]] = False
    # (integer * 10^k + fraction) / 10^k, both exact doubles: the quotient is the decimal correctly
    # rounded, as float() reads it
    t = numerator[good].astype(np.float64) / scale[good].astype(np.float64)
    raw_id, size, extended = raw_id[good], n_hex[good] // 2, n_id[good] == 8
    cols = FrameColumns(t=t, can_id=raw_id & 0x1FFFFFFF, extended=extended, remote=np.zeros(len(t), bool),
                        error=extended & (raw_id & 0x20000000 != 0), dlc=size, size=size, data=data[good],
                        number=np.zeros(len(t), dtype=np.int64), origin="")
    return ok, cols, starts, ends
