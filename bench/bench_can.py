"""Benchmarks of the CAN path (``make bench``).

Prints:
- offline navigation of a one-hour drive log (candump ``-L``, wheel mount) as a
  multiple of real time (target: 1000x or more), the plain SINS and with the aiding
  filter, and the ratio of the two measured in the same run;
- decode throughput, frames/s: this host's columnar reader and decoder (a log in blocks of
  arrays, :mod:`host_stack.columns`) and its frame-by-frame one (the live path's) against
  python-can's ``LogReader`` plus cantools ``decode_message`` per frame, measured in
  the same run on the same log, with the two paths' counts compared;
- live latency from the frame that completes an increment to the navigation
  output, median and p99, on python-can's virtual bus with the ECU paced in real
  time;
- the module's bus load at 4 rev/s and at the highest wheel speed, as a share of
  500 kbit/s (8-byte frames with 11-bit identifiers, worst-case bit stuffing: 135 bits);
- authenticated increments (:mod:`dbc.secoc`): the front end (read, decode, verify, assemble) and
  the whole navigation of the hour's log with its authenticators and the key, against the same
  drive's log without them, in the same run (target: within 1.5 times), and the authenticated
  module's bus load.
"""

from __future__ import annotations

import dataclasses
import tempfile
import threading
import time
from pathlib import Path

import can
import numpy as np

import dbc
from dbc import candump
from dbc.bus import bus_load
from host_stack.front_end import FrontEnd, LogFile
from host_stack.pipeline import module_frame_ids, run_host
from host_stack.receive import from_bus, read_log
from module_fw import simulation
from module_fw.ecu import send_on_bus
from rotmod.nav.policy import AIDING_MODES
from rotmod.sim import rotation, scenario


