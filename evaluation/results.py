"""``docs/results.md``: every measured figure, generated from the protocols' and benchmarks' outputs.

Holds :func:`render` (the page from what ``make results`` left under ``out/``: the static
test's and the field test's JSON, the WID wheels' reports, the benchmarks' printed figures)
and :func:`main` (``python -m evaluation.results [OUT] [PAGE]``, which also rewrites the README's headline
table, :func:`headline`). Each section names the
command that regenerates it; a section whose input is missing is kept as the page's previous
version had it, marked so (:func:`render`'s ``previous``), or says so instead of a figure: the
page never shows a number that no run of its command wrote.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from evaluation.consistency import NEES_BOUNDS
from evaluation.field_test import MODES as FIELD_MODES
from evaluation.static_test import AXES, CONFIGS, FIGURES, PAPER

UNITS = {"e_deg": "attitude e, deg", "dV_mps": "velocity dV, m/s", "dS_km": "position dS, km"}
MOUNT_NAMES = {"chassis": "chassis", "vertical": "vertical platform", "longitudinal": "longitudinal platform",
               "reoriented": "reoriented longitudinal platform", "wheel": "wheel",
               "wheel-encoderless": "wheel, no index sensor", "rear-axle": "rear axle, both wheels fused"}


def write_medians(argv: list[str] | None, name: str, medians: Callable[..., dict],
                  default_out: str | None = None) -> int:
    """A protocol's command, ``python -m evaluation.PROTOCOL OUT [SEEDS]`` (``OUT`` may be left out
    where ``default_out`` is given): ``medians(seeds, progress=print)`` over ``SEEDS`` (10) into
    ``OUT/name`` with the seed count, the file a section of this page reads."""
    from host_stack.outputs import write_json

    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args or default_out is None else default_out)
    seeds = int(args[1]) if len(args) > 1 else 10
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / name, {"seeds": seeds, "medians": medians(seeds, progress=print)})
    print(f"wrote {out / name}")
    return 0


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def _num(v: float | None, spec: str = ".2f") -> str:
    return "never" if v is None else format(v, spec)


def static_section(out: Path) -> list[str]:
    """The paper's static table beside ours (``make static-test``)."""
    res = _load(out / "static-test" / "static_test.json")
    lines = ["## Static test (`make static-test`)", ""]
    if res is None:
        return lines + ["Not measured: run `make static-test`.", ""]
    st = res["settings"]
    lines += [f"The paper's turntable, {st['duration_s']:.0f} s, {st['preset']}, {st['rotation_hz']} rev/s; "
              f"ours the median |figure| at 300 s over {res['seeds']} seeds, with the host's closure "
              "(`closure` mode); the paper's its single run. `reoriented`: the horizontal axis, the main IMU "
              f"turned 90 deg every {st['reorientation_s']:g} s ({st['sequence']} positions).", "",
              "| figure at 300 s | axis | " + " | ".join(f"{c}: paper | {c}: ours" for c in CONFIGS) + " |",
              "|---|---|" + "---|---|" * len(CONFIGS)]
    closure = res["modes"]["closure"]
    for f in FIGURES:
        for axis in AXES:
            cells = []
            for c in CONFIGS:
                paper = f"{PAPER[c][axis][f]:.2f}" if c in PAPER else "-"
                cells += [paper, f"{closure[c][axis][f]:.2f}"]
            label = UNITS[f] if axis == "x" else ""
            lines.append(f"| {label} | {axis.upper()} | " + " | ".join(cells) + " |")
    modes = res["modes"]
    lines += ["", "Attitude figure e at 300 s (deg) in every mode (`point`: the paper's point-sample method; "
              "`integral`: revolution integrals; `closure`: with closure; `_white`: white noise only):", "",
              "| config | axis | " + " | ".join(modes) + " |", "|---|---|" + "---|" * len(modes)]
    for c in CONFIGS:
        for axis in AXES:
            cells = " | ".join(f"{modes[m][c][axis]['e_deg']:.3f}" for m in modes)
            lines.append(f"| {c} | {axis.upper()} | {cells} |")
    return lines + [""]


