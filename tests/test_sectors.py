"""Sector increments: cut in the module, carried by their frames, navigated between revolutions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from evaluation import field_test
from host_stack.front_end import FrontEnd
from host_stack.navigate import HostNavigator
from host_stack.pipeline import run_host
from module_fw import simulation
from rotmod.nav.policy import AIDING_MODES
from rotmod.revolution.sectors import SectorClock, compose_sectors
from rotmod.sim import imu_errors, scenario
from rotmod.types import TWO_PI
from rotmod.vocabulary import UsageError
from tests.can_helpers import received


@pytest.fixture(scope="module")
def weave_platform():
    """The vertical platform on the weave at 0.5 rev/s, 30 s of it, 8 sectors a revolution."""
    return scenario.build("field", "vertical", 0, route="weave", rotation_hz=0.5, drive_s=40.0, sectors=8)


def _streamed(sc):
    return field_test.scenario_increments(sc)


@pytest.mark.parametrize("mount", ["vertical", "wheel"])
def test_sectors_compose_exactly_to_their_increment_which_they_leave_unchanged(mount):
    sc8 = scenario.build("field", mount, 0, drive_s=40.0, sectors=8)
    inc8 = _streamed(sc8)
    start = (float(sc8.samples.t[0]), sc8.start_angle) if sc8.mount.is_wheel else None
    inc1 = field_test.streamed_increments(dataclasses.replace(sc8, sectors=1), sc8.samples, start, 0.0)
    assert inc1.sectors is None  # one a revolution: nothing cut
    for name in ("t0", "t1", "turn", "dtheta_m", "dv_m"):  # the increments are those without sectors
        np.testing.assert_allclose(getattr(inc8, name), getattr(inc1, name), rtol=0, atol=1e-12)
    cut = [(x, s) for x, s in zip(inc8, inc8.sectors) if s is not None]
    assert len(cut) > 0.8 * len(inc8)
    for x, s in cut:
        dtheta, dv = compose_sectors(s)
        np.testing.assert_allclose(dtheta, x.dtheta_m, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dv, x.dv_m, rtol=0, atol=1e-12)
        assert s.t0[0] == x.t0 and s.t1[-1] == x.t1 and np.all(s.t1 > s.t0)
        assert np.isclose(s.turn.sum(), x.turn) and np.isclose(s.angle1[-1], x.angle1)
        if x.full:  # every boundary but the last on the lattice k 2 pi / 8 from the revolution's start
            k = (s.angle1[:-1] - (x.angle1 - x.turn)) / (TWO_PI / 8)
            np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    full = [len(s) for x, s in cut if x.full]
    if mount == "vertical":
        assert min(full) == max(full) == 8
    else:  # at speed a wheel's eighth of a turn is under two samples: every other boundary is skipped
        assert max(full) == 8 and min(full) >= 2


def test_a_platforms_boundaries_follow_its_motor_not_its_gyro(weave_platform):
    """On the weave the vertical axis gyro reads the car's yaw as well as the motor: boundaries from
    the motor's period lie at the motor's own eighths of a turn (the simulator's true angle), where
    the gyro's would be off by the yaw since the pulse."""
    sc = weave_platform
    inc = _streamed(sc)
    errors = []
    for x, s in zip(inc, inc.sectors):
        if s is None or not x.full:
            continue
        true = sc.profile.angle(s.t1[:-1]) - sc.profile.angle(np.array([x.t0]))[0]
        errors.append(np.abs(true - (s.angle1[:-1] - (x.angle1 - x.turn))))
    errors = np.concatenate(errors)
    assert len(errors) > 50 and errors.max() < 0.02  # rad: the motor's jitter; the weave yaws by 0.2 rad
    clock = SectorClock(8, "gyro")
    clock.start(0.0, 0.0, True)  # the gyro rule on an axis that turned by a yaw too: off by it
    t = np.linspace(0.0, 2.0, 201)
    yaw = 0.1 * np.sin(np.pi * t)
    due = clock.due(0.0, 2.0, 0.02, lambda t0, t1: (t, np.pi * t + yaw))
    assert due is not None and abs(due[0] - 0.25) > 0.01


def _front(frames):
    """What the front end makes of ``frames``: the increments, and the sectors passed on as they came."""
    front = FrontEnd()
    out = [t[1] for item in received(frames) for t in front.take(item)] + [t[1] for t in front.finish()]
    return front, [x for x in out if x.sector < 0], [x for x in out if x.sector >= 0], out


def test_sector_frames_give_the_host_the_modules_sectors_and_a_lost_one_costs_them_alone(weave_platform):
    sc = weave_platform
    core = _streamed(sc)
    frames = list(simulation.ecu_frames(sc))
    _, incs, pieces, _ = _front(frames)
    by_seq = {x.seq: x for x in incs}
    compared = 0
    for x, s in zip(core, core.sectors):
        h = by_seq.get(x.seq)
        if s is None or h is None or h.sectors is None:
            continue
        compared += 1
        np.testing.assert_allclose(h.sectors.t1, s.t1, atol=2e-6)
        # the frames' LSB; the last sector, the increment less the others, takes their roundings
        np.testing.assert_allclose(h.sectors.dtheta_m[:-1], s.dtheta_m[:-1], atol=1e-5)
        np.testing.assert_allclose(h.sectors.dv_m[:-1], s.dv_m[:-1], atol=2.5e-4)
        np.testing.assert_allclose(h.sectors.dtheta_m[-1], s.dtheta_m[-1], atol=8e-5)
        np.testing.assert_allclose(h.sectors.dv_m[-1], s.dv_m[-1], atol=2e-3)
        np.testing.assert_allclose(compose_sectors(h.sectors)[1], h.dv_m, atol=1e-9)  # exact by construction
    assert compared >= 0.9 * sum(s is not None for s in core.sectors)
    # each sector but the last also came on its own as it ended, before its increment: the same one
    for x in incs:
        mine = [p for p in pieces if p.seq == x.seq]
        if x.sectors is not None:
            assert len(mine) == len(x.sectors) - 1
            np.testing.assert_array_equal([p.t1 for p in mine], x.sectors.t1[:-1])
            np.testing.assert_array_equal([p.dtheta_m for p in mine], x.sectors.dtheta_m[:-1])
            np.testing.assert_array_equal([p.dv_m for p in mine], x.sectors.dv_m[:-1])
    # one sector's velocity frame lost: that increment comes whole, the others with their sectors
    vel = [i for i, m in enumerate(frames) if m.arbitration_id == 0x11C]
    lost = vel[len(vel) // 2]
    damaged = frames[:lost] + frames[lost + 1:]
    front, again, _, _ = _front(damaged)
    assert len(again) == len(incs)
    whole = [x for x, y in zip(again, incs) if (x.sectors is None) != (y.sectors is None)]
    assert len(whole) == 1 and whole[0].sectors is None
    assert front.counts["incomplete_sector"] == 1 and front.counts["sectors_dropped"] == 1
    report = run_host(received(damaged), sc.nav).report()
    assert report["sectors_dropped"] == {"sectors_dropped": 1, "incomplete_sector": 1}
    assert report["frames_rejected_total"] == 0 and report["increments"] == len(incs)


def test_the_states_written_as_sectors_come_are_those_their_increment_makes(weave_platform):
    """A sector's record goes out as its frames arrive, a revolution before its increment; it is the
    state the increment's own navigation makes there when no sector came on its own."""
    sc = weave_platform
    _, incs, _, everything = _front(list(simulation.ecu_frames(sc)))
    live, late = HostNavigator(sc.nav), HostNavigator(sc.nav)
    live_recs = [r for x in everything for r in live.add(x)]
    late_recs = [r for x in incs for r in late.add(x)]
    done = {x.seq for x in incs}  # the drive stops in a revolution: its sectors went out, it never ends
    assert 0 < sum(r.seq not in done for r in live_recs) < 8
    live_recs = [r for r in live_recs if r.seq in done]
    assert len(live_recs) == len(late_recs) > 7 * len(incs) * 0.8
    assert [r.t for r in live_recs] == [r.t for r in late_recs]
    pos = np.array([[r.state.lat, r.state.lon, r.state.alt] for r in live_recs])
    ref = np.array([[r.state.lat, r.state.lon, r.state.alt] for r in late_recs])
    np.testing.assert_allclose(pos, ref, rtol=0, atol=1e-12)
    assert sum(r.state.within for r in live_recs) == sum((x.sectors is not None and len(x.sectors) - 1) or 0
                                                        for x in incs)


def test_the_weave_is_followed_between_revolutions_and_each_revolution_agrees(perfect_weave):
    """Error-free sensors at 0.5 rev/s on the weave: one increment a revolution drifts by metres (its
    trapezoid sees the weave's lateral velocity at the revolution's ends only); with 8 sectors the
    position is integrated over eighths of a turn. At each revolution's end the velocity and
    attitude are the per-revolution ones (the revolution's own increment, exact)."""
    runs = {n: field_test.run_mount("vertical", "paper", scenario=sc) for n, sc in perfect_weave.items()}
    one, eight = runs[1], runs[8]
    assert eight.figures["max_m"] < one.figures["max_m"] / 20
    assert len(eight.nav.t) >= 7 * len(one.nav.t)
    ends = np.isin(eight.nav.t, one.nav.t)
    assert ends.sum() == len(one.nav.t)
    np.testing.assert_allclose(eight.nav.velocity_n[ends], one.nav.velocity_n, atol=2e-3)
    rel = (eight.nav.c_nb[ends].inv() * one.nav.c_nb).magnitude()
    assert rel.max() < 1e-5


def test_a_wheels_revolutions_are_navigated_as_without_sectors_and_its_sectors_fill_in():
    """A wheel's revolution is one circumference, which its trapezoid follows: with 8 sectors (the
    MTi-1's errors, the constrained navigation) its state at each revolution's end is the one it
    has without them, position included, and the sectors' records lie between, near the path."""
    runs = {}
    for n in (1, 8):
        sc = scenario.build("field", "wheel", 0, drive_s=60.0, sectors=n)
        runs[n] = field_test.run_mount("wheel", "constrained", scenario=sc)
    one, eight = runs[1], runs[8]
    ends = np.isin(eight.nav.t, one.nav.t)
    assert ends.sum() == len(one.nav.t) and len(eight.nav.t) > 4 * len(one.nav.t)  # none at rest
    # the module's streamed cuts and the batch ones differ in rounding alone
    np.testing.assert_allclose(eight.nav.lat[ends], one.nav.lat, rtol=0, atol=1e-13)  # rad: < 1 um
    np.testing.assert_allclose(eight.nav.lon[ends], one.nav.lon, rtol=0, atol=1e-13)
    np.testing.assert_allclose(eight.nav.velocity_n[ends], one.nav.velocity_n, rtol=0, atol=1e-9)
    assert np.max(eight.horizontal_m[ends]) == pytest.approx(np.max(one.horizontal_m), rel=1e-9)
    assert np.max(eight.horizontal_m[~ends]) < 1.2 * np.max(one.horizontal_m) + 0.05


@pytest.fixture(scope="module")
def perfect_weave():
    spec = imu_errors.preset("mti1").perfect()
    out = {}
    for n in (1, 8):
        sc = scenario.build("field", "vertical", 0, route="weave", rotation_hz=0.5, spec=spec, closure=False,
                            sectors=n)
        out[n] = dataclasses.replace(sc, nav=dataclasses.replace(sc.nav, updates=AIDING_MODES["none"]))
    return out


@pytest.mark.parametrize("mount, sectors", [("chassis", 8), ("vertical", 0), ("wheel", 17)])
def test_sectors_out_of_range_or_on_a_fixed_imu_are_usage_errors(mount, sectors):
    with pytest.raises(UsageError, match="--sectors"):
        scenario.build("field", mount, 0, drive_s=20.0, sectors=sectors)
