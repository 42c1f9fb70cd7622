"""Helpers the CAN-path test files share (their fixtures are in ``conftest.py``)."""

from __future__ import annotations

from host_stack.receive import Received
from rotmod.sim.scenario import write_scenario_file


def received(frames):
    """Frames as the receiver hands them on, each with its place."""
    return [Received(m, f"frame {i}") for i, m in enumerate(frames)]


def scenario_json(tmp_path, sc):
    """The scenario's ``scenario.json`` in ``tmp_path``."""
    return write_scenario_file(sc, tmp_path / "scenario.json", 0)
