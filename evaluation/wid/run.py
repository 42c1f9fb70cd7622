"""A WID trial's wheels through the encoder-less module and the host, scored against its GNSS-RTK.

Holds :class:`WidOptions` (what ``rotmod wid`` may change), :func:`run_wheel` (one wheel
IMU: its module traffic as a candump log, the host on it, the figures, ``report.json`` and
``map.png``), :func:`run_trial` (every wheel, and which are the rear ones, found from the
data: ``wheels.json``) and :func:`run_pair` (the rear pair so found as two modules on one bus,
fused by the host as one axle). The data path is the product's: :func:`module_fw.recording.recorded_traffic`
makes the frames a real module would have sent, :func:`host_stack.pipeline.run_host` reads
them back from the log.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from evaluation.consistency import NEES_FROM_S, mean_nees, position_nees
from evaluation.wid.reader import read_wid
from evaluation.wid.reference import (
    WidReference,
    chassis_yaw,
    rear_pair,
    steering_departure,
    wheel_clock_offset,
)
from host_stack.axle_host import AxleModules
from host_stack.front_end import LogFile
from host_stack.navigate import NavRecord
from host_stack.outputs import write_json
from host_stack.pipeline import run_host
from module_fw.recorded_drive import write_recorded_axle, write_recorded_drive
from module_fw.recording import wheel_distance, wheel_side
from rotmod.nav.axle import SIDES, AxleSettings
from rotmod.nav.gnss_aiding import lever_chord

WHEELS = ("IMU1", "IMU2", "IMU3", "IMU4")  #: a trial's wheel IMU files
PAIR = "rear-pair"  #: ``--wheel``'s name for the rear pair fused
#: m: the WID car's effective rolling radius as its dataset states it (1.81 m a revolution)
WHEEL_RADIUS = 0.288
#: the axle of a real car with wheel IMUs fixed by hand: its track (a Skoda Roomster's, hub to hub,
#: m), how far the two IMUs sit from where the track puts them (m: the hub caps, the axle direction
#: each IMU's own axis gives, off the axle by a degree or two) and how far the two axles' headings
#: from those axes are apart (rad: the mounting, the toe)
WID_AXLE = AxleSettings(track=1.5, track_sigma=0.1, heading_sigma=math.radians(10.0))


@dataclass(frozen=True)
class WidOptions:
    """How a trial is run: the host's aiding, what it is told, how the clocks are aligned."""

    aiding: str = "aided"  #: a :data:`rotmod.vocabulary.AIDING_MODES` name
    wheel_radius: float = WHEEL_RADIUS  #: the car's rolling radius, m (known to 1 %)
    gnss_sigma: float = 0.05  #: the GNSS-RTK's horizontal sigma, m
    gnss_whole_drive: bool = False  #: GNSS throughout (a calibration run), not only at the start
    clock_align: str = "fit"  #: :data:`evaluation.wid.reference.CLOCK_ALIGNMENTS`
    clock_offset: float | None = None  #: s, the IMU-to-GNSS clock offset when known
    imu: str = "xsens-dot"  #: the host's filter preset (:data:`rotmod.nav.imu_presets.HOST_PRESETS`)
    key: bytes | None = None  #: the modules' key (``--key``): their frames authenticated, and verified


class WidError(ValueError):
    """A wheel that could not be run, and why."""


def trial_chassis_yaw(trial: Path) -> tuple | None:
    """The trial's chassis IMU (``CAR.csv``) as ``(t, yaw)``, or None where there is none."""
    if not (trial / "CAR.csv").exists():
        return None
    car = read_wid(trial / "CAR.csv")
    return car.t, chassis_yaw(car.t, car.gyro, car.accel, car.saturated)


