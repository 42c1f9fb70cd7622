"""What the navigation does with an increment, decided from the mount: the one rule.

Holds :class:`MountPolicy`: whether revolution closure runs at all, which
increments may update it, and when the attitude across the axis is held (the
standstill hold, a zero angular rate update). Every caller (the host, the field
and static protocols) asks it; nothing else restates these rules.

- Closure needs a rotating mount, and the vehicle's own rotation about the axis
  known: true on average for a wheel axle (pitch) and a longitudinal platform axis
  (roll) on a road, and for any axis while the vehicle stands still; not for a
  vertical axis on the move, which calibrates only when the vehicle is known to be
  at rest (``stationary``, a turntable test) or the module reports the rotation
  stopped.
- An increment merged across a loss on the bus, or holding a saturated sample,
  never calibrates.
- A stopped wheel is a stopped car: its increments hold the axes across the axle
  (their unmodulated biases would otherwise act at every stop).
"""

from __future__ import annotations

from dataclasses import dataclass

from rotmod.mount import Mount
from rotmod.types import Increment


@dataclass(frozen=True)
class MountPolicy:
    """Closure and standstill rules for one mount."""

    closure: bool  #: revolution closure runs
    standstill_hold: bool  #: hold the cross-axis attitude on stopped increments
    calibrate_at_rest_only: bool  #: the vehicle's rotation about the axis is known only at rest
    stationary: bool = False  #: the vehicle never moves (a turntable test)

    @classmethod
    def for_mount(cls, mount: Mount, closure: bool = True, stationary: bool = False) -> MountPolicy:
        """The policy the mount implies; ``closure=False`` switches closure off."""
        return cls(closure=closure and mount.rotating, standstill_hold=mount.is_wheel,
                   calibrate_at_rest_only=mount.kind == "vertical", stationary=stationary)

    def may_calibrate(self, inc: Increment) -> bool:
        """True when ``inc`` may update the closure estimate."""
        if not self.closure or inc.saturated or inc.merged != 1:
            return False
        return not self.calibrate_at_rest_only or self.stationary or inc.stopped

    def holds(self, inc: Increment) -> bool:
        """True when the cross-axis attitude is held over ``inc`` (a stopped wheel)."""
        return self.standstill_hold and inc.stopped
