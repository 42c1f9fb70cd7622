"""Several modules' clocks on one timeline, from when their increments arrive.

Holds :class:`ClockAlignment`. Each module counts time from its own boot; the host stamps
every frame it receives on one clock. An increment ending at module time ``t1`` is complete
when its last frame arrives, at ``rx = t1 + offset + latency`` with a latency that is never
negative and often close to nothing, so the smallest ``rx - t1`` seen is each module's offset
(the one-way estimate of NTP's filters). A module's time plus its :meth:`~ClockAlignment.shift`
is the reference module's time (no shift until the reference is heard). The increments
themselves are never changed: each module is navigated on its own clock, and only what
relates two of them (the axle's measurement, the GNSS fixes, the records) is moved.

Units: s.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class ClockAlignment:
    """The offsets learnt so far, per module (node-id)."""

    reference: int  #: the module whose clock is the timeline
    offsets: dict[int, float] = field(default_factory=dict)  #: s: the smallest receive time minus t1

    def observe(self, node: int, t1: float, rx: float) -> None:
        """An increment of module ``node`` ending at its time ``t1``, complete at receive time ``rx``."""
        seen = self.offsets.get(node)
        if seen is None or rx - t1 < seen:
            self.offsets[node] = rx - t1

    def shift(self, node: int) -> float:
        """s added to module ``node``'s times to put them on the reference's timeline."""
        if node not in self.offsets or self.reference not in self.offsets:
            return 0.0
        return self.offsets[node] - self.offsets[self.reference]
