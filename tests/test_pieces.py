"""A module whose samples stop and take up again (a gap, a changed rate): the increment it ends on,
the angle it takes up with while the wheel turns, a mark crossed at once, and the host's coast."""

import numpy as np
from scipy.spatial.transform import Rotation

from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import Sample
from rotmod.mount import Mount
from rotmod.revolution.demodulation import angle_while_turning, start_angle_from_gravity
from rotmod.types import ImuSamples

DT = 1.0 / 120.0
G = 9.80665


def _turning(phi0: float, rate: float, accel: float, duration: float = 1.0, mount: str = "wheel-right"):
    """Samples of a sensor turning about its z at ``phi(t) = phi0 + rate t + accel t^2 / 2`` on a
    level, still axle: gravity's reaction turning against it (closed form, midpoint samples)."""
    c_bm = Mount(kind=mount).c_bm
    f_m = c_bm.inv().apply([0.0, 0.0, -G])
    t = np.arange(0.0, duration + DT / 2, DT)
    phi = phi0 + rate * t + 0.5 * accel * t**2
    mid = 0.5 * (phi[:-1] + phi[1:])
    dth = np.zeros((len(t) - 1, 3))
    dth[:, 2] = np.diff(phi)
    dv = Rotation.from_rotvec(np.outer(mid, [0.0, 0.0, 1.0])).inv().apply(f_m) * DT
    return ImuSamples(t, dth, dv, np.zeros(len(t) - 1, dtype=bool)), c_bm


def test_the_angle_while_turning_is_the_closed_forms_and_at_rest_the_power_up_rule():
    for rate, accel in ((-25.0, 3.0), (12.0, -8.0), (0.0, 0.0)):
        samples, c_bm = _turning(1.3, rate, accel)
        err = np.angle(np.exp(1j * (angle_while_turning(samples, c_bm, 0.5) - 1.3)))
        assert abs(err) < 1e-4, (rate, accel, err)
    still, c_bm = _turning(-2.0, 0.0, 0.0)
    assert np.isclose(angle_while_turning(still, c_bm, 0.5), start_angle_from_gravity(still, c_bm, G, 0.5))
    turning, _ = _turning(-2.0, 20.0, 0.0)
    off = np.angle(np.exp(1j * (start_angle_from_gravity(turning, c_bm, G, 0.5) + 2.0)))
    assert abs(off) > 0.5  # the power-up rule (a mean force) cannot take up a turning wheel


def _events(samples: ImuSamples):
    return [Sample(float(samples.t[k]), float(samples.t[k + 1]), samples.dtheta[k], samples.dv[k], False)
            for k in range(len(samples))]


def _increments(frames):
    from host_stack.assemble import IncrementAssembler
    from host_stack.decode import FrameDecoder

    dec, asm = FrameDecoder(), IncrementAssembler()
    return [i for m in frames if (x := dec.decode(m)) for i in asm.add(x)]


def test_the_increments_a_module_ends_on_hold_every_sample_it_had():
    """The samples stop at 2.5 s, mid-revolution: with finish() the increments span the whole
    record and their turns sum to the integrated axis gyro; without it the tail is never sent."""
    samples, _ = _turning(0.4, 9.0, 0.0, duration=2.5)
    cfg = EcuConfig(sample_rate_hz=120.0, index="axis_gyro", stall_timeout=0.5, start_angle=0.4)
    ecu = ModuleEcu(cfg)
    frames = list(ecu.run(_events(samples))) + list(ecu.finish())
    incs = _increments(frames)
    assert np.isclose(incs[-1].t1, samples.t[-1]) and not incs[-1].end_pulse
    assert np.isclose(sum(i.turn for i in incs), samples.dtheta[:, 2].sum(), rtol=1e-4)
    plain = _increments(list(ModuleEcu(cfg).run(_events(samples))))
    assert plain[-1].t1 < samples.t[-1] - 0.05