def field_section(out: Path) -> list[str]:
    """The field table (``make field-test``)."""
    res = _load(out / "field-test" / "field_test.json")
    lines = ["## Field test (`make field-test`)", ""]
    if res is None:
        return lines + ["Not measured: run `make field-test`.", ""]
    lines += [f"{res['laps']} lap(s) of the {res['route_length_m'] / 1000:.2f} km route, {res['preset']}, "
              f"medians over {res['seeds']} seeds; `aided` has GNSS for the first {res['gnss_s']:.0f} s, "
              "`constrained` none at all (the start heading given). The route is a closed loop, so the "
              "final figure flatters: the maximum is the honest one.", "",
              "| mount | mode | final % of distance | max % | to 10 m, s | to 50 m, s | to 100 m, s |",
              "|---|---|---|---|---|---|---|"]
    for mount, modes in res["medians"].items():
        for mode in FIELD_MODES:
            if mode not in modes:
                continue
            f = modes[mode]
            lines.append(f"| {MOUNT_NAMES.get(mount, mount)} | {mode} | {_num(f['final_pct'])} | "
                         f"{_num(f['max_pct'])} | {_num(f['autonomy_10m_s'], '.1f')} | "
                         f"{_num(f['autonomy_50m_s'], '.1f')} | {_num(f['autonomy_100m_s'], '.1f')} |")
    if "error_budget" in res:
        lines += ["", "The wheel's unaided error by source, each alone (median final / max % of distance):",
                  "", "| source | final % | max % |", "|---|---|---|"]
        lines += [f"| {k} | {v['final_pct']:.2f} | {v['max_pct']:.2f} |"
                  for k, v in res["error_budget"].items()]
    return lines + [""]


def sectors_section(out: Path) -> list[str]:
    """The rotating mounts with 8 sectors a revolution against one increment a revolution: the field
    test (``rotmod field-test --sectors 8``) and the static test's attitude (``--sectors 8``)."""
    lines = ["## Sector increments (`rotmod field-test --sectors 8`, `rotmod static-test --sectors 8`)", ""]
    one = _load(out / "field-test" / "field_test.json")
    eight = _load(out / "field-test-sectors" / "field_test.json")
    if one is None or eight is None:
        return lines + ["Not measured: run `make results`.", ""]
    lines += [f"The field test's rotating mounts with 8 sectors a revolution (medians over {eight['seeds']} "
              "seeds, max % of distance) beside one increment a revolution (the field table above): the "
              "maximum over every record, and over the records at the revolutions' ends alone (the instants "
              "both have: more records sample more of an error), each with the median over seeds of each "
              "seed's maximum with sectors over its own without. The chassis IMU and the rear axle are not "
              "cut.", "",
              "| mount | mode | max %, 1 sector | 8 sectors, every record | ratio "
              "| 8 sectors, revolution ends | ratio |", "|---|---|---|---|---|---|---|"]
    for mount, modes in eight["medians"].items():
        if mount in ("chassis", "rear-axle"):
            continue
        for mode in FIELD_MODES:
            if mode not in modes:
                continue
            pairs = list(zip(one["per_seed"][mount][mode], eight["per_seed"][mount][mode], strict=True))
            every = np.median([b["max_pct"] / a["max_pct"] for a, b in pairs])
            ends = np.median([b["max_rev_pct"] / a["max_pct"] for a, b in pairs])
            lines.append(f"| {MOUNT_NAMES.get(mount, mount)} | {mode} | "
                         f"{_num(one['medians'][mount][mode]['max_pct'], '.3f')} | "
                         f"{_num(modes[mode]['max_pct'], '.3f')} | {every:.3f} | "
                         f"{_num(modes[mode]['max_rev_pct'], '.3f')} | {ends:.3f} |")
    st1 = _load(out / "static-test" / "static_test.json")
    st8 = _load(out / "static-test-sectors" / "static_test.json")
    if st1 is not None and st8 is not None:
        lines += ["", "The static test's attitude figure e at 300 s (deg, `closure` mode, median over "
                  f"{st8['seeds']} seeds) at the end of the record's last revolution, and with 8 sectors "
                  "at the worst of its sector ends (the host's output between revolutions, the biases "
                  "across the axis that the earlier revolutions' sums show taken off each sector):", "",
                  "| config | axis | 1 sector | 8 sectors | ratio |", "|---|---|---|---|---|"]
        for c in ("vertical", "horizontal"):
            for axis in AXES:
                a, b = st1["modes"]["closure"][c][axis]["e_deg"], st8["modes"]["closure"][c][axis]["e_deg"]
                lines.append(f"| {c} | {axis.upper()} | {a:.3f} | {b:.3f} | {b / a:.2f} |")
    return lines + [""]


