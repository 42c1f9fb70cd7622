"""The host never loses the drive: outages, heavy loss, wraps, stale re-sends, module restarts.

Black-box on the module's simulated traffic (the wheel's 2 km drive, 303 s): frames
removed, repeated or re-sent, a second ECU booted in the middle; the host's report
and navigation against the undamaged run.
"""

import dataclasses

import numpy as np
import pytest

from evaluation.scoring import Reference
from host_stack.pipeline import run_host
from host_stack.receive import Received
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import Pulse, simulated
from rotmod.nav.policy import AIDING_MODES
from rotmod.sim import scenario

REV_STATE, ROT_X = 0x11A, 0x111


@pytest.fixture(scope="module")
def drive():
    sc = scenario.build("field", "wheel", seed=0)
    frames = list(ModuleEcu(EcuConfig.for_scenario(sc)).run(simulated(sc.samples, sc.pulses)))
    tr = scenario.truth(sc)
    return sc, frames, Reference(tr.t, tr.lat, tr.lon, tr.alt)


def _run(frames, cfg, sc=None):
    fixes = scenario.gnss_fixes(sc) if sc is not None and "gnss" in cfg.updates else ()
    return run_host([Received(m, f"frame {i}") for i, m in enumerate(frames)], cfg, fixes=fixes)


def _configs(sc):
    """Closure on and off, plain SINS; and the aided filter (GNSS for 30 s)."""
    return {"closure on": sc.nav, "closure off": dataclasses.replace(sc.nav, closure=False),
            "aided": dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)}


def _seq(msg) -> int:
    return msg.data[1] >> 4 | (msg.data[2] & 0x0F) << 4  # RevSeq: bits 12-19


@pytest.mark.parametrize("outage", [5.0, 10.0, 60.0])
def test_an_outage_of_any_length_is_spanned_and_counted(drive, outage):
    sc, frames, ref = drive
    cut = [m for m in frames if not 100.0 <= m.timestamp < 100.0 + outage]
    for name, cfg in _configs(sc).items():
        clean, run = _run(frames, cfg, sc), _run(cut, cfg, sc)
        rep = run.report()
        assert rep["gaps"] >= 1 and rep["lost_increments"] >= outage * 2, name  # >= 2 increments a second
        assert rep["module_restarts"] == 0, name
        assert run.records[-1].t == pytest.approx(clean.records[-1].t, abs=1e-6), name  # to the end
        rows = np.array([r.t for r in run.records])
        assert not np.any((rows > 100.0 + outage + 2.0) & (rows < 150.0 + outage)) or \
            np.diff(rows[rows > 100.0 + outage]).max() < 2.0, name  # navigating again at once
        a, b = ref.score(clean.records), ref.score(run.records)
        if outage == 10.0 and name != "aided":  # the paper's SINS, closure on (600 m) and off (22 km)
            assert abs(b["final_m"] - a["final_m"]) <= 0.2 * a["final_m"], \
                (name, a["final_m"], b["final_m"])
        if name == "aided" and outage <= 10.0:
            # the turn total gives the distance across the gap: the error stays put (a minute of
            # driving through corners has no one direction: there only the navigation goes on)
            assert b["max_m"] <= 1.2 * a["max_m"] + 0.5, (a, b)


def test_thirty_percent_random_loss_keeps_navigating_to_the_end(drive):
    sc, frames, ref = drive
    rng = np.random.default_rng(7)
    lossy = [m for m in frames if rng.random() > 0.3]
    cfg = _configs(sc)["aided"]
    run, clean = _run(lossy, cfg, sc), _run(frames, cfg, sc)
    rep = run.report()
    # an increment survives whole with all eight of its frames (0.7^8 = 6 %); the rest merge into them
    assert len(run.records) > 0.03 * len(clean.records)
    assert run.records[-1].t > clean.records[-1].t - 5.0
    assert rep["lost_increments"] > 0.8 * len(clean.records) and rep["module_restarts"] == 0
    assert rep["frames_seen"] == rep["frames_accepted"] + rep["frames_rejected_total"]
    assert ref.score(run.records)["final_m"] < 0.05 * ref.score(run.records)["distance_m"]


def test_a_loss_at_the_sequence_wrap_is_a_gap_not_a_restart(drive):
    sc, frames, ref = drive
    # RevSeq 255 of the first round: one of its ROT_X frames goes missing
    k = next(i for i, m in enumerate(frames) if m.arbitration_id == ROT_X and _seq(m) == 255)
    cut = frames[:k] + frames[k + 1:]
    for name, cfg in _configs(sc).items():
        clean, run = _run(frames, cfg, sc), _run(cut, cfg, sc)
        rep = run.report()
        assert rep["module_restarts"] == 0 and rep["gaps"] == 1 and rep["lost_increments"] == 1, name
        a, b = ref.score(clean.records)["final_m"], ref.score(run.records)["final_m"]
        assert abs(b - a) < 0.02 * a + 0.05, (name, a, b)  # one merged increment, exact sums


