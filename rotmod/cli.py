"""Command line: a thin layer over the library.

``rotmod static-test --seeds N --out DIR`` runs the source paper's static test
(:mod:`rotmod.static_test`), prints the table with the paper's figures beside
ours and writes ``DIR/static_test.json`` and ``DIR/static_test.png``.
``rotmod field-test --out DIR`` runs the field protocol (:mod:`rotmod.field_test`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _cmd_static_test(args: argparse.Namespace) -> int:
    from rotmod import static_test

    st = static_test.StaticTestSettings(duration_s=args.duration, rotation_hz=args.rotation_hz,
                                        preset=args.preset)
    result = static_test.run_static_test(args.seeds, st, progress=None if args.quiet else _progress)
    print(static_test.format_tables(result))
    for p in static_test.write_outputs(result, Path(args.out)):
        print(f"wrote {p}")
    return 0


def _cmd_field_test(args: argparse.Namespace) -> int:
    from rotmod import field_test

    result = field_test.run_field_test(laps=args.laps, preset=args.preset, seed=args.seed,
                                       progress=None if args.quiet else _progress)
    print(field_test.format_table(result))
    for p in field_test.write_outputs(result, Path(args.out)):
        print(f"wrote {p}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from rotmod.imu_errors import PRESETS

    parser = argparse.ArgumentParser(prog="rotmod", description="Rotation-modulated MEMS IMU tools")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("static-test", help="the paper's static turntable test (DESIGN §3)")
    p.add_argument("--seeds", type=int, default=20, help="number of seeded runs (default 20)")
    p.add_argument("--out", default="out/static-test", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="record length, s")
    p.add_argument("--rotation-hz", type=float, default=0.5, help="rotation rate, rev/s")
    p.add_argument("--preset", default="mti1", choices=sorted(PRESETS), help="IMU preset")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_static_test)
    p = sub.add_parser("field-test", help="the field protocol: 2 km route, four mounts (DESIGN §6)")
    p.add_argument("--laps", type=int, default=1, help="laps of the ~2 km route")
    p.add_argument("--out", default="out/field-test", help="output folder")
    p.add_argument("--preset", default="mti1", choices=sorted(PRESETS), help="IMU preset")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_field_test)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "seeds", 1) < 1:
        parser.error("--seeds must be at least 1")
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
