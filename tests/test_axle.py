"""Both rear wheels in one covariance (:mod:`rotmod.nav.axle`): without a measurement across them
the joint filter is each wheel's own, to rounding; the rigid axle's measurement matrix is its
residual's derivative (finite differences); fused, the axle navigates better than its wheels."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from evaluation.axle_test import run_axle
from evaluation.field_test import MODE_UPDATES, scenario_increments
from rotmod.nav.axle import SIDES, AxleNavigator, AxleSettings
from rotmod.nav.ekf import ATT, POS, VEL, N
from rotmod.nav.navigator import LevelledNavigator
from rotmod.sim.scenario import build_axle


@pytest.fixture(scope="module")
def axle_drive():
    """The first 80 s of both rear wheels (seed 0, the constrained mode's updates)."""
    left, right = build_axle(0, updates=MODE_UPDATES["constrained"])
    incs = {k: [x for x in scenario_increments(sc) if x.t1 < 80.0] for k, sc in zip(SIDES, (left, right),
                                                                                  strict=False)}
    merged = sorted(((k, x) for k in SIDES for x in incs[k]), key=lambda p: p[1].t1)
    return left, right, incs, merged


def _run(axle: AxleNavigator, merged) -> dict:
    out: dict = {k: [] for k in SIDES}
    for side, x in merged:
        out[side] += axle.add(side, x)
    return out


def test_without_a_measurement_across_them_each_wheel_navigates_as_alone(axle_drive):
    left, right, incs, merged = axle_drive
    fused = _run(AxleNavigator(left.nav, right.nav, AxleSettings(max_apart=-1.0)), merged)
    for k, sc in zip(SIDES, (left, right), strict=False):
        nav = LevelledNavigator(sc.nav)
        alone = [s for x in incs[k] for s in nav.add(x)]
        # the same arithmetic but for the order of the 38-state products' sums
        pos = [(s.lat, s.lon) for s in fused[k]], [(s.lat, s.lon) for s in alone]
        assert np.allclose(*pos, rtol=0, atol=1e-14)  # rad: 0.06 um
        vel = [s.velocity_n for s in fused[k]], [s.velocity_n for s in alone]
        assert np.allclose(*vel, rtol=0, atol=1e-12)


def test_the_rigid_axle_measurement_is_its_residuals_derivative(axle_drive):
    """Each column of ``H`` (both wheels' horizontal position and velocity, attitude) against the
    residual's change when that error is put into the solution, both wheels mid-drive."""
    left, right, _, merged = axle_drive
    axle = AxleNavigator(left.nav, right.nav)
    _run(axle, merged)
    navs = {k: axle.wheels[k].nav for k in SIDES}
    side = merged[-1][0]
    r0, H, _ = axle.measurement(navs, side)
    for k in SIDES:
        for state, eps in [(POS.start, 1e-3), (POS.start + 1, 1e-3), (VEL.start, 1e-3), (VEL.start + 1, 1e-3),
                           (ATT.start, 1e-6), (ATT.start + 1, 1e-6), (ATT.start + 2, 1e-6)]:
            nav = navs[k]
            saved = copy.deepcopy(nav.sins)
            dx = np.zeros(N)
            dx[state] = eps
            nav._apply(dx)  # the solution less dx: its error less dx
            r1, _, _ = axle.measurement(navs, side)
            nav.sins = saved
            numeric = (r1 - r0) / -eps
            column = H[:, SIDES.index(k) * N + state]
            assert numeric == pytest.approx(column, abs=2e-3 + 1e-3 * np.abs(column).max()), (k, state)


def test_fused_the_axle_is_better_than_its_wheels_and_keeps_its_track():
    """Seed 2 of the field route without GNSS: the axle centre's largest error under the mean of the
    two wheels' alone, its end error under both (``docs/results.md`` has the medians over seeds)."""
    out = run_axle(2, "constrained")
    single = [out[f"single_{k}"] for k in SIDES]
    assert out["fused_centre"]["max_pct"] < np.mean([s["max_pct"] for s in single])
    assert out["fused_centre"]["final_pct"] < min(s["final_pct"] for s in single)
    assert out["constraints"] > 2000
