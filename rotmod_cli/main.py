"""The ``rotmod`` command line, a thin layer over the library.

Commands (see the README): ``static-test``, ``field-test`` (the core's evaluation
protocols), ``simulate`` (a scenario's module traffic as a candump log, with truth
and GNSS), ``navigate`` (the host offline on a log), ``ecu`` and ``host`` (live on
a python-can bus), ``demo`` (ECU and host together on a bus).
Exit status: 0 when the work was done (rejected frames are reported, not fatal),
1 when nothing usable was found, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import re
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _cmd_static_test(args: argparse.Namespace) -> int:
    from rotmod.protocols import static_test

    st = static_test.StaticTestSettings(duration_s=args.duration, rotation_hz=args.rotation_hz,
                                        preset=args.preset, reorientation_s=args.reorientation_s,
                                        sequence=args.sequence, aux_preset=args.aux_preset,
                                        use_aux=not args.no_aux)
    result = static_test.run_static_test(args.seeds, st, progress=None if args.quiet else _progress)
    print(static_test.format_tables(result))
    for p in static_test.write_outputs(result, Path(args.out)):
        print(f"wrote {p}")
    return 0


def _cmd_field_test(args: argparse.Namespace) -> int:
    from rotmod.protocols import field_test

    progress = None if args.quiet else _progress
    result = field_test.run_field_test(seeds=args.seeds, laps=args.laps, preset=args.preset,
                                       progress=progress)
    if args.budget:
        result["error_budget"] = field_test.error_budget(args.budget, preset=args.preset, progress=progress)
    print(field_test.format_table(result))
    for p in field_test.write_outputs(result, Path(args.out)):
        print(f"wrote {p}")
    return 0


def _scenario(args: argparse.Namespace):
    from rotmod.sim import scenario

    try:
        return scenario.build(args.scenario, args.mount, seed=args.seed, preset_name=args.preset,
                              laps=getattr(args, "laps", 1), duration=getattr(args, "duration", 300.0))
    except ValueError as e:  # the scenario asked for is not one there is
        raise UsageError(str(e)) from None


def _cmd_simulate(args: argparse.Namespace) -> int:
    from module_fw import simulation

    sc = _scenario(args)
    paths = simulation.write(sc, args.out)
    meta = json.loads(paths["scenario"].read_text())
    print(f"{sc.name}: {meta['frames']} frames")
    for p in paths.values():
        print(f"wrote {p}")
    return 0


def _error_row(label: str, e: dict) -> str:
    a = e["autonomy_s"]

    def fmt(v: float | None) -> str:
        return f"{v:10.1f}" if v is not None else f"{'never':>10s}"

    share = f"{e['final_share_pct']:10.2f}" if e["final_share_pct"] is not None else f"{'-':>10s}"
    return (f"{label:26s}{e['final_horizontal_m']:10.2f}{e['max_horizontal_m']:10.2f}{share}"
            f"{fmt(a['10m'])}{fmt(a['50m'])}{fmt(a['100m'])}")


ERROR_HEADER = (f"{'':26s}{'final m':>10s}{'max m':>10s}{'% dist':>10s}{'t>10m s':>10s}{'t>50m s':>10s}"
                f"{'t>100m s':>10s}")


def _print_report(rep: dict) -> None:
    print(f"frames seen {rep['frames_seen']}, accepted {rep['frames_accepted']}, "
          f"rejected {rep['frames_rejected_total']} {rep['frames_rejected'] or ''}")
    print(f"increments {rep['increments']}, gaps {rep['gaps']} (lost {rep['lost_increments']}), "
          f"module restarts {rep['module_restarts']}, navigation records {rep['navigation_records']}")
    if "kernel_drops" in rep:
        print(f"frames the kernel dropped for the host's socket (receive buffer full): {rep['kernel_drops']}")
    if rep.get("increments_dropped"):
        print(f"increments kept out: {rep['increments_dropped']}")
    for line in rep["unreadable_lines"][:5]:
        print(f"  {line}")
    if "errors" in rep:
        print("horizontal error against the reference:")
        print(ERROR_HEADER)
        print(_error_row("host (through CAN)", rep["errors"]))


def _host_config(args: argparse.Namespace, log: Path | None):
    """The navigation's configuration and the scenario's truth file (or None)."""
    import dataclasses

    import numpy as np

    from rotmod.nav.config import NavConfig
    from rotmod.nav.policy import AIDING_MODES
    from rotmod.sim.scenario import read_nav_config

    beside = log.parent / "scenario.json" if log else None
    if args.scenario_file:
        cfg, truth = read_nav_config(args.scenario_file)
    elif beside is not None and beside.exists():
        cfg, truth = read_nav_config(beside)
    elif args.lat is None or args.lon is None:
        raise UsageError("give --scenario-file, or --mount, --lat, --lon, --alt and --heading")
    else:
        cfg, truth = NavConfig(mount=args.mount, lat=np.deg2rad(args.lat), lon=np.deg2rad(args.lon),
                               alt=args.alt, heading=np.deg2rad(args.heading)), None
    changes: dict = {}
    if args.aiding is not None:
        changes["updates"] = AIDING_MODES[args.aiding]
    if args.gnss_until is not None:
        changes["gnss_until"] = args.gnss_until
    if args.wheel_radius is not None:
        changes["wheel_radius"] = args.wheel_radius
    if args.heading_from_gnss:
        if not args.gnss:
            raise UsageError("--heading-from-gnss needs --gnss")
        changes["heading_from_gnss"] = True
        changes["heading_sigma"] = max(cfg.heading_sigma, math.radians(10.0))
    return dataclasses.replace(cfg, **changes), truth


def _fixes(args: argparse.Namespace, cfg) -> list:
    """GNSS fixes from ``--gnss`` (none without it); a note when the configuration wants GNSS."""
    if not args.gnss:
        if "gnss" in cfg.updates:
            _progress("note: the aiding uses GNSS but no --gnss file was given")
        return []
    from host_stack.gnss_input import read_fixes

    fixes, counts = read_fixes(args.gnss, args.gnss_time_offset)
    _progress(f"gnss: {counts['fixes']} fixes from {args.gnss} ({counts['invalid']} without a position, "
              f"{counts['unreadable']} unreadable lines); used up to module time {cfg.gnss_until:g} s")
    return fixes


def _reference(args: argparse.Namespace, truth: Path | None):
    from host_stack.pipeline import Reference

    if args.reference:
        return Reference.from_csv(args.reference)
    return Reference.from_csv(truth) if truth is not None else None


def _cmd_navigate(args: argparse.Namespace) -> int:
    from host_stack.front_end import LogFile
    from host_stack.pipeline import run_host

    log = Path(args.log)
    if not log.exists():
        print(f"rotmod navigate: {log}: no such file", file=sys.stderr)
        return 1
    cfg, truth = _host_config(args, log)
    ref = _reference(args, truth)
    run = run_host(LogFile(log), cfg, args.out, ref, fixes=_fixes(args, cfg), keep_records=False,
                   stop_on_interrupt=True)
    rep = run.report(ref)
    _print_report(rep)
    for name in ("nav.csv", "track.gpx", "report.json", "nav.png"):
        if (Path(args.out) / name).exists():
            print(f"wrote {Path(args.out) / name}")
    if run.interrupted:
        return _interrupted("navigate")
    if not run.navigated:
        print(f"rotmod navigate: {log}: no usable increment found", file=sys.stderr)
        return 1
    if run.front.unreadable_count:  # navigated around it, but the input is damaged: say so in the status too
        print(f"rotmod navigate: {log}: {run.front.unreadable_count} unreadable line(s) or record(s), the "
              f"first {run.front.unreadable[0]}", file=sys.stderr)
        return 1
    return 0


def _interrupted(command: str) -> int:
    """Ctrl-C ended a run: say so; the exit status of an interrupt."""
    print(f"rotmod {command}: interrupted; the outputs are valid up to the last record", file=sys.stderr)
    return 130


def _bus(args: argparse.Namespace):
    import can

    return can.Bus(interface=args.interface, channel=args.channel, receive_own_messages=False)


def _cmd_ecu(args: argparse.Namespace) -> int:
    """The module live: CANopen node and ECU on one bus, until the scenario ends (or Ctrl-C)."""
    from module_fw.canopen.device import ModuleDevice
    from module_fw.ecu import EcuConfig
    from module_fw.sources import platform_source, replay_source

    sc = _scenario(args)
    has_motor = sc.mount.rotating and not sc.mount.is_wheel
    source = platform_source(sc) if has_motor else replay_source(sc)
    store = Path(args.store)
    store.parent.mkdir(parents=True, exist_ok=True)
    with _bus(args) as bus:
        dev = ModuleDevice(bus, store, node_id=args.node_id, source=source, base=EcuConfig.for_scenario(sc),
                           realtime=not args.fast, self_start=not args.wait_for_nmt)
        dev.set_scenario_defaults(sc)
        _progress(f"ecu: {sc.name}, CANopen node {dev.node_id} on {args.interface}:{args.channel}"
                  + (", waiting for NMT start" if args.wait_for_nmt else ""))
        dev.start()
        try:
            dev.wait()
        except KeyboardInterrupt:
            _progress("ecu: interrupted")
        finally:
            dev.stop()
    print(f"sent {dev.frames_sent} frames on {args.interface}:{args.channel}")
    return 0


def _cmd_host(args: argparse.Namespace) -> int:
    from host_stack.pipeline import module_frame_ids, run_host
    from host_stack.publish import NavPublisher
    from host_stack.receive import from_bus

    cfg, truth = _host_config(args, None)
    ref = _reference(args, truth)
    ids = module_frame_ids()
    with _bus(args) as bus:
        pub = NavPublisher(bus) if args.publish else None
        live: dict = {}
        run = run_host(from_bus(bus, ids, idle_stop=args.idle_stop, stats=live), cfg, args.out, ref, pub,
                       fixes=_fixes(args, cfg), keep_records=False, stop_on_interrupt=True, live=live)
    _print_report(run.report(ref))
    if run.interrupted:
        return _interrupted("host")
    return 0 if run.navigated else 1


def _cmd_demo(args: argparse.Namespace) -> int:
    """ECU and host on one bus: python-can's virtual bus by default, or SocketCAN."""
    import can

    from host_stack.pipeline import module_frame_ids, run_host
    from host_stack.publish import NavPublisher
    from host_stack.receive import from_bus
    from module_fw import simulation
    from module_fw.ecu import send_on_bus
    from rotmod.protocols.field_test import core_navigation

    t0 = time.monotonic()
    args.scenario, args.mount = args.scenario or "field", args.mount or "wheel"
    sc = _scenario(args)
    if args.aiding != "none":  # the product: the aiding filter, GNSS for the first 30 s
        import dataclasses

        from rotmod.nav.policy import AIDING_MODES
        from rotmod.sim.scenario import gnss_fixes

        nav = dataclasses.replace(sc.nav, updates=AIDING_MODES[args.aiding], gnss_until=DEMO_GNSS_S)
        sc = dataclasses.replace(sc, nav=nav)
    fixes = gnss_fixes(sc) if "gnss" in sc.nav.updates else []
    _progress(f"demo: {sc.name} on {args.interface}:{args.channel} "
              f"({'real time' if args.realtime else 'as fast as the bus takes it'})")
    frames = list(simulation.ecu_frames(sc))
    out = Path(args.out)
    ids = module_frame_ids()
    host_bus = can.Bus(interface=args.interface, channel=args.channel)
    ecu_bus = can.Bus(interface=args.interface, channel=args.channel)
    sender = threading.Thread(target=send_on_bus, args=(frames, ecu_bus, args.realtime), daemon=True)
    simulation.write(sc, out / "simulated")  # the same traffic as a log, with truth and GNSS
    from host_stack.pipeline import Reference

    ref = Reference.from_csv(out / "simulated" / "truth.csv")
    count = {"n": 0}

    def tick(rec) -> None:
        count["n"] += 1
        if count["n"] % 200 == 0:
            _progress(f"demo: module time {rec.t:7.1f} s, {count['n']} navigation records")

    sender.start()
    try:
        frames_in = from_bus(host_bus, ids, timeout=0.2, idle_stop=2.0, wait_first=30.0)
        run = run_host(frames_in, sc.nav, out / "host", ref,
                       NavPublisher(host_bus), on_record=tick, fixes=fixes, keep_records=False)
    finally:
        sender.join()
        host_bus.shutdown()
        ecu_bus.shutdown()
    rep = run.report(ref)
    print(f"demo: {sc.name}, {len(frames)} frames sent by the module ECU, host on {args.interface}")
    _print_report(rep)
    if run.navigated:  # the same samples through the core alone: the CAN path must equal it
        from dbc.increment_codec import IncrementCodec
        from host_stack.navigate import NavRecord
        from host_stack.pipeline import score
        from rotmod.types import NavState

        core = core_navigation(sc, IncrementCodec().angle_lsb)
        recs = [NavRecord(float(core.t[i]), NavState(core.t[i], core.lat[i], core.lon[i], core.alt[i],
                                                     core.velocity_n[i], core.c_nb[i]), "navigating", 1, i)
                for i in range(1, len(core.t))]
        print(_error_row("core pipeline (no CAN)", score(recs, ref)))
    print(f"outputs in {out / 'host'} (nav.csv, track.gpx, report.json, nav.png); "
          f"took {time.monotonic() - t0:.1f} s")
    return 0 if run.navigated else 1


