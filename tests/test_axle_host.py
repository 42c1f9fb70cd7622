"""Two modules on one bus navigated as one axle by the host (:mod:`host_stack.axle_host`): through CAN
it is the core axle navigation to quantisation; a module lost for a while leaves the other wheel
navigating, said in the records and the report, and fused again when it is back; a module whose
clock started elsewhere is put on the other's timeline from the data alone."""

from __future__ import annotations

import dataclasses
import heapq
import json

import numpy as np
import pytest
from can_helpers import received

from evaluation.field_test import MODE_UPDATES, axle_navigation
from host_stack.axle_host import AxleModules
from host_stack.pipeline import run_host
from module_fw import simulation
from rotmod import earth
from rotmod.nav.axle import SIDES
from rotmod.sim.scenario import AxleScenario, build_axle, write_scenario_file

QUANTUM = 2 * np.pi / 2**18  # the angle grid the module reports cut angles on
NODES = dict(zip(SIDES, (34, 33), strict=True))


@pytest.fixture(scope="module")
def axle():
    """Both rear wheels of seed 1 without GNSS (stops, NHC, odometry), and their modules' frames."""
    up = MODE_UPDATES["constrained"]
    sc = AxleScenario(*(dataclasses.replace(w, nav=dataclasses.replace(w.nav, updates=up))
                        for w in build_axle(1)))
    frames = {n: list(simulation.ecu_frames(w, node_id=n)) for n, w in zip(sc.nodes, (sc.left, sc.right))}
    return sc, frames


def _modules(sc: AxleScenario) -> AxleModules:
    return AxleModules(NODES, {"left": sc.left.nav, "right": sc.right.nav})


def _bus(*streams):
    return received(heapq.merge(*streams, key=lambda m: m.timestamp))


def _matched(run, states) -> np.ndarray:
    """m: the run's records from the same number of states, both in time order (horizontal)."""
    recs = sorted(run.records, key=lambda r: r.t)  # a wheel's levelled states come out together
    assert len(recs) == len(states)
    assert np.abs(np.array([r.t for r in recs]) - [s.t for s in states]).max() < 1e-5  # s
    lat, lon = np.array([r.state.lat for r in recs]), np.array([r.state.lon for r in recs])
    ref = np.array([(s.lat, s.lon) for s in states])
    d = earth.lla_difference_ned(lat, lon, 0.0, ref[:, 0], ref[:, 1], 0.0)
    return np.hypot(d[:, 0], d[:, 1])


def _apart(run, states) -> np.ndarray:
    """m: the run's records from the states at the same times (horizontal)."""
    t = np.array([s.t for s in states])
    lat, lon = np.array([s.lat for s in states]), np.array([s.lon for s in states])
    rt = np.array([r.t for r in run.records])
    rl, ro = np.array([r.state.lat for r in run.records]), np.array([r.state.lon for r in run.records])
    d = earth.lla_difference_ned(rl, ro, 0.0, np.interp(rt, t, lat), np.interp(rt, t, lon), 0.0)
    return np.hypot(d[:, 0], d[:, 1])


def test_two_modules_through_can_are_the_core_axle_to_quantisation(axle):
    sc, frames = axle
    run = run_host(_bus(*frames.values()), sc.right.nav, axle=_modules(sc))
    _, core = axle_navigation(sc.left, sc.right, angle_quantum=QUANTUM)
    apart = _matched(run, core)
    # quantisation, and two wheels' increments finished within a frame's latency taken the other way round
    assert np.median(apart) < 0.005 and apart.max() < 0.03  # m
    rep = run.report()
    assert rep["frames_rejected_total"] == 0 and rep["module_navigated"] == [34, 33]
    assert rep["fusion"]["axle_constraints"] > 0.9 * len(run.records)
    assert rep["fusion"]["clock_shift_s"] == {"34": 0.0, "33": 0.0}
    moving = [r for r in run.records if r.t > 20.0]
    assert {r.modules for r in moving} == {"34+33"} and {r.quality for r in moving} == {"navigating"}


