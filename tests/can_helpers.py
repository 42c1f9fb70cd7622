"""Helpers the CAN-path test files share (their fixtures are in ``conftest.py``)."""

from __future__ import annotations

import time

from host_stack.receive import Received
from rotmod.sim.scenario import write_scenario_file


def received(frames):
    """Frames as the receiver hands them on, each with its place."""
    return [Received(m, f"frame {i}") for i, m in enumerate(frames)]


def scenario_json(tmp_path, sc):
    """The scenario's ``scenario.json`` in ``tmp_path``."""
    return write_scenario_file(sc, tmp_path / "scenario.json", 0)


def frames_for(bus, seconds: float) -> list:
    """Every frame ``bus`` receives over ``seconds`` of wall time."""
    out, t0 = [], time.monotonic()
    while time.monotonic() - t0 < seconds:
        m = bus.recv(0.05)
        if m is not None:
            out.append(m)
    return out
