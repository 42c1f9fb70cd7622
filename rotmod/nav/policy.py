"""What the navigation does with an increment, decided from the mount: the one rule.

Holds :class:`MountPolicy`: whether revolution closure runs at all, which
increments may update it, and when the attitude across the axis is held (the
standstill hold, a zero angular rate update). Every caller (the host, the field
and static protocols) asks it; nothing else restates these rules.

- Closure needs a rotating mount, and the vehicle's own rotation about the axis
  known: true on average for a wheel axle (pitch) and a longitudinal platform axis
  (roll) on a road, and for any axis while the vehicle stands still; not for a
  vertical axis on the move, which calibrates only when the vehicle is known to be
  at rest (``stationary``, a turntable test; the levelling at the start, which assumes
  it) or the module reports the rotation stopped.
- An increment holding a saturated sample never calibrates, nor one in which the main
  IMU was turned through its own samples (a reoriented module without its auxiliary IMU:
  the axis component is then no one sensor's). With the auxiliary IMU, calibrated on the
  position the turn leaves, it does, as that position's. One merged across a
  loss on the bus does: its totals are exact sums, so a pulse-to-pulse chain through
  it measures the axis gyro as well as any (skipping them biased closure towards the
  increments that survive a lossy bus).
- A stopped wheel is a stopped car: its increments hold the axes across the axle
  (their unmodulated biases would otherwise act at every stop), and with the filter
  they are zero-velocity and zero-rate updates.
- The filter's updates (:data:`UPDATES`) apply where the mount allows: odometry and
  zero-velocity updates only on a wheel (only a wheel tells the host it stopped and
  how far it rolled), the non-holonomic constraint on any vehicle mount while it
  moves, GNSS on any; none on a turntable. On a wheel without an index sensor the
  non-holonomic constraint and odometry are taken in a vehicle frame built from the
  axle and gravity (:attr:`MountPolicy.vehicle_from_axle`).
"""

from __future__ import annotations

from dataclasses import dataclass

from rotmod.mount import Mount
from rotmod.types import Increment
from rotmod.vocabulary import AIDING_MODES

__all__ = ["AIDING_MODES", "UPDATES", "MountPolicy"]

UPDATES = ("zupt", "nhc", "odometry", "gnss")  #: the aiding filter's updates



@dataclass(frozen=True)
class MountPolicy:
    """Closure and standstill rules for one mount."""

    closure: bool  #: revolution closure runs
    standstill_hold: bool  #: hold the cross-axis attitude on stopped increments
    calibrate_at_rest_only: bool  #: the vehicle's rotation about the axis is known only at rest
    stationary: bool = False  #: the vehicle never moves (a turntable test)
    updates: frozenset[str] = frozenset()  #: the filter's updates this mount can take
    index_sensor: bool = True  #: revolutions end at an index sensor's pulses (False: encoder-less)
    #: a motor-turned platform: its gyros' cross-axis errors are taken off its velocity changes too
    #: (:class:`rotmod.nav.sector_path.ErrorMaps`)
    platform: bool = False
    #: the sectors' double integral corrects the position over each increment (a platform, whose
    #: revolution lasts a fixed time: a manoeuvre fits inside it); a wheel's revolution is a fixed
    #: distance, one circumference, which its trapezoid follows, and the sectors there only give the
    #: output between revolutions (docs/design.md, "Sector increments")
    sector_position: bool = True
    #: a platform's error maps follow its sectors (:func:`rotmod.nav.sector_path.error_maps`): about
    #: a vertical axis the mount turns with the vehicle's yaw, which a weave puts at the revolution's
    #: frequency; about a horizontal one by the vehicle's roll or pitch, where the sectors' maps add
    #: only their angle estimates' noise to the whole increment's (docs/design.md)
    sector_maps: bool = False

    @classmethod
    def for_mount(cls, mount: Mount, closure: bool = True, stationary: bool = False,
                  updates: tuple[str, ...] = (), index_sensor: bool = True) -> MountPolicy:
        """The policy the mount implies; ``closure=False`` switches closure off; ``updates``
        are the filter updates asked for (those the mount cannot take are dropped)."""
        allowed = set() if stationary else set(updates)
        if not mount.is_wheel:
            allowed -= {"odometry", "zupt"}
        return cls(closure=closure and mount.rotating and index_sensor, standstill_hold=mount.is_wheel,
                   calibrate_at_rest_only=mount.kind == "vertical", stationary=stationary,
                   updates=frozenset(allowed), index_sensor=index_sensor,
                   platform=mount.rotating and not mount.is_wheel, sector_position=not mount.is_wheel,
                   sector_maps=mount.kind == "vertical")

    @property
    def filtering(self) -> bool:
        """The aiding filter runs (it estimates the biases even with GNSS alone)."""
        return bool(self.updates)

    @property
    def vehicle_from_axle(self) -> bool:
        """The vehicle frame is found from the axle and gravity, not the mount frame: a wheel
        without an index sensor, whose angle (its own gyro, integrated) drifts about the axle."""
        return self.standstill_hold and not self.index_sensor

    def may_calibrate(self, inc: Increment, at_rest: bool = False) -> bool:
        """True when ``inc`` may update the closure estimate; ``at_rest``: the vehicle is known to
        stand still over it (the levelling's increments)."""
        if not self.closure or inc.saturated or (inc.reoriented and not inc.aux):
            return False
        return not self.calibrate_at_rest_only or self.stationary or inc.stopped or at_rest

    def holds(self, inc: Increment) -> bool:
        """True when the cross-axis attitude is held over ``inc`` (a stopped wheel)."""
        return self.standstill_hold and inc.stopped

    def zero_velocity(self, inc: Increment) -> bool:
        """True when ``inc`` is a zero-velocity and zero-rate update (a stopped wheel)."""
        return "zupt" in self.updates and inc.stopped

    def constrained(self, inc: Increment) -> bool:
        """True when the non-holonomic constraint applies at the end of ``inc`` (moving)."""
        return "nhc" in self.updates and not inc.stopped

    def rolled(self, inc: Increment) -> bool:
        """True when ``inc``'s turn measures the distance rolled (a wheel, not saturated)."""
        return "odometry" in self.updates and not inc.saturated
