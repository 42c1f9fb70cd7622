"""The module ECU on a simulated scenario: its traffic, and the files a drive leaves.

Holds :func:`ecu_frames` (the module's frames for a scenario, in module time
order; both modules' of an axle, on one bus) and :func:`write` (``module.log`` as a
candump ``-L`` log, ``truth.csv``, ``gnss.csv`` and ``scenario.json``, everything
``rotmod simulate`` writes).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Iterator
from pathlib import Path

import can

from dbc import candump
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import simulated
from rotmod.sim.scenario import AxleScenario, Scenario, write_reference_files, write_scenario_file


def ecu_frames(sc: Scenario | AxleScenario, key: bytes | None = None, **changes: object
               ) -> Iterator[can.Message]:
    """The module's traffic for the scenario, stamped in module time (``changes`` to its
    :class:`EcuConfig`, e.g. ``node_id``; ``key`` the module's, its frames then authenticated, its
    first boot with it); an axle's two modules under their node-ids, in time order (their clocks
    started together)."""
    if isinstance(sc, AxleScenario):
        wheels = zip((sc.left, sc.right), sc.nodes, strict=True)
        return heapq.merge(*(ecu_frames(w, key, **changes, node_id=n) for w, n in wheels),
                           key=lambda m: m.timestamp)
    ecu = ModuleEcu(EcuConfig.for_scenario(sc, **changes), key=key)
    return ecu.run(simulated(sc.samples, sc.pulses, sc.aux_samples))


def write_frames(frames: Iterable[can.Message], path: Path, channel: str = "can0") -> int:
    """Frames into a log file of the format its suffix names (:data:`rotmod.vocabulary.LOG_FORMATS`):
    candump ``-L`` by our writer, the others by python-can's own; returns the frames written."""
    if path.suffix == ".log":
        return candump.write_log(frames, path, channel=channel)
    n = 0
    with can.Logger(str(path)) as writer:
        for msg in frames:
            writer.on_message_received(msg)
            n += 1
    return n


def write(sc: Scenario | AxleScenario, out_dir: str | Path, channel: str = "can0", log_format: str = "log",
          frames: Iterable[can.Message] | None = None, key: bytes | None = None) -> dict[str, Path]:
    """Write ``module.LOG_FORMAT`` (a candump ``-L`` log by default), ``truth.csv``, ``gnss.csv`` and
    ``scenario.json`` into ``out_dir``; ``frames`` the scenario's :func:`ecu_frames` where the
    caller has them already, else the module's (authenticated under ``key`` when given)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = out / f"module.{log_format}"
    n = write_frames(ecu_frames(sc, key) if frames is None else frames, log, channel)
    paths = {"log": log, **write_reference_files(sc.centre if isinstance(sc, AxleScenario) else sc, out)}
    paths["scenario"] = write_scenario_file(sc, out / "scenario.json", n)
    return paths