def axle_section(out: Path) -> list[str]:
    """Both rear wheels fused against each alone (``python -m evaluation.axle_test``)."""
    res = _load(out / "axle" / "axle.json")
    lines = ["## Rear axle, two modules fused (`python -m evaluation.axle_test out/axle 10`)", ""]
    if res is None:
        return lines + ["Not measured: run `make results`.", ""]
    lines += ["Both rear wheels of one car on the field route, each module with its own IMU errors and "
              f"rolling radius, medians over {res['seeds']} seeds: each wheel alone, and the two in one "
              "covariance with the rigid axle measured across them (`rotmod.nav.axle`), scored at the axle's "
              "centre.", "",
              "| mode | left alone, end / max % | right alone (the `wheel` mount) | fused centre | "
              "fused max over the right's |", "|---|---|---|---|---|"]
    for mode, m in res["medians"].items():
        cells = " | ".join(f"{m[k]['final_pct']:.3f} / {m[k]['max_pct']:.3f}"
                           for k in ("single_left", "single_right", "fused_centre"))
        lines.append(f"| {mode} | {cells} | {m['fused_over_single']:.2f} |")
    return lines + [""]


def weave_section(out: Path) -> list[str]:
    """The weave route at the revolution rate (``python -m evaluation.weave_test``)."""
    res = _load(out / "weave" / "weave.json")
    lines = ["## A weave faster than the revolutions (`python -m evaluation.weave_test out/weave 10`)", ""]
    if res is None:
        return lines + ["Not measured: run `make results`.", ""]
    lines += ["The vertical platform on the `weave` route (a straight road at 30 km/h weaving 0.5 m to "
              "either side at 0.5 Hz, about 0.5 g lateral), navigated as `rotmod navigate` does by default "
              "without GNSS (`constrained`: for a platform, the non-holonomic constraint), one increment a "
              "revolution and with sector increments (`--sectors 8`); medians over "
              f"{res['seeds']} seeds, with the MTi-1 model and with error-free sensors (the aliasing alone). "
              "`max / 1 sector`: the median over seeds of each seed's maximum error over its own with one "
              "increment a revolution.", "",
              "| rev/s | sensors | sectors | max, m | max % | end, m | max / 1 sector | nav.csv records |",
              "|---|---|---|---|---|---|---|---|"]
    for hz, by in res["medians"].items():
        for sensors, per in by.items():
            for n, m in per.items():
                lines.append(f"| {hz} | {sensors} | {n} | {m['max_m']:.2f} | {m['max_pct']:.2f} | "
                             f"{m['final_m']:.2f} | {m['ratio_max']:.3f} | {m['records']:.0f} |")
    return lines + [""]


def wid_section(out: Path) -> list[str]:
    """Every wheel of the WID trials (``rotmod wid TRIAL --wheel all``)."""
    lines = ["## Real wheels: WID (`rotmod wid $WID/TRIAL --wheel rear-pair --out out/wid/TRIAL`)", ""]
    trials = sorted(p.parent for p in (out / "wid").glob("*/wheels.json"))
    if not trials:
        return lines + ["Not measured: run `make results`.", ""]
    lines += ["One run per trial and wheel (real data: no seeds); the encoder-less module, the GNSS-RTK used "
              "until one second after the car first exceeds 2 m/s, the rest of the drive scored against it; "
              "then the rear pair as two modules on one bus, fused by the host (one configuration for both "
              "trials), scored at the axle's centre.",
              "", "| trial | wheel | rear | distance, m | end, m | end % | max, m | max % | RMS, m |",
              "|---|---|---|---|---|---|---|---|---|"]
    for trial in trials:
        wheels = json.loads((trial / "wheels.json").read_text())
        for wheel in sorted(wheels["figures"]):
            rep = json.loads((trial / wheel / "report.json").read_text())
            rear = "yes" if wheel in wheels["rear"] else "no"
            lines.append(f"| {trial.name} | {wheel} ({rep['mount']}) | {rear} | "
                         f"{rep['distance_m']:.0f} | {rep['final_m']:.2f} | {rep['final_pct']:.2f} | "
                         f"{rep['max_m']:.2f} | {rep['max_pct']:.2f} | {rep['rms_m']:.2f} |")
        for wheel, why in wheels.get("failed", {}).items():
            lines.append(f"| {trial.name} | {wheel} | | not run: {why} | | | | | |")
        pair = _load(trial / "rear-pair" / "report.json")
        if pair is not None:
            places = (("distance_m", 0), ("final_m", 2), ("final_pct", 2), ("max_m", 2), ("max_pct", 2),
                      ("rms_m", 2))
            cells = " | ".join(f"{pair[k]:.{p}f}" for k, p in places)
            lines.append(f"| {trial.name} | {' + '.join(pair['wheels'])} fused | both | {cells} |")
    return lines + [""]


