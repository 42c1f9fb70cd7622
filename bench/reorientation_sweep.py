"""The two-position mechanism's cost and its best interval, from a sweep (``make reorientation-sweep``).

The static test's ``reoriented`` configuration (:mod:`rotmod.protocols.static_test`:
horizontal axis at 0.5 rev/s, 300 s, closure as the host runs it) for the MTi-1 and
the LSM9DS1 as the main IMU, the LSM9DS1 (+-2000 dps) standing in over the turns, over
the time in each position. Printed, medians over seeds of the magnitude of each
figure at 300 s:

- the attitude figure of each axis, and their root sum square (the interval that
  minimises it is the best);
- the cost of the auxiliary IMU: the same with an error-free auxiliary IMU, and the
  difference;
- the sequence: ``four`` (0/90/180/270 deg) against ``two`` (0/90 deg) at 20 s;
- the single-axis horizontal turntable with closure as the baseline.

Writes ``out/reorientation-sweep/reorientation_sweep.json`` and ``.png``.
Usage: ``python bench/reorientation_sweep.py [--seeds N] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from evaluation import static_test
from evaluation.metrics import asymptotic
from rotmod.sim.imu_errors import PRESETS, preset

DWELLS_S = (5.0, 10.0, 20.0, 40.0, 80.0)
MAINS = ("mti1", "lsm9ds1")
AUX = "lsm9ds1-2000dps"
PERFECT_AUX = "_error-free-aux"


def one(args: tuple) -> dict:
    """One run: (config, main preset, aux preset, settings changes, seed) -> e (deg) per axis."""
    config, main, aux, changes, seed = args
    if aux == PERFECT_AUX:
        PRESETS[PERFECT_AUX] = preset(AUX).perfect()
    st = dataclasses.replace(static_test.StaticTestSettings(preset=main, aux_preset=aux), **changes)
    run = static_test.simulate_run(config, seed, st)
    dw, da = static_test.run_residuals(run, preset(main), "closure", preset(aux))
    fig = asymptotic(dw, da, st.duration_s)
    return {k: np.abs(v).tolist() for k, v in fig.items()}


def medians(rows: list[dict]) -> dict:
    out = {k: np.median([r[k] for r in rows], axis=0).tolist() for k in rows[0]}
    out["e_rss_deg"] = float(np.median([np.linalg.norm(r["e_deg"]) for r in rows]))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", default="out/reorientation-sweep")
    a = ap.parse_args(argv)
    jobs: dict[str, list[tuple]] = {}
    for main_imu in MAINS:
        jobs[f"{main_imu} horizontal"] = [("horizontal", main_imu, AUX, {}, s) for s in range(a.seeds)]
        for d in DWELLS_S:
            for aux in (AUX, PERFECT_AUX):
                jobs[f"{main_imu} {aux} {d:g}"] = [("reoriented", main_imu, aux, {"reorientation_s": d}, s)
                                                  for s in range(a.seeds)]
        two = {"reorientation_s": 20.0, "sequence": "two"}
        jobs[f"{main_imu} two 20"] = [("reoriented", main_imu, AUX, two, s)
                                      for s in range(a.seeds)]
    flat = [(k, j) for k, js in jobs.items() for j in js]
    results: dict[str, list[dict]] = {k: [] for k in jobs}
    with ProcessPoolExecutor(max_workers=2) as pool:
        for i, ((key, _), r) in enumerate(zip(flat, pool.map(one, [j for _, j in flat]))):
            results[key].append(r)
            if i % 20 == 0:
                print(f"  {i + 1}/{len(flat)} runs", file=sys.stderr, flush=True)
    med = {k: medians(v) for k, v in results.items()}
    summary: dict = {"seeds": a.seeds, "dwells_s": DWELLS_S, "medians": med, "best_dwell_s": {}}
    for main_imu in MAINS:
        base = med[f"{main_imu} horizontal"]
        print(f"\nmain IMU {main_imu}, auxiliary {AUX}; median |e| at 300 s (deg), closure; "
              f"single-axis horizontal: X {base['e_deg'][0]:.3f} Y {base['e_deg'][1]:.3f} "
              f"Z {base['e_deg'][2]:.3f}, "
              f"dV_Z {base['dV_mps'][2]:.2f} m/s")
        print(f"{'dwell s':>8s}{'e X':>9s}{'e Y':>9s}{'e Z':>9s}{'rss':>9s}{'dV Z m/s':>10s}"
              f"{'rss, error-free aux':>22s}{'aux cost':>10s}")
        for d in DWELLS_S:
            m, p = med[f"{main_imu} {AUX} {d:g}"], med[f"{main_imu} {PERFECT_AUX} {d:g}"]
            print(f"{d:8g}{m['e_deg'][0]:9.3f}{m['e_deg'][1]:9.3f}{m['e_deg'][2]:9.3f}{m['e_rss_deg']:9.3f}"
                  f"{m['dV_mps'][2]:10.2f}{p['e_rss_deg']:22.3f}{m['e_rss_deg'] - p['e_rss_deg']:10.3f}")
        best = min(DWELLS_S, key=lambda d: med[f"{main_imu} {AUX} {d:g}"]["e_rss_deg"])
        summary["best_dwell_s"][main_imu] = best
        two, four = med[f"{main_imu} two 20"], med[f"{main_imu} {AUX} 20"]
        print(f"best interval: {best:g} s.  sequence at 20 s: four rss {four['e_rss_deg']:.3f} deg, "
              f"dV_Z {four['dV_mps'][2]:.2f} m/s; two rss {two['e_rss_deg']:.3f} deg, "
              f"dV_Z {two['dV_mps'][2]:.2f} m/s")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "reorientation_sweep.json").write_text(json.dumps(summary, indent=1))
    plot(med, out / "reorientation_sweep.png")
    print(f"\nwrote {out / 'reorientation_sweep.json'} and {out / 'reorientation_sweep.png'}")
    return 0


def plot(med: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, main_imu in zip(axs, MAINS):
        for aux, style in ((AUX, "-o"), (PERFECT_AUX, "--s")):
            ax.plot(DWELLS_S, [med[f"{main_imu} {aux} {d:g}"]["e_rss_deg"] for d in DWELLS_S], style,
                    label="LSM9DS1 standing in" if aux == AUX else "error-free auxiliary IMU")
        ax.axhline(med[f"{main_imu} horizontal"]["e_rss_deg"], color="grey", ls=":", label="single axis")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("time in each position (s)")
        ax.set_ylabel("median |e| at 300 s, root sum square of X, Y, Z (deg)")
        ax.set_title(f"main IMU {main_imu}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
