"""Damaged traffic: flipped bits, loss, duplicates, bursts, reordering, wrong DLC, unknown
identifiers and GNSS jumps are detected and counted by reason, never navigated; fuzzed frames
and orders never break the decoder or the assembler."""

import dataclasses

import can
import numpy as np
import pytest
from can_helpers import received
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dbc
from host_stack.assemble import IncrementAssembler
from host_stack.decode import FrameDecoder
from host_stack.pipeline import run_host
from rotmod.sim import scenario


def _corrupt(frames, rng, kind, rate):
    out = []
    for m in frames:
        r = rng.random()
        if kind == "flip" and r < rate:
            data = bytearray(m.data)
            data[rng.integers(8)] ^= 1 << int(rng.integers(8))
            out.append(can.Message(arbitration_id=m.arbitration_id, data=data, timestamp=m.timestamp,
                                   is_extended_id=False))
            continue
        if kind == "drop" and r < rate:
            continue
        out.append(m)
        if kind == "dup" and r < rate:
            out.append(m)
    return out


def test_flipped_bits_are_rejected_exactly_as_lost_frames(wheel):
    sc, frames = wheel
    rng = np.random.default_rng(3)
    flipped = _corrupt(frames, rng, "flip", 0.02)
    kept = [m for m, f in zip(frames, flipped) if bytes(m.data) == bytes(f.data)]
    a = run_host(received(flipped), sc.nav)
    b = run_host(received(kept), sc.nav)
    assert a.report()["frames_rejected"]["crc"] == len(frames) - len(kept)
    pa = np.array([[r.state.lat, r.state.lon] for r in a.records])
    pb = np.array([[r.state.lat, r.state.lon] for r in b.records])
    assert np.array_equal(pa, pb)  # a corrupted frame is never used, only counted


@pytest.mark.parametrize("kind,rate", [("drop", 0.01), ("drop", 0.10), ("dup", 0.05)])
def test_loss_and_duplicates_are_detected_and_navigation_goes_on(wheel, kind, rate):
    sc, frames = wheel
    run = run_host(received(_corrupt(frames, np.random.default_rng(5), kind, rate)), sc.nav)
    rep = run.report()
    assert run.navigated and rep["increments"] > 100
    if kind == "drop":
        assert rep["gaps"] > 0 and rep["lost_increments"] > 0
    else:
        assert rep["frames_rejected"]["counter_repeat"] > 0


def test_one_percent_frame_loss_grows_the_error_by_under_ten_percent(wheel):
    """The aided host (odometry, NHC, stops, GNSS for 30 s) with 1 % of the frames lost: the
    merged increments keep the motion (the totals span the gap), so the maximum error barely moves."""

    from evaluation.scoring import Reference
    from rotmod.nav.policy import AIDING_MODES

    sc, frames = wheel
    ref = scenario.truth(sc)
    cfg = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
    fixes = scenario.gnss_fixes(sc)
    reference = Reference(ref.t, ref.lat, ref.lon, ref.alt)
    clean = reference.score(run_host(received(frames), cfg, fixes=fixes).records)["max_m"]
    worst = []
    for seed in range(3):
        lossy = _corrupt(frames, np.random.default_rng(100 + seed), "drop", 0.01)
        run = run_host(received(lossy), cfg, fixes=fixes)
        worst.append(reference.score(run.records)["max_m"])
    assert max(worst) <= 1.10 * clean + 0.5


def test_bursts_reordering_wrong_dlc_and_unknown_ids(wheel):
    sc, frames = wheel
    f = list(frames)
    del f[4000:4300]  # a burst: ~30 increments lost
    f[6000], f[6011] = f[6011], f[6000]  # reordered across increments
    short = can.Message(arbitration_id=f[7000].arbitration_id, data=bytes(f[7000].data[:6]),
                        is_extended_id=False)
    f.insert(7000, short)
    noise = [can.Message(arbitration_id=0x7A0 + (i % 16), data=bytes(8), is_extended_id=False)
             for i in range(8000)]
    mixed = [m for pair in zip(f, noise) for m in pair] + f[len(noise):]
    rep = run_host(received(mixed), sc.nav).report()
    assert rep["frames_rejected"]["unknown_id"] == 8000
    assert rep["frames_rejected"]["bad_dlc"] == 1
    assert rep["gaps"] >= 1 and rep["lost_increments"] >= 25
    assert rep["navigation_records"] > 1000


_IDS = [m.frame_id for m in dbc.database().messages]


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(st.sampled_from(_IDS + [0x7FF, 0x000]), st.binary(min_size=0, max_size=8), st.booleans())
def test_decoder_never_raises_and_only_passes_valid_crcs(fid, data, fix_crc):
    d = FrameDecoder()
    data = bytearray(data)
    if fix_crc and len(data) == 8 and fid in _IDS:
        dbc.protect(fid, data, data[1] & 0x0F)
    x = d.decode(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
    if x is not None:
        assert dbc.check(fid, data) and len(data) == 8
        ref = dbc.database().decode_message(fid, bytes(data), scaling=False, decode_choices=False)
        assert all(ref[k] == x.raw[k] for k in ref)
    else:
        assert sum(d.rejected.values()) == 1


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
          deadline=None)
@given(st.lists(st.integers(0, 2000), min_size=1, max_size=300), st.randoms(use_true_random=False))
def test_assembler_survives_any_order_and_never_emits_implausible_increments(wheel, picks, rnd):
    _sc, frames = wheel
    d = FrameDecoder()
    decoded = [x for x in (d.decode(m) for m in frames[3000:5000]) if x is not None]
    a = IncrementAssembler()
    for i in picks:
        for inc in a.add(decoded[i % len(decoded)]):
            vehicle = inc.dtheta_m - np.array([0, 0, inc.turn])
            assert np.linalg.norm(vehicle) <= a.limit_rotation * inc.merged
            assert 0 < inc.duration <= a.limit_duration * inc.merged


def test_a_gnss_jump_is_rejected_counted_and_changes_nothing(wheel):
    """One fix 50 m off (a multipath jump) inside the GNSS window: the innovation test keeps it out,
    the report counts it, and the navigation is that of the run without it."""

    from evaluation.scoring import Reference
    from rotmod.nav.policy import AIDING_MODES

    sc, frames = wheel
    cfg = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
    fixes = scenario.gnss_fixes(sc)
    k = next(i for i, f in enumerate(fixes) if f.t > 20.0)
    jumped = list(fixes)
    jumped[k] = dataclasses.replace(fixes[k], lat=fixes[k].lat + 50.0 / 6.37e6)
    ref = scenario.truth(sc)
    reference = Reference(ref.t, ref.lat, ref.lon, ref.alt)
    run = run_host(received(frames), cfg, fixes=jumped)
    without = run_host(received(frames), cfg, fixes=fixes[:k] + fixes[k + 1:])
    in_window = sum(f.t <= 30.0 for f in fixes)
    assert run.report()["gnss_fixes"] == {"given": len(fixes), "used": in_window - 1, "rejected": 1,
                                          "stale": 0}
    a = reference.score(run.records)["max_m"]
    b = reference.score(without.records)["max_m"]
    assert abs(a - b) < 1e-6