def run_wheel(trial: str | Path, wheel: str, out: str | Path, opts: WidOptions = WidOptions(),
              chassis: tuple | None = None, say: Callable[[str], None] = print) -> dict:
    """One wheel of a trial into ``out``; returns the report written. ``chassis`` is
    :func:`trial_chassis_yaw` of the trial (read here when not given). ``WidError`` when the
    wheel's file is not there or nothing navigated."""
    trial, out = Path(trial), Path(out)
    if wheel == PAIR:
        return run_pair(trial, out, opts, say)
    path = trial / f"{wheel}.csv"
    if not path.exists():
        valid = ", ".join(w for w in WHEELS if (trial / f"{w}.csv").exists()) or "none"
        raise WidError(f"{path}: no such wheel file (wheels in {trial}: {valid}; or all)")
    rec = read_wid(path)
    rolled = wheel_distance(rec, opts.wheel_radius)
    ref = WidReference.load(trial / "GNSS.csv", rec.t, rolled, opts.gnss_sigma, opts.clock_align,
                            opts.clock_offset)
    drive = write_recorded_drive(rec, out, opts.wheel_radius, opts.imu, opts.key)  # 'rotmod record's path
    side, n = drive.cfg.mount, drive.frames
    if rec.defects.total:
        say(f"{trial.name} {wheel}: recording defects: {rec.defects.summary()}")
    cfg = ref.nav_config(drive.cfg, opts.aiding, opts.gnss_sigma)
    if opts.gnss_whole_drive:
        cfg = dataclasses.replace(cfg, gnss_until=math.inf)
    covariance = NeesLog()
    run = run_host(LogFile(out / "module.log"), cfg, out / "host", fixes=ref.fixes, keep_records=False,
                   key=opts.key, on_record=covariance.add)
    if not run.navigated:
        raise WidError(f"{path}: nothing navigated")
    figures, hz = ref.score(run.track)
    figures["position_nees"] = covariance.mean(ref, cfg.gnss_until + NEES_FROM_S, cfg.gnss_lever_sigma)
    report = {"trial": trial.name, "wheel": wheel, "mount": side, "frames": n, "aiding": opts.aiding,
              "imu": opts.imu, **figures, **run.navigator.wheel_estimates, **drive.report(),
              "authentication": run.report()["authentication"]}
    chassis = chassis if chassis is not None else trial_chassis_yaw(trial)
    if chassis is not None:  # the chassis IMU, on the wheels' clock: does this wheel steer?
        departure = steering_departure(run.track, *chassis, cfg.gnss_until)
        report["steering_departure_deg"] = math.degrees(departure)
    f = figures
    return _written(out, report, ref, run.track, hz, say,
                    f"{trial.name} {wheel} ({side}): {f['distance_m']:.0f} m driven; horizontal error at the "
                    f"end {f['final_m']:.1f} m ({f['final_pct']:.1f} %), max {f['max_m']:.1f} m "
                    f"({f['max_pct']:.1f} %), RMS {f['rms_m']:.1f} m; GNSS until {cfg.gnss_until:.1f} s "
                    f"(motion from {ref.motion_s:.1f} s)")


