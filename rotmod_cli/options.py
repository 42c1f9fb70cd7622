"""The ``rotmod`` commands' arguments: names, types, ranges and help, from the light vocabulary."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from rotmod import vocabulary as vocab
from rotmod.vocabulary import MOUNTS, UsageError

__all__ = ["UsageError", "build_parser", "parse"]


def number(kind: type, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False):
    """An argparse type: a finite ``kind`` within ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"not {what}: {text}") from None
        if not math.isfinite(value) or value < lo or value > hi or (lo_open and value == lo):
            span = f"{'above' if lo_open else 'from'} {lo:g} to {hi:g}" if hi < 1e8 else f"at least {lo:g}"
            raise argparse.ArgumentTypeError(f"{text.strip()} is out of range ({span})")
        return value

    return parse


def folder(text: str) -> str:
    """An argparse type: an output folder that can be made and written."""
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text}: exists and is not a folder")
    try:
        Path(text).mkdir(parents=True, exist_ok=True)
        (Path(text) / ".rotmod-write-test").write_text("")
        (Path(text) / ".rotmod-write-test").unlink()
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{text}: cannot write there ({e.strerror or e})") from None
    return text


POSITIVE, FINITE = number(float, 0.0, 1e6, lo_open=True), number(float, -1e9, 1e9)
SEEDS, NODE_ID = number(int, 1, 10000), number(int, 1, 127)
MODULE_NODE = number(int, 33, 38)  #: dbc.layout.MODULE_NODES (not imported: cantools is slow to load)
ECU_NODE = lambda text: 255 if text.strip() == "255" else MODULE_NODE(text)  # noqa: E731 - 255: none
AXLE = lambda t: tuple(map(MODULE_NODE, t.split(","))) if "," in t else MODULE_NODE("LEFT,RIGHT?")  # noqa: E731
SECTORS = number(int, 1, vocab.MAX_SECTORS)
LENGTH, DURATION = number(float, 0.05, 3.0), number(float, 20.0, 4 * 3600.0)  #: radius/track, m; record, s
AIDING = list(vocab.AIDING_MODES)
ROUTE_HELP = "field: the paper's 2 km loop; weave: a 0.5 Hz weave at 30 km/h; wid: a WID trial's 190 m drive"
STRICT = "exit status 3 when any input was rejected or unreadable"
AIDING_HELP = ("the aiding filter: none (the paper's SINS), unaided (stops only), constrained (+ NHC and "
               "odometry), aided (+ GNSS)")


def _add(p: argparse.ArgumentParser, *options: tuple) -> None:
    """Options as ``(flag, kind, default, help)``: ``kind`` a type, choices (a tuple) or ``bool`` (a flag)."""
    for flag, kind, default, text in options:
        if kind is bool:
            p.add_argument(flag, action="store_true", help=text)
        elif isinstance(kind, (tuple, list)):
            p.add_argument(flag, choices=kind, default=default, help=text)
        else:
            p.add_argument(flag, type=kind, default=default, help=text)


def _scenario(p: argparse.ArgumentParser, positional: bool = True) -> None:
    if positional:
        p.add_argument("scenario", choices=["static", "field"], help="static turntable or field drive")
    else:
        p.add_argument("--scenario", choices=["static", "field"], default="field")
    p.add_argument("--mount", default="wheel", choices=list(MOUNTS), metavar="MOUNT",
                   help="static: none, vertical, horizontal; field: chassis, vertical, longitudinal, wheel, "
                        "wheel-encoderless, reoriented. " + vocab.mount_help())
    _add(p, ("--seed", number(int, 0, 2**32 - 1), 0, "the run's seed"),
         ("--preset", vocab.IMU_PRESETS, "mti1", "the simulated IMU"),
         ("--laps", number(int, 1, 50), 1, "field: laps"),
         ("--duration", DURATION, None, "static: the record, s (300); field: the drive cut after, s"),
         ("--route", vocab.FIELD_ROUTES, "field", ROUTE_HELP),
         ("--rotation-hz", number(float, *vocab.PLATFORM_RATE_RANGE), None,
          "a motor-turned platform's rate, rev/s (static 0.5, field 4)"),
         ("--sectors", SECTORS, 1, "sectors a revolution is cut into, each sent as it ends (1: none)"))
    _road(p)


