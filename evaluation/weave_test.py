"""The weave route at the platform's revolution rate: what a per-revolution output cannot follow.

Holds :func:`run_weave` (one seed: the vertical platform on the weave route of
:func:`rotmod.sim.trajectory.weave_route`, turned at a given rate, navigated as ``rotmod navigate``
does by default without GNSS, the ``constrained`` mode, scored against the axis point's truth) and
:func:`weave_medians` (medians over seeds at each rate, with the preset's errors and error-free:
the error-free figure is the aliasing alone), one increment a revolution and with :data:`SECTORS`
sectors. The source paper names the limitation: its output comes once a revolution, so a
manoeuvre faster than half the revolution rate is not seen; sector increments remove it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from evaluation.field_test import run_mount
from rotmod.sim import imu_errors
from rotmod.sim.scenario import build

RATES = (0.5, 4.0)  #: rev/s: the paper's turntable rate (one revolution a weave), and its platform's
SECTORS = (1, 8)  #: a revolution's sectors: one increment a revolution, and eight
FIGURES = ("max_m", "max_pct", "final_m", "records")


def run_weave(seed: int, rotation_hz: float, error_free: bool = False, mode: str = "constrained",
              sectors: int = 1) -> dict:
    """One seed at ``rotation_hz`` (rev/s) with ``sectors`` a revolution: the maximum and final
    horizontal error (m, % of the distance) and the navigation records (one a sector)."""
    spec = imu_errors.preset("mti1").perfect() if error_free else None
    sc = build("field", "vertical", seed, route="weave", rotation_hz=rotation_hz, spec=spec,
               closure=not error_free, sectors=sectors)
    r = run_mount("vertical", mode, scenario=sc)
    return {"max_m": r.figures["max_m"], "max_pct": r.figures["max_pct"], "final_m": r.figures["final_m"],
            "records": len(r.nav.t) - 1}


def weave_medians(seeds: int, rates: tuple[float, ...] = RATES,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Medians over ``seeds`` of each figure, by rate (rev/s, as text), by sensors (``mti1``,
    ``error_free``) and by sectors a revolution (as text), with ``ratio_max``: each seed's maximum
    error with sectors over its own without, their median."""
    out: dict = {}
    for hz in rates:
        out[f"{hz:g}"] = {}
        for sensors, error_free in (("mti1", False), ("error_free", True)):
            by = out[f"{hz:g}"][sensors] = {}
            runs = {n: [run_weave(seed, hz, error_free, sectors=n) for seed in range(seeds)] for n in SECTORS}
            for n, rows in runs.items():
                by[str(n)] = {f: float(np.median([r[f] for r in rows])) for f in FIGURES}
                by[str(n)]["ratio_max"] = float(np.median([r["max_m"] / one["max_m"]
                                                           for r, one in zip(rows, runs[1])]))
            if progress:
                progress(f"weave at {hz:g} rev/s, {sensors}: {seeds} seeds")
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m evaluation.weave_test [OUT [SEEDS]]``: :func:`weave_medians` into ``OUT/weave.json``
    (``out/weave`` by default)."""
    from evaluation.results import write_medians

    return write_medians(argv, "weave.json", weave_medians, default_out="out/weave")


if __name__ == "__main__":
    raise SystemExit(main())
