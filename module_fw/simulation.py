"""The module ECU on a simulated scenario: its traffic, and the files a drive leaves.

Holds :func:`ecu_frames` (the module's frames for a scenario, in module time
order) and :func:`write` (``module.log`` as a candump ``-L`` log, ``truth.csv``,
``gnss.csv`` and ``scenario.json``, everything ``rotmod simulate`` writes).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import can

from dbc import candump
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import simulated
from rotmod.sim.scenario import Scenario, write_reference_files, write_scenario_file


def ecu_frames(sc: Scenario) -> Iterator[can.Message]:
    """The module's traffic for the scenario, stamped in module time."""
    return ModuleEcu(EcuConfig.for_scenario(sc)).run(simulated(sc.samples, sc.pulses, sc.aux_samples))


def write(sc: Scenario, out_dir: str | Path, channel: str = "can0") -> dict[str, Path]:
    """Write ``module.log``, ``truth.csv``, ``gnss.csv`` and ``scenario.json`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "module.log"
    n = candump.write_log(ecu_frames(sc), log, channel=channel)
    paths = {"log": log, **write_reference_files(sc, out)}
    paths["scenario"] = write_scenario_file(sc, out / "scenario.json", n)
    return paths
