"""Benchmarks of the core (``make bench``): speed as multiples of real time.

Prints, for a 100 Hz and a 1 kHz IMU on the wheel of the field route:
- simulation (exact increments) speed;
- SINS steps per second: the batch inertial solver, with the step-by-step NED
  mechanisation measured in the same run as the baseline;
- revolution processing, batch against the per-revolution streaming form;
- per-revolution navigation (compensation + NED SINS), the host's live path.
Target (issue): SINS at 1000x real time or more for a 100 Hz IMU on this 2-core machine.
Times are best-of-n wall clock; the machine is shared, so read the ratios.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from rotmod.frames import rotation_z
from rotmod.mount import wheel_mount
from rotmod.nav import strapdown
from rotmod.nav.navigator import navigate
from rotmod.nav.policy import MountPolicy
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments, single_increment
from rotmod.sim import imu_sim, rotation, trajectory
from rotmod.types import NavState


def best_of(fn: Callable[[], object], n: int = 3) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def row(what: str, seconds: float, span: float, steps: int, ratio: float | None = None) -> None:
    r = f"{ratio:9.1f}" if ratio is not None else f"{'':9s}"
    print(f"{what:52s}{seconds:10.3f}{span / seconds:14.0f}{steps / seconds:12.0f}{r}")


def main() -> None:
    traj = trajectory.field_route(2)  # ~10 minutes of driving
    mount = wheel_mount("right")
    prof = rotation.WheelProfile(traj, mount, 0.3)
    print(f"route: {traj.duration:.0f} s, {traj.path_length / 1000:.1f} km, wheel mount")
    print(f"{'what':52s}{'seconds':>10s}{'x real time':>14s}{'steps/s':>12s}{'ratio':>9s}")
    samples = None
    for rate in (100.0, 1000.0):
        t = imu_sim.sample_times(traj.duration - 0.5, rate)
        span = t[-1] - t[0]
        n = len(t) - 1
        ts = best_of(lambda t=t: imu_sim.simulate_imu(traj, mount, prof, t), 2)
        samples = imu_sim.simulate_imu(traj, mount, prof, t)
        row(f"simulate {rate:.0f} Hz IMU (exact increments)", ts, span, n)
        c_bs = mount.c_bm * rotation_z(prof.angle(t)) * mount.c_rs
        dth = (c_bs[:-1] * Rotation.from_rotvec(samples.dtheta) * c_bs[1:].inv()).as_rotvec()
        dv = c_bs[:-1].apply(samples.dv)
        st0 = NavState(t[0], traj.lat0, traj.lon0, traj.alt0, np.zeros(3),
                                 traj.state([t[0]]).c_nb[0])
        tb = best_of(lambda t=t, dth=dth, dv=dv, st0=st0: strapdown.integrate_batch(st0, t, dth, dv, "hold"))
        m = min(n, 20000)  # the step-by-step baseline on the first 20000 steps, scaled
        tn = best_of(lambda t=t, dth=dth, dv=dv, st0=st0, m=m:
                     strapdown.integrate(st0, t[:m + 1], dth[:m], dv[:m], "hold"), 1) * n / m
        row(f"SINS batch, inertial frame, {rate:.0f} Hz", tb, span, n, tn / tb)
        row(f"SINS step by step, NED (baseline), {rate:.0f} Hz", tn, span, n, 1.0)
    pulses = rotation.index_pulses(prof, samples.t[-1])
    cuts = make_cuts(samples, pulses, stall_timeout=0.5)
    span = samples.t[-1] - samples.t[0]
    nrev = len(cuts) - 1
    tr = best_of(lambda: revolution_increments(samples, cuts))
    k = min(nrev, 300)

    def streaming() -> None:
        for j in range(k):
            single_increment(samples, cuts.t[j], cuts.t[j + 1], cuts.angle[j], cuts.angle[j + 1])

    tstream = best_of(streaming, 1) * nrev / k
    row("revolution processing, batch, 1 kHz samples", tr, span, nrev, tstream / tr)
    row("revolution processing, one by one (baseline)", tstream, span, nrev, 1.0)
    inc = revolution_increments(samples, cuts)
    st0 = NavState(cuts.t[0], traj.lat0, traj.lon0, traj.alt0, np.zeros(3),
                             traj.state([cuts.t[0]]).c_nb[0])
    tnav = best_of(lambda: navigate(st0, inc, mount.c_bm, MountPolicy.for_mount(mount), vertical="hold"))
    row("per-revolution navigation (the host's live path)", tnav, span, len(inc))
    print("target: SINS >= 1000x real time for a 100 Hz IMU")


if __name__ == "__main__":
    main()
