"""The heading found from the GNSS course, as figures: medians over 5 seeds.

The simulated wheel, aided (GNSS for the first 30 s), its heading given 150 deg wrong with a
10 deg uncertainty: the filter alone, and with the heading found from the GNSS course
(``heading_from_gnss``). Prints the final and maximum horizontal error as % of distance
per seed and the medians; ``tests/test_field_test.py`` holds the bounds on seed 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from evaluation.field_test import GNSS_S, MODE_UPDATES, core_navigation, score
from rotmod.sim.scenario import build

SEEDS = 5
OFFSET = np.deg2rad(150.0)


def main() -> None:
    rows: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    for seed in range(SEEDS):
        sc = build("field", "wheel", seed)
        for found in (False, True):
            cfg = dataclasses.replace(sc.nav, updates=MODE_UPDATES["aided"], gnss_until=GNSS_S,
                                      heading=sc.nav.heading + OFFSET, heading_sigma=np.deg2rad(10.0),
                                      heading_from_gnss=found)
            run = dataclasses.replace(sc, nav=cfg)
            f = score(run, core_navigation(run))[0]
            rows[found].append((f["final_pct"], f["max_pct"]))
            print(f"seed {seed}, {'from the GNSS course' if found else 'filter alone'}: final "
                  f"{f['final_pct']:.3f} %, max {f['max_pct']:.3f} %", flush=True)
    for found, label in ((False, "filter alone"), (True, "from the GNSS course")):
        med = np.median(np.array(rows[found]), axis=0)
        print(f"{label}: medians over {SEEDS} seeds: final {med[0]:.3f} %, max {med[1]:.3f} %")


if __name__ == "__main__":
    main()
