"""A corpus of logs navigated on Dask: ``rotmod batch INPUT... --out DIR`` (``docs/cli.md``).

Holds :func:`find_logs` (the logs under files and folders, every format the host reads),
:func:`navigate_one` (one task: :func:`evaluation.offline.navigate_log` with ``navigate``'s
defaults into the log's own folder, and its summary row; a failure is a row, never an
exception) and :func:`run_batch` (one task per log on a Dask ``LocalCluster`` or an existing
scheduler, a progress bar, ``summary.csv`` and ``summary.parquet``).

A log's outputs go to ``DIR/<its path relative to its input>/``, with ``batch.json`` (its row,
and the log's size and modification time) written last: a log whose ``batch.json`` matches
it is complete and skipped on the next run (``force`` redoes it). The log is read where its
task runs: a separate cluster's workers must see the same paths.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from rotmod import vocabulary

#: the columns of ``summary.csv`` and ``summary.parquet``, in order
COLUMNS = ("path", "status", "error", "frames_seen", "frames_rejected_total", "increments", "gaps",
           "module_restarts", "distance_m", "final_share_pct", "max_horizontal_m", "module_time_s",
           "elapsed_s")
STATUSES = ("ok", "damaged", "failed")  #: navigated cleanly; navigated, frames rejected; nothing navigated
ROW_FILE = "batch.json"  #: a log's row, written after its outputs: its presence marks them complete
CSV_LOG_HEADER = "timestamp,arbitration_id,extended,remote,error,dlc,data"  #: python-can's CSV log
SUFFIXES = tuple(f".{f}" for f in vocabulary.LOG_FORMATS)


@dataclass(frozen=True)
class LogTask:
    """One log of the batch: where it is, the name of its row and its output folder."""

    log: Path  #: absolute
    name: str  #: its path relative to its input (a file given itself: its name)
    out: Path  #: ``DIR/<name>``
    key: bytes | None = None  #: the modules' key: only authenticated increments navigated (``--key``)


def _is_log(path: Path) -> bool:
    """A file the host reads: by suffix, and a ``.csv`` only with python-can's header (a truth or
    GNSS table beside a log is not one)."""
    if path.suffix.lower() not in SUFFIXES:
        return False
    if path.suffix.lower() != ".csv":
        return True
    try:
        with path.open(errors="replace") as f:
            return f.readline().strip().lower().startswith(CSV_LOG_HEADER)
    except OSError:
        return False


def find_logs(inputs: Iterable[str | Path], out: str | Path) -> list[LogTask]:
    """The logs of ``inputs`` (files as given, folders searched recursively, sorted), each with its
    output folder under ``out``; the output folder itself is never searched. A file or folder that
    does not exist is an error named here, before anything runs."""
    out = Path(out).resolve()
    tasks: dict[Path, LogTask] = {}
    for given in map(Path, inputs):
        if not given.exists():
            raise OSError(f"{given}: no such file or folder")
        if given.is_file():
            found = [(given.resolve(), given.name)]
        else:
            root = given.resolve()
            found = [(p, str(p.relative_to(root))) for p in sorted(root.rglob("*"))
                     if p.is_file() and out not in p.parents and _is_log(p)]
        for log, name in found:
            tasks.setdefault(log, LogTask(log, name, out / name))
    names = [t.name for t in tasks.values()]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        raise ValueError(f"logs of different inputs share an output folder: {', '.join(clash)} "
                         "(give their common parent folder instead)")
    return list(tasks.values())


def _stamp(log: Path) -> list[float]:
    st = log.stat()
    return [st.st_size, st.st_mtime]


def _row(task: LogTask, report: dict | None, status: str, error: str, elapsed: float,
         navigated_m: float | None = None) -> dict:
    rep = report or {}
    errors = rep.get("errors") or {}
    span = rep.get("module_time_s")
    return {"path": task.name, "status": status, "error": error,
            "frames_seen": rep.get("frames_seen"), "frames_rejected_total": rep.get("frames_rejected_total"),
            "increments": rep.get("increments"), "gaps": rep.get("gaps"),
            "module_restarts": rep.get("module_restarts"),
            "distance_m": errors.get("distance_m", navigated_m),
            "final_share_pct": errors.get("final_pct"), "max_horizontal_m": errors.get("max_m"),
            "module_time_s": span[1] - span[0] if span else None, "elapsed_s": round(elapsed, 3)}


def navigate_one(task: LogTask) -> dict:
    """Navigate ``task``'s log as ``rotmod navigate LOG --out DIR/<name>`` with its defaults and
    return its summary row (:data:`COLUMNS`). Never raises: a log that cannot be navigated is a
    ``failed`` row whose ``error`` is the one line ``navigate`` would print."""
    from evaluation.metrics import path_length
    from evaluation.offline import navigate_log
    from host_stack.outputs import write_json

    t0 = time.perf_counter()
    task.out.mkdir(parents=True, exist_ok=True)
    (task.out / ROW_FILE).unlink(missing_ok=True)
    try:
        run, ref = navigate_log(task.log, task.out, workers=1, key=task.key)  # a Dask worker has no children
    except Exception as e:  # the log's own problem (bad file, no scenario): its row says what
        text = " ".join(str(e).split()) or type(e).__name__
        row = _row(task, None, "failed", text, time.perf_counter() - t0)
    else:
        report = run.report(ref)
        navigated = float(path_length(*run.track.arrays()[1:])[-1]) if len(run.track) else None
        code, line = run.outcome(str(task.log))
        refused = sum(report["authentication"].get("frames_rejected", {}).values())
        status = "failed" if code else ("damaged" if report["frames_rejected_total"] or refused else "ok")
        row = _row(task, report, status, line if code else "", time.perf_counter() - t0, navigated)
    write_json(task.out / ROW_FILE, {"row": row, "log": _stamp(task.log)})
    return row


def completed_row(task: LogTask) -> dict | None:
    """The row of an earlier run of ``task`` whose outputs are complete and whose log is unchanged
    (None: run it). A failed log is always run again."""
    try:
        kept = json.loads((task.out / ROW_FILE).read_text())
    except (OSError, ValueError):
        return None
    row = kept.get("row", {})
    if kept.get("log") != _stamp(task.log) or row.get("status") not in ("ok", "damaged"):
        return None
    return row


class SummaryWriter:
    """``summary.csv`` a row at a time as tasks finish (a crash leaves it valid up to the last row),
    then sorted by path with ``summary.parquet`` beside it, each written whole and renamed."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.rows: list[dict] = []
        self._partial = (out / "summary.csv").open("w", newline="")
        self._csv = csv.DictWriter(self._partial, COLUMNS)
        self._csv.writeheader()

    def add(self, row: dict) -> None:
        self.rows.append(row)
        self._csv.writerow(row)
        self._partial.flush()

    def close(self) -> list[dict]:
        """The rows sorted by path; both files written."""
        import pandas as pd

        self._partial.close()
        rows = sorted(self.rows, key=lambda r: r["path"])
        tmp = self.out / "summary.csv.tmp"
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, COLUMNS)
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.out / "summary.csv")
        frame = pd.DataFrame(rows, columns=list(COLUMNS))
        for col in COLUMNS[3:]:
            frame[col] = pd.to_numeric(frame[col])  # None: a missing figure, NaN or <NA>
        frame.to_parquet(self.out / "summary.parquet.tmp", index=False)
        os.replace(self.out / "summary.parquet.tmp", self.out / "summary.parquet")
        return rows


