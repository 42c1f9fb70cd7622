"""Authenticated increments: the MAC against RFC 4493, the freshness value, and the attack.

The attack: a second drive's frames under the module's identifiers (E2E valid, every ``RevSeq``
colliding, its authenticators under another key) interleaved with an authenticated log, and the
first minute of that log sent again at its end. The host with the key navigates exactly what it
navigates from the clean log, and counts every spoofed and replayed frame by its reason.
"""

import filecmp
import json
from collections import Counter

import can
import pytest
from cryptography.hazmat.primitives.ciphers import Cipher, algorithms, modes
from hypothesis import given
from hypothesis import strategies as st

import dbc
from dbc import secoc
from evaluation.offline import navigate_log
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.simulation import ecu_frames, write
from module_fw.sources import simulated
from rotmod.sim import scenario

KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")  # RFC 4493's
OTHER_KEY = bytes(16)
NOT_AUTHENTICATED = {"ROTMOD_STATUS", "ROTMOD_INDEX_PULSE"}  # counted, never navigated


def _cmac_by_hand(key: bytes, msg: bytes) -> bytes:
    """AES-CMAC written out from RFC 4493 over AES-ECB: subkeys, padding, CBC."""
    def aes(block: bytes) -> bytes:
        enc = Cipher(algorithms.AES(key), modes.ECB()).encryptor()
        return enc.update(block) + enc.finalize()

    def double(b: bytes) -> bytes:
        v = int.from_bytes(b, "big") << 1
        return ((v & ((1 << 128) - 1)) ^ (0x87 if v >> 128 else 0)).to_bytes(16, "big")

    k1 = double(aes(bytes(16)))
    k2 = double(k1)
    blocks = [msg[i:i + 16] for i in range(0, len(msg), 16)] or [b""]
    last = blocks[-1]
    if len(last) == 16:
        last = bytes(a ^ b for a, b in zip(last, k1))
    else:
        last = bytes(a ^ b for a, b in zip(last + b"\x80" + bytes(15 - len(last)), k2))
    x = bytes(16)
    for b in [*blocks[:-1], last]:
        x = aes(bytes(a ^ c for a, c in zip(x, b)))
    return x


def test_the_hand_written_cmac_gives_rfc_4493s_examples():
    msg = bytes.fromhex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
                        "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710")
    expected = {0: "bb1d6929e95937287fa37d129b756746", 16: "070a16b46b4d4144f79bdd9dd04a287c",
                40: "dfa66747de9ae63030ca32611497c827", 64: "51f0bebf7e3b9d92fc49741779363cfe"}
    for n, mac in expected.items():
        assert _cmac_by_hand(KEY, msg[:n]).hex() == mac


@given(st.lists(st.tuples(st.integers(0x100, 0x7FF), st.binary(min_size=8, max_size=8)), max_size=12),
       st.integers(0, secoc.BOOT_LIMIT - 1), st.integers(0, secoc.SEQ_LIMIT - 1), st.integers(0, 15))
def test_the_authenticator_is_the_documented_bytes_under_aes_cmac_truncated(frames, boot, seq, part):
    fv = secoc.Freshness(boot, seq, part)
    msg = (0x11E).to_bytes(2, "big") + boot.to_bytes(2, "big") + seq.to_bytes(4, "big") + bytes([part])
    msg += b"".join(i.to_bytes(2, "big") + d for i, d in sorted(frames))
    full = _cmac_by_hand(KEY, msg)
    assert secoc.Authenticator(KEY).mac(0x11E, fv, frames) == int.from_bytes(full[:3], "big")


@given(st.integers(0, 1000), st.integers(0, 200_000), st.integers(0, 15), st.integers(-10_000, 10_000),
       st.integers(0, 15), st.sampled_from([256, 4096]))