def road_terms(text: str) -> tuple[str, ...]:
    """An argparse type: road terms, comma-separated (:data:`rotmod.vocabulary.ROAD_TERMS`)."""
    terms = tuple(t.strip() for t in text.split(",") if t.strip())
    if unknown := [t for t in terms if t not in vocab.ROAD_TERMS]:
        raise argparse.ArgumentTypeError(f"unknown road term(s) {', '.join(unknown)}; choose from "
                                         f"{', '.join(vocab.ROAD_TERMS)}")
    return terms


def _road(p: argparse.ArgumentParser) -> None:
    _add(p, ("--road", vocab.ROADS, "ideal", "field: the road (docs/design.md, 'The road model')"),
         ("--road-without", road_terms, (), "field: road terms switched off, comma-separated"))


def _host(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mount", default=None, choices=list(MOUNTS), metavar="MOUNT",
                   help="without a scenario file: the mount (default wheel). " + vocab.mount_help())
    _add(p, ("--scenario-file", str, None, "scenario.json of 'rotmod simulate' (default: beside the log)"),
         ("--reference", str, None, "reference track CSV (t_s,lat_deg,lon_deg,h_m) for error figures"),
         ("--lat", number(float, -90.0, 90.0), None, "start latitude, deg"),
         ("--lon", number(float, -180.0, 180.0), None, "start longitude, deg"),
         ("--alt", number(float, -1000.0, 20000.0), None, "start height, m (default 0)"),
         ("--heading", number(float, -360.0, 360.0), None, "start heading, deg (default 0)"),
         ("--imu", vocab.IMU_PRESETS, None, "the IMU's filter preset (docs/robustness.md)"),
         ("--aiding", AIDING, None, AIDING_HELP + "; default: all the inputs allow (aided with --gnss)"),
         ("--gnss", str, None, "GNSS positions: a CSV (t_s,lat_deg,lon_deg,h_m) or an NMEA 0183 file"),
         ("--gnss-until", number(float, 0.0, 1e7), None, "use GNSS up to this module time, s"),
         ("--gnss-time-offset", FINITE, 0.0, "module time minus GNSS time, s (NMEA: from its first fix)"),
         ("--wheel-radius", LENGTH, None, "nominal rolling radius, m"),
         ("--heading-from-gnss", bool, False, "the heading from the GNSS course once moving"),
         ("--node", MODULE_NODE, None, "the one module navigated, its node-id (default: the first heard)"),
         ("--axle", AXLE, None, "LEFT,RIGHT: one axle's two modules fused (default: a scenario file's)"),
         ("--track", LENGTH, None, "the axle's track, m"), ("--strict", bool, False, STRICT))
    _key(p, "only increments authenticated under it are navigated")


def key_file(text: str) -> bytes:
    """An argparse type: the 128-bit key in the file ``text`` (:func:`dbc.secoc.load_key`)."""
    from dbc.secoc import load_key  # its crypto library loads only when a key is given

    try:
        return load_key(text)
    except (OSError, ValueError) as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _key(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--key", type=key_file, default=None, metavar="FILE",
                   help=f"the modules' 128-bit key, a file of 32 hex digits: {what} (docs/network.md)")