def test_a_stale_re_send_changes_nothing(drive):
    sc, frames, _ = drive
    first = [m for m in frames if m.arbitration_id in range(0x111, 0x11B)][:10]  # increment 0's frames
    k = next(i for i, m in enumerate(frames) if m.arbitration_id == REV_STATE and _seq(m) == 2) + 1
    resent = frames[:k] + first + frames[k:]
    cfg = sc.nav
    clean, run = _run(frames, cfg), _run(resent, cfg)
    rep = run.report()
    assert rep["module_restarts"] == 0 and rep["increments_dropped"].get("late_frame") == 1
    assert [r.state.lat for r in run.records] == [r.state.lat for r in clean.records]
    assert rep["frames_seen"] == rep["frames_accepted"] + rep["frames_rejected_total"]


def test_swapped_frames_lose_nothing(drive):
    sc, frames, _ = drive
    swapped = list(frames)
    for k in range(200, len(swapped) - 1, 97):  # neighbours swapped, across increments too
        swapped[k], swapped[k + 1] = swapped[k + 1], swapped[k]
    clean, run = _run(frames, sc.nav), _run(swapped, sc.nav)
    rep = run.report()
    assert rep["gaps"] == 0 and not rep["increments_dropped"].get("incomplete_increment")
    assert len(run.records) == len(clean.records)


def _shift(ev, dt):
    if isinstance(ev, Pulse):
        return dataclasses.replace(ev, t=ev.t + dt)
    return dataclasses.replace(ev, t0=ev.t0 + dt, t1=ev.t1 + dt)


def test_a_module_restart_is_seen_in_its_frames_and_the_timeline_goes_on(drive):
    """The ECU killed at 100 s and booted again at 104 s with its clock from zero: the host sees the
    new boot count, maps the new clock onto its timeline (by the receive times), coasts across the
    4 s it knows nothing of and navigates on, scored against the right truth times."""
    sc, frames, ref = drive
    events = list(simulated(sc.samples, sc.pulses))
    def t_of(e):
        return e.t if isinstance(e, Pulse) else e.t0

    before = [m for m in frames if m.timestamp < 100.0]
    later = [_shift(e, -104.0) for e in events if t_of(e) >= 104.0]
    second = list(ModuleEcu(EcuConfig.for_scenario(sc, start_angle=None), boot=1).run(later))
    for m in second:  # received on the host's clock, which did not restart
        m.timestamp += 104.0
    cfg = _configs(sc)["aided"]
    run = _run(before + second, cfg, sc)
    rep = run.report()
    assert rep["module_restarts"] == 1
    t = np.array([r.t for r in run.records])
    assert np.all(np.diff(t) > 0) and t[-1] > 300.0  # one monotonic timeline, to the end of the drive
    assert not np.any((t > 100.0) & (t < 104.0))
    after = next(r for r in run.records if r.t > 104.0)
    assert after.quality == "degraded"  # the motion across the restart is not known
    err = ref.score(run.records)
    assert err["distance_m"] < 1.05 * ref.score(_run(frames, cfg, sc).records)["distance_m"]
    assert err["max_m"] < 0.05 * err["distance_m"]


def test_an_outage_from_the_stop_into_the_drive_levels_on_the_stop_alone(drive):
    """Frames lost from 4 to 18 s: the first stop's last 6 s and the pulling away (from 10 s) come
    as one merged increment in which the wheel turned. Levelling takes the stop's increments
    alone: at rest the attitude is within 0.5 deg of the truth (2.4-3.0 deg when the merged
    increment's 8 s of accelerating were levelled on as well). The fixes inside the outage are
    counted stale, not taken back 14 s at the present velocity (all 60 were rejected jumps)."""
    from evaluation.metrics import navigation_errors
    from rotmod.sim.imu_sim import axis_point_truth
    from rotmod.types import NavTrack

    sc, frames, ref = drive
    cut = [m for m in frames if not 4.0 <= m.timestamp < 18.0]
    run = _run(cut, _configs(sc)["aided"], sc)
    at_rest = NavTrack.from_states([r.state for r in run.records if r.t < 4.0])
    truth = axis_point_truth(sc.traj, sc.mount, at_rest.t)
    error = np.degrees(np.linalg.norm(navigation_errors(at_rest, truth)["attitude_rad"], axis=1))
    assert len(at_rest) >= 6 and error.max() < 0.5, error
    fixes = run.report()["gnss_fixes"]
    assert fixes["stale"] >= 50 and fixes["rejected"] == 0, fixes
    assert ref.score(run.records)["max_m"] < 0.005 * ref.score(run.records)["distance_m"]