def test_the_truncated_sequence_number_is_completed_from_the_last_value_accepted(boot, last_seq, last_part,
                                                                                  step, part, modulo):
    last = secoc.Freshness(boot, last_seq, last_part)
    true = secoc.Freshness(boot, last_seq + step, part)
    if true.seq < 0 or not -secoc.EPOCHS_SEARCHED * modulo < step < modulo:
        return
    found = list(secoc.sequence_candidates(true.seq % modulo, modulo, part, boot, last))
    assert (true, true > last) in found
    assert found[0][1] and found[0][0] > last  # the likeliest is the one fresh value
    assert all(not fresh and fv <= last for fv, fresh in found[1:])


def test_a_new_boot_is_fresh_an_older_one_is_not():
    last = secoc.Freshness(5, 9000, 15)
    newer = list(secoc.sequence_candidates(3, 4096, 15, 6, last))
    older = list(secoc.sequence_candidates(3, 4096, 15, 4, last))
    assert newer[0] == (secoc.Freshness(6, 3, 15), True) and all(f for _, f in newer)
    assert older[0] == (secoc.Freshness(4, 3, 15), False) and not any(f for _, f in older)
    assert len(newer) == secoc.EPOCHS_SEARCHED


@pytest.mark.parametrize("text, problem", [("00" * 15, "found 30"), ("zz" * 16, "other characters"),
                                           ("00" * 17, "found 34")])
def test_a_bad_key_file_is_named_with_its_problem(tmp_path, text, problem):
    path = tmp_path / "module.key"
    path.write_text(text + "\n")
    with pytest.raises(ValueError, match=problem) as e:
        secoc.load_key(path)
    assert str(path) in str(e.value)
    path.write_text(" 2b7e1516 28aed2a6\nabf71588 09cf4f3c\n")
    assert secoc.load_key(path) == KEY


def _name(msg: can.Message) -> str:
    return dbc.database().get_message_by_frame_id(msg.arbitration_id).name


def _repeats(frames: list[can.Message]) -> Counter:
    """Frames equal to the frame of their identifier before them, by name."""
    last: dict[int, bytes] = {}
    out: Counter = Counter()
    for m in frames:
        out[_name(m)] += last.get(m.arbitration_id) == bytes(m.data)
        last[m.arbitration_id] = bytes(m.data)
    return +out


@pytest.fixture(scope="module")
def attack(tmp_path_factory):
    """The clean authenticated drive, the attacked log, and each navigated with the key."""
    root = tmp_path_factory.mktemp("attack")
    sc = scenario.build_named("field", "wheel", seed=0, duration=90.0, sectors=4)
    clean = list(ecu_frames(sc, KEY))
    write(sc, root / "clean", frames=clean)
    other = scenario.build_named("field", "wheel", seed=1, duration=90.0, sectors=4)
    spoof = [m for m in ecu_frames(other, OTHER_KEY)]
    for m in spoof:  # each of its bursts just before the module's: every RevSeq collides
        m.timestamp -= 0.002
    end = clean[-1].timestamp
    replay = [can.Message(arbitration_id=m.arbitration_id, data=m.data, timestamp=m.timestamp + end + 1.0,
                          is_extended_id=False)
              for m in clean if m.timestamp < 60.0]
    attacked = sorted(clean + spoof, key=lambda m: m.timestamp) + replay
    write(sc, root / "attacked", frames=attacked)
    runs = {}
    for name, key, workers in (("clean", KEY, 1), ("attacked", KEY, 1), ("attacked-worker", KEY, 2),
                               ("clean-unauthenticated", None, 1)):
        src = root / name.split("-")[0] / "module.log"
        out = root / f"out-{name}"
        runs[name] = (navigate_log(src, out, workers=workers, key=key)[0].report(), out)
    return sc, clean, spoof, replay, attacked, runs


