"""The WID clock alignment and what the figures owe to it: every trial and wheel.

For each wheel of each trial under ``$ROTMOD_WID_DIR`` (default ``../shared/data/wid``): the
IMU-to-GNSS clock offset from the two records' first 0.3 m of motion (``threshold``), from the
fit of the fixes over the start of motion (``fit``, what ``rotmod wid`` uses), and a check
the navigation cannot have: the GNSS speed over the whole drive fitted to the wheel's
(``whole drive``). Then the error at the end (% of distance) with each, and with the fitted
offset moved by -0.1 and +0.1 s; last, the rear wheels' error with the fit's own settings
changed (its span 3 and 8 m instead of 5, its loss scale 0.05 and 0.3 m instead of 0.1). Real
data: one run per trial and wheel, no seeds. The WID alignment figures of the changelog are this
script's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.optimize import least_squares

from evaluation.wid.reader import read_wid, read_wid_gnss
from evaluation.wid.reference import clean_track, fit_clock_offset
from module_fw.recording import wheel_distance
from rotmod import earth

WID = Path(os.environ.get("ROTMOD_WID_DIR", "../shared/data/wid"))
TRIALS = ("trial06", "trial10")
WHEELS = ("IMU1", "IMU2", "IMU3", "IMU4")
RADIUS = 0.288  #: m, the car's rolling radius (``rotmod wid``'s default, given to it explicitly)
SPEED_SMOOTH_S = 0.2  #: the wheel's speed is averaged over this, s (the fixes come at ~5 Hz)
SPEED_LOSS = 0.3  #: m/s: the soft-L1 scale of the speed fit (a fix that jumped)
REAR = ("IMU2", "IMU4")  #: what ``rotmod wid --wheel all`` finds on both trials
FIT_VARIANTS = {"span 3 m": {"span": 3.0}, "span 8 m": {"span": 8.0},
                "loss 0.05 m": {"loss_scale": 0.05}, "loss 0.3 m": {"loss_scale": 0.3}}


def fit_variant(trial: Path, wheel: str, **settings: float) -> float:
    """The fitted offset (s) with the fit's settings changed."""
    rec = read_wid(trial / f"{wheel}.csv")
    fixes, t_rows, distance_rows = read_wid_gnss(trial / "GNSS.csv")
    return fit_clock_offset(fixes, t_rows, distance_rows, rec.t, wheel_distance(rec, RADIUS), **settings)


def whole_drive_offset(trial: Path, wheel: str, guess: float) -> float:
    """The offset (s) at which the GNSS speed over the whole drive (fix to fix, outliers off)
    best matches the wheel's rolled speed times a free scale."""
    rec = read_wid(trial / f"{wheel}.csv")
    rolled = wheel_distance(rec, RADIUS)
    fixes, _, _ = read_wid_gnss(trial / "GNSS.csv")
    t = np.array([f.t for f in fixes])
    ned = earth.lla_difference_ned(np.array([f.lat for f in fixes]), np.array([f.lon for f in fixes]), 0.0,
                                   fixes[0].lat, fixes[0].lon, 0.0)
    north, east = clean_track(ned[:, 0], ned[:, 1])
    dt = np.diff(t)
    mid, v_gnss = 0.5 * (t[1:] + t[:-1]), np.hypot(np.diff(north), np.diff(east)) / dt
    keep = dt < 0.5  # a gap in the fixes is no speed
    v_wheel = uniform_filter1d(np.gradient(rolled, rec.t), max(1, int(SPEED_SMOOTH_S * 120)))

    def residual(p: np.ndarray) -> np.ndarray:
        offset, scale = p
        return v_gnss[keep] - (1.0 + scale) * np.interp(mid[keep] - offset, rec.t, v_wheel)

    return float(least_squares(residual, [guess, 0.0], loss="soft_l1", f_scale=SPEED_LOSS).x[0])


def wid(trial: Path, wheel: str, out: Path, *options: str) -> dict:
    """``rotmod wid`` on one wheel (the command, as a user runs it): its report."""
    cmd = [sys.executable, "-m", "rotmod_cli.main", "wid", str(trial), "--wheel", wheel, "--out", str(out),
           "--wheel-radius", str(RADIUS), *options]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {done.stderr.strip()}")
    return json.loads((out / "report.json").read_text())


def end_pct(trial: Path, wheel: str, out: Path, *options: str) -> float:
    """``rotmod wid`` on one wheel: its error at the end, % of distance."""
    return float(wid(trial, wheel, out, *options)["final_pct"])


def main() -> None:
    if not WID.exists():
        sys.exit(f"no WID recordings under {WID} (set ROTMOD_WID_DIR)")
    print("trial   wheel  offset s: threshold   fit  whole drive | end %: threshold   fit  fit-0.1  fit+0.1"
          "  whole drive")
    with tempfile.TemporaryDirectory() as tmp:
        for name in TRIALS:
            trial = WID / name
            for wheel in WHEELS:
                out = Path(tmp) / name / wheel
                runs = {a: wid(trial, wheel, out / a, "--clock-align", a) for a in ("threshold", "fit")}
                ref = {a: r["imu_to_gnss_offset_s"] for a, r in runs.items()}
                check = whole_drive_offset(trial, wheel, ref["fit"])
                pct = [runs[a]["final_pct"] for a in ("threshold", "fit")]
                pct += [end_pct(trial, wheel, out, "--clock-offset", f"{ref['fit'] + d:.6f}")
                        for d in (-0.1, 0.1)]
                pct.append(end_pct(trial, wheel, out, "--clock-offset", f"{check:.6f}"))
                print(f"{name} {wheel}   {ref['threshold']:+16.3f} {ref['fit']:+6.3f} {check:+10.3f}   |"
                      f" {pct[0]:14.2f} {pct[1]:5.2f} {pct[2]:8.2f} {pct[3]:8.2f} {pct[4]:10.2f}", flush=True)
        print("\nrear wheels, end % with the fit's settings changed:")
        for label, settings in FIT_VARIANTS.items():
            row = []
            for name in TRIALS:
                for wheel in REAR:
                    offset = f"{fit_variant(WID / name, wheel, **settings):.6f}"
                    pct = end_pct(WID / name, wheel, Path(tmp) / "v", "--clock-offset", offset)
                    row.append(f"{name} {wheel} {pct:.2f}")
            print(f"  {label:12s} " + "  ".join(row), flush=True)


if __name__ == "__main__":
    main()
