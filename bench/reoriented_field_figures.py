"""The reoriented platform's road figures (``python bench/reoriented_field_figures.py``).

Medians over seeds of the field route's horizontal error at the end (% of distance) and the
time to 100 m, the paper's SINS and aided, for the reoriented longitudinal platform as it is
(20 s stays, four positions, 0.5 s moves, the LSM9DS1 standing in) and with one thing changed:
an error-free auxiliary IMU, two positions, 0.25 s moves, 60 s stays (10 seeds each); then
error-free sensors with four and with two positions (4 seeds), and the accelerometer's turn-on
bias as the only error, single axis against reoriented with an error-free stand-in (3 seeds).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from evaluation.field_test import run_mount
from rotmod.sim import imu_errors, scenario
from rotmod.sim.imu_errors import SensorSpec, preset

PERFECT_AUX, PERFECT_MAIN, ACCEL_BIAS = "_error-free-aux", "_error-free-main", "_accel-bias-only"


def _presets() -> None:
    imu_errors.PRESETS[PERFECT_AUX] = preset(scenario.AUX_PRESET).perfect()
    m = preset("mti1")
    imu_errors.PRESETS[PERFECT_MAIN] = m.perfect()
    imu_errors.PRESETS[ACCEL_BIAS] = dataclasses.replace(
        m, gyro=SensorSpec(range=m.gyro.range),
        accel=SensorSpec(range=m.accel.range, bias_repeatability=m.accel.bias_repeatability))


def figures(mount: str, seeds: int, modes: tuple[str, ...] = ("paper", "aided"), preset_name: str = "mti1",
            aux: str = scenario.AUX_PRESET, **schedule: object) -> dict[str, dict[str, float]]:
    """Medians over ``seeds`` of the end error (%), the maximum (%) and the time to 100 m (s)."""
    reo = dataclasses.replace(scenario.REORIENTED, **schedule)
    rows: dict[str, list] = {m: [] for m in modes}
    for seed in range(seeds):
        sc = scenario.build("field", mount, seed, preset_name, aux_preset=aux, reorientation=reo)
        for mode in modes:
            f = run_mount(mount, mode, scenario=sc).figures
            rows[mode].append((f["final_pct"], f["max_pct"], f["autonomy_100m_s"] or np.inf))
    return {m: dict(zip(("final_pct", "max_pct", "to_100m_s"), np.median(np.array(r), axis=0).tolist()))
            for m, r in rows.items()}


def show(what: str, res: dict) -> None:
    print(what + ": " + "; ".join(f"{m} {v['final_pct']:.2f} % end, {v['max_pct']:.2f} % max, "
                                  f"{v['to_100m_s']:.1f} s to 100 m" for m, v in res.items()), flush=True)


def main() -> int:
    _presets()
    show("single axis (longitudinal), 10 seeds", figures("longitudinal", 10))
    show("reoriented, 10 seeds", figures("reoriented", 10))
    show("reoriented, error-free auxiliary IMU, 10 seeds", figures("reoriented", 10, aux=PERFECT_AUX))
    show("reoriented, two positions, 10 seeds", figures("reoriented", 10, sequence="two"))
    show("reoriented, 0.25 s moves, 10 seeds", figures("reoriented", 10, turn_s=0.25))
    show("reoriented, 60 s stays, 10 seeds", figures("reoriented", 10, dwell_s=60.0))
    for seq in ("four", "two"):
        show(f"reoriented, error-free sensors, {seq} positions, 4 seeds",
             figures("reoriented", 4, ("paper",), PERFECT_MAIN, PERFECT_AUX, sequence=seq))
    show("single axis, accelerometer bias only, 3 seeds", figures("longitudinal", 3, ("paper",), ACCEL_BIAS))
    show("reoriented, accelerometer bias only, error-free auxiliary IMU, 3 seeds",
         figures("reoriented", 3, ("paper",), ACCEL_BIAS, PERFECT_AUX))
    return 0


if __name__ == "__main__":
    sys.exit(main())
