"""The host's stages chained: frames in, navigation and report out.

Holds :class:`Reference` (what a run may be scored against: the evaluation's), :class:`HostRun`
(the counters and records of a run) and :func:`run_host`, used both offline (a log
file) and live (a bus): the front end (:mod:`host_stack.front_end`: decoding, checks,
increments) then the navigation; given a :class:`~host_stack.front_end.LogFile` on a
machine with two cores or more, the front end runs in a worker process beside the
navigation (the results are the same). Outputs go to ``out_dir``: ``nav.csv``, ``track.gpx``,
``report.json`` (rewritten atomically every ``report_every`` records and at the
end) and ``nav.png``.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

import dbc
from dbc import layout
from host_stack.authenticate import REASONS as AUTH_REJECTIONS
from host_stack.authenticate import load_freshness, save_freshness
from host_stack.axle_host import AxleHostNavigator, AxleModules
from host_stack.front_end import MODULE_FRAMES, FrontEnd, LogFile, worker_batches
from host_stack.navigate import HostNavigator, NavRecord
from host_stack.outputs import GpxWriter, NavCsvWriter, plot_track, write_json
from host_stack.publish import NavPublisher
from host_stack.receive import Received, Unreadable
from host_stack.track import Track
from rotmod import earth
from rotmod.nav.config import NavConfig
from rotmod.types import PositionFix


def module_frame_ids() -> list[int]:
    """Identifiers of the modules' frames: the DBC's messages sent by ROTMOD, under every node-id a
    module may take (:mod:`dbc.layout`)."""
    return sorted(layout.module_frame_id(n, m.frame_id) for m in dbc.database().messages
                  if m.name in MODULE_FRAMES for n in layout.MODULE_NODES)


class Reference(Protocol):
    """What a run is scored against (:class:`evaluation.scoring.Reference` is one): its position
    at given times, and the figures of a track against it."""

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def score(self, track: Track) -> dict: ...


OUTPUTS = ("report.json", "nav.csv", "track.gpx", "nav.png")  #: what a run writes into its folder
#: what the assembler counts and keeps out: increments (and repeated frames) it could not use
INCREMENT_DROPS = ("duplicate_increment", "late_frame", "incomplete_increment", "implausible",
                   "duplicate_frame", "baseline_increment")
#: what the sector collector counts (:mod:`host_stack.sectors`): increments navigated whole because their
#: sectors were not all there or not usable, and sectors' frames left without their increment
SECTOR_DROPS = ("sectors_dropped", "incomplete_sector")
UNAUTHENTICATED_NOTE = "increments not authenticated (no --key): any node on the bus could have sent them"


@dataclass
class HostRun:
    """What a run saw and produced."""

    front: FrontEnd  #: what the front end counted (in a worker process: its counters at the last batch)
    #: every navigation record, when the run keeps them (``keep_records``; tests and analysis)
    records: list[NavRecord] = field(default_factory=list)
    track: Track = field(default_factory=Track)  #: the compact track, always
    completed: bool = False  #: the input ended and everything was navigated (False: interrupted or failed)
    interrupted: bool = False  #: stopped by Ctrl-C
    live: dict = field(default_factory=dict)  #: what the receiver counts live (``kernel_drops``)
    navigator: HostNavigator | AxleHostNavigator | None = None

    @property
    def navigated(self) -> bool:
        return len(self.track) > 0

    def outcome(self, source: str, strict: bool = False) -> tuple[int, str | None]:
        """The exit status of the run and its one line for standard error (None: nothing to say):
        0 navigated (damaged input a warning, counted in the report), 1 nothing usable found,
        3 navigated but ``strict`` and some input was rejected or unreadable, 130 interrupted (the
        outputs valid up to the last record). The one rule of every command."""
        if self.interrupted:
            return 130, "interrupted; the outputs are valid up to the last record"
        if not self.navigated:
            if self.front.unreadable_count:  # the first unreadable line says why, with its place
                return 1, f"{self.front.unreadable[0]}; no usable increment found"
            failed = {r: self.front.counts.get(r, 0) for r in AUTH_REJECTIONS}
            if self.front.key is not None and any(failed.values()):  # the module's key, or another's?
                return 1, (f"{source}: no increment authenticated under the key ("
                           f"{failed['unauthenticated']} frame(s) unauthenticated, "
                           f"{failed['stale_freshness']} stale): is it the module's?")
            return 1, f"{source}: no usable increment found"
        rejected = int(sum(self.front.decoder.rejected.values())) + \
            sum(self.front.counts.get(r, 0) for r in AUTH_REJECTIONS)
        if strict and (rejected or self.front.unreadable_count):
            return 3, (f"strict: {source}: {rejected} frame(s) rejected, {self.front.unreadable_count} "
                       "unreadable line(s) or record(s) (report.json counts them by reason)")
        if self.front.unreadable_count:
            return 0, (f"warning: {source}: {self.front.unreadable_count} unreadable line(s) or record(s), "
                       f"the first {self.front.unreadable[0]}")
        return 0, None

    def report(self, reference: Reference | None = None) -> dict:
        f = self.front
        dec, counts = f.decoder, f.counts
        rej: Counter[str] = Counter(dec.rejected)
        if f.unreadable_count:
            rej["unreadable_line"] = f.unreadable_count
        dropped = {k: int(counts[k]) for k in INCREMENT_DROPS if counts.get(k)}
        out = {
            "completed": self.completed,
            # frames: seen = accepted + rejected; what the assembler then could not use is counted
            # apart, by increment (and repeated frames), under increments_dropped
            "frames_seen": dec.seen + f.unreadable_count,
            "frames_accepted": dec.accepted,
            "frames_rejected": dict(rej),
            "frames_rejected_total": int(sum(rej.values())),
            "increments_dropped": dropped,
            "rejection_examples": dict(dec.examples),
            "unreadable_lines": f.unreadable,
            "counter_jumps": int(dec.notes.get("counter_jump", 0)),
            "index_pulses": f.pulses,
            "status_frames": f.status_frames,
            "increments": int(counts.get("increments", 0)),
            "gaps": int(counts.get("gaps", 0)),
            "lost_increments": int(counts.get("lost_increments", 0)),
            "module_restarts": int(counts.get("restarts", 0)),
            "navigation_records": self.track.count,
            # frames accepted by module node-id, and the module navigated
            "modules": {str(n): int(k) for n, k in sorted(f.modules.items())},
            "module_navigated": f.node if not f.fuse else list(f.fuse),
            # SecOC: with a key, frames rejected after the decoder's checks, by reason
            "authentication": {"authenticated": True,
                               "frames_rejected": {r: int(counts.get(r, 0)) for r in AUTH_REJECTIONS}}
            if f.key is not None else {"authenticated": False, "note": UNAUTHENTICATED_NOTE},
        }
        sector_drops = {k: int(counts[k]) for k in SECTOR_DROPS if counts.get(k)}
        if sector_drops:
            out["sectors_dropped"] = sector_drops
        if isinstance(self.navigator, AxleHostNavigator):
            out["fusion"] = self.navigator.report()

        out.update(self.live)
        if self.navigator is not None and self.navigator.coasted["gaps"]:
            out["coasted"] = dict(self.navigator.coasted)
        fixes = self.navigator.gnss_fixes if self.navigator is not None else None
        if fixes and fixes["given"]:
            out["gnss_fixes"] = fixes
        if len(self.track):
            t = self.track.t
            out["module_time_s"] = [float(t[0]), float(t[-1])]
        if reference is not None and len(self.track):
            out["errors"] = reference.score(self.track)
        return out


def run_host(items: Iterable[Received | Unreadable], cfg: NavConfig, out_dir: str | Path | None = None,
             reference: Reference | None = None, publisher: NavPublisher | None = None,
             report_every: int = 200, on_record: Callable[[NavRecord], None] | None = None,
             fixes: Iterable[PositionFix] = (), keep_records: bool = True, stop_on_interrupt: bool = False,
             live: dict | None = None, workers: int | None = None, node: int | None = None,
             axle: AxleModules | None = None, key: bytes | None = None,
             freshness: str | Path | None = None) -> HostRun:
    """Decode, check, assemble and navigate ``items``; write the outputs as it goes.

    ``fixes`` are GNSS positions (module time), used while ``cfg`` says (``gnss`` among
    its updates, up to ``gnss_until``). ``keep_records=False`` keeps only the compact
    :class:`~host_stack.track.Track` (the command line's hours-long runs): memory stays
    flat but for 64 bytes a record. ``stop_on_interrupt``: Ctrl-C ends the run like the end
    of its input (the outputs closed and valid, ``completed`` false, :attr:`HostRun.interrupted`).
    ``live`` is the receiver's counters (:func:`host_stack.receive.from_bus` ``stats``), reported.
    ``items`` a :class:`~host_stack.front_end.LogFile`: with ``workers`` 2 (the default where
    the machine has two cores) its front end runs in a worker process; 1 keeps it in this one.
    ``node`` the module navigated (its node-id; None: the first heard), the others' frames counted;
    ``axle`` two modules navigated as the wheels of one axle instead (:mod:`host_stack.axle_host`;
    ``cfg`` then unused). ``key`` the modules' 128-bit key: their increments are navigated only
    once authenticated (:mod:`host_stack.authenticate`; None: not authenticated, and the report says so).
    ``freshness`` a file of the last freshness values accepted (with ``key``): the verifiers start
    from it, so that a replay of an earlier drive is stale, and it is rewritten at the end.
    """
    if freshness is not None and key is None:
        raise ValueError("a freshness file is kept only with a key (--key FILE)")
    start = load_freshness(freshness, key) if freshness is not None and key is not None else {}
    navigator = HostNavigator(cfg, fixes) if axle is None else AxleHostNavigator(axle, fixes)
    fuse = axle.fuse if axle is not None else ()
    run = HostRun(FrontEnd(node=node, fuse=fuse, key=key, freshness=start), navigator=navigator,
                  live=live if live is not None else {})
    if workers is None:
        workers = 2 if (os.cpu_count() or 1) >= 2 else 1
    if isinstance(items, LogFile) and workers > 1:
        def batches() -> Iterator[list]:
            for incs, counters in worker_batches(items, node=node, fuse=fuse, key=key, freshness=start):
                run.front.take_counters(counters)
                yield incs
        source: Iterator[list] = batches()
    elif isinstance(items, LogFile):
        source = run.front.log_batches(items.path)
    else:
        source = run.front.batches(items)
    out = Path(out_dir) if out_dir is not None else None
    csvw = gpx = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        for name in OUTPUTS:  # an earlier run's outputs never stand beside this one's
            (out / name).unlink(missing_ok=True)
        write_json(out / "report.json", run.report())
        csvw, gpx = NavCsvWriter(out / "nav.csv"), GpxWriter(out / "track.gpx")

    def emit(rec: NavRecord) -> None:
        run.track.append(rec)
        if keep_records:
            run.records.append(rec)
        if csvw is not None:
            csvw.write(rec)
            gpx.write(rec)
        if publisher is not None:
            counts = run.front.counts
            publisher.publish(rec, counts.get("increments", 0), int(sum(run.front.decoder.rejected.values())),
                              counts.get("gaps", 0))
        if on_record is not None:
            on_record(rec)
        if out is not None and run.track.count % report_every == 0:
            write_json(out / "report.json", run.report())

    try:
        for incs in source:
            for node, inc, rx in incs:
                for rec in (navigator.add(inc, node) if axle is None else navigator.add(inc, node, rx)):
                    emit(rec)
        for rec in (navigator.finish() if axle is not None else navigator.finish(run.front.node)):
            emit(rec)
        run.completed = True
    except KeyboardInterrupt:
        if not stop_on_interrupt:
            raise
        run.interrupted = True
    finally:
        source.close()  # a worker still reading ends
        if freshness is not None:
            save_freshness(freshness, run.front.accepted_freshness(), key)
        if csvw is not None:
            csvw.close()
            gpx.close()
        if out is not None:
            write_json(out / "report.json", run.report(reference))
            if len(run.track):
                t, lat, lon, alt = run.track.arrays()
                nav = earth.lla_difference_ned(lat, lon, alt, lat[0], lon[0], alt[0])
                ref = err = None
                if reference is not None:
                    rl, ro, ra = reference.at(t)
                    ref = earth.lla_difference_ned(rl, ro, ra, lat[0], lon[0], alt[0])
                    err = np.hypot(nav[:, 0] - ref[:, 0], nav[:, 1] - ref[:, 1])
                plot_track(out / "nav.png", nav, ref, err, t)
    return run