def best_of(fn, n: int = 3) -> float:
    best = np.inf
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    tmp = Path(tempfile.mkdtemp(prefix="rotmod-bench-"))
    t = time.perf_counter()
    sc = scenario.build("field", "wheel", seed=0, laps=13)  # 13 laps: just over an hour
    frames = list(simulation.ecu_frames(sc))
    log = tmp / "hour.log"
    candump.write_log(frames, log)
    span = sc.samples.t[-1] - sc.samples.t[0]
    size = log.stat().st_size / 1e6
    print(f"one-hour drive: {span:.0f} s module time, {len(frames)} frames, {size:.1f} MB "
          f"(built in {time.perf_counter() - t:.0f} s)")

    # as `rotmod navigate` runs a log: the front end (read, decode, check, assemble) in a worker
    # process beside the navigation, the compact track kept; the baseline, in the same run,
    # everything in one process
    def host(cfg, workers, out=None, **kw):
        return run_host(LogFile(log), cfg, out, keep_records=False, workers=workers, **kw)

    tn1 = best_of(lambda: host(sc.nav, 1), 2)
    tn = best_of(lambda: host(sc.nav, 2), 2)
    to = best_of(lambda: host(sc.nav, 2, tmp / "out"), 1)
    print(f"offline navigation of the log: {tn:.2f} s = {span / tn:.0f}x real time "
          f"({span / to:.0f}x writing nav.csv, track.gpx, report.json, plot); in one process "
          f"{span / tn1:.0f}x, ratio {tn1 / tn:.2f}; target 1000x")
    aided = dataclasses.replace(sc.nav, updates=AIDING_MODES["aided"], gnss_until=30.0)
    fixes = scenario.gnss_fixes(sc)
    tf1 = best_of(lambda: host(aided, 1, fixes=fixes), 2)
    tf = best_of(lambda: host(aided, 2, fixes=fixes), 3)
    print(f"offline navigation with the aiding filter (NHC, odometry, stops, GNSS for 30 s): {tf:.2f} s = "
          f"{span / tf:.0f}x real time, {tf / tn:.2f} times the plain SINS's time; in one process "
          f"{span / tf1:.0f}x, ratio {tf1 / tf:.2f}; target 1000x")

    from host_stack.columns import read_columns
    from host_stack.decode import FrameDecoder

    def by_frames() -> FrameDecoder:
        d = FrameDecoder()
        for item in read_log(log):
            d.decode(item.msg)
        return d

    def by_columns() -> FrameDecoder:
        d = FrameDecoder()
        for cols, _bad in read_columns(log):
            d.decode_columns(cols)
        return d

    db = dbc.database()

    def baseline() -> None:
        for msg in can.LogReader(str(log)):
            db.decode_message(msg.arbitration_id, msg.data)

    same = all(getattr(by_frames(), k) == getattr(by_columns(), k) for k in ("seen", "accepted", "rejected"))
    t_cols, t_frames, t_base = best_of(by_columns, 3), best_of(by_frames, 2), best_of(baseline, 1)
    print(f"decode throughput (read, E2E CRC and counter checks, decode): columnar "
          f"{len(frames) / t_cols:,.0f} frames/s, frame by frame {len(frames) / t_frames:,.0f}; python-can "
          f"LogReader + cantools decode_message {len(frames) / t_base:,.0f} frames/s; ratio columnar / "
          f"baseline {t_base / t_cols:.1f} (target 5), frame by frame / baseline {t_base / t_frames:.1f}; "
          f"counts {'identical' if same else 'DIFFERENT'}")

    # live latency: 20 s of driving, paced in real time on the virtual bus
    seg = [m for m in frames if 15.0 <= m.timestamp < 35.0]
    ids = module_frame_ids()
    host_bus = can.Bus(interface="virtual", channel="bench-latency")
    ecu_bus = can.Bus(interface="virtual", channel="bench-latency")
    latencies: list[float] = []
    last_rx = {"t": 0.0}

    def stamped(items):
        for it in items:
            last_rx["t"] = time.perf_counter()
            yield it

    def on_record(_rec) -> None:
        latencies.append(time.perf_counter() - last_rx["t"])

    # the standstill before the segment goes out at once (the host levels on it), the
    # segment itself paced in real time
    prime = [m for m in frames if m.timestamp < 15.0]

    def ecu() -> None:
        send_on_bus(prime, ecu_bus, realtime=False)
        time.sleep(0.5)
        n_prime[0] = len(latencies)
        send_on_bus(seg, ecu_bus, realtime=True)

    n_prime = [0]
    sender = threading.Thread(target=ecu, daemon=True)
    sender.start()
    frames_in = from_bus(host_bus, ids, timeout=0.05, idle_stop=1.5, wait_first=30.0)
    run_host(stamped(frames_in), sc.nav, on_record=on_record)
    sender.join()
    host_bus.shutdown()
    ecu_bus.shutdown()
    lat = np.array(latencies[n_prime[0]:]) * 1e3
    print(f"live latency, frame in to navigation out (virtual bus, real-time ECU, {len(lat)} increments): "
          f"median {np.median(lat):.2f} ms, p99 {np.percentile(lat, 99):.2f} ms")

    # bus load: the module's traffic with index pulses at 4 rev/s (the frame count is what
    # matters here; the samples are those of the static scenario)
    pl = scenario.build("static", "vertical", seed=0, duration=30.0)
    pl.pulses = rotation.index_pulses(rotation.constant_rate(4.0, 40.0), pl.samples.t[-1])
    pl4 = list(simulation.ecu_frames(pl))
    load4 = bus_load(pl4, 5.0, 25.0)
    speed = np.abs(sc.traj.motion(np.array([m.timestamp for m in frames]))[1])
    fast = [m for m, v in zip(frames, speed) if v > 13.5]
    t_fast = np.array([m.timestamp for m in fast])
    load_max = max(bus_load(frames, a, a + 1.0) for a in t_fast[::200]) if len(fast) else float("nan")
    print(f"module bus load: {100 * load4:.2f} % of 500 kbit/s at 4 rev/s (platform); "
          f"{100 * load_max:.2f} % at the highest wheel speed (50 km/h, 7.4 rev/s)")
    # with sectors: the vertical platform at 4 rev/s, 8 sectors a revolution, counted from its module.log
    sec = scenario.build("field", "vertical", seed=0, drive_s=40.0, sectors=8)
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "module.log"
        simulation.write_frames(simulation.ecu_frames(sec), log)
        logged = [r.msg for r in read_log(log) if hasattr(r, "msg")]
    load8 = bus_load(logged, 10.0, 35.0)
    print(f"module bus load with 8 sectors a revolution at 4 rev/s (platform, from its module.log): "
          f"{100 * load8:.2f} % of 500 kbit/s (target 5 %), {load8 / load4:.2f} x one increment a revolution")
    authenticated(sc, tmp, span, load4, load_max, load8)


