"""The end-to-end demo: the module ECU and the host together on one bus, scored against truth.

Holds :func:`run_demo`: a scenario (the field route with the IMU on the rear wheel by default)
simulated, its module traffic sent by the ECU on a python-can bus (the in-process ``virtual``
one by default, SocketCAN when asked) while the host decodes, checks, assembles, navigates
(GNSS for the first :data:`GNSS_S` seconds with the default aiding) and publishes its solution
on the same bus; then the same samples through the core alone (no CAN), which the CAN path
must equal. Writes ``out/host/`` (the host's outputs) and ``out/simulated/`` (the same traffic
as a log, with truth and GNSS).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from pathlib import Path

from dbc.bus import open_bus
from dbc.increment_codec import IncrementCodec
from evaluation.field_test import core_navigation
from evaluation.scoring import Reference
from host_stack.navigate import NavRecord
from host_stack.pipeline import HostRun, module_frame_ids, run_host
from host_stack.publish import NavPublisher
from host_stack.receive import from_bus
from host_stack.summary import error_row, report_lines
from module_fw import simulation
from module_fw.ecu import send_on_bus
from rotmod.sim.scenario import AxleScenario, Scenario, gnss_fixes
from rotmod.types import NavState
from rotmod.vocabulary import AIDING_MODES, UsageError

GNSS_S = 30.0  #: s of GNSS the demo's host gets (10 s at rest, 20 s of driving)


def core_records(sc: Scenario) -> list[NavRecord]:
    """The scenario's navigation through the core alone, as the host's records."""
    core = core_navigation(sc, IncrementCodec().angle_lsb)
    return [NavRecord(float(core.t[i]), NavState(core.t[i], core.lat[i], core.lon[i], core.alt[i],
                                                 core.velocity_n[i], core.c_nb[i]), "navigating", 1, i)
            for i in range(1, len(core.t))]


def run_demo(sc: Scenario, out: str | Path, interface: str = "virtual", channel: str = "rotmod",
             realtime: bool = False, aiding: str = "aided", say: Callable[[str], None] = print,
             progress: Callable[[str], None] | None = None) -> HostRun:
    """ECU and host on one bus over the scenario ``sc``; prints the summary through ``say``."""
    if isinstance(sc, AxleScenario):
        raise UsageError("the demo runs one module: a wheel, not the rear-axle")
    t_start = time.monotonic()
    if aiding != "none":
        sc = dataclasses.replace(sc, nav=dataclasses.replace(sc.nav, updates=AIDING_MODES[aiding],
                                                             gnss_until=GNSS_S))
    fixes = gnss_fixes(sc) if "gnss" in sc.nav.updates else []
    out = Path(out)
    count = [0]

    def tick(rec: NavRecord) -> None:
        count[0] += 1
        if progress and count[0] % 200 == 0:
            progress(f"demo: module time {rec.t:7.1f} s, {count[0]} navigation records")

    # the buses first: one that cannot open fails at once; both shut down whatever happens
    with open_bus(interface, channel) as host_bus, open_bus(interface, channel) as ecu_bus:
        if progress:
            progress(f"demo: {sc.name} on {interface}:{channel} "
                     f"({'real time' if realtime else 'as fast as the bus takes it'})")
        frames = list(simulation.ecu_frames(sc))
        # the same traffic as a log, with truth and GNSS
        simulation.write(sc, out / "simulated", frames=frames)
        ref = Reference.from_csv(out / "simulated" / "truth.csv")
        sender = threading.Thread(target=send_on_bus, args=(frames, ecu_bus, realtime), daemon=True)
        sender.start()
        try:
            frames_in = from_bus(host_bus, module_frame_ids(), timeout=0.2, idle_stop=2.0, wait_first=30.0)
            run = run_host(frames_in, sc.nav, out / "host", ref, NavPublisher(host_bus), on_record=tick,
                           fixes=fixes, keep_records=False)
        finally:
            sender.join()
    say(f"demo: {sc.name}, {len(frames)} frames sent by the module ECU, host on {interface}")
    for line in report_lines(run.report(ref)):
        say(line)
    if run.navigated:  # the same samples through the core alone: the CAN path must equal it
        say(error_row("core pipeline (no CAN)", ref.score(core_records(sc))))
    say(f"outputs in {out / 'host'} (nav.csv, track.gpx, report.json, nav.png); "
        f"took {time.monotonic() - t_start:.1f} s")
    return run