def _cmd_config(args: argparse.Namespace) -> int:
    """CANopen configuration of the module: scan, get, set, save, restore, nmt, watch."""
    import can

    from host_stack.canopen_master import ConfigError, ModuleMaster

    bus = can.Bus(interface=args.interface, channel=args.channel)
    master = ModuleMaster(bus, args.node_id, timeout=args.timeout)
    try:
        if args.action == "scan":
            found = master.scan()
            print("nodes: " + (", ".join(str(n) for n in found) if found else "none answered"))
            return 0 if found else 1
        if args.action == "get":
            default = ["Rotation rate setpoint", "Operating mode", "Stall timeout", "Producer heartbeat time",
                       "Measured rotation rate", "Revolution count", "Module state"]
            for name in args.names or default:
                var = master.variable(name)
                print(f"{var.name} = {master.get(name)}")
            return 0
        if args.action == "set":
            if len(args.names) != 2:
                raise ConfigError("set needs a parameter name and a value")
            master.set(args.names[0], args.names[1])
            print(f"{master.variable(args.names[0]).name} = {master.get(args.names[0])}")
            return 0
        if args.action in ("save", "restore"):
            getattr(master, args.action)()
            note = " (defaults at the next reset)" if args.action == "restore" else ""
            print(f"{args.action}: done{note}")
            return 0
        if args.action == "nmt":
            master.nmt(args.names[0] if args.names else "")
            print(f"nmt {args.names[0]}: sent")
            return 0
        if args.action == "watch":
            period = master.get("Producer heartbeat time") / 1000.0
            for t, ev in master.watch_heartbeat(args.duration, period):
                note = f" (over {3 * period:.2f} s)" if ev == "missing" else ""
                print(f"{t:7.2f} s heartbeat {ev}{note}")
            return 0
        raise ConfigError(f"unknown action {args.action!r}")
    except ConfigError as e:
        print(f"rotmod config: {e}", file=sys.stderr)
        return 1
    finally:
        master.close()
        bus.shutdown()


