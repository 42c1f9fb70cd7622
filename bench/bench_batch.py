"""Benchmark of ``rotmod batch`` (``make bench``).

Prints, for one corpus of simulated two-lap wheel drives navigated as ``rotmod navigate`` would
(every output written, scored on each drive's truth):
- the corpus' wall time with 1 and with 2 Dask worker processes on a ``LocalCluster``, the
  workers started (and their imports made) before the clock starts, the best of two runs each,
  interleaved, and the ratio of the two;
- what that throughput makes of a 1,000-hour corpus: worker-hours, and hours on N machines
  with as many workers as this one (docs/batch.md).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from dask.distributed import Client, LocalCluster

from evaluation.batch import run_batch
from module_fw import simulation
from rotmod.sim import scenario

LOGS, LAPS = 8, 2
CORPUS_HOURS = 1000.0


def _warm() -> bool:
    import matplotlib.pyplot  # noqa: F401

    import evaluation.batch
    import evaluation.offline  # noqa: F401

    return True


def timed(corpus: Path, out: Path, workers: int) -> tuple[float, list[dict]]:
    """Seconds to navigate ``corpus`` on ``workers`` warmed processes, and its rows."""
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(_warm)
        t0 = time.perf_counter()
        rows = run_batch([corpus], out, scheduler=cluster.scheduler_address, force=True)
        return time.perf_counter() - t0, rows


def main() -> None:
    tmp = Path(tempfile.mkdtemp(prefix="rotmod-bench-batch-"))
    t = time.perf_counter()
    for seed in range(LOGS):
        sc = scenario.build("field", "wheel", seed=seed, laps=LAPS)
        simulation.write(sc, tmp / "corpus" / f"drive{seed}")
    built = time.perf_counter() - t
    times: dict[int, float] = {1: float("inf"), 2: float("inf")}
    rows: list[dict] = []
    for workers in (1, 2, 1, 2):  # interleaved, the best of two each: the machine's speed drifts
        took, got = timed(tmp / "corpus", tmp / f"w{workers}", workers)
        times[workers] = min(times[workers], took)
        assert [r["status"] for r in got] == ["ok"] * LOGS, "a log of the corpus failed"
        rows = got
    one, two = times[1], times[2]
    drive_s = sum(r["module_time_s"] for r in rows)
    print(f"batch corpus: {LOGS} wheel drives of {LAPS} laps, {drive_s / 3600:.2f} h of module time "
          f"(built in {built:.0f} s)")
    print(f"batch, 1 worker:  {one:.1f} s ({drive_s / one:.0f}x real time)")
    print(f"batch, 2 workers: {two:.1f} s ({drive_s / two:.0f}x real time); 2 workers / 1: {one / two:.2f}x")
    worker_h = CORPUS_HOURS / (drive_s / one)
    per_machine = drive_s / two  # this machine's rate with its two workers
    hours = ", ".join(f"{n} machine{'s' if n > 1 else ''} {CORPUS_HOURS / per_machine / n:.2f} h"
                      for n in (1, 10, 100))
    print(f"a {CORPUS_HOURS:,.0f}-hour corpus at these rates: {worker_h:.1f} worker-hours; {hours} "
          "(machines like this one, two workers each)")


if __name__ == "__main__":
    main()
