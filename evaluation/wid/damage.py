"""A WID trial damaged the ways real recordings are: every defect reason in every wheel file.

Holds :func:`damage_trial`: a copy of a trial whose ``IMUk.csv`` each get a row of NaN and -Inf
at the time stamp of the row before, a repeated row, a time stamp going back, a saturated gyro
sample, a 1.58 s gap and, over their last fifth, half the sample rate (the other files copied as
they are). What ``tests/test_recording_defects.py`` and ``make results`` run the product on.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from evaluation.wid.run import WHEELS
from module_fw.recording_defects import DEFECT_REASONS

GAP_S = 1.58  #: s, the gap (a trial outside the two shipped has one this long)


def _damage_rows(lines: list[str], rate_hz: float, kinds: frozenset[str]) -> list[str]:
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
        k = at(0.55)
        del out[k:k + round(GAP_S * rate_hz)]
    if "rate_change" in kinds:  # the logger falls back to half its rate
        k = at(0.80)
        out[k:] = out[k::2]
    return head + [",".join(c) + "\n" for c in out]


def damage_trial(trial: str | Path, out: str | Path, rate_hz: float = 120.0,
                 kinds: tuple[str, ...] = DEFECT_REASONS) -> Path:
    """A copy of ``trial`` in ``out`` (made), damaged in ``kinds``; returns ``out``."""
    trial, out = Path(trial), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for f in trial.iterdir():
        if f.is_file() and f.stem in WHEELS:
            lines = f.read_text().splitlines(keepends=True)
            (out / f.name).write_text("".join(_damage_rows(lines, rate_hz, frozenset(kinds))))
        elif f.is_file():
            shutil.copy(f, out / f.name)
    return out