KEY = bytes.fromhex("000102030405060708090a0b0c0d0e0f")  #: any key: the cost does not depend on it


def authenticated(sc, tmp: Path, span: float, load4: float, load_max: float, load8: float) -> None:
    """The hour's drive with its authenticators, verified, against the same drive without them."""
    plain, signed = tmp / "hour.log", tmp / "hour-authenticated.log"
    frames = list(simulation.ecu_frames(sc, KEY))
    candump.write_log(frames, signed)

    def front(log: Path, key: bytes | None) -> None:
        for _ in FrontEnd(key=key).log_batches(log):
            pass

    def host(log: Path, key: bytes | None, workers: int) -> None:
        run_host(LogFile(log), sc.nav, None, keep_records=False, workers=workers, key=key)

    f0, f1 = best_of(lambda: front(plain, None), 2), best_of(lambda: front(signed, KEY), 2)
    n0, n1 = best_of(lambda: host(plain, None, 2), 2), best_of(lambda: host(signed, KEY, 2), 2)
    o0, o1 = best_of(lambda: host(plain, None, 1), 1), best_of(lambda: host(signed, KEY, 1), 1)
    print(f"authenticated increments, the hour's log ({len(frames)} frames with their authenticators): "
          f"front end (read, decode, verify, assemble) {span / f1:.0f}x real time against {span / f0:.0f}x "
          f"without, ratio {f1 / f0:.2f}; navigate {span / n1:.0f}x against {span / n0:.0f}x, ratio "
          f"{n1 / n0:.2f}; in one process {span / o1:.0f}x against {span / o0:.0f}x, ratio {o1 / o0:.2f} "
          f"(target 1.5)")
    pl = scenario.build("static", "vertical", seed=0, duration=30.0)
    pl.pulses = rotation.index_pulses(rotation.constant_rate(4.0, 40.0), pl.samples.t[-1])
    auth4 = bus_load(list(simulation.ecu_frames(pl, KEY)), 5.0, 25.0)
    speed = np.abs(sc.traj.motion(np.array([m.timestamp for m in frames]))[1])
    t_fast = np.array([m.timestamp for m, v in zip(frames, speed) if v > 13.5])
    auth_max = max(bus_load(frames, a, a + 1.0) for a in t_fast[::220]) if len(t_fast) else float("nan")
    sec = scenario.build("field", "vertical", seed=0, drive_s=40.0, sectors=8)
    auth8 = bus_load(list(simulation.ecu_frames(sec, KEY)), 10.0, 35.0)
    print(f"authenticated module bus load: {100 * auth4:.2f} % of 500 kbit/s at 4 rev/s "
          f"({auth4 / load4:.2f} x without); {100 * auth_max:.2f} % at 50 km/h on a wheel "
          f"({auth_max / load_max:.2f} x); with 8 sectors at 4 rev/s "
          f"{100 * auth8:.2f} % ({auth8 / load8:.2f} x)")


if __name__ == "__main__":
    main()
