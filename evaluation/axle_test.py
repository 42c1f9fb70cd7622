"""Both rear wheels of one car, fused (:class:`rotmod.nav.axle.AxleNavigator`), against each wheel alone.

Holds :func:`run_axle` (one seed of the field route in one mode: the two wheels' scenarios of
:func:`rotmod.sim.scenario.build_axle`, each wheel navigated alone as the ``wheel`` mount is, then
both through the axle navigator, every track scored against its hub's truth and the fused one's
axle centre against the centre's) and :func:`axle_medians` (medians over seeds, the ratios of
the fused figures to the single wheels'). The modes are the field test's
(:data:`evaluation.field_test.MODE_UPDATES`, GNSS for the first :data:`~evaluation.field_test.GNSS_S`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from evaluation.field_test import GNSS_S, MODE_UPDATES, scenario_increments
from evaluation.metrics import path_length
from rotmod import earth
from rotmod.nav.axle import SIDES, AxleNavigator, AxleSettings
from rotmod.nav.navigator import LevelledNavigator
from rotmod.sim.imu_sim import axis_point_truth
from rotmod.sim.scenario import Scenario, build_axle, gnss_fixes
from rotmod.types import NavState

FIGURES = ("single_left", "single_right", "fused_centre")


def _error_ned(sc: Scenario, states: list[NavState]) -> tuple[NDArray, NDArray, float]:
    """Times, the horizontal error (north, east; m) of ``states`` against the hub's truth, distance (m)."""
    t = np.array([s.t for s in states])
    truth = axis_point_truth(sc.traj, sc.mount, t)
    lat, lon = np.array([s.lat for s in states]), np.array([s.lon for s in states])
    d = earth.lla_difference_ned(lat, lon, 0.0, truth.lat, truth.lon, 0.0)[:, :2]
    return t, d, float(path_length(truth.lat, truth.lon, truth.alt)[-1])


def _shares(hz: NDArray, distance: float) -> dict:
    return {"final_pct": float(100 * hz[-1] / distance), "max_pct": float(100 * hz.max() / distance)}


def run_axle(seed: int, mode: str, settings: AxleSettings | None = None) -> dict:
    """One seed in one mode: ``single_left``, ``single_right`` and ``fused_centre``, each with
    ``final_pct`` and ``max_pct``; ``constraints``, the rigid-axle updates made."""
    left, right = build_axle(seed, updates=MODE_UPDATES[mode],
                             gnss_until=GNSS_S if "gnss" in MODE_UPDATES[mode] else float("inf"))
    fixes = gnss_fixes(right) if "gnss" in MODE_UPDATES[mode] else []  # one receiver on the car
    scs = {"left": left, "right": right}
    incs = {k: list(scenario_increments(sc)) for k, sc in scs.items()}
    out: dict = {}
    for k in SIDES:
        nav = LevelledNavigator(scs[k].nav)
        for f in fixes:
            nav.add_fix(f)
        states = [s for x in incs[k] for s in nav.add(x)] + nav.finish()
        _, d, dist = _error_ned(scs[k], states)
        out[f"single_{k}"] = _shares(np.hypot(d[:, 0], d[:, 1]), dist)
    axle = AxleNavigator(left.nav, right.nav, settings or AxleSettings())
    for f in fixes:
        axle.add_fix(f)
    fused: dict[str, list[NavState]] = {k: [] for k in SIDES}
    for side, x in sorted(((k, x) for k in SIDES for x in incs[k]), key=lambda p: p[1].t1):
        fused[side] += axle.add(side, x)
    for k in SIDES:
        fused[k] += axle.finish(k)
    (tl, dl, _), (tr, dr, dist) = (_error_ned(scs[k], fused[k]) for k in SIDES)
    left_at_right = np.column_stack([np.interp(tr, tl, dl[:, i]) for i in range(2)])
    centre = 0.5 * (left_at_right + dr)  # the axle centre's error, at the right wheel's times
    out["fused_centre"] = _shares(np.hypot(centre[:, 0], centre[:, 1]), dist)
    out["constraints"] = axle.constraints
    return out


def axle_medians(seeds: int, modes: tuple[str, ...] = ("constrained", "aided"),
                 progress: Callable[[str], None] | None = None) -> dict:
    """Medians over ``seeds`` per mode of each figure, and ``fused_over_single``: the fused centre's
    median maximum error over the single right wheel's (the ``wheel`` mount's)."""
    out = {}
    for mode in modes:
        runs = []
        for seed in range(seeds):
            runs.append(run_axle(seed, mode))
            if progress:
                progress(f"rear axle {mode}: seed {seed + 1}/{seeds}")
        med = {f: {k: float(np.median([r[f][k] for r in runs])) for k in ("final_pct", "max_pct")}
               for f in FIGURES}
        med["fused_over_single"] = med["fused_centre"]["max_pct"] / med["single_right"]["max_pct"]
        out[mode] = med
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m evaluation.axle_test OUT [SEEDS]``: :func:`axle_medians` into ``OUT/axle.json``."""
    import sys

    from host_stack.outputs import write_json

    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0])
    seeds = int(args[1]) if len(args) > 1 else 10
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "axle.json", {"seeds": seeds, "medians": axle_medians(seeds, progress=print)})
    print(f"wrote {out / 'axle.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
