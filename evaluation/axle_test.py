"""Both rear wheels of one car, fused (:class:`rotmod.nav.axle.AxleNavigator`), against each wheel alone.

Holds :func:`run_axle` (one seed of the field route in one mode: the two wheels' scenarios of
:func:`rotmod.sim.scenario.build_axle`, each wheel navigated alone as the ``wheel`` mount is and
scored against its hub, then both through the axle navigator, the axle centre scored against the
vehicle's reference point: :func:`evaluation.field_test.run_axle_mount`) and :func:`axle_medians`
(medians over seeds, the ratios of the fused figures to the single wheels'). The modes are the
field test's (:data:`evaluation.field_test.MODE_UPDATES`, GNSS for the first
:data:`~evaluation.field_test.GNSS_S`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from evaluation.field_test import run_axle_mount, run_mount
from rotmod.nav.axle import SIDES, AxleSettings
from rotmod.sim.scenario import build_axle

FIGURES = ("single_left", "single_right", "fused_centre")


def run_axle(seed: int, mode: str, settings: AxleSettings | None = None) -> dict:
    """One seed in one mode: ``single_left``, ``single_right`` and ``fused_centre``, each with
    ``final_pct`` and ``max_pct``; ``constraints``, the rigid-axle updates made."""
    scs = build_axle(seed)
    out: dict = {}
    for k, sc in zip(SIDES, scs):
        f = run_mount(f"wheel-{k}", mode, scenario=sc).figures
        out[f"single_{k}"] = {"final_pct": f["final_pct"], "max_pct": f["max_pct"]}
    f = run_axle_mount(mode, scenarios=scs, settings=settings).figures
    out["fused_centre"] = {"final_pct": f["final_pct"], "max_pct": f["max_pct"]}
    out["constraints"] = f["axle_constraints"]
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
    from evaluation.results import write_medians

    return write_medians(argv, "axle.json", axle_medians)


if __name__ == "__main__":
    raise SystemExit(main())
