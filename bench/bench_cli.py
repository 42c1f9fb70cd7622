"""Benchmark of the command line's start-up (``make bench``): ``rotmod --help`` beside ``import numpy``.

The command line imports heavy libraries only where a command uses them, so that ``--help`` and
argument errors answer at once. Prints the best of several runs of each, measured side by side in
one run (interleaved, so that the machine's load falls on both alike), and their ratio; the
target is at most 2.5 times numpy's import.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

RUNS = 7
ROTMOD = Path(sys.executable).with_name("rotmod")


def best(commands: dict[str, list[str]], runs: int = RUNS) -> dict[str, float]:
    """The best wall time (s) of each command over ``runs`` interleaved runs."""
    out = dict.fromkeys(commands, float("inf"))
    for _ in range(runs):
        for name, cmd in commands.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            out[name] = min(out[name], time.perf_counter() - t0)
    return out


def main() -> None:
    times = best({"python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
                  "rotmod --help": [str(ROTMOD), "--help"],
                  "rotmod navigate --help": [str(ROTMOD), "navigate", "--help"]})
    base = times["python -c 'import numpy'"]
    print(f"command-line start-up, best of {RUNS} interleaved runs:")
    for name, t in times.items():
        print(f"  {name:28s} {1000 * t:7.1f} ms   {t / base:5.2f} x numpy's import")


if __name__ == "__main__":
    main()