def test_spoofed_and_replayed_frames_do_not_move_the_navigation(attack):
    _, _, spoof, replay, attacked, runs = attack
    clean_report, clean_out = runs["clean"]
    assert clean_report["authentication"] == {"authenticated": True,
                                              "frames_rejected": {"unauthenticated": 0, "stale_freshness": 0}}
    increments = clean_report["increments"]
    assert increments > 250 and clean_report["navigation_records"] > 3 * increments  # at the sectors' rate
    for name in ("attacked", "attacked-worker"):
        report, out = runs[name]
        assert filecmp.cmp(clean_out / "nav.csv", out / "nav.csv", shallow=False), name
        rejected = report["authentication"]["frames_rejected"]
        # a spoofed frame bit for bit the frame of its identifier before it (both drives on one route:
        # equal times, counters) is a repeat: the decoder drops one of the two, which leaves the same
        repeats = _repeats(attacked)
        assert report["frames_rejected"] == {"counter_repeat": sum(repeats.values())}
        spoofed = sum(_name(m) not in NOT_AUTHENTICATED for m in spoof)
        authenticated_repeats = sum(n for name, n in repeats.items() if name not in NOT_AUTHENTICATED)
        assert 0 < authenticated_repeats < spoofed / 10
        assert rejected["unauthenticated"] == spoofed - authenticated_repeats
        assert rejected["stale_freshness"] == sum(_name(m) not in NOT_AUTHENTICATED for m in replay)
        assert report["module_restarts"] == 0 and report["increments"] == clean_report["increments"]
        assert json.loads((out / "report.json").read_text())["authentication"]["frames_rejected"] == rejected


def test_without_a_key_the_frames_navigate_as_before_and_the_report_says_so(attack):
    *_, runs = attack
    report, out = runs["clean-unauthenticated"]
    assert report["authentication"]["authenticated"] is False and "not authenticated" in \
        report["authentication"]["note"]
    assert filecmp.cmp(runs["clean"][1] / "nav.csv", out / "nav.csv", shallow=False)


def test_the_key_file_is_what_the_host_needs(tmp_path, attack):
    sc, clean, *_ = attack
    write(sc, tmp_path, frames=clean)
    run, _ = navigate_log(tmp_path / "module.log", tmp_path / "out", workers=1, key=OTHER_KEY)
    report = run.report()
    assert report["increments"] == 0 and report["navigation_records"] == 0
    auth = sum(_name(m) not in NOT_AUTHENTICATED for m in clean)
    # a frame equal to one of its name still waiting in its group is a repeat of it
    waiting_repeats = report["increments_dropped"].get("duplicate_frame", 0)
    assert report["authentication"]["frames_rejected"]["unauthenticated"] == auth - waiting_repeats


def test_a_restart_counts_only_with_a_fresh_authenticated_boot():
    sc = scenario.build_named("field", "wheel", seed=0, duration=40.0)
    events = list(simulated(sc.samples, sc.pulses))
    cut = next(i for i, e in enumerate(events) if getattr(e, "t0", 0.0) > 20.0)
    cfg = EcuConfig.for_scenario(sc)
    first = list(ModuleEcu(cfg, boot=0, key=KEY, key_boot=0).run(events[:cut]))
    second = list(ModuleEcu(dataclasses_replace(cfg), boot=1, key=KEY, key_boot=1).run(events[cut:]))
    older = [can.Message(arbitration_id=m.arbitration_id, data=m.data, timestamp=m.timestamp + 40.0,
                         is_extended_id=False)
             for m in first]
    from host_stack.pipeline import run_host
    from host_stack.receive import Received

    run = run_host([Received(m, f"frame {i}") for i, m in enumerate(first + second + older)], sc.nav, key=KEY)
    report = run.report()
    assert report["module_restarts"] == 1
    assert report["authentication"]["frames_rejected"] == {
        "unauthenticated": 0, "stale_freshness": sum(_name(m) not in NOT_AUTHENTICATED for m in older)}


def dataclasses_replace(cfg: EcuConfig) -> EcuConfig:
    """The second boot starts where the first stopped: no known start angle."""
    import dataclasses

    return dataclasses.replace(cfg, start_angle=None)