def test_a_mark_crossed_in_the_first_sample_is_counted_not_cut():
    """Taking up 1e-4 rad short of a mark at 20 rad/s: the mark passes inside the first sample. No
    increment shorter than a sample is made (it raised before), and the next mark is one turn on."""
    start = 2 * np.pi - 1e-4
    samples, _ = _turning(start, 20.0, 0.0, duration=2.0)
    cfg = EcuConfig(sample_rate_hz=120.0, index="axis_gyro", stall_timeout=0.5, start_angle=start)
    incs = _increments(list(ModuleEcu(cfg).run(_events(samples))))
    pulse_ends = [i for i in incs if i.end_pulse]
    assert pulse_ends and all(i.duration >= DT for i in incs)
    full = [i for i in incs if i.full]
    assert full and all(np.isclose(i.turn, 2 * np.pi, rtol=1e-3) for i in full)


def _wheel_navigator(index_sensor: bool, gnss: bool = False):
    from rotmod.nav.config import NavConfig
    from rotmod.nav.navigator import RevolutionNavigator
    from rotmod.types import NavState

    updates = ("zupt", "nhc", "odometry") + (("gnss",) if gnss else ())
    cfg = NavConfig(mount="wheel-right", index_sensor=index_sensor, closure=index_sensor, updates=updates)
    # heading 30 deg, the mount frame pitched 40 deg about the axle (an encoder-less module's drift)
    c_nb = Rotation.from_euler("ZYX", [30.0, 40.0, 0.0], degrees=True)
    state = NavState(0.0, 0.5, 0.1, 0.0, np.array([np.sqrt(3) / 2, 0.5, 0.0]) * 10.0, c_nb)
    return RevolutionNavigator(state, cfg.c_bm, cfg.policy, cfg=cfg)


def test_a_coast_goes_along_the_last_turn_and_levels_an_encoderless_wheel_about_its_axle():
    """10 m/s at 0.2 rad/s of turn over a 1.5 s gap: the arc's chord, the heading and velocity turned
    by 0.3 rad; the encoder-less wheel's mount frame (which the restarted module takes from gravity
    as level) levelled about the axle, which keeps its direction; the heading loosened only when
    GNSS is to come."""
    from rotmod import earth
    from rotmod.nav import aiding
    from rotmod.nav.ekf import ATT

    for index_sensor in (False, True):
        nav = _wheel_navigator(index_sensor)
        c0 = nav.sins.C
        nav._last_step = (Rotation.from_euler("z", -0.2).as_matrix() @ c0, c0, 1.0)  # 0.2 rad/s
        axle0 = nav.sins.C @ nav._axis_b
        lat0, lon0 = nav.sins.lat, nav.sins.lon
        heading_var = nav.filter.P[ATT.start + 2, ATT.start + 2]
        nav.coast(1.5)
        d = earth.lla_difference_ned(nav.sins.lat, nav.sins.lon, 0.0, lat0, lon0, 0.0)
        chord = 2 * 10.0 / 0.2 * np.sin(0.15)
        assert np.isclose(np.hypot(d[0], d[1]), chord, rtol=1e-6)
        assert np.isclose(np.arctan2(d[1], d[0]), np.radians(30.0) + 0.15, atol=1e-6)
        assert np.isclose(np.arctan2(nav.sins.v[1], nav.sins.v[0]), np.radians(30.0) + 0.3)
        heading = aiding.vehicle_heading(nav.sins.C, nav._axle_b)
        assert np.isclose(heading, np.radians(30.0) + 0.3, atol=1e-9)
        pitch = Rotation.from_matrix(nav.sins.C).as_euler("ZYX", degrees=True)[1]
        assert np.isclose(pitch, 40.0 if index_sensor else 0.0, atol=1e-6)
        turned_axle = Rotation.from_rotvec([0, 0, 0.3]).apply(axle0)
        assert np.allclose(nav.sins.C @ nav._axis_b, turned_axle, atol=1e-9)
        assert np.isclose(nav.filter.P[ATT.start + 2, ATT.start + 2], heading_var)  # no GNSS to come
    nav = _wheel_navigator(False, gnss=True)
    nav.gnss.used = 1
    before = nav.filter.P[ATT.start + 2, ATT.start + 2]
    nav.coast(1.5)
    assert np.isclose(nav.filter.P[ATT.start + 2, ATT.start + 2] - before, (0.3 * 1.5) ** 2)