ROAD_MOUNTS = ("wheel", "wheel-encoderless")  #: the road section's simulated rows


def _rear_wheel_reports(out: Path) -> list[dict]:
    """The WID rear wheels' reports (``out/wid/TRIAL/IMUk/report.json``, the rear ones of wheels.json)."""
    reports = []
    for trial in sorted(p.parent for p in (out / "wid").glob("*/wheels.json")):
        for wheel in json.loads((trial / "wheels.json").read_text())["rear"]:
            rep = _load(trial / wheel / "report.json")
            if rep is not None:
                reports.append(rep)
    return reports


def _sigmas(wid: list[dict]) -> str:
    """The WID reports' reference sigmas as a parenthesis (empty where none carries one)."""
    named = [f"{r['trial']} {r['wheel']} {r['reference_sigma_m']:.2f} m" for r in wid
             if "reference_sigma_m" in r]
    return f" (`reference_sigma_m`: {', '.join(named)})" if named else ""


#: ``rotmod field-test --road rough --route wid``'s outputs: the rough road on a WID trial's drive
ROUGH_WID_ROUTE = "field-test-rough-wid"


def _times(real: float, sim: float | None) -> str:
    """The simulated figure ``sim`` as a multiple of the real one ``real``, in words."""
    return "never reached" if sim is None else f"{sim / real:.2f} times the real"


