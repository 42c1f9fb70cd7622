"""The index events of a module without an index sensor: cuts made by its own axis gyro.

Holds :class:`AxisGyroIndex` (streaming: an event where the integrated axis gyro crosses the
index mark, one sample at a time, as the firmware runs it), :func:`pulses_from_axis_gyro`
(the same over a record) and :func:`encoderless_pulses` (over a record with the module's hold
at stops: what the gyro integrates while the wheel stands is bias, not rotation, and comes off
the angle). Such cuts are defined by the gyro, so closure cannot calibrate it; the navigation
estimates its scale from gravity instead (``docs/design.md``, "The navigation").

Units: s, rad.
"""

from __future__ import annotations

import numpy as np

from rotmod.revolution.cuts import STANDSTILL_RATE, Cut, CutSchedule
from rotmod.types import TWO_PI, ImuSamples, IndexPulses


class AxisGyroIndex:
    """Index events for a module without an index sensor, one sample at a time.

    An event is made where the integrated axis gyro crosses ``index_angle + 2 pi n``,
    interpolated linearly within the sample; ``phi0`` is the angle at the first
    sample. Such cuts are defined by the gyro, so revolution closure cannot
    calibrate that gyro (``docs/design.md``, "The physics").
    """

    def __init__(self, phi0: float = 0.0, index_angle: float = 0.0) -> None:
        self.g = phi0
        self.index_angle = index_angle
        self._crossed: tuple[float, int] | None = None  #: the last mark crossed (rad) and the direction

    def take_back(self, rotation: float) -> None:
        """What the axis gyro integrated while the wheel stood (its bias, rad) comes off the angle,
        so that it does not bring the next event forward; never back across the mark last
        crossed: the cut schedule counts marks by the events' directions, and a silent crossing
        back would make the next event in the same direction a turn away (a wheel at rest on the
        mark, its bias across it, went a full turn in 0.03 s)."""
        g = self.g - float(rotation)
        if self._crossed is not None:
            mark, d = self._crossed
            g = min(g, mark - 1e-9) if d < 0 else max(g, mark + 1e-9)
        self.g = g

    def add_sample(self, t0: float, t1: float, dtheta_z: float) -> list[tuple[float, int]]:
        """Events ``(time, direction)`` within ``[t0, t1]``."""
        return [(t, d) for t, d, _ in self.crossings(t0, t1, dtheta_z)]

    def crossings(self, t0: float, t1: float, dtheta_z: float) -> list[tuple[float, int, int]]:
        """``(time, direction, mark)`` per crossing; the mark crossed is ``index_angle + 2 pi mark``."""
        g0, g1 = self.g, self.g + float(dtheta_z)
        self.g = g1
        k0 = int(np.floor((g0 - self.index_angle) / TWO_PI))
        k1 = int(np.floor((g1 - self.index_angle) / TWO_PI))
        if k0 == k1:
            return []
        d = 1 if k1 > k0 else -1
        marks = range(k0 + 1, k1 + 1) if d > 0 else range(k0, k1, -1)
        self._crossed = (self.index_angle + TWO_PI * marks[-1], d)
        return [(t0 + (self.index_angle + TWO_PI * k - g0) / (g1 - g0) * (t1 - t0), d, k) for k in marks]


def pulses_from_axis_gyro(samples: ImuSamples, phi0: float = 0.0, index_angle: float = 0.0
                          ) -> IndexPulses:
    """:class:`AxisGyroIndex` over a whole record, as :class:`~rotmod.types.IndexPulses`."""
    idx = AxisGyroIndex(phi0, index_angle)
    ev = [e for k in range(len(samples))
          for e in idx.crossings(samples.t[k], samples.t[k + 1], samples.dtheta[k, 2])]
    return IndexPulses(np.array([e[0] for e in ev]), np.array([e[1] for e in ev], dtype=int),
                       np.array([e[2] for e in ev], dtype=int))


def encoderless_pulses(samples: ImuSamples, phi0: float, index_angle: float = 0.0,
                       stall_timeout: float = np.inf, standstill_rate: float = STANDSTILL_RATE
                       ) -> IndexPulses:
    """The index events an encoder-less module makes over a record, its stops held.

    As the module (``module_fw.ecu``) does: :class:`AxisGyroIndex` runs beside the cut
    schedule (opened at ``phi0``, the wheel's angle at the first sample), and what the
    axis gyro integrates over an increment the schedule calls stopped is taken off the
    index's angle (bias, not rotation: it must not bring the next event forward).
    Feeding the result to :func:`make_cuts` gives the module's cuts.
    """
    t, gz = samples.t, samples.dtheta[:, 2]
    cum = np.concatenate([[0.0], np.cumsum(gz)])
    idx = AxisGyroIndex(phi0, index_angle)
    sched = CutSchedule(float(np.max(samples.dt)), index_angle, stall_timeout, standstill_rate,
                        (float(t[0]), phi0))
    ev: list[tuple[float, int, int]] = []
    last: Cut | None = None
    for k in range(len(samples)):
        new = idx.crossings(t[k], t[k + 1], gz[k])
        for tp, d, _ in new:
            sched.add_pulse(tp, d)
        ev += new
        cuts = sched.add_sample(t[k], t[k + 1], gz[k], (samples.dv[k, 0], samples.dv[k, 1]))
        last = last or sched.first
        for cut in cuts:
            assert last is not None
            if not cut.is_pulse and cut.angle == last.angle:  # a stopped increment
                idx.take_back(float(np.interp(cut.t, t, cum) - np.interp(last.t, t, cum)))
            last = cut
        sched.trim()
    return IndexPulses(np.array([e[0] for e in ev]), np.array([e[1] for e in ev], dtype=int),
                       np.array([e[2] for e in ev], dtype=int))
