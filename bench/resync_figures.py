"""The host across damage, as figures (``make resync-figures``): medians over 5 seeds.

The simulated wheel's drive (the 2 km lap) through the module's traffic, then the host on
it undamaged, with a 10 s outage (frames from 100 to 110 s removed) and with 10 % and 30 %
of its frames lost at random. Prints per seed and the medians: the change of the paper
SINS's final error through the outage (closure on and off), the aided maximum error with
and without it, and the aided final error under random loss as a share of the distance.
The tests (``tests/test_resync.py``) hold the bounds on seed 0; these are the figures the
changelog records.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from evaluation.scoring import Reference
from host_stack.pipeline import run_host
from host_stack.receive import Received
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import simulated
from rotmod.nav.policy import AIDING_MODES
from rotmod.sim import scenario

SEEDS = 5


def _run(frames, cfg, sc):
    fixes = scenario.gnss_fixes(sc) if "gnss" in cfg.updates else ()
    return run_host([Received(m, f"frame {i}") for i, m in enumerate(frames)], cfg, fixes=fixes,
                    keep_records=False).track


def main() -> None:
    keys = ("closure on: final change %", "closure off: final change %", "aided max m", "aided max m, outage",
            "aided final %, 10 % loss", "aided final %, 30 % loss")
    rows: dict[str, list[float]] = {k: [] for k in keys}
    for seed in range(SEEDS):
        sc = scenario.build("field", "wheel", seed=seed)
        frames = list(ModuleEcu(EcuConfig.for_scenario(sc)).run(simulated(sc.samples, sc.pulses)))
        tr = scenario.truth(sc)
        ref = Reference(tr.t, tr.lat, tr.lon, tr.alt)
        cut = [m for m in frames if not 100.0 <= m.timestamp < 110.0]
        for key, closure in ((keys[0], True), (keys[1], False)):
            cfg = dataclasses.replace(sc.nav, closure=closure)
            a = ref.score(_run(frames, cfg, sc))["final_m"]
            b = ref.score(_run(cut, cfg, sc))["final_m"]
            rows[key].append(100.0 * (b - a) / a)
        aided = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
        rows[keys[2]].append(ref.score(_run(frames, aided, sc))["max_m"])
        rows[keys[3]].append(ref.score(_run(cut, aided, sc))["max_m"])
        for share, key in ((0.1, keys[4]), (0.3, keys[5])):
            rng = np.random.default_rng(7 + seed)
            e = ref.score(_run([m for m in frames if rng.random() > share], aided, sc))
            rows[key].append(100.0 * e["final_m"] / e["distance_m"])
        print(f"seed {seed}: " + ", ".join(f"{k} {v[-1]:.2f}" for k, v in rows.items()), flush=True)
    print(f"medians over {SEEDS} seeds: " + ", ".join(f"{k} {np.median(v):.2f}" for k, v in rows.items()))
    print("largest over the seeds: " + ", ".join(f"{k} {np.max(np.abs(v)):.2f}" for k, v in rows.items()))


if __name__ == "__main__":
    main()
