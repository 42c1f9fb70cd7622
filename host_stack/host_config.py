"""What the host is told before it navigates: one configuration from a scenario file and options.

Holds :func:`host_config`: the :class:`rotmod.nav.config.NavConfig` of a run from, in order,
``scenario.json`` (given, or found beside the log), or the start given by hand (mount name from
:data:`rotmod.vocabulary.MOUNTS`, position and heading in degrees); then the options that
override it. Two modules of one axle (a scenario file's ``axle``, or ``axle`` given) are navigated
together (:class:`host_stack.axle_host.AxleModules`), each its own configuration with the same
overrides, unless ``node`` names one. The aiding defaults to the best the inputs allow
(:func:`rotmod.vocabulary.best_aiding`): the paper's plain SINS only on request.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

from host_stack.axle_host import AxleModules
from host_stack.gnss_input import read_fixes
from rotmod.nav.axle import SIDES, AxleSettings
from rotmod.nav.config import NavConfig
from rotmod.sim.scenario import AXLE_MOUNT, AXLE_NODES, read_axle, read_nav_config
from rotmod.types import PositionFix
from rotmod.vocabulary import AIDING_MODES, MOUNTS, UsageError, best_aiding

#: rad: the heading's uncertainty at least, when it is to be found from the GNSS course (the given
#: one then a placeholder)
COURSE_HEADING_SIGMA = math.radians(10.0)


def host_config(log: Path | None = None, scenario_file: str | Path | None = None, mount: str | None = None,
                lat_deg: float | None = None, lon_deg: float | None = None, alt_m: float | None = None,
                heading_deg: float | None = None, aiding: str | None = None, has_gnss: bool = False,
                gnss_until: float | None = None, wheel_radius: float | None = None,
                heading_from_gnss: bool = False, imu: str | None = None, node: int | None = None,
                axle: tuple[int, int] | None = None, track: float | None = None
                ) -> tuple[NavConfig, Path | None, AxleModules | None]:
    """The navigation's configuration, the scenario's truth file (None without one) and the axle's
    modules (None: one module is navigated).

    The start (``lat_deg``, ``lon_deg``, ``alt_m``, ``heading_deg``), where given, overrides a
    scenario file's (a recorded drive's holds none). ``aiding`` names a :data:`AIDING_MODES` set;
    without it a scenario file's own updates apply, or else every update the mount can take,
    GNSS among them when ``has_gnss``. ``imu`` names the filter's preset. ``axle`` the node-ids of
    an axle's modules (left, right; the ``rear-axle`` mount's by default), ``track`` its track (m).
    """
    beside = log.parent / "scenario.json" if log is not None else None
    found = scenario_file or (beside if beside is not None and beside.exists() else None)
    axle_file = None
    if found:
        cfg, truth = read_nav_config(found)
        axle_file = read_axle(found)
    elif lat_deg is None or lon_deg is None:
        where = f"no scenario.json beside {log}: " if log is not None else ""
        raise UsageError(f"{where}give --scenario-file, or --mount, --lat, --lon (and --alt, --heading)")
    else:
        name = MOUNTS[mount or "wheel"]
        cfg, truth = NavConfig(mount=name.kind, index_sensor=name.index_sensor, closure=name.index_sensor,
                               lat=math.radians(lat_deg), lon=math.radians(lon_deg)), None
    start = (("lat", lat_deg), ("lon", lon_deg), ("heading", heading_deg))
    changes: dict = {k: math.radians(v) for k, v in start if v is not None}
    changes.update({k: v for k, v in (("alt", alt_m), ("imu", imu)) if v is not None})
    if aiding is not None:
        changes["updates"] = AIDING_MODES[aiding]
    elif not cfg.updates:
        changes["updates"] = best_aiding(has_gnss)
    if gnss_until is not None:
        changes["gnss_until"] = gnss_until
    if wheel_radius is not None:
        changes["wheel_radius"] = wheel_radius
    if heading_from_gnss:
        if not has_gnss:
            raise UsageError("--heading-from-gnss needs --gnss")
        changes["heading_from_gnss"] = True
        changes["heading_sigma"] = max(cfg.heading_sigma, COURSE_HEADING_SIGMA)
    cfg = dataclasses.replace(cfg, **changes)
    if node is not None or (axle is None and axle_file is None and mount != AXLE_MOUNT):
        return cfg, truth, None
    nodes, cfgs, file_track = axle_file or ({}, {}, AxleSettings().track)
    if axle is not None:
        nodes = dict(zip(SIDES, axle, strict=True))
    # without a scenario file's own: the one configuration, the left module its mirror image
    own = {"left": dataclasses.replace(cfg, mount=cfg.mount.replace("right", "left")), "right": cfg}
    own.update({k: dataclasses.replace(c, **changes) for k, c in cfgs.items()})
    modules = AxleModules(nodes or dict(zip(SIDES, AXLE_NODES, strict=True)), own,
                          AxleSettings(track=track if track is not None else file_track))
    return cfg, truth, modules


def host_inputs(gnss: str | None, gnss_time_offset: float, say: Callable[[str], None], **options
                ) -> tuple[NavConfig, Path | None, list[PositionFix], AxleModules | None]:
    """:func:`host_config` with ``options`` and the GNSS fixes of the file ``gnss`` (none without one);
    says through ``say`` what aiding it uses, how many fixes it read and which modules it fuses."""
    cfg, truth, axle = host_config(has_gnss=bool(gnss), **options)
    fixes: list[PositionFix] = []
    if gnss:
        fixes, counts = read_fixes(gnss, gnss_time_offset)
        say(f"gnss: {counts['fixes']} fixes from {gnss} ({counts['invalid']} without a position, "
            f"{counts['unreadable']} unreadable lines); used up to module time {cfg.gnss_until:g} s")
    say(f"aiding: {', '.join(cfg.updates) or 'none (the paper SINS)'}")
    if axle is not None:
        say(f"axle: modules {axle.nodes['left']} (left) and {axle.nodes['right']} (right), "
            f"track {axle.settings.track:g} m")
    return cfg, truth, fixes, axle