class NeesLog:
    """The records' positions and horizontal covariances as the host makes them (``on_record``),
    for the position NEES against the reference (:mod:`evaluation.consistency`)."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float, float, float, NDArray]] = []

    def add(self, rec: NavRecord) -> None:
        p, c = rec.state.p_horizontal, rec.state.c_nb_matrix
        c = rec.state.c_nb.as_matrix() if c is None else c
        self.rows.append((rec.t, rec.state.lat, rec.state.lon, math.atan2(c[1, 0], c[0, 0]),
                          np.full((2, 2), np.nan) if p is None else p))

    def mean(self, ref: WidReference, after: float, lever: float) -> float | None:
        """The mean position NEES after ``after`` (s, module time) against ``ref``'s track: the fixes'
        antenna, not the navigated hub. The fixes took the lever arm between them into the position
        at the heading they ended at; as the car turns from it, the rest moves the antenna by
        ``2 L sin(turn/2)`` (``L`` the lever arm's length, m) in a direction not known, half of its
        square on each of north and east; with the track's own sigma (:attr:`WidReference.sigma_m`)
        that is the reference's uncertainty, added to the navigation's (north and east each)."""
        if not self.rows:
            return None
        t, lat, lon, yaw = (np.array([r[i] for r in self.rows]) for i in range(4))
        rlat, rlon, _ = ref.track.at(t)
        turn = yaw - yaw[min(int(np.searchsorted(t, after)), len(t) - 1)]
        var = 0.5 * lever_chord(lever, turn) ** 2 + ref.sigma_m**2
        p = np.array([r[4] for r in self.rows]) + var[:, None, None] * np.eye(2)
        return mean_nees(t, position_nees(lat, lon, p, rlat, rlon), after)


def _written(out: Path, report: dict, ref: WidReference, track, hz, say: Callable[[str], None], line: str
             ) -> dict:
    """``report.json`` and ``map.png`` into ``out``, ``line`` said and what was written; the report."""
    write_json(out / "report.json", report)
    ref.write_map(out / "map.png", track, hz)
    say(line)
    say(f"wrote {out / 'report.json'}, {out / 'map.png'}, {out / 'module.log'}")
    return report


def run_trial(trial: str | Path, out: str | Path, opts: WidOptions = WidOptions(),
              say: Callable[[str], None] = print) -> tuple[dict, dict[str, str]]:
    """Every wheel of a trial, each into ``out/IMUk``, and ``out/wheels.json``: which are the rear
    (non-steering) wheels, each wheel's departure from the chassis yaw, its side and figures.
    Returns that summary and the wheels that failed, with why (the others go on)."""
    trial, out = Path(trial), Path(out)
    departure, side, figures, failed, defects = {}, {}, {}, {}, {}
    chassis = trial_chassis_yaw(trial)
    for wheel in WHEELS:
        try:
            report = run_wheel(trial, wheel, out / wheel, opts, chassis, say)
        except (WidError, ValueError, OSError) as e:
            failed[wheel] = str(e)
            say(f"{trial.name} {wheel}: not run: {e}")
            continue
        departure[wheel] = report.get("steering_departure_deg", float("nan"))
        side[wheel] = report["mount"]
        figures[wheel] = {k: report[k] for k in ("final_pct", "max_pct", "final_m", "max_m", "rms_m")}
        defects[wheel] = sum(report["recording_defects"].values())
    rear = rear_pair(departure, side)
    if rear:
        front = sorted(set(departure) - set(rear))
        say(f"rear (non-steering) wheels, from the data: {', '.join(rear)}: their heading departs "
            f"{', '.join(f'{departure[w]:.1f}' for w in rear)} deg RMS from the chassis IMU's yaw, the "
            f"steered {', '.join(front)} {', '.join(f'{departure[w]:.1f}' for w in front)} deg")
    summary = {"rear": rear, "steering_departure_deg": departure, "mount": side, "figures": figures,
               "failed": failed, "defects": defects}
    write_json(out / "wheels.json", summary)
    return summary, failed


def run_pair(trial: str | Path, out: str | Path, opts: WidOptions = WidOptions(),
             say: Callable[[str], None] = print) -> dict:
    """The trial's rear pair (found from the data: :func:`run_trial` into ``out/IMUk``) as two
    encoder-less modules on one bus, nodes 34 (left) and 33 (right), the left's frames on the bus
    at its clock moved onto the right's (:func:`~evaluation.wid.reference.wheel_clock_offset`:
    the two axle gyros), fused by the host; the GNSS on the right wheel's clock. Writes
    ``out/rear-pair``: ``module.log``, ``scenario.json``, ``host/``, ``report.json`` (a single
    wheel's fields, the wheel-specific ones by wheel, and the host's ``fusion``) and ``map.png``."""
    trial, out = Path(trial), Path(out)
    summary, _ = run_trial(trial, out, opts, say)
    if len(summary["rear"]) != 2:
        raise WidError(f"{trial}: no rear pair found (wheels run: {', '.join(summary['figures']) or 'none'})")
    recs = {w: read_wid(trial / f"{w}.csv") for w in summary["rear"]}
    wheel = {wheel_side(r).removeprefix("wheel-"): w for w, r in recs.items()}
    left, right = (recs[wheel[s]] for s in SIDES)
    shift = wheel_clock_offset(left, right)  # s: the left wheel's clock onto the right's (the bus's)
    pair = out / PAIR
    axle = write_recorded_axle([left, right], pair, opts.wheel_radius, opts.imu, track=WID_AXLE.track,
                               bus_shift=(shift, 0.0), key=opts.key)
    rolled = wheel_distance(right, opts.wheel_radius)
    ref = WidReference.load(trial / "GNSS.csv", right.t, rolled, opts.gnss_sigma, opts.clock_align,
                            opts.clock_offset)
    cfgs = {}
    for s in SIDES:  # the antenna taken above the axle's centre, its lever's uncertainty as for one wheel
        cfg = ref.nav_config(axle.cfgs[s], opts.aiding, opts.gnss_sigma)
        lever = (0.0, WID_AXLE.track / 2 if s == "left" else -WID_AXLE.track / 2, 0.0)
        cfgs[s] = dataclasses.replace(cfg, gnss_lever_b=lever, gnss_until=math.inf if opts.gnss_whole_drive
                                      else cfg.gnss_until)
    modules = AxleModules(axle.nodes, cfgs, WID_AXLE)
    covariance = NeesLog()
    run = run_host(LogFile(axle.log), cfgs["right"], pair / "host", fixes=ref.fixes, keep_records=False,
                   axle=modules, key=opts.key, on_record=covariance.add)
    if not run.navigated:
        raise WidError(f"{trial}: the rear pair: nothing navigated")
    figures, hz = ref.score(run.track)
    figures["position_nees"] = covariance.mean(ref, cfgs["right"].gnss_until + NEES_FROM_S,
                                               cfgs["right"].gnss_lever_sigma)
    host_report = run.report()
    fusion = host_report["fusion"]
    by_wheel = {wheel[s]: fusion["wheels"][str(axle.nodes[s])] for s in SIDES}
    recordings = {wheel[s]: axle.recordings[s] for s in SIDES}
    defects = {k: sum(r["recording_defects"].get(k, 0) for r in recordings.values())
               for r0 in recordings.values() for k in r0["recording_defects"]}
    per_wheel = {k: {w: e.get(k) for w, e in by_wheel.items()}
                 for k in ("rolling_radius_m", "rolling_radius_sigma", "axis_gyro_scale")}
    per_wheel.update({k: {w: r[k] for w, r in recordings.items()}
                      for k in ("recording_defects_first", "recording_pieces")})
    report = {"trial": trial.name, "wheel": PAIR, "wheels": [wheel[s] for s in SIDES], "mount": "rear-axle",
              "frames": axle.frames, "aiding": opts.aiding, "imu": opts.imu, **figures, **per_wheel,
              "authentication": host_report["authentication"],
              "recording_defects": defects, "wheel_clock_offset_s": shift, "fusion": fusion}
    f = figures
    return _written(pair, report, ref, run.track, hz, say,
                    f"{trial.name} rear pair {wheel['left']}+{wheel['right']} fused: {f['distance_m']:.0f} m "
                    f"driven; horizontal error at the end {f['final_m']:.2f} m ({f['final_pct']:.2f} %), max "
                    f"{f['max_m']:.2f} m ({f['max_pct']:.2f} %); the left wheel's clock "
                    f"{shift * 1e3:+.0f} ms from the right's, {fusion['axle_constraints']} axle measurements")