def test_a_module_lost_for_30_s_leaves_the_other_wheel_then_rejoins(axle):
    sc, frames = axle
    lost = (120.0, 150.0)
    left = [m for m in frames[34] if not lost[0] <= m.timestamp < lost[1]]
    clean = run_host(_bus(*frames.values()), sc.right.nav, axle=_modules(sc))
    run = run_host(_bus(left, frames[33]), sc.right.nav, axle=_modules(sc))
    assert run.completed
    during = [r for r in run.records if lost[0] + 2.0 < r.t < lost[1] - 1.0]  # not the increments either side
    assert during and {r.modules for r in during} == {"33"} and {r.quality for r in during} == {"degraded"}
    after = [r for r in run.records if r.t > lost[1] + 5.0]
    assert {r.modules for r in after} == {"34+33"}
    alone = run.report()["fusion"]["alone"]
    assert 28.0 < alone["33"]["seconds"] < 31.0, alone
    # the right wheel alone for 30 s at up to 15 m/s: metres, not the tens of metres of a reset
    assert _apart(run, [r.state for r in clean.records]).max() < 3.0


def test_a_module_whose_clock_started_elsewhere_is_aligned_from_the_data(axle):
    """Module 34 booted 2.5 s before module 33: its times are 2.5 s ahead, its frames arrive on the
    bus with 33's. The host finds the offset from when the increments arrive, and navigates as if
    the clocks agreed."""
    sc, frames = axle
    ahead = 2.5
    later = {k: dataclasses.replace(getattr(sc.left, k), t=getattr(sc.left, k).t + ahead)
             for k in ("samples", "pulses")}
    left = dataclasses.replace(sc.left, **later)
    early = list(simulation.ecu_frames(left, node_id=34))
    for m in early:
        m.timestamp -= ahead  # received on the bus's clock, as 33's
    clean = run_host(_bus(*frames.values()), sc.right.nav, axle=_modules(sc))
    run = run_host(_bus(early, frames[33]), sc.right.nav, axle=_modules(sc))
    shift = run.report()["fusion"]["clock_shift_s"]
    assert shift["33"] == 0.0 and shift["34"] == pytest.approx(-ahead, abs=1e-3)
    assert _matched(run, sorted((r.state for r in clean.records), key=lambda s: s.t)).max() < 0.005  # m


def test_navigate_fuses_a_simulated_rear_axle_by_itself(tmp_path, axle):
    """``rotmod simulate field --mount rear-axle`` writes both modules' log and a scenario file naming
    the axle; ``navigate`` finds the axle there, and its report and nav.csv name both modules."""
    from rotmod_cli.main import main

    sc, frames = axle
    simulation.write(sc, tmp_path, frames=heapq.merge(*frames.values(), key=lambda m: m.timestamp))
    meta = json.loads((tmp_path / "scenario.json").read_text())
    assert meta["axle"]["left"]["node"] == 34 and meta["axle"]["track_m"] == 1.5
    assert main(["navigate", str(tmp_path / "module.log"), "--out", str(tmp_path / "nav")]) == 0
    rep = json.loads((tmp_path / "nav" / "report.json").read_text())
    assert rep["fusion"]["left"] == 34 and rep["modules"] == {"33": len(frames[33]), "34": len(frames[34])}
    rows = (tmp_path / "nav" / "nav.csv").read_text().splitlines()
    assert rows[0].endswith(",modules") and rows[-1].endswith(",34+33")
    assert rep["errors"]["max_pct"] < 0.2  # the axle centre against the car's reference point
    single = write_scenario_file(sc.right, tmp_path / "one.json", 0)
    assert main(["navigate", str(tmp_path / "module.log"), "--scenario-file", str(single), "--node", "33",
                 "--out", str(tmp_path / "one")]) == 0
    assert json.loads((tmp_path / "one" / "report.json").read_text())["module_navigated"] == 33
