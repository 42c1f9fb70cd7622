"""The ``rotmod`` command line (``docs/cli.md``): arguments in, one library call a command.

Heavy libraries are imported by the command that uses them: ``--help`` answers at once. Exit
status: 0 done (warnings on stderr), 1 nothing usable or bad input, 2 bad usage, 130 interrupted;
a failure is one line on stderr, never a traceback (``ROTMOD_DEBUG=1`` for one)."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections import Counter
from collections.abc import Sequence
from functools import partial
from pathlib import Path

from rotmod_cli.options import UsageError, parse

_progress = partial(print, file=sys.stderr, flush=True)  # progress lines, apart from the results


def _cmd_static_test(args: argparse.Namespace) -> int:
    from evaluation import static_test

    st = static_test.StaticTestSettings(duration_s=args.duration, rotation_hz=args.rotation_hz,
                                        preset=args.preset, reorientation_s=args.reorientation_s,
                                        sequence=args.sequence, aux_preset=args.aux_preset,
                                        use_aux=not args.no_aux, sectors=args.sectors)
    print(static_test.run(args.seeds, st, Path(args.out), None if args.quiet else _progress))
    return 0


def _cmd_field_test(args: argparse.Namespace) -> int:
    from evaluation import field_test

    print(field_test.run(args.seeds, args.laps, args.preset, args.budget, Path(args.out),
                         None if args.quiet else _progress, args.sectors, _road(args), args.route))
    return 0


def _road(args: argparse.Namespace):
    from rotmod.sim.road import road_named  # a road term that is not one: its UsageError

    return road_named(args.road, args.road_without)


def _scenario(args: argparse.Namespace):
    from rotmod.sim import scenario  # a scenario that is not one there is: its UsageError

    return scenario.build_named(args.scenario, args.mount, seed=args.seed, preset_name=args.preset,
                                laps=args.laps, duration=args.duration, route=args.route,
                                rotation_hz=args.rotation_hz, sectors=args.sectors, road=_road(args))


def _cmd_simulate(args: argparse.Namespace) -> int:
    from module_fw import simulation

    paths = simulation.write(_scenario(args), args.out, log_format=args.log_format, key=args.key)
    print("\n".join(f"wrote {p}" for p in paths.values()))
    return 0


def _host_options(args: argparse.Namespace) -> dict:
    """The host's options of a command line by :func:`evaluation.offline.host_setup`'s names."""
    same = ("scenario_file", "mount", "aiding", "gnss_until", "wheel_radius", "heading_from_gnss", "imu",
            "node", "axle", "track", "gnss", "gnss_time_offset", "reference")
    start = {"lat_deg": args.lat, "lon_deg": args.lon, "alt_m": args.alt, "heading_deg": args.heading}
    return {**{k: getattr(args, k) for k in same}, **start}


def _finish(args: argparse.Namespace, run, ref, source: str) -> int:
    """The run's summary on stdout, its outcome's line on stderr; the exit status."""
    from host_stack.summary import report_lines

    print("\n".join(report_lines(run.report(ref))))
    status, line = run.outcome(source, args.strict)
    if line:
        print(f"rotmod {args.command}: {line}", file=sys.stderr)
    return status


def _cmd_record(args: argparse.Namespace) -> int:
    from module_fw.recorded_drive import write_recorded_drive
    from module_fw.recording_layout import CsvLayout, read_layout

    if args.format == "csv" and not args.layout:
        raise UsageError("--format csv needs --layout FILE (columns, units, spin axis: docs/robustness.md)")
    if args.format == "wid":
        from evaluation.wid.reader import read_wid as read
    else:
        read = partial(read_layout, layout=CsvLayout.from_toml(args.layout))
    drive = write_recorded_drive(read(args.file), args.out, args.wheel_radius, args.imu)
    print("\n".join(drive.lines()))
    return _defects(args, drive.defects.total, f"{args.file}: recording defects: {drive.defects.summary()}")


def _defects(args: argparse.Namespace, count: int, line: str) -> int:
    """0, or 3 with ``--strict``, after warning of ``count`` defects (none: silent)."""
    if count:
        print(f"rotmod {args.command}: {line}", file=sys.stderr)
    return 3 if count and args.strict else 0


def _cmd_navigate(args: argparse.Namespace) -> int:
    from evaluation.offline import navigate_log
    from host_stack.pipeline import OUTPUTS

    run, ref = navigate_log(args.log, args.out, _progress, key=args.key, **_host_options(args))
    status = _finish(args, run, ref, args.log)
    print("\n".join(f"wrote {Path(args.out) / n}" for n in OUTPUTS if (Path(args.out) / n).exists()))
    return status


def _cmd_batch(args: argparse.Namespace) -> int:
    from evaluation.batch import run_batch

    rows = run_batch(args.inputs, args.out, args.workers, args.scheduler, args.force, _progress, args.key)
    n = Counter(r["status"] for r in rows)
    print(f"wrote {Path(args.out) / 'summary.csv'} and summary.parquet: {n['ok']} ok, "
          f"{n['damaged']} damaged, {n['failed']} failed")
    if n["failed"] == len(rows):
        return 1
    first = next((f"; the first, {r['path']}: {r['error']}" for r in rows if r["status"] == "failed"), "")
    line = f"{n['failed']} log(s) failed, {n['damaged']} damaged{first}"
    return _defects(args, n["failed"] + n["damaged"], line)


def _bus(args: argparse.Namespace):
    from dbc.bus import open_bus

    return open_bus(args.interface, args.channel, receive_own_messages=False)


def _cmd_ecu(args: argparse.Namespace) -> int:
    from module_fw.canopen.device import run_device

    with _bus(args) as bus:
        sent = run_device(bus, _scenario(args), Path(args.store), args.node_id, not args.fast,
                          not args.wait_for_nmt, _progress, key=args.key)
    print(f"sent {sent} frames on {args.interface}:{args.channel}")
    return 0


def _cmd_host(args: argparse.Namespace) -> int:
    from evaluation.offline import host_setup
    from host_stack.pipeline import module_frame_ids, run_host
    from host_stack.publish import NavPublisher
    from host_stack.receive import from_bus

    cfg, ref, fixes, axle = host_setup(None, _progress, **_host_options(args))
    with _bus(args) as bus:
        live: dict = {}
        run = run_host(from_bus(bus, module_frame_ids(), idle_stop=args.idle_stop, stats=live), cfg, args.out,
                       ref, NavPublisher(bus) if args.publish else None, fixes=fixes, keep_records=False,
                       stop_on_interrupt=True, live=live, node=args.node, axle=axle, key=args.key,
                       freshness=args.freshness)
    return _finish(args, run, ref, f"{args.interface}:{args.channel}")


def _cmd_demo(args: argparse.Namespace) -> int:
    from evaluation.demo import run_demo

    return 0 if run_demo(_scenario(args), args.out, args.interface, args.channel, args.realtime, args.aiding,
                         progress=_progress).navigated else 1


def _cmd_dbc(args: argparse.Namespace) -> int:
    from dbc.layout import dbc_text

    text = dbc_text(args.nodes)
    if args.out:
        Path(args.out).write_text(text)
    print(f"wrote {args.out}" if args.out else text, end="\n" if args.out else "")
    return 0


def _cmd_config(args: argparse.Namespace) -> int:
    from host_stack.canopen_master import configure

    lines, ok = configure(args.interface, args.channel, args.node_id, args.timeout, args.action, args.names,
                          args.duration)
    print("\n".join(lines))
    return 0 if ok else 1


def _cmd_wid(args: argparse.Namespace) -> int:
    from evaluation.wid.run import WidOptions, run_trial, run_wheel

    opts = WidOptions(args.aiding, args.wheel_radius, args.gnss_sigma, args.gnss_whole_drive,
                      args.clock_align, args.clock_offset, args.imu, args.key)
    if args.wheel == "all":
        summary, failed = run_trial(args.trial, args.out, opts)
        if not summary["figures"]:
            return 1
        count = len(failed) + sum(summary["defects"].values())
        line = f"{len(failed)} wheel(s) not run, {count - len(failed)} recording defect(s)"
        return _defects(args, count, line)
    rep = run_wheel(args.trial, args.wheel, args.out, opts)  # a WidError is one line and status 1
    return _defects(args, sum(rep["recording_defects"].values()), "recording defects (see report.json)")


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status (see the module docstring)."""
    args = parse(sys.argv[1:] if argv is None else argv)
    name = f"rotmod {args.command}"
    logging.getLogger("canopen").setLevel(logging.CRITICAL)  # its SDO aborts come back as our one line
    try:
        return int(globals()["_cmd_" + args.command.replace("-", "_")](args))
    except (UsageError, KeyboardInterrupt) as e:
        print(f"{name}: {e if isinstance(e, UsageError) else 'interrupted'}", file=sys.stderr)
        return 2 if isinstance(e, UsageError) else 130
    except BrokenPipeError:  # the reader went away (| head): nothing more to say
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - the interpreter flushes it at exit
        return 0
    except Exception as e:  # bad input, a bus error and the like: one line
        if os.environ.get("ROTMOD_DEBUG"):
            raise
        kind = "" if isinstance(e, (ValueError, OSError, LookupError)) else f"{type(e).__name__}: "
        text = "out of memory: ask for less" if isinstance(e, MemoryError) else " ".join(str(e).split())
        print(f"{name}: {kind}{text or type(e).__name__}", file=sys.stderr)  # their text says what
        return 1


if __name__ == "__main__":
    sys.exit(main())