def road_section(out: Path) -> list[str]:
    """The rough road beside the WID rear wheels, its budget, and what it does to every mount
    (``rotmod field-test --road rough``, the ideal road's with the same preset beside it)."""
    rough = _load(out / "field-test-rough" / "field_test.json")
    short = _load(out / ROUGH_WID_ROUTE / "field_test.json")
    ideal = _load(out / "field-test-dot" / "field_test.json")
    lines = ["## The road model (`rotmod field-test --seeds 10 --road rough --preset xsens-dot --budget 5 "
             f"--out out/field-test-rough`, and with `--route wid --out out/{ROUGH_WID_ROUTE}`)", ""]
    wid = _rear_wheel_reports(out)
    if rough is None or not wid:
        return lines + ["Not measured: run `make results`.", ""]
    preset, seeds, name = rough["preset"], rough["seeds"], rough["road"]["name"]
    low, high = NEES_BOUNDS
    lines += [f"The simulated wheel on the `{name}` road ({preset} model, medians over {seeds} seeds; "
              "GNSS by the WID trials' rule, until one second after the car first exceeds 2 m/s) "
              "beside the WID rear wheels (one run each; their encoder-less modules with the filter's "
              "`xsens-dot` preset), on the same measures. The position NEES is the mean over the drive after "
              f"the GNSS (2 for a consistent filter; judged consistent from {low:g} to {high:g}); against "
              "WID's GNSS-RTK it allows for the antenna's unknown place on the car as the car turns, and "
              "for the track's own error, measured against the wheel's rolled distance"
              + _sigmas(wid) + ".", "",
              "The simulated drives are the field loop and, on the rows marked WID-like, the `wid` route "
              "(`rotmod field-test --route wid`, the same road, preset and seeds): a WID trial's length and "
              "shape, an open drive of about 190 m at up to 4 m/s, where the loop returns near its start "
              "and so hides much of the error a start leaves (the heading, the radius) from a maximum "
              "taken as a share of its 2 km.", "",
              "| drive | mode | distance, m | end % | max % | RMS, m | position NEES |",
              "|---|---|---|---|---|---|---|"]
    sims = {"": rough, ", WID-like drive": short} if short is not None else {"": rough}
    for suffix, res in sims.items():
        for mount in ROAD_MOUNTS:
            for mode in ("aided", "constrained"):
                f = res["medians"][mount][mode]
                rms, dist = (float(np.median([r[k] for r in res["per_seed"][mount][mode]]))
                             for k in ("rms_m", "distance_m"))
                lines.append(f"| simulated {MOUNT_NAMES[mount]}{suffix} | {mode} | {dist:.0f} | "
                             f"{_num(f['final_pct'])} | {_num(f['max_pct'])} | {rms:.2f} | "
                             f"{_num(f['position_nees'])} |")
    for rep in wid:
        lines.append(f"| WID {rep['trial']} {rep['wheel']} | {rep['aiding']} | {rep['distance_m']:.0f} | "
                     f"{rep['final_pct']:.2f} | "
                     f"{rep['max_pct']:.2f} | {rep['rms_m']:.2f} | {_num(rep.get('position_nees'))} |")
    real_max = float(np.median([r["max_pct"] for r in wid]))

    def beside(res: dict) -> str:
        return "; ".join(f"{v:.2f} % for the {MOUNT_NAMES[m]} ({_times(real_max, v)})"
                         for m, v in ((m, res["medians"][m]["aided"]["max_pct"]) for m in ROAD_MOUNTS))

    lines += ["", f"The WID rear wheels' median maximum is {real_max:.2f} %; the simulated aided maxima are, "
              f"on the field loop, {beside(rough)}"
              + (f"; and on the WID-like drive, like for like, {beside(short)}" if short is not None else "")
              + "."]
    spread = short.get("nees_spread", {}) if short is not None else {}
    aided_spread = [(m, spread[m]["aided"]) for m in ROAD_MOUNTS if "aided" in spread.get(m, {})]
    if aided_spread:
        lines += ["", "One drive's NEES is one draw of the errors its start leaves; the aided seeds' NEES "
                  "on the WID-like drive spread as: " + "; ".join(
                      f"the {MOUNT_NAMES[m]} {s['below']} of {s['seeds']} below {low:g}, {s['in_bounds']} "
                      f"within, {s['above']} above (quartiles {s['q25']:.2f}, {s['median']:.2f}, "
                      f"{s['q75']:.2f})" for m, s in aided_spread) + "."]
    if "road_budget" in rough:
        both = short is not None and "road_budget" in short
        lines += ["", f"The aided wheel's error on the `{name}` road by term, each alone on the ideal road "
                  "(all navigated as off the ideal road), medians over the budget's seeds"
                  + (", on the field loop and on the WID-like drive" if both else "") + ":", "",
                  "| term | end % | max % | position NEES |"
                  + (" WID-like: end % | max % | NEES |" if both else ""),
                  "|---|---|---|---|" + ("---|---|---|" if both else "")]
        for k, v in rough["road_budget"].items():
            row = f"| {k} | {v['final_pct']:.3f} | {v['max_pct']:.3f} | {_num(v['position_nees'])} |"
            w = short["road_budget"].get(k) if both else None
            if w is not None:
                row += f" {w['final_pct']:.3f} | {w['max_pct']:.3f} | {_num(w['position_nees'])} |"
            lines.append(row)
    if ideal is not None and ideal["preset"] == preset:
        lines += ["", f"Every mount and mode, the ideal road against the `{name}` one (the same {preset} "
                  f"model and seeds; `aided` has GNSS for {ideal['gnss_s']:.0f} s on the ideal road and "
                  f"{rough['gnss_s']:.1f} s on the other, so only the modes without GNSS compare like for "
                  "like): the median maximum, % of distance.", "",
                  "| mount | mode | ideal | rough | rough / ideal |", "|---|---|---|---|---|"]
        for mount, modes in rough["medians"].items():
            for mode in FIELD_MODES:
                a, b = ideal["medians"][mount][mode]["max_pct"], modes[mode]["max_pct"]
                ratio = f"{b / a:.2f}" if a and b is not None else "-"
                label = MOUNT_NAMES.get(mount, mount)
                lines.append(f"| {label} | {mode} | {_num(a)} | {_num(b)} | {ratio} |")
    return lines + [""]


