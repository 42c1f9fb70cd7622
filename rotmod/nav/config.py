"""What the navigation must know: the mount, where it starts, how to level.

Holds :class:`NavConfig`, the one configuration of the navigation that the host,
the scenarios (``scenario.json``) and the evaluation protocols share; the mount's
closure and standstill rules follow from it (:class:`rotmod.nav.policy.MountPolicy`).
"""

from __future__ import annotations

from dataclasses import dataclass

from scipy.spatial.transform import Rotation

from rotmod.mount import Mount
from rotmod.nav.policy import MountPolicy


@dataclass(frozen=True)
class NavConfig:
    """What the navigation must know: the mount, where it starts, how to level."""

    mount: str = "wheel-right"  #: a :data:`rotmod.mount.MOUNT_AXES` kind
    lat: float = 0.0  #: rad
    lon: float = 0.0  #: rad
    alt: float = 0.0  #: m
    heading: float = 0.0  #: rad, given (a MEMS gyro cannot find north)
    align_s: float = 9.0  #: levelling period at rest from the first increment, s
    closure: bool = True  #: revolution closure (where the mount allows it)
    vertical: str = "hold"  #: the vertical channel: "hold" (a level road) or "free"
    stationary: bool = False  #: the vehicle never moves (a turntable test)

    def __post_init__(self) -> None:
        Mount(kind=self.mount)  # an unknown mount kind raises here

    @property
    def c_bm(self) -> Rotation:
        return Mount(kind=self.mount).c_bm

    @property
    def policy(self) -> MountPolicy:
        return MountPolicy.for_mount(Mount(kind=self.mount), self.closure, self.stationary)