def _cmd_wid(args: argparse.Namespace) -> int:
    """A WID trial's wheel IMU (or every wheel: ``--wheel all``) through the encoder-less module and
    the host, against its GNSS-RTK; with every wheel, which are the rear ones."""
    if args.wheel != "all":
        return _wid_wheel(args, Path(args.out))[0]
    from host_stack.outputs import write_json
    from host_stack.wid_reference import rear_pair

    rc, departure, side, figures = 0, {}, {}, {}
    chassis = _chassis_yaw(Path(args.trial))
    for k in range(1, 5):
        wheel = f"IMU{k}"
        one = argparse.Namespace(**{**vars(args), "wheel": wheel})
        code, report = _wid_wheel(one, Path(args.out) / wheel, chassis)
        rc = max(rc, code)
        if report:
            departure[wheel] = report.get("steering_departure_deg", float("nan"))
            side[wheel] = report["mount"]
            figures[wheel] = report["error_end_pct_of_distance"]
    rear = rear_pair(departure, side)
    if rear:
        front = sorted(set(departure) - set(rear))
        print(f"rear (non-steering) wheels, from the data: {', '.join(rear)}: their heading departs "
              f"{', '.join(f'{departure[w]:.1f}' for w in rear)} deg RMS from the chassis IMU's yaw, the "
              f"steered {', '.join(front)} {', '.join(f'{departure[w]:.1f}' for w in front)} deg")
    write_json(Path(args.out) / "wheels.json", {"rear": rear, "steering_departure_deg": departure,
                                                "mount": side, "error_end_pct_of_distance": figures})
    return rc


