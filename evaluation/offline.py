"""One log navigated offline: what ``rotmod navigate LOG`` runs (``docs/cli.md``).

Holds :func:`navigate_log`, the one place that turns a log file and the host's options into a
run: the navigation's configuration (``scenario.json`` beside the log found by itself), the
reference to score against (``--reference``, else the scenario's truth file) and the GNSS fixes,
then :func:`host_stack.pipeline.run_host` writing its outputs. ``rotmod navigate`` and every task
of ``rotmod batch`` (:mod:`evaluation.batch`) call it, so they write the same files.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from evaluation.scoring import Reference
from host_stack.front_end import LogFile
from host_stack.host_config import host_inputs
from host_stack.pipeline import HostRun, run_host


def host_setup(log: Path | None, say: Callable[[str], None], gnss: str | None = None,
               gnss_time_offset: float = 0.0, reference: str | Path | None = None, **options
               ) -> tuple:
    """``(cfg, reference or None, fixes, axle)`` of a run on ``log`` (None: live) with the host
    ``options`` (:func:`host_stack.host_config.host_config`'s); ``say`` hears what aiding and which
    fixes it uses."""
    cfg, truth, fixes, axle = host_inputs(gnss, gnss_time_offset, say, log=log, **options)
    ref = reference or truth
    return cfg, Reference.from_csv(ref) if ref else None, fixes, axle


def navigate_log(log: str | Path, out: str | Path, say: Callable[[str], None] = lambda _line: None,
                 workers: int | None = None, key: bytes | None = None, **options
                 ) -> tuple[HostRun, Reference | None]:
    """Navigate the log file ``log`` into the folder ``out`` (``report.json``, ``nav.csv``,
    ``track.gpx``, ``nav.png``); returns the run and the reference it was scored against.

    ``options`` are :func:`host_setup`'s; ``workers`` and ``key`` (the modules' 128-bit key: only
    authenticated increments navigated) :func:`run_host`'s (``workers`` 1: the front end in this
    process, as a task of a process pool must). Ctrl-C ends the run with its outputs valid."""
    log_file = LogFile(Path(log))  # a missing file or an unknown format named before anything runs
    cfg, ref, fixes, axle = host_setup(log_file.path, say, **options)
    run = run_host(log_file, cfg, out, ref, fixes=fixes, keep_records=False, stop_on_interrupt=True,
                   node=options.get("node"), axle=axle, workers=workers, key=key)
    return run, ref
