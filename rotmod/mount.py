"""Where the rotating IMU sits on the vehicle: the mount geometry.

Holds :data:`MOUNT_AXES` (the rotation axis and the mount frame's x axis in the
body frame, per mount kind), :class:`Mount` and the constructors
:func:`platform_mount`, :func:`fixed_mount` and :func:`wheel_mount`. The host needs
the mount frame as much as the simulator does, so it lives here, not in
:mod:`rotmod.sim`.

Frames: the mount frame m is fixed to the vehicle, its z axis is the rotation axis
and its x axis points where the rotating part is at angle zero; the rotating frame r
is ``C_mr = Rz(phi)``; the sensor frame s is the rotating frame turned by a small
misalignment ``C_rs``. The sensor is at ``p_axis + C_bm C_mr r_lever`` in the body
frame. Angles in rad, lengths in m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from rotmod.frames import mount_frame

MOUNT_AXES = {
    # name: (rotation axis in body FRD, x axis of the mount frame in body)
    "none": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
    "chassis": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
    "vertical": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
    "longitudinal": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "lateral": ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),
    "wheel-right": ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),
    "wheel-left": ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0)),
}
FIXED_KINDS = ("none", "chassis")  #: mounts that do not rotate


@dataclass(frozen=True)
class Mount:
    """Geometry of the rotating IMU on the vehicle.

    ``kind`` is one of :data:`MOUNT_AXES` (unknown kinds raise ``ValueError``);
    ``axis_position_b`` (m) is the point of the
    rotation axis (platform centre or wheel hub) relative to the reference point;
    ``lever_r`` (m) the IMU offset from the axis in the rotating frame;
    ``misalignment`` (rad, rotation vector) the sensor frame relative to the rotating
    frame; ``index_angle`` (rad) the angle at which the index pulse fires.
    """

    kind: str = "vertical"
    axis_position_b: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lever_r: tuple[float, float, float] = (0.0, 0.0, 0.0)
    misalignment: tuple[float, float, float] = (0.0, 0.0, 0.0)
    index_angle: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in MOUNT_AXES:
            raise ValueError(f"unknown mount {self.kind!r}; choose one of {sorted(MOUNT_AXES)}")

    @property
    def c_bm(self) -> Rotation:
        """``C_bm``: mount frame to body frame."""
        axis, x = MOUNT_AXES[self.kind]
        return mount_frame(axis, x)

    @property
    def c_rs(self) -> Rotation:
        """``C_rs``: sensor frame to rotating frame (the misalignment)."""
        return Rotation.from_rotvec(np.asarray(self.misalignment, dtype=float))

    @property
    def is_wheel(self) -> bool:
        return self.kind.startswith("wheel")

    @property
    def rolling_sign(self) -> float:
        """Forward distance per rad of modulation turn per m of radius: -1 right wheel, +1 left."""
        return -1.0 if self.kind == "wheel-right" else 1.0

    @property
    def rotating(self) -> bool:
        """False for an IMU fixed to the body (``none``, ``chassis``)."""
        return self.kind not in FIXED_KINDS


def platform_mount(axis: str = "vertical", **kw: object) -> Mount:
    """A powered turntable with its axis ``vertical``, ``longitudinal`` or ``lateral``."""
    if axis not in ("vertical", "longitudinal", "lateral"):
        raise ValueError(f"platform axis must be vertical, longitudinal or lateral, not {axis!r}")
    return Mount(kind=axis, **kw)  # type: ignore[arg-type]


def fixed_mount() -> Mount:
    """An IMU fixed to the body (no rotation), sensor axes = body axes."""
    return Mount(kind="none")


def wheel_mount(side: str = "right", track: float = 1.5, **kw: object) -> Mount:
    """A rear (non-steering) wheel hub, sensor z along the axle pointing outwards.

    The right wheel spins negatively about its outward sensor z when driving forward,
    the left one positively (mirror mounting, as the WID IMU1/2 vs IMU3/4).
    """
    if side not in ("right", "left"):
        raise ValueError(f"wheel side must be right or left, not {side!r}")
    y = track / 2 if side == "right" else -track / 2
    return Mount(kind=f"wheel-{side}", axis_position_b=(0.0, y, 0.0), **kw)  # type: ignore[arg-type]