def _chassis_yaw(trial: Path) -> tuple | None:
    """The trial's chassis IMU (``CAR.csv``) as ``(t, yaw)``, or None where there is none."""
    from host_stack.wid_reference import chassis_yaw
    from module_fw.sources import read_wid

    if not (trial / "CAR.csv").exists():
        return None
    car = read_wid(trial / "CAR.csv")
    return car.t, chassis_yaw(car.t, car.gyro, car.accel, car.corrupt)


def _wid_wheel(args: argparse.Namespace, out: Path, chassis: tuple | None = None) -> tuple[int, dict]:
    """One wheel of a WID trial into ``out``; the exit status and the report written (empty on failure).

    ``chassis`` is :func:`_chassis_yaw` of the trial (read here when not given)."""
    from dbc import candump
    from host_stack.front_end import LogFile
    from host_stack.outputs import write_json
    from host_stack.pipeline import run_host
    from host_stack.wid_reference import WidReference, steering_departure
    from module_fw.recording import wid_traffic
    from module_fw.sources import read_wid, rest_period, wheel_distance, wheel_side
    from rotmod.mount import Mount

    trial = Path(args.trial)
    rec = read_wid(trial / f"{args.wheel}.csv")
    rolled = wheel_distance(rec, args.wheel_radius)
    ref = WidReference.load(trial / "GNSS.csv", rec.t, rolled, args.gnss_sigma, args.clock_align,
                            args.clock_offset)
    side = wheel_side(rec)
    frames, _ = wid_traffic(rec, Mount(kind=side), ref.lat, ref.alt)
    out.mkdir(parents=True, exist_ok=True)
    n = candump.write_log(frames, out / "module.log")
    cfg = ref.nav_config(side, rest_period(rec), args.wheel_radius, args.aiding, args.gnss_sigma)
    if args.gnss_whole_drive:
        cfg = dataclasses.replace(cfg, gnss_until=math.inf)
    run = run_host(LogFile(out / "module.log"), cfg, out / "host", fixes=ref.fixes, keep_records=False)
    if not run.navigated:
        print(f"rotmod wid: {trial}: nothing navigated", file=sys.stderr)
        return 1, {}
    figures, hz = ref.score(run.track)
    report = {"trial": trial.name, "wheel": args.wheel, "mount": side, "frames": n, "aiding": args.aiding,
              **figures, **run.navigator.wheel_estimates}
    chassis = chassis if chassis is not None else _chassis_yaw(trial)
    if chassis is not None:  # the chassis IMU, on the wheels' clock: does this wheel steer?
        departure = steering_departure(run.track, *chassis, cfg.gnss_until)
        report["steering_departure_deg"] = math.degrees(departure)
    write_json(out / "report.json", report)
    ref.write_map(out / "map.png", run.track, hz)
    print(f"{trial.name} {args.wheel} ({side}): {figures['distance_m']:.0f} m driven; horizontal error at "
          f"the end {hz[-1]:.1f} m ({figures['error_end_pct_of_distance']:.1f} %), max {hz.max():.1f} m; "
          f"GNSS until {cfg.gnss_until:.1f} s (motion from {ref.motion_s:.1f} s)")
    print(f"wrote {out / 'report.json'}, {out / 'map.png'}, {out / 'module.log'}")
    return 0, report