def test_the_command_line_takes_a_key_file_and_names_a_bad_one(tmp_path, capsys):
    from rotmod_cli.main import main

    key, other, bad = tmp_path / "module.key", tmp_path / "other.key", tmp_path / "bad.key"
    key.write_text(KEY.hex() + "\n")
    other.write_text(OTHER_KEY.hex() + "\n")
    bad.write_text("not a key\n")
    sim = tmp_path / "signed"
    assert main(["simulate", "field", "--mount", "wheel", "--duration", "40", "--key", str(key),
                 "--out", str(sim)]) == 0
    names = Counter(_name(m) for m in can.LogReader(str(sim / "module.log")))
    assert names["ROTMOD_AUTH"] > 20  # one an increment
    assert main(["navigate", str(sim / "module.log"), "--key", str(key), "--out", str(tmp_path / "a")]) == 0
    auth = json.loads((tmp_path / "a" / "report.json").read_text())["authentication"]
    assert auth == {"authenticated": True, "frames_rejected": {"unauthenticated": 0, "stale_freshness": 0}}
    capsys.readouterr()
    assert main(["navigate", str(sim / "module.log"), "--key", str(other), "--out", str(tmp_path / "b")]) == 1
    assert "no increment authenticated under the key" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["navigate", str(sim / "module.log"), "--key", str(bad), "--out", str(tmp_path / "c")])
    assert e.value.code == 2 and f"{bad}: a key file holds 32 hex digits" in capsys.readouterr().err


def test_a_host_that_keeps_its_freshness_takes_an_earlier_drive_played_again_for_a_replay(tmp_path):
    """Without a store, a host started afresh navigates a recording of an earlier drive as if the
    module spoke (nothing it has seen is newer); with ``freshness`` it starts from the values its
    last run accepted: the replay is stale, frame by frame, and the module's next boot is taken."""
    from host_stack.authenticate import load_freshness, save_freshness
    from host_stack.pipeline import run_host
    from host_stack.receive import Received

    sc = scenario.build_named("field", "wheel", seed=0, duration=40.0)
    events = list(simulated(sc.samples, sc.pulses))
    cfg = EcuConfig.for_scenario(sc)
    drive = list(ModuleEcu(cfg, boot=0, key=KEY, key_boot=0).run(events))
    later = list(ModuleEcu(cfg, boot=1, key=KEY, key_boot=1).run(events))  # the next drive, alike

    def host(frames, store=None):
        return run_host([Received(m, f"frame {i}") for i, m in enumerate(frames)], sc.nav, key=KEY,
                        freshness=store).report()

    store = tmp_path / "freshness.json"
    first = host(drive, store)
    kept = load_freshness(store, KEY)
    assert first["increments"] > 20 and set(kept) == {33} and kept[33].boot == 0 and kept[33].seq > 20
    assert host(drive)["increments"] == first["increments"]  # no store: the replay navigated
    replayed = host(drive, store)
    auth = sum(_name(m) not in NOT_AUTHENTICATED for m in drive)
    assert replayed["increments"] == 0 and replayed["module_restarts"] == 0
    assert replayed["authentication"]["frames_rejected"] == {"unauthenticated": 0, "stale_freshness": auth}
    assert load_freshness(store, KEY) == kept  # nothing fresh: the store as it was
    assert host(later, store)["increments"] == first["increments"]  # the next boot is fresh
    assert load_freshness(store, KEY)[33].boot == 1
    assert load_freshness(store, OTHER_KEY) == {}  # kept under another key: not this key's
    save_freshness(store, {}, KEY)
    assert load_freshness(store, KEY) == {}
    store.write_text("{}")
    with pytest.raises(ValueError, match=r"freshness\.json: not a freshness file"):
        host(drive, store)
    with pytest.raises(ValueError, match="only with a key"):
        run_host([], sc.nav, freshness=store)
