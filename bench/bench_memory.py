"""Memory benchmark (``make bench``): the host's peak memory against the drive's length.

Prints the maximum resident set size of a process navigating a 1-lap (5 min) and a
20-lap (1 h 40 min) log of the wheel, the outputs written as on the command line
(``rotmod navigate``: nav.csv, GPX, report, plot), and the difference: the target is
at most 20 MB more for the 20 laps. Each run is its own process, so neither sees the
other's memory (its VmHWM: the parent's peak, the simulation's, does not carry over); the
baseline is the 1-lap run of the same invocation.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dbc import candump
from module_fw import simulation
from rotmod.sim import scenario

CHILD = """
import resource, sys
from pathlib import Path
from host_stack.front_end import LogFile
from host_stack.pipeline import run_host
from rotmod.sim import scenario
cfg = scenario.build("field", "wheel", seed=0, laps=1).nav  # the start is the same for any laps
run = run_host(LogFile(Path(sys.argv[1])), cfg, sys.argv[2], keep_records=False)
# VmHWM, the peak of this process's own memory: ru_maxrss would carry the parent's over exec;
# the front-end worker's (forked: the pages it shares with this one counted in both) from the
# children's ru_maxrss once it has been joined
hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM:")).split()[1]
print(hwm, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, len(run.track))
"""


def peak_rss_mb(log: Path, out: Path) -> tuple[float, float, int]:
    """Peak RSS (MB) of a process navigating ``log`` as ``rotmod navigate`` does, of its front-end
    worker, and the navigation records."""
    res = subprocess.run([sys.executable, "-c", CHILD, str(log), str(out)], check=True,
                         capture_output=True, text=True)
    kb, worker_kb, n = res.stdout.split()
    return int(kb) / 1024.0, int(worker_kb) / 1024.0, int(n)


def main() -> None:
    tmp = Path(tempfile.mkdtemp(prefix="rotmod-bench-mem-"))
    rows = {}
    for laps in (1, 20):
        t = time.perf_counter()
        sc = scenario.build("field", "wheel", seed=0, laps=laps)
        log = tmp / f"laps{laps}.log"
        n = candump.write_log(simulation.ecu_frames(sc), log)
        del sc
        print(f"{laps}-lap log: {n} frames, {log.stat().st_size / 1e6:.0f} MB (built in "
              f"{time.perf_counter() - t:.0f} s)", flush=True)
        rows[laps] = peak_rss_mb(log, tmp / f"out{laps}")
    (a, wa, na), (b, wb, nb) = rows[1], rows[20]
    print(f"host peak memory (max RSS): 1 lap {a:.0f} MB ({na} records), 20 laps {b:.0f} MB ({nb} records): "
          f"{b - a:+.1f} MB for 19 more laps, {(b - a) / 19:.2f} MB a lap; target at most +20 MB")
    print(f"its front-end worker (forked, sharing the host's pages): 1 lap {wa:.0f} MB, 20 laps {wb:.0f} MB: "
          f"{wb - wa:+.1f} MB")


if __name__ == "__main__":
    main()
