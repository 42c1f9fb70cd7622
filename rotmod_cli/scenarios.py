"""Scenarios: a simulated drive or turntable run, pushed through the module ECU.

Holds :class:`Scenario` (everything about one simulated run: samples, pulses,
mount, truth, the ECU and host configuration), :func:`build` (the ``static`` and
``field`` scenarios of the command line), :func:`ecu_frames` (the module's
traffic), :func:`write` (log, truth, GNSS, scenario file) and
:func:`core_navigation` (the same samples through the core pipeline alone, with no
CAN: the reference the CAN path must equal).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
from scipy.spatial.transform import Rotation

from host_stack.navigate import HostConfig
from module_fw.ecu import EcuConfig, ModuleEcu, write_candump_log
from module_fw.sources import simulated
from rotmod import field_test
from rotmod.frames import euler_from_attitude
from rotmod.imu_errors import ImuErrorState, corrupt, preset
from rotmod.imu_sim import ImuSamples, PointTruth, axis_point_truth, sample_times, simulate_imu
from rotmod.navigator import LevelledNavigator, Step
from rotmod.revolution import make_cuts, revolution_increments
from rotmod.rotation import (
    FixedProfile,
    IndexPulses,
    Mount,
    constant_rate,
    fixed_mount,
    index_pulses,
    platform_mount,
)
from rotmod.strapdown import NavTrack
from rotmod.trajectory import GroundTrajectory, simulate_gnss, static

STATIC_MOUNTS = {"none": "none", "vertical": "vertical", "horizontal": "longitudinal"}
FIELD_MOUNTS = ("chassis", "vertical", "longitudinal", "wheel")


@dataclass
class Scenario:
    name: str
    traj: GroundTrajectory
    mount: Mount
    samples: ImuSamples
    pulses: IndexPulses | None
    ecu: EcuConfig
    host: HostConfig
    seed: int


def build(kind: str, mount: str, seed: int = 0, preset_name: str = "mti1", laps: int = 1,
          duration: float = 300.0) -> Scenario:
    """The ``static`` (``none|vertical|horizontal``) or ``field`` (``chassis|vertical|
    longitudinal|wheel``) scenario, seeded."""
    spec = preset(preset_name)
    if kind == "static":
        if mount not in STATIC_MOUNTS:
            raise ValueError(f"static mounts: {sorted(STATIC_MOUNTS)}, not {mount!r}")
        traj = static(duration + 12.0)
        if mount == "none":
            m, prof = fixed_mount(), FixedProfile()
        else:
            m = platform_mount(STATIC_MOUNTS[mount])
            prof = constant_rate(0.5, duration + 12.0, ripple=1e-4, jitter=1e-4, seed=seed + 1000)
        t = sample_times(duration + 10.0, spec.rate_hz)
    elif kind == "field":
        if mount not in FIELD_MOUNTS:
            raise ValueError(f"field mounts: {list(FIELD_MOUNTS)}, not {mount!r}")
        from rotmod.trajectory import field_route

        traj = field_route(laps)
        m, prof = field_test._mount_and_profile(mount, traj, seed)
        if mount == "wheel":
            gyro = dataclasses.replace(spec.gyro, range=field_test.WHEEL_GYRO_RANGE)
            spec = dataclasses.replace(spec, gyro=gyro)
        t = sample_times(traj.duration - 0.5, spec.rate_hz)
    else:
        raise ValueError(f"scenario must be 'static' or 'field', not {kind!r}")
    exact = simulate_imu(traj, m, prof, t)
    dth, dv, sat = corrupt(ImuErrorState.draw(spec, seed), exact.dt, exact.dtheta, exact.dv)
    samples = ImuSamples(t, dth, dv, sat)
    rotating = m.rotating
    pulses = index_pulses(prof, t[-1]) if rotating else None
    if pulses is not None:  # the module's clock stamps them to the microsecond
        pulses.t = np.round(pulses.t * 1e6) * 1e-6
    start_angle = field_test.wheel_start_angle(samples, m, traj) if m.is_wheel else None
    stall = 0.5 if rotating else 0.1
    ecu = EcuConfig(sample_rate_hz=spec.rate_hz, stall_timeout=stall, start_angle=start_angle,
                    rotating=rotating)
    first = t[0] if (start_angle is not None or not rotating) else float(pulses.t[pulses.t > t[0]][0])
    truth0 = axis_point_truth(traj, m, [first])
    heading = float(euler_from_attitude(truth0.c_nb[0])[2])
    host = HostConfig(mount=m.kind if m.kind != "none" else "none", lat=float(truth0.lat[0]),
                      lon=float(truth0.lon[0]), alt=float(truth0.alt[0]), heading=heading,
                      align_s=field_test.ALIGN_S)
    return Scenario(f"{kind}-{mount}", traj, m, samples, pulses, ecu, host, seed)


def ecu_frames(sc: Scenario) -> Iterator[can.Message]:
    """The module's traffic for the scenario, in module time order."""
    return ModuleEcu(sc.ecu).run(simulated(sc.samples, sc.pulses))


