"""The host's front end: received frames in, checked increments out, everything counted.

Holds :class:`FrontEnd` (decode and check each frame, count the unreadable lines, the
index pulses and the status frames, given the modules' key pass on only the frames it
authenticates (:mod:`host_stack.authenticate`), assemble each module's increments), :class:`LogFile` (a log
file as the input of a run, which can be read in another process) and
:func:`worker_batches` (the front end over a log in a worker process, its increments
handed over in batches). The front end is half the host's work on a log; on a machine
with two cores the navigation need not wait for it.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import signal
import traceback
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import dbc
from dbc import layout
from dbc.secoc import Freshness
from host_stack.assemble import IncrementAssembler
from host_stack.authenticate import IncrementVerifier
from host_stack.columns import FrameColumns, read_columns
from host_stack.decode import Decoded, FrameDecoder
from host_stack.receive import LOG_FORMATS, Received, Unreadable, read_log
from rotmod.types import Increment, Increments

try:
    import fcntl
except ImportError:  # not Unix: the pipe's default size
    fcntl = None

MODULE_FRAMES = tuple(m.name for m in dbc.database().messages if "ROTMOD" in m.senders)
UNREADABLE_KEPT = 50  #: unreadable lines quoted in the report (all are counted)
BATCH = 64  #: increments a worker hands over at a time: 12 kB, so that a pipe (64 kB) takes a send at once
PIPE_BYTES = 1 << 20  #: how far ahead a worker may read: 5,000 increments, twenty minutes of a wheel


#: an increment, the node-id of the module it came from, and the receive time (s) of the frame that
#: completed it (host time: how several modules' clocks are aligned, :mod:`host_stack.clocks`)
Tagged = tuple[int, Increment, float]


@dataclass
class FrontEnd:
    """Decoder, one assembler a module navigated, and the counters of what was not a navigation frame.

    One module is navigated (``node``; None: the first heard, with a ``key`` the first
    authenticated) unless ``fuse`` names several: then their increments come out together, each on
    its module's clock. Other modules' frames are counted, not assembled. With ``key`` (the
    modules' 128-bit key) a module's increment and sector frames are assembled only once
    authenticated.
    """

    decoder: FrameDecoder = field(default_factory=lambda: FrameDecoder(list(MODULE_FRAMES)))
    unreadable: list[str] = field(default_factory=list)  #: the first :data:`UNREADABLE_KEPT` of them
    unreadable_count: int = 0
    status_frames: int = 0
    pulses: int = 0
    node: int | None = None  #: the one module navigated (None: the first heard; unused with ``fuse``)
    fuse: tuple[int, ...] = ()  #: the modules navigated together, by node-id (empty: one, ``node``)
    modules: Counter[int] = field(default_factory=Counter)  #: frames accepted, by module node-id
    assemblers: dict[int, IncrementAssembler] = field(default_factory=dict)  #: by node-id
    key: bytes | None = None  #: the modules' key (None: frames taken unauthenticated)
    verifiers: dict[int, IncrementVerifier] = field(default_factory=dict)  #: by node-id, with a key
    auth_counts: dict[int, Counter[str]] = field(default_factory=dict)  #: by node-id: what they rejected
    #: by node-id: the last freshness value accepted, where each verifier starts (a host's store)
    freshness: dict[int, Freshness] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.decoder.keep_data = self.key is not None  # the MACs cover the bytes as received

    @property
    def counts(self) -> Counter[str]:
        """What the assemblers counted, summed over the modules navigated, and their verifiers."""
        navigated = self.fuse or ((self.node,) if self.node is not None else tuple(self.auth_counts))
        return sum((a.counts for a in self.assemblers.values()), Counter()) + \
            sum((self.auth_counts[n] for n in navigated if n in self.auth_counts), Counter())

    def take(self, item: Received | Unreadable) -> list[Tagged]:
        """One received item; the increments it completes (in order, often none), with their module."""
        if isinstance(item, Unreadable):
            self._unreadable(item)
            return []
        frame = self.decoder.decode(item.msg, item.where)
        return [] if frame is None else self._frame(frame)

    def take_block(self, cols: FrameColumns, bad: list[Unreadable]) -> list[Tagged]:
        """A block of a log's frames as columns (:mod:`host_stack.columns`) and the unreadable items
        met in it, checked and decoded at once: what :meth:`take` makes of them one by one."""
        for item in bad:
            self._unreadable(item)
        out: list[Tagged] = []
        for frame in self.decoder.decode_columns(cols).frames():
            out += self._frame(frame)
        return out

    def _unreadable(self, item: Unreadable) -> None:
        self.unreadable_count += 1
        if len(self.unreadable) < UNREADABLE_KEPT:
            self.unreadable.append(f"{item.where}: {item.reason}")

    def _frame(self, frame: Decoded) -> list[Tagged]:
        node = frame.node
        self.modules[node] += 1
        if self.fuse:
            if node not in self.fuse:
                return []
        elif node != self.node:
            if self.node is not None:
                return []
            if self.key is None:
                self.node = node
        if frame.name == "ROTMOD_STATUS":
            self.status_frames += 1
            return []
        if frame.name == "ROTMOD_INDEX_PULSE":
            self.pulses += 1
            return []
        if self.key is None:
            frames = [frame]
        else:
            frames = (self.verifiers.get(node) or self._verifier(node)).add(frame)
        if not frames:
            return []
        if self.node is None and not self.fuse:
            self.node = node  # the first module whose frames are authenticated
        assembler = self.assemblers.get(node)
        if assembler is None:
            assembler = self.assemblers[node] = IncrementAssembler()
        return [(node, inc, f.t) for f in frames for inc in assembler.add(f)]

    def _verifier(self, node: int) -> IncrementVerifier:
        v = self.verifiers.get(node)
        if v is None:
            counts = self.auth_counts.setdefault(node, Counter())
            auth_id = layout.module_frame_id(node, dbc.database().get_message_by_name("ROTMOD_AUTH").frame_id)
            v = self.verifiers[node] = IncrementVerifier(self.key, auth_id, counts,
                                                         last=self.freshness.get(node))
        return v

    def accepted_freshness(self) -> dict[int, Freshness]:
        """By node-id, the last freshness value accepted: this run's, or the one it started from."""
        return {**self.freshness, **{n: v.last for n, v in self.verifiers.items() if v.last is not None}}

    def finish(self) -> list[Tagged]:
        """The increments still held at the end of the input."""
        for v in self.verifiers.values():
            v.finish()
        return [(node, inc, math.inf) for node, a in self.assemblers.items() for inc in a.finish()]

    def counters(self) -> dict:
        """What the front end counted (small, for handing to another process)."""
        d = self.decoder
        return {"seen": d.seen, "accepted": d.accepted, "rejected": d.rejected, "notes": d.notes,
                "examples": d.examples, "counts": {n: a.counts for n, a in self.assemblers.items()},
                "unreadable": self.unreadable, "unreadable_count": self.unreadable_count,
                "status_frames": self.status_frames, "pulses": self.pulses, "node": self.node,
                "modules": self.modules, "auth_counts": self.auth_counts,
                "freshness": self.accepted_freshness()}

    def take_counters(self, c: dict) -> None:
        """Another front end's :meth:`counters` as this one's (the worker's, in the parent)."""
        d = self.decoder
        d.seen, d.accepted, d.rejected, d.notes, d.examples = (c["seen"], c["accepted"], c["rejected"],
                                                               c["notes"], c["examples"])
        self.assemblers = {n: IncrementAssembler(counts=k) for n, k in c["counts"].items()}
        self.unreadable, self.unreadable_count = c["unreadable"], c["unreadable_count"]
        self.status_frames, self.pulses = c["status_frames"], c["pulses"]
        self.node, self.modules, self.auth_counts = c["node"], c["modules"], c["auth_counts"]
        self.freshness = c["freshness"]

    def batches(self, items: Iterable[Received | Unreadable]) -> Iterator[list[Tagged]]:
        """``items`` through the front end, in this process: each item's increments, then the rest."""
        for item in items:
            incs = self.take(item)
            if incs:
                yield incs
        yield self.finish()

    def log_batches(self, path: Path) -> Iterator[list[Tagged]]:
        """The log file at ``path`` through the front end a block at a time (:meth:`take_block`):
        what :meth:`batches` makes of :func:`read_log`'s items, in larger batches."""
        for cols, bad in read_columns(path):
            incs = self.take_block(cols, bad)
            if incs:
                yield incs
        yield self.finish()


@dataclass(frozen=True)
class LogFile:
    """A log file (candump ``.log``, ``.asc``, ``.blf``) as a run's input: iterating it reads
    it (:func:`host_stack.receive.read_log`); :func:`host_stack.pipeline.run_host` may read
    it in a worker process instead."""

    path: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))
        if not self.path.is_file():  # named before any worker starts on it
            what = "a folder, not a log file" if self.path.is_dir() else "no such file"
            raise OSError(f"{self.path}: {what}")
        if self.path.suffix.lower() not in LOG_FORMATS:
            raise ValueError(f"{self.path}: not a log format this host reads ({', '.join(LOG_FORMATS)})")

    def __iter__(self) -> Iterator[Received | Unreadable]:
        return read_log(self.path)


