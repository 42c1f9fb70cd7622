"""The names every command and configuration shares, kept free of heavy imports.

Holds :data:`MOUNTS` (the one vocabulary of mount names: what each is, the mount geometry it
means and whether the module has an index sensor), :data:`AIDING_MODES` (the aiding filter's
named sets of updates) and :func:`best_aiding` (the default: every update the inputs allow),
:data:`IMU_PRESETS` and :data:`REORIENTATION_SEQUENCES` (the names of
:data:`rotmod.sim.imu_errors.PRESETS` and :data:`rotmod.reorientation.SEQUENCES`, which a test
holds equal), :data:`LOG_FORMATS` (the CAN logs read and written) and :class:`UsageError`. The
command line builds its choices from here, so that ``rotmod --help`` needs neither numpy nor scipy.
"""

from __future__ import annotations

from typing import NamedTuple


class UsageError(ValueError):
    """An option, or a combination of them, that a command cannot use (its exit status is 2)."""


class MountName(NamedTuple):
    """What a mount name means: its geometry (:data:`rotmod.mount.MOUNT_AXES`) and its sensors."""

    kind: str  #: the geometry's kind
    index_sensor: bool  #: revolutions end at an index sensor (False: the module's own gyro)
    help: str


MOUNTS: dict[str, MountName] = {
    "none": MountName("none", True, "no rotation (the static test's reference)"),
    "chassis": MountName("chassis", True, "fixed to the chassis, no rotation"),
    "vertical": MountName("vertical", True, "a platform turning about the vertical axis"),
    "longitudinal": MountName("longitudinal", True, "a platform turning about the longitudinal axis"),
    "horizontal": MountName("longitudinal", True, "the static turntable's horizontal axis (longitudinal)"),
    "reoriented": MountName("longitudinal", True,
                            "the longitudinal platform with the two-position mechanism and auxiliary IMU"),
    "wheel": MountName("wheel-right", True, "the right (non-steering) wheel, with an index sensor"),
    "wheel-right": MountName("wheel-right", True, "the right wheel, with an index sensor"),
    "wheel-left": MountName("wheel-left", True, "the left wheel, with an index sensor"),
    "wheel-encoderless": MountName("wheel-right", False, "the right wheel, no index sensor"),
    "wheel-left-encoderless": MountName("wheel-left", False, "the left wheel, no index sensor"),
    "rear-axle": MountName("wheel-right", True, "both rear wheels, a module each (node 34 left, 33 right)"),
}
STATIC_MOUNTS = ("none", "vertical", "horizontal")  #: the static turntable test's mounts
FIELD_MOUNTS = ("chassis", "vertical", "longitudinal", "wheel", "wheel-encoderless", "reoriented")
#: the field drives: the source paper's ~2 km loop, a 0.5 Hz weave on a straight road at 30 km/h, and
#: a drive the length and shape of a WID trial's (190 m at 4 m/s)
FIELD_ROUTES = ("field", "weave", "wid")
#: the simulated roads (:mod:`rotmod.sim.road`): ``ideal`` rolls without slip on a level surface;
#: ``smooth`` and ``rough`` add every term, on ISO 8608 class A and class C roads
ROADS = ("ideal", "smooth", "rough")
#: the road model's terms, each switched off alone (``--road-without``)
ROAD_TERMS = ("longitudinal_slip", "lateral_slip", "rolling_radius", "roughness", "imbalance",
              "g_sensitivity", "temperature")
#: rev/s, what a motor-turned platform's rate setpoint may be: the EDS's limits of object 0x2000
#: (``tests/test_vocabulary.py`` holds them equal)
PLATFORM_RATE_RANGE = (0.5, 5.0)
#: sectors a revolution may be cut into (:mod:`rotmod.revolution.sectors`): the EDS's limit of object
#: 0x2009, the frames' 4-bit sector number
MAX_SECTORS = 16

#: named sets of the aiding filter's updates: ``none`` the paper's SINS (no filter); ``unaided``
#: the module's own data only (bias estimation, zero-velocity and zero-rate updates at stops);
#: ``constrained`` with the non-holonomic constraint and odometry (no GNSS); ``aided`` with GNSS too
AIDING_MODES: dict[str, tuple[str, ...]] = {
    "none": (), "unaided": ("zupt",), "constrained": ("zupt", "nhc", "odometry"),
    "aided": ("zupt", "nhc", "odometry", "gnss")}

#: the CAN log formats read and written (python-can's: candump, Vector ASC and BLF, ASAM MDF4, PEAK
#: TRC, python-can's CSV), by suffix
LOG_FORMATS = ("log", "asc", "blf", "mf4", "trc", "csv")
IMU_PRESETS = ("mti1", "lsm9ds1", "lsm9ds1-2000dps", "xsens-dot", "tactical")
REORIENTATION_SEQUENCES = ("two", "four")


def mount_help(names: tuple[str, ...] | None = None) -> str:
    """One line listing mount names (all of :data:`MOUNTS` by default)."""
    return "; ".join(f"{n}: {MOUNTS[n].help}" for n in (names or tuple(MOUNTS)))


def best_aiding(has_gnss: bool) -> tuple[str, ...]:
    """The updates a host uses by default: every one from the module's own data (stops, the
    non-holonomic constraint, odometry), and GNSS when fixes are given; the mount's policy
    (:class:`rotmod.nav.policy.MountPolicy`) drops those it cannot take."""
    return AIDING_MODES["aided"] if has_gnss else AIDING_MODES["constrained"]