def _bus(p: argparse.ArgumentParser) -> None:
    _add(p, ("--interface", str, "virtual", "python-can interface (virtual, socketcan, ...)"),
         ("--channel", str, "rotmod", "python-can channel (e.g. vcan0)"))


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (``docs/cli.md``)."""
    parser = argparse.ArgumentParser(prog="rotmod", description="Rotation-modulated MEMS IMU: module, CAN, "
                                     "host and evaluation (docs/cli.md)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("demo", help="the module ECU and the host together on a bus (virtual by default)")
    _scenario(p, positional=False)
    _bus(p)
    _add(p, ("--realtime", bool, False, "pace the module in real time"),
         ("--aiding", AIDING, "aided", AIDING_HELP + " (for 30 s)"), ("--out", folder, "out/demo", "folder"))
    p = sub.add_parser("simulate", help="a scenario's module traffic as a candump log, with truth and GNSS")
    _scenario(p)
    _add(p, ("--out", folder, "out/simulate", "output folder"),
         ("--log-format", vocab.LOG_FORMATS, "log", "the module log's format: candump, asc, blf, mf4, ..."))
    _key(p, "the module authenticates its increments under it")
    p = sub.add_parser("record", help="a wheel IMU file (a CSV through a layout, or WID's) as a module log")
    p.add_argument("file")
    _add(p, ("--format", ("csv", "wid"), "csv", "csv: through --layout; wid: a WID IMUk.csv"),
         ("--layout", str, None, "csv: a TOML file naming the columns, units, spin axis and rate"),
         ("--wheel-radius", LENGTH, 0.3, "rolling radius, m"),
         ("--imu", vocab.IMU_PRESETS, None, "filter preset"),
         ("--out", folder, "out/record", "output folder"), ("--strict", bool, False, STRICT))
    p = sub.add_parser("navigate", help="the host offline on a log (candump .log, .asc, .blf, ...)")
    p.add_argument("log")
    _add(p, ("--out", folder, "out/navigate", "output folder"))
    _host(p)
    p = sub.add_parser("batch", help="a corpus of logs navigated on Dask, one summary (docs/batch.md)")
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="log files, or folders searched recursively")
    _add(p, ("--out", folder, "out/batch", "output folder"), ("--scheduler", str, None, "tcp://HOST:PORT"),
         ("--workers", number(int, 1, 512), None, "local worker processes (default: one per core)"),
         ("--force", bool, False, "run again logs with complete outputs"), ("--strict", bool, False, STRICT))
    _key(p, "only increments authenticated under it are navigated")
    p = sub.add_parser("ecu", help="the module ECU live on a bus, a CANopen node")
    _scenario(p)
    _bus(p)
    _add(p, ("--fast", bool, False, "as fast as possible instead of real time"),
         ("--node-id", ECU_NODE, None, "CANopen node-id, 33 to 38 (default 33; 255: none, LSS gives one)"),
         ("--store", str, "out/ecu/parameters.json", "file 'rotmod config save' stores to"),
         ("--wait-for-nmt", bool, False, "pre-operational until NMT start"))
    _key(p, "provisioned into the module's store (replacing one stored), its increments authenticated")
    p = sub.add_parser("host", help="the host live on a bus")
    _host(p)
    _bus(p)
    _add(p, ("--out", folder, "out/host", "output folder"), ("--publish", bool, False, "send HOST_NAV_*"),
         ("--idle-stop", POSITIVE, None, "stop after this many idle seconds"),
         ("--freshness", str, None, "with --key: the last freshness values accepted, kept across runs"))
    p = sub.add_parser("dbc", help="the DBC of a bus with several modules, from their node-ids")
    _add(p, ("--nodes", lambda text: [MODULE_NODE(n) for n in text.split(",")], [33],
              "module node-ids, comma-separated (33 to 38)"),
         ("--out", str, None, "DBC file to write (default: standard output)"))
    p = sub.add_parser("config", help="CANopen configuration of the module (scan, get, set, save, ...)")
    p.add_argument("action", choices=["scan", "get", "set", "save", "restore", "nmt", "watch", "lss", "key"])
    p.add_argument("names", nargs="*", help="get: names; set: name value; nmt: start|stop|preop|reset [all]; "
                   "lss: SERIAL NODE-ID (none: those without a node-id); key: FILE (in PRE-OPERATIONAL)")
    _bus(p)
    _add(p, ("--node-id", NODE_ID, None, "default: the DBC's CANopenNodeId"),
         ("--timeout", number(float, 0.0, 60.0, lo_open=True), 0.5, "SDO and LSS answer timeout, s"),
         ("--duration", POSITIVE, 5.0, "watch: seconds"))
    p = sub.add_parser("static-test", help="the paper's static turntable test")
    _add(p, ("--seeds", SEEDS, 20, "seeded runs; figures are medians over them"),
         ("--out", folder, "out/static-test", "output folder"), ("--duration", DURATION, 300.0, "record, s"),
         ("--rotation-hz", number(float, 0.0, 50.0, lo_open=True), 0.5, "rotation rate, rev/s"),
         ("--sectors", SECTORS, 1, "figures at the worst sector end of the last revolution (1: its end)"),
         ("--preset", vocab.IMU_PRESETS, "mti1", "IMU preset"),
         ("--reorientation-s", number(float, 1.0, 3600.0), 20.0, "reoriented: seconds in each position"),
         ("--sequence", vocab.REORIENTATION_SEQUENCES, "four", "reoriented: 0/90 (two), 0/90/180/270 (four)"),
         ("--aux-preset", vocab.IMU_PRESETS, "lsm9ds1-2000dps", "reoriented: the stand-in over the turns"),
         ("--no-aux", bool, False, "reoriented: the main IMU through the turns"),
         ("--quiet", bool, False, "no progress lines"))
    p = sub.add_parser("field-test", help="the field protocol: the 2 km route, every mount and mode")
    _add(p, ("--seeds", SEEDS, 10, "seeded runs; figures are medians over them"),
         ("--laps", number(int, 1, 50), 1, "laps of the route"), ("--out", folder, "out/field-test", "to"),
         ("--route", vocab.FIELD_ROUTES, "field", ROUTE_HELP),
         ("--preset", vocab.IMU_PRESETS, "mti1", "IMU preset"),
         ("--budget", number(int, 0, 10000), 0, "also the wheel's error by source, over this many seeds"),
         ("--sectors", SECTORS, 1, "the rotating mounts' sectors a revolution (the axle's: 1)"),
         ("--quiet", bool, False, "no progress lines"))
    _road(p)
    p = sub.add_parser("wid", help="a WID trial's wheel IMU through the module and the host, against GNSS")
    p.add_argument("trial", help="the trial's folder (IMUk.csv, GNSS.csv), e.g. ../shared/data/wid/trial06")
    _add(p, ("--wheel", str, "IMU1", "the wheel IMU file's name (IMU1 to IMU4), or all"),
         ("--aiding", AIDING, "aided", AIDING_HELP), ("--wheel-radius", LENGTH, 0.288, "rolling radius, m"),
         ("--gnss-sigma", number(float, 0.0, 100.0, lo_open=True), 0.05, "GNSS-RTK horizontal sigma, m"),
         ("--gnss-whole-drive", bool, False, "GNSS throughout (a calibration run)"),
         ("--clock-align", ("fit", "threshold"), "fit", "IMU/GNSS clocks: fitted, or the first 0.3 m"),
         ("--clock-offset", number(float, -1e6, 1e6), None, "the IMU/GNSS clock offset when known, s"),
         ("--imu", vocab.IMU_PRESETS, "xsens-dot", "filter preset"), ("--strict", bool, False, STRICT),
         ("--out", folder, "out/wid", "output folder"))
    _key(p, "the recorded modules authenticate their increments, the host verifies them")
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments of a command line (exit status 2 with a message for bad ones)."""
    # a value such as -inf is not an option: a leading space keeps argparse from taking it for one
    # (float() ignores it), so that "config set NAME -inf" reaches the module and its limit check
    return build_parser().parse_args([" " + a if re.fullmatch(r"-(inf|infinity|nan)", a, re.I) else a
                                      for a in argv])