def truth(sc: Scenario, rate_hz: float = 10.0) -> PointTruth:
    t = np.arange(sc.samples.t[0], sc.samples.t[-1], 1.0 / rate_hz)
    return axis_point_truth(sc.traj, sc.mount, t)


def write(sc: Scenario, out_dir: str | Path) -> dict[str, Path]:
    """Write ``module.log`` (candump -L), ``truth.csv``, ``gnss.csv`` and ``scenario.json``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"log": out / "module.log", "truth": out / "truth.csv", "gnss": out / "gnss.csv",
             "scenario": out / "scenario.json"}
    n = write_candump_log(ecu_frames(sc), paths["log"], channel="can0")
    tr = truth(sc)
    with open(paths["truth"], "w") as f:
        f.write("t_s,lat_deg,lon_deg,h_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg\n")
        eul = np.rad2deg(euler_from_attitude(tr.c_nb))
        for i in range(len(tr.t)):
            v = tr.velocity_n[i]
            f.write(f"{tr.t[i]:.3f},{np.rad2deg(tr.lat[i]):.9f},{np.rad2deg(tr.lon[i]):.9f},{tr.alt[i]:.3f},"
                    f"{v[0]:.4f},{v[1]:.4f},{v[2]:.4f},{eul[i, 0]:.4f},{eul[i, 1]:.4f},{eul[i, 2]:.4f}\n")
    g = simulate_gnss(sc.traj, 5.0, seed=sc.seed)
    with open(paths["gnss"], "w") as f:
        f.write("t_s,lat_deg,lon_deg,h_m\n")
        for i in range(len(g["t"])):
            f.write(f"{g['t'][i]:.3f},{np.rad2deg(g['lat'][i]):.9f},{np.rad2deg(g['lon'][i]):.9f},"
                    f"{g['alt'][i]:.3f}\n")
    meta = {"name": sc.name, "seed": sc.seed, "frames": n, "host": dataclasses.asdict(sc.host),
            "truth": paths["truth"].name}
    paths["scenario"].write_text(json.dumps(meta, indent=1))
    return paths


def host_config_from(path: str | Path) -> HostConfig:
    """The host configuration stored in a ``scenario.json``."""
    return HostConfig(**json.loads(Path(path).read_text())["host"])


def core_navigation(sc: Scenario) -> NavTrack:
    """The scenario through the core alone (no CAN): batch cuts and increments, the navigator."""
    cfg = sc.host
    if sc.mount.rotating:
        start = (sc.samples.t[0], sc.ecu.start_angle) if sc.ecu.start_angle is not None else None
        from module_fw.encoder import FrameEncoder

        cuts = make_cuts(sc.samples, sc.pulses, sc.ecu.index_angle, sc.ecu.stall_timeout,
                         standstill_rate=sc.ecu.standstill_rate, start=start,
                         angle_quantum=FrameEncoder().angle_quantum)
    else:
        from rotmod.revolution import Cuts
        n = int(np.floor((sc.samples.t[-1] - sc.samples.t[0] - 2 * 0.01) / sc.ecu.stall_timeout + 1e-9))
        ct = sc.samples.t[0] + np.arange(n + 1) * sc.ecu.stall_timeout
        cuts = Cuts(ct, np.zeros(len(ct)), np.zeros(len(ct), dtype=bool))
    inc = revolution_increments(sc.samples, cuts)
    allow = ~inc.saturated
    if cfg.mount == "vertical":
        allow &= (~inc.full) & (inc.turn == 0)
    wheel = cfg.mount.startswith("wheel")
    nav = LevelledNavigator(cfg.lat, cfg.lon, cfg.alt, cfg.heading, cfg.c_bm, cfg.align_s,
                            cfg.closure and cfg.mount not in ("none", "chassis"), cfg.vertical,
                            standstill_hold=wheel)
    states = []
    for j in range(len(inc)):
        states += nav.add(Step(inc.duration[j], inc.dtheta_m[j], inc.dv_m[j], inc.turn[j], bool(inc.full[j]),
                               bool(inc.end_pulse[j]), bool(allow[j]), float(inc.t0[j])))
    states += nav.finish()
    rows = [states[0], *states]  # row 0 stands for the start (not compared)
    return NavTrack(np.concatenate([inc.t0[:1], inc.t1]), np.array([r.lat for r in rows]),
                    np.array([r.lon for r in rows]), np.array([r.alt for r in rows]),
                    np.array([r.velocity_n for r in rows]),
                    Rotation.from_quat([r.c_nb.as_quat() for r in rows]))
