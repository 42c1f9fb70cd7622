"""A WID trial damaged the ways real recordings are: every defect reason in every wheel file.

Holds :func:`damage_trial`: a copy of a trial whose ``IMUk.csv`` each get a row of NaN and -Inf
at the time stamp of the row before, a repeated row, a time stamp going back, a saturated gyro
sample, a 1.58 s gap and, over their last fifth, half the sample rate (the other files copied as
they are). What ``tests/test_recording_defects.py`` and ``make results`` run the product on.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from evaluation.wid.run import WHEELS, run_wheel
from host_stack.outputs import write_json
from module_fw.recording_defects import DEFECT_REASONS

GAP_S = 1.58  #: s, the gap (a trial outside the two shipped has one this long)


def _damage_rows(lines: list[str], rate_hz: float, kinds: frozenset[str], gap_at: float) -> list[str]:
    """The lines of one file, damaged in ``kinds`` (the two header lines stay as they are)."""
    head, rows = lines[:2], lines[2:]
    n = len(rows)
    cells = [r.rstrip("\n").split(",") for r in rows]
    col = {name.strip(): i for i, name in enumerate(lines[1].rstrip("\n").split(","))}
    out = [list(c) for c in cells]

    def at(share: float) -> int:
        return int(share * n)

    if "non_finite" in kinds:  # NaN and -Inf at the time stamp of the row before
        k = at(0.30)
        bad = list(out[k - 1])
        for name, value in (("Gyr_X", "NaN"), ("Gyr_Z", "-Inf"), ("Acc_Y", "NaN")):
            bad[col[name]] = value
        out.insert(k, bad)
    if "repeated_time" in kinds:  # the same row twice
        k = at(0.35)
        out.insert(k, list(out[k - 1]))
    if "time_backwards" in kinds:  # back by two samples
        k = at(0.40)
        out[k][col["SampleTimeFine"]] = out[k - 3][col["SampleTimeFine"]]
    if "saturated" in kinds:  # the DOT's range
        out[at(0.45)][col["Gyr_Y"]] = " 2000.0"
    if "gap" in kinds:
        k = at(gap_at)
        del out[k:k + round(GAP_S * rate_hz)]
    if "rate_change" in kinds:  # the logger falls back to half its rate
        k = at(0.80)
        out[k:] = out[k::2]
    return head + [",".join(c) + "\n" for c in out]


def damage_trial(trial: str | Path, out: str | Path, rate_hz: float = 120.0,
                 kinds: tuple[str, ...] = DEFECT_REASONS, gap_at: float = 0.55) -> Path:
    """A copy of ``trial`` in ``out`` (made), damaged in ``kinds``, the gap at the share ``gap_at`` of
    each file's rows; returns ``out``."""
    trial, out = Path(trial), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for f in trial.iterdir():
        if f.is_file() and f.stem in WHEELS:
            lines = f.read_text().splitlines(keepends=True)
            (out / f.name).write_text("".join(_damage_rows(lines, rate_hz, frozenset(kinds), gap_at)))
        elif f.is_file():
            shutil.copy(f, out / f.name)
    return out


GAP_SHARES = (0.35, 0.45, 0.55, 0.65, 0.75)  #: where :func:`gap_sweep` puts the gap (share of the rows)


def gap_sweep(trial: str | Path, out: str | Path, wheels: tuple[str, ...]) -> dict:
    """``wheels`` of ``trial`` with the gap alone at each of :data:`GAP_SHARES`: their end and maximum
    error (% of distance), by wheel and share; written to ``out/gap_sweep.json``."""
    trial, out = Path(trial), Path(out)
    result: dict = {"trial": trial.name, "gap_s": GAP_S, "shares": list(GAP_SHARES), "wheels": {}}
    for share in GAP_SHARES:
        damaged = damage_trial(trial, out / f"gap{share:.2f}" / trial.name, kinds=("gap",), gap_at=share)
        for wheel in wheels:
            rep = run_wheel(damaged, wheel, out / f"gap{share:.2f}" / wheel, say=lambda _: None)
            result["wheels"].setdefault(wheel, []).append([rep["final_pct"], rep["max_pct"]])
    write_json(out / "gap_sweep.json", result)
    return result


def main(argv: list[str] | None = None) -> int:
    """``python -m evaluation.wid.damage TRIAL OUT [--sweep [WHEEL...]]``: a damaged copy of TRIAL in
    OUT, or with ``--sweep`` the gap sweep of the wheels named (none: the rear ones, from
    ``OUT/wheels.json`` of a ``rotmod wid --wheel all`` there)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print(main.__doc__, file=sys.stderr)
        return 2
    if len(args) > 2 and args[2] == "--sweep":
        wheels = tuple(args[3:]) or tuple(json.loads((Path(args[1]) / "wheels.json").read_text())["rear"])
        res = gap_sweep(args[0], args[1], wheels)
        print(json.dumps(res["wheels"]))
    else:
        print(damage_trial(args[0], args[1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