def damaged_section(out: Path) -> list[str]:
    """The WID trials damaged in every way (:mod:`evaluation.wid.damage`), and the gap alone moved
    along the drive, against the clean runs."""
    lines = ["## Damaged recordings (`python -m evaluation.wid.damage`, then `rotmod wid`)", ""]
    trials = sorted(p.parent for p in (out / "wid-damaged").glob("*/wheels.json"))
    if not trials:
        return lines + ["Not measured: run `make results`.", ""]
    lines += ["Every wheel file of the trial with a row of NaN and -Inf, a repeated row, a time stamp going "
              "back, a saturated gyro sample, a 1.58 s gap at 55 % of its rows and half the sample rate over "
              "its last fifth; each defect counted once per file (trial10's IMU3 and IMU4 hold two rows of "
              "NaN as recorded). The rear wheels, end and maximum error in % of distance:", "",
              "| trial | wheel | clean end % | damaged end % | clean max % | damaged max % | defects |",
              "|---|---|---|---|---|---|---|"]
    for trial in trials:
        hurt = json.loads((trial / "wheels.json").read_text())
        clean = _load(out / "wid" / trial.name / "wheels.json")
        for wheel in (clean or hurt)["rear"]:
            c = clean["figures"].get(wheel) if clean else None
            d = hurt["figures"].get(wheel)
            if d is None:
                lines.append(f"| {trial.name} | {wheel} | | not run: {hurt['failed'].get(wheel, '')} | | | |")
                continue
            rep = json.loads((trial / wheel / "report.json").read_text())
            found = ", ".join(f"{k} {v}" for k, v in rep["recording_defects"].items() if v)
            ce, cm = (f"{c['final_pct']:.2f}", f"{c['max_pct']:.2f}") if c else ("-", "-")
            lines.append(f"| {trial.name} | {wheel} | {ce} | {d['final_pct']:.2f} | {cm} | "
                         f"{d['max_pct']:.2f} | {found} |")
    sweeps = sorted((out / "wid-damaged").glob("*/gap_sweep.json"))
    if sweeps:
        first = json.loads(sweeps[0].read_text())
        lines += ["", f"The {first['gap_s']} s gap alone, at each share of the rows: the end error, % of "
                  "distance "
                  "(across a gap the motion is unknown; the host coasts at the last speed and turn rate, "
                  "so what a gap costs depends on what the car did in it):", "",
                  "| trial | wheel | " + " | ".join(f"gap at {s:.0%}" for s in first["shares"])
                  + " | median |",
                  "|---|---|" + "---|" * (len(first["shares"]) + 1)]
        for path in sweeps:
            sw = json.loads(path.read_text())
            for wheel, figs in sw["wheels"].items():
                ends = [f[0] for f in figs]
                lines.append(f"| {sw['trial']} | {wheel} | " + " | ".join(f"{e:.2f}" for e in ends)
                             + f" | {float(np.median(ends)):.2f} |")
    return lines + [""]


def bench_section(out: Path) -> list[str]:
    """What ``make bench`` printed, as it printed it."""
    lines = ["## Benchmarks (`make bench`)", ""]
    text = out / "bench" / "bench.txt"
    if not text.exists():
        return lines + ["Not measured: run `make bench`.", ""]
    return lines + ["Ratios are against baselines measured in the same run; these machines are shared, so "
                    "read the ratios rather than the absolute figures ([benchmarks.md](benchmarks.md)).", "",
                    "```", text.read_text().rstrip(), "```", ""]


HEADLINE_NOT_MEASURED = "not yet measured"  #: the README's table with neither the field test nor WID