def _wire(tagged: list[Tagged]) -> tuple[list[int], Increments, list[float]]:
    """A batch as the worker sends it: the increments as columns (:class:`Increments`), which
    pickle in a few arrays where an :class:`Increment` each costs the parent more than its
    navigation's strapdown step to unpickle."""
    return [t[0] for t in tagged], Increments.from_rows([t[1] for t in tagged]), [t[2] for t in tagged]


def _unwire(nodes: list[int], incs: Increments, rx: list[float]) -> list[Tagged]:
    return list(zip(nodes, incs, rx))


def _worker(path: Path, conn, batch: int, node: int | None, fuse: tuple[int, ...], key: bytes | None,
            freshness: dict[int, Freshness]) -> None:
    """The front end over the log at ``path``: ``(increments, counters)`` down ``conn`` per batch
    (:meth:`FrontEnd.counters`, for the report), then None; ``("error", text)`` on a failure."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to act on: it ends this
    front = FrontEnd(node=node, fuse=fuse, key=key, freshness=freshness)
    try:
        buf: list[Tagged] = []
        size = min(16, batch)  # the first batches small: the navigation starts at once
        for incs in front.log_batches(path):
            buf.extend(incs)
            while len(buf) >= size:
                conn.send((_wire(buf[:size]), front.counters()))
                buf = buf[size:]
                size = min(2 * size, batch)
        conn.send((_wire(buf), front.counters()))
        conn.send(None)
    except Exception:  # handed to the parent, which raises it
        conn.send(("error", traceback.format_exc()))
    finally:
        conn.close()


def _widen(conn, size: int = PIPE_BYTES) -> None:
    """Let the worker read up to ``size`` bytes ahead (Linux; elsewhere the pipe's default, 64 kB):
    with 64 kB it waits on the navigation whenever that is a block of the log behind it, and the
    navigation then waits on it."""
    if hasattr(fcntl, "F_SETPIPE_SZ"):  # Linux
        with contextlib.suppress(OSError):  # above /proc/sys/fs/pipe-max-size: the default stays
            fcntl.fcntl(conn.fileno(), fcntl.F_SETPIPE_SZ, size)


def worker_batches(log: LogFile, batch: int = BATCH, node: int | None = None, fuse: tuple[int, ...] = (),
                   key: bytes | None = None, freshness: dict[int, Freshness] | None = None
                   ) -> Iterator[tuple[list[Tagged], dict]]:
    """The front end over ``log`` (module ``node``'s frames, or ``fuse``'s, authenticated under
    ``key`` when given, from the values ``freshness`` holds, as :class:`FrontEnd` takes them) in a
    worker process: ``(increments, its counters so far)`` per batch.

    The worker reads ahead while the caller navigates. A failure in it is raised here as
    ``RuntimeError`` with its traceback; closing the generator early (an interrupt) ends it.
    """
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    parent, child = ctx.Pipe(duplex=False)
    _widen(parent)
    proc = ctx.Process(target=_worker, args=(log.path, child, batch, node, fuse, key, freshness or {}),
                       daemon=True)
    proc.start()
    child.close()
    try:
        while True:
            try:
                msg = parent.recv()
            except EOFError:
                raise RuntimeError(f"{log.path}: the front-end worker ended without finishing "
                                   f"(exit code {proc.exitcode})") from None
            if msg is None:
                return
            if msg[0] == "error":
                raise RuntimeError(f"{log.path}: the front-end worker failed:\n{msg[1]}")
            yield _unwire(*msg[0]), msg[1]
    finally:
        parent.close()
        if proc.is_alive():
            proc.terminate()
        proc.join()