def progress_bar(done: int, total: int, failed: int, elapsed: float, width: int = 30) -> str:
    """One line of the batch's progress: ``[#####.....] 3/7 logs, 1 failed, 12 s``."""
    full = round(width * done / total) if total else width
    return f"[{'#' * full}{'.' * (width - full)}] {done}/{total} logs, {failed} failed, {elapsed:.0f} s"


def run_batch(inputs: Sequence[str | Path], out: str | Path, workers: int | None = None,
              scheduler: str | None = None, force: bool = False,
              progress: Callable[[str], None] | None = None, key: bytes | None = None) -> list[dict]:
    """Navigate every log of ``inputs`` on Dask; returns the summary's rows (sorted by path).

    ``scheduler`` an existing cluster's address (``tcp://HOST:PORT``); else a ``LocalCluster`` of
    ``workers`` processes (one per core by default), one thread each. ``force`` runs logs whose
    outputs are complete again. ``progress`` hears the progress bar's line as it changes. ``key``
    the modules' key (``--key``): each log's increments navigated only once authenticated."""
    from dask.distributed import Client, LocalCluster, as_completed

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tasks = [dataclasses.replace(t, key=key) for t in find_logs(inputs, out)]
    if not tasks:
        raise ValueError(f"no log in {', '.join(map(str, inputs))} (suffixes {', '.join(SUFFIXES)})")
    summary = SummaryWriter(out)
    todo = []
    for task in tasks:
        kept = None if force else completed_row(task)
        if kept is not None:
            summary.add(kept)
        else:
            todo.append(task)
    t0, failed = time.perf_counter(), 0
    say = progress or (lambda _line: None)
    say(f"batch: {len(tasks)} logs, {len(tasks) - len(todo)} complete from an earlier run")
    if todo:
        cluster = None
        if scheduler is None:
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        try:
            with Client(scheduler or cluster, timeout="30s") as client:
                futures = client.map(navigate_one, todo, pure=False)
                by_key = {f.key: t for f, t in zip(futures, todo)}
                for fut in as_completed(futures):
                    try:
                        row = fut.result()
                    except Exception as e:  # the worker died under it: the log's row says so
                        text = f"worker lost: {type(e).__name__}: {e}"
                        row = _row(by_key[fut.key], None, "failed", text, 0.0)
                    summary.add(row)
                    failed += row["status"] == "failed"
                    say(progress_bar(len(summary.rows), len(tasks), failed, time.perf_counter() - t0))
        finally:
            if cluster is not None:
                cluster.close()
    return summary.close()