def headline(out: Path) -> list[str]:
    """The README's small table: the wheel in each mode, a platform, the real rear wheels."""
    rows = ["| what | end % | max % |", "|---|---|---|"]
    res = _load(out / "field-test" / "field_test.json")
    if res is not None:
        n = res["seeds"]
        for mount, mode, what in (("wheel", "paper", "the paper's SINS"),
                                  ("wheel", "constrained", "no GNSS at all: stops, NHC, odometry"),
                                  ("wheel", "aided", f"GNSS for the first {res['gnss_s']:.0f} s")):
            f = res["medians"][mount][mode]
            rows.append(f"| simulated wheel, {what} ({n} seeds) | {_num(f['final_pct'])} | "
                        f"{_num(f['max_pct'])} |")
    for trial in sorted(p.parent for p in (out / "wid").glob("*/wheels.json")):
        wheels = json.loads((trial / "wheels.json").read_text())
        for wheel in wheels["rear"]:
            f = wheels["figures"][wheel]
            rows.append(f"| real rear wheel, WID {trial.name} {wheel} (GNSS at the start only) | "
                        f"{f['final_pct']:.2f} | {f['max_pct']:.2f} |")
        pair = _load(trial / "rear-pair" / "report.json")
        if pair is not None:
            rows.append(f"| real rear pair fused, WID {trial.name} | {pair['final_pct']:.2f} | "
                        f"{pair['max_pct']:.2f} |")
    if len(rows) == 2:
        rows.append(f"| {HEADLINE_NOT_MEASURED}: run `make results` | | |")
    return rows


def update_readme(readme: Path, out: Path) -> None:
    """Replace the README's headline block (between its ``results`` markers) with :func:`headline`,
    unless ``out`` holds neither the field test nor WID and the block has figures (kept then)."""
    text = readme.read_text()
    begin, end = "<!-- results:begin -->\n", "<!-- results:end -->"
    a, b = text.index(begin) + len(begin), text.index(end)
    rows = headline(out)
    if HEADLINE_NOT_MEASURED in rows[-1] and HEADLINE_NOT_MEASURED not in text[a:b]:
        return
    readme.write_text(text[:a] + "\n".join(rows) + "\n" + text[b:])


NOT_MEASURED = "Not measured"  #: how a section whose inputs are missing begins its text
KEPT = ("_Kept from this page's previous version: its inputs were not under `out/` when the page "
        "was generated._")


def _previous_sections(page: str) -> dict[str, list[str]]:
    """The sections (``## `` headings) of a page :func:`render` wrote, by heading line."""
    sections: dict[str, list[str]] = {}
    current: list[str] | None = None
    for line in page.splitlines():
        if line.startswith("## "):
            current = sections[line] = [line]
        elif current is not None:
            current.append(line)
    return sections


def render(out: Path, previous: str | None = None) -> str:
    """The whole page from the outputs under ``out``; a section whose inputs are missing taken from
    ``previous`` (the page as it was) where it has that section measured, marked as kept."""
    before = _previous_sections(previous) if previous else {}
    lines = ["# Results", "",
             "Generated by `python -m evaluation.results` (`make results`) from the outputs the commands "
             "below wrote under `out/`; do not edit by hand. Simulated figures are medians over seeds. What "
             "the figures mean: [design.md](design.md), \"Evaluation\"; their history: "
             "[CHANGELOG.md](../CHANGELOG.md).", ""]
    for section in (field_section, axle_section, weave_section, sectors_section, wid_section, road_section,
                    damaged_section, static_section, bench_section):
        fresh = section(out)
        kept = before.get(fresh[0], [])
        if any(x.startswith(NOT_MEASURED) for x in fresh) and kept and \
                not any(x.startswith(NOT_MEASURED) for x in kept):
            body = [x for x in kept[1:] if x != KEPT]
            fresh = [fresh[0], "", KEPT, *body[1:]] if body[:1] == [""] else [fresh[0], KEPT, *body]
        lines += fresh
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m evaluation.results [OUT [PAGE]]``: write the page (default ``out`` into
    ``docs/results.md``)."""
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path("out")
    page = Path(args[1]) if len(args) > 1 else Path("docs/results.md")
    page.write_text(render(out, page.read_text() if page.exists() else None) + "\n")
    print(f"wrote {page}")
    readme = page.parent.parent / "README.md"
    if readme.exists():
        update_readme(readme, out)
        print(f"wrote {readme} (its headline results)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