DEMO_GNSS_S = 30.0  #: s of GNSS the demo's host gets
#: m: the WID car's effective rolling radius as its dataset states it (1.81 m a revolution)
WID_WHEEL_RADIUS = 0.288



def _number(kind: type, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False):
    """An argparse type: a finite ``kind`` within ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not math.isfinite(value) or value < lo or value > hi or (lo_open and value == lo):
            low = "above" if lo_open else "from"
            raise argparse.ArgumentTypeError(f"{text} is out of range ({low} {lo:g} to {hi:g})")
        return value

    return parse


POSITIVE = _number(float, 0.0, 1e6, lo_open=True)
FINITE = _number(float, -1e9, 1e9)
SEEDS = _number(int, 1, 10000)
NODE_ID = _number(int, 1, 127)
RADIUS = _number(float, 0.05, 2.0)  #: a wheel's rolling radius, m
DURATION = _number(float, 20.0, 4 * 3600.0)  #: a static record, s

def _add_scenario_args(p: argparse.ArgumentParser, positional: bool = True) -> None:
    from rotmod.sim.imu_errors import PRESETS

    if positional:
        p.add_argument("scenario", choices=["static", "field"], help="static turntable or field drive")
    else:
        p.add_argument("--scenario", choices=["static", "field"], default=None)
    p.add_argument("--mount", default=None if not positional else "wheel",
                   help="static: none|vertical|horizontal; field: chassis|vertical|longitudinal|wheel")
    p.add_argument("--seed", type=_number(int, 0, 2**32 - 1), default=0)
    p.add_argument("--preset", default="mti1", choices=sorted(PRESETS))
    p.add_argument("--laps", type=_number(int, 1, 50), default=1, help="field: laps of the route")
    p.add_argument("--duration", type=DURATION, default=300.0, help="static: seconds")


def _add_host_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario-file", help="scenario.json written by 'rotmod simulate' (mount, start)")
    p.add_argument("--reference", help="reference track CSV (t_s,lat_deg,lon_deg,h_m) for error figures")
    p.add_argument("--mount", default="wheel-right", help="without a scenario file: the mount kind")
    p.add_argument("--lat", type=_number(float, -90.0, 90.0), help="start latitude, deg")
    p.add_argument("--lon", type=_number(float, -180.0, 180.0), help="start longitude, deg")
    p.add_argument("--alt", type=_number(float, -1000.0, 20000.0), default=0.0, help="start height, m")
    p.add_argument("--heading", type=_number(float, -360.0, 360.0), default=0.0, help="start heading, deg")
    p.add_argument("--aiding", choices=["none", "unaided", "constrained", "aided"], default=None,
                   help="the aiding filter: none (the paper's SINS), unaided (stops only), constrained "
                        "(+ non-holonomic constraint), aided (+ odometry and GNSS); default: the scenario's")
    p.add_argument("--gnss", help="GNSS positions: a CSV (t_s,lat_deg,lon_deg,h_m) or an NMEA 0183 file")
    p.add_argument("--gnss-until", type=_number(float, 0.0, 1e7), default=None,
                   help="use GNSS up to this module time, s")
    p.add_argument("--gnss-time-offset", type=FINITE, default=0.0,
                   help="module time minus GNSS time, s (NMEA: from its first fix)")
    p.add_argument("--wheel-radius", type=RADIUS, default=None, help="nominal rolling radius, m")
    p.add_argument("--heading-from-gnss", action="store_true",
                   help="find the heading from the GNSS course once moving (--heading a placeholder)")


def _add_bus_args(p: argparse.ArgumentParser, default_interface: str = "virtual") -> None:
    p.add_argument("--interface", default=default_interface,
                   help="python-can interface (virtual, socketcan, ...)")
    p.add_argument("--channel", default="rotmod", help="python-can channel (e.g. vcan0)")


def build_parser() -> argparse.ArgumentParser:
    from rotmod.reorientation import SEQUENCES
    from rotmod.sim.imu_errors import PRESETS

    parser = argparse.ArgumentParser(prog="rotmod", description="Rotation-modulated MEMS IMU tools")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("static-test", help="the paper's static turntable test (DESIGN §3)")
    p.add_argument("--seeds", type=SEEDS, default=20, help="number of seeded runs (default 20)")
    p.add_argument("--out", default="out/static-test", help="output folder")
    p.add_argument("--duration", type=DURATION, default=300.0, help="record length, s")
    p.add_argument("--rotation-hz", type=_number(float, 0.0, 50.0, lo_open=True), default=0.5,
                   help="rotation rate, rev/s")
    p.add_argument("--preset", default="mti1", choices=sorted(PRESETS), help="IMU preset")
    p.add_argument("--reorientation-s", type=_number(float, 1.0, 3600.0), default=20.0,
                   help="reoriented: seconds in each position of the two-position mechanism")
    p.add_argument("--sequence", default="four", choices=sorted(SEQUENCES),
                   help="reoriented: positions 0/90 deg (two) or 0/90/180/270 deg (four)")
    p.add_argument("--aux-preset", default="lsm9ds1-2000dps", choices=sorted(PRESETS),
                   help="reoriented: the auxiliary IMU standing in over the turns")
    p.add_argument("--no-aux", action="store_true",
                   help="reoriented: the main IMU through the turns (mapped by the commanded servo angle)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_static_test)
    p = sub.add_parser("field-test", help="the field protocol: 2 km route, four mounts (DESIGN §6)")
    p.add_argument("--laps", type=_number(int, 1, 50), default=1, help="laps of the ~2 km route")
    p.add_argument("--out", default="out/field-test", help="output folder")
    p.add_argument("--preset", default="mti1", choices=sorted(PRESETS), help="IMU preset")
    p.add_argument("--seeds", type=SEEDS, default=10, help="seeded runs; figures are medians over them")
    p.add_argument("--budget", type=_number(int, 0, 10000), default=0, metavar="SEEDS",
                   help="also break the wheel's unaided error down by source, over this many seeds")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_field_test)
    p = sub.add_parser("simulate", help="a scenario's module traffic as a candump log, with truth and GNSS")
    _add_scenario_args(p)
    p.add_argument("--out", default="out/simulate", help="output folder")
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("navigate", help="the host offline on a log (candump .log, .asc, .blf)")
    p.add_argument("log")
    p.add_argument("--out", default="out/navigate")
    _add_host_args(p)
    p.set_defaults(func=_cmd_navigate)
    p = sub.add_parser("ecu", help="the module ECU live on a bus")
    _add_scenario_args(p)
    _add_bus_args(p)
    p.add_argument("--fast", action="store_true", help="as fast as possible instead of real time")
    p.add_argument("--node-id", type=NODE_ID, default=None, help="CANopen node-id (default: the DBC's, 33)")
    p.add_argument("--store", default="out/ecu/parameters.json",
                   help="file of the parameters stored by 'rotmod config save'")
    p.add_argument("--wait-for-nmt", action="store_true",
                   help="stay pre-operational until the master sends NMT start")
    p.set_defaults(func=_cmd_ecu)
    p = sub.add_parser("host", help="the host live on a bus")
    _add_host_args(p)
    _add_bus_args(p)
    p.add_argument("--out", default="out/host")
    p.add_argument("--publish", action="store_true", help="publish the navigation solution on the bus")
    p.add_argument("--idle-stop", type=POSITIVE, default=None, help="stop after this many idle seconds")
    p.set_defaults(func=_cmd_host)
    p = sub.add_parser("config", help="CANopen configuration of the module (scan, get, set, save, ...)")
    p.add_argument("action", choices=["scan", "get", "set", "save", "restore", "nmt", "watch"])
    p.add_argument("names", nargs="*", help="get: names; set: name value; nmt: start|stop|preop|reset")
    p.add_argument("--node-id", type=NODE_ID, default=None, help="default: the DBC's CANopenNodeId")
    p.add_argument("--timeout", type=_number(float, 0.0, 60.0, lo_open=True), default=0.5,
                   help="SDO answer timeout, s")
    p.add_argument("--duration", type=POSITIVE, default=5.0, help="watch: seconds")
    _add_bus_args(p)
    p.set_defaults(func=_cmd_config)
    p = sub.add_parser("wid", help="a WID trial's wheel IMU through the module and the host, against GNSS")
    p.add_argument("trial", help="the trial's folder (IMUk.csv, GNSS.csv), e.g. ../shared/data/wid/trial06")
    p.add_argument("--wheel", default="IMU1", help="the wheel IMU file's name (IMU1..IMU4), or all")
    p.add_argument("--aiding", choices=["none", "unaided", "constrained", "aided"], default="aided")
    p.add_argument("--wheel-radius", type=RADIUS, default=WID_WHEEL_RADIUS,
                   help="the car's rolling radius, m (known to 1 %%; default the WID car's)")
    p.add_argument("--gnss-sigma", type=_number(float, 0.0, 100.0, lo_open=True), default=0.05,
                   help="GNSS-RTK horizontal sigma, m")
    p.add_argument("--gnss-whole-drive", action="store_true",
                   help="use the GNSS throughout (a calibration run), not only until 1 s after 2 m/s")
    p.add_argument("--clock-align", choices=["fit", "threshold"], default="fit",
                   help="IMU/GNSS clocks: the fixes over the start of motion fitted to the rolled distance, "
                        "or both records' first 0.3 m alone")
    p.add_argument("--clock-offset", type=_number(float, -1e6, 1e6), default=None,
                   help="the IMU/GNSS clock offset when known, s (IMU clock plus it: the GNSS file's)")
    p.add_argument("--out", default="out/wid")
    p.set_defaults(func=_cmd_wid)
    p = sub.add_parser("demo", help="ECU and host together on a bus (virtual by default)")
    _add_scenario_args(p, positional=False)
    _add_bus_args(p)
    p.add_argument("--realtime", action="store_true", help="pace the module in real time")
    p.add_argument("--aiding", choices=["none", "unaided", "constrained", "aided"], default="aided",
                   help="the host's aiding filter (aided: GNSS for the first 30 s)")
    p.add_argument("--out", default="out/demo")
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The command line. Exit status: 0 done, 1 bad input (a file, a bus, the data), 2 bad usage
    (arguments, an output folder that cannot be written), 130 interrupted; every failure one line
    on stderr, never a traceback (set ``ROTMOD_DEBUG=1`` for one)."""
    parser = build_parser()
    # a value such as -inf is not an option: a leading space keeps argparse from taking it for one
    # (float() ignores it), so that "config set NAME -inf" reaches the module and its limit check
    argv = [" " + a if re.fullmatch(r"-(inf|infinity|nan)", a, re.I) else a
            for a in (sys.argv[1:] if argv is None else argv)]
    args = parser.parse_args(argv)
    name = f"rotmod {args.command}"
    logging.getLogger("canopen").setLevel(logging.CRITICAL)  # its SDO aborts come back as our one line
    try:
        _check_out(args)
        return int(args.func(args))
    except UsageError as e:
        print(f"{name}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (| head): nothing more to say
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - the interpreter flushes it at exit
        return 0
    except Exception as e:  # bad input, a bus error and the like: one line
        if os.environ.get("ROTMOD_DEBUG"):
            raise
        named = isinstance(e, (ValueError, OSError, MemoryError, LookupError))  # their text says what
        print(f"{name}: {'' if named else type(e).__name__ + ': '}{_one_line(e)}", file=sys.stderr)
        return 1


class UsageError(ValueError):
    """An argument the command cannot use."""


def _one_line(e: BaseException) -> str:
    text = str(e) or type(e).__name__
    if isinstance(e, MemoryError):
        text = "out of memory: ask for less (a shorter record, fewer laps)"
    return " ".join(text.split())


def _check_out(args: argparse.Namespace) -> None:
    """``--out`` must be a folder that can be made and written."""
    out = getattr(args, "out", None)
    if out is None:
        return
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out {out}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".rotmod-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UsageError(f"--out {out}: cannot write there ({e.strerror or e})") from None


if __name__ == "__main__":
    sys.exit(main())
