"""One motor model: the module live on a platform sends the batch simulation's traffic bit for bit
while its setpoint is unchanged, and follows a new setpoint from the moment it comes."""

import can
import numpy as np
import pytest

import dbc
from host_stack.front_end import MODULE_FRAMES
from module_fw import simulation
from module_fw.canopen.device import ModuleDevice
from module_fw.ecu import EcuConfig
from module_fw.sources import Pulse, Sample, platform_source
from rotmod.sim import scenario

MODULE_IDS = {m.frame_id for m in dbc.database().messages if m.name in MODULE_FRAMES}


def _live_frames(sc, tmp_path, channel):
    """The module frames a live device on the scenario's platform sends, run as fast as it can."""
    spy = can.Bus(interface="virtual", channel=channel)
    bus = can.Bus(interface="virtual", channel=channel)
    dev = ModuleDevice(bus, tmp_path / "p.json", source=platform_source(sc), base=EcuConfig.for_scenario(sc),
                       realtime=False, self_start=True)
    dev.set_scenario_defaults(sc)
    try:
        dev.start()
        dev.wait()
    finally:
        dev.stop()
        bus.shutdown()
    out = []
    while (m := spy.recv(0.2)) is not None:
        if m.arbitration_id in MODULE_IDS:
            out.append((m.arbitration_id, bytes(m.data)))
    spy.shutdown()
    return out, dev.source.live


@pytest.mark.parametrize("mount", ["vertical", "horizontal"])
def test_an_unchanged_setpoint_sends_the_simulations_traffic_bit_for_bit(tmp_path, mount):
    sc = scenario.build("static", mount, seed=0, duration=30.0)
    batch = [(m.arbitration_id, bytes(m.data)) for m in simulation.ecu_frames(sc)
             if m.arbitration_id in MODULE_IDS]
    live, went_live = _live_frames(sc, tmp_path, f"live-{mount}")
    assert not went_live and len(batch) > 500
    assert live == batch


def test_a_new_setpoint_goes_on_from_the_motor_where_it_was():
    """The source serves the scenario's samples, then a setpoint doubles the rate: the samples run on
    without a gap, and the axis gyro reads the new rate once the motor has slewed to it."""
    sc = scenario.build("static", "vertical", seed=0, duration=30.0)
    src = platform_source(sc)
    first = [e for e in src.advance(12.0) if isinstance(e, Sample)]
    assert src.set_rate(12.0, sc.rotation_hz) and not src.live  # the same setpoint changes nothing
    src.set_rate(12.0, 2.0 * sc.rotation_hz)
    after = [e for e in src.advance(16.0) if isinstance(e, Sample)]
    assert src.live and np.isclose(after[0].t0, first[-1].t1)
    rate = np.array([e.dtheta[2] / (e.t1 - e.t0) for e in after[-100:]])
    assert np.isclose(np.median(rate), 2 * np.pi * 2.0 * sc.rotation_hz, rtol=1e-3)


def test_a_pulse_served_ahead_of_its_sample_is_not_served_again_when_the_platform_goes_live():
    """A pulse is available at its instant, its sample only at the sample's end: a setpoint that comes
    between the two must not make the live platform send that pulse a second time (two cuts inside one
    sample, which no increment can be made from)."""
    sc = scenario.build("static", "vertical", seed=0, duration=30.0)
    p = float(sc.pulses.t[np.searchsorted(sc.pulses.t, 10.0)])
    k = int(np.searchsorted(sc.samples.t, p, side="right"))  # the sample [t[k-1], t[k]] holds the pulse
    between = 0.5 * (p + sc.samples.t[k])
    src = platform_source(sc)
    served = [e for e in src.advance(between) if isinstance(e, Pulse)]
    assert served[-1].t == p
    src.set_rate(between, 2.0 * sc.rotation_hz)
    later = [e.t for e in src.advance(20.0) if isinstance(e, Pulse)]
    assert len(later) >= 5 and later[0] > p and np.all(np.diff(later) > 0)


def test_a_pulse_on_a_chunks_edge_is_sent_once():
    """The bench platform at 4 rev/s advanced in 20 ms steps: its crossings fall on chunk edges
    (every 0.25 s), which each search found a few ulp apart: every pulse comes, once (every other
    one was lost, and the module saw a stall each time)."""
    from module_fw.canopen.device import default_source

    src, t, pulses = default_source(4.0), 0.0, []
    for _ in range(500):
        t += 0.02
        pulses += [e.t for e in src.advance(t) if isinstance(e, Pulse)]
    steady = np.array([p for p in pulses if p > 2.0])
    assert len(steady) == 32 and np.allclose(np.diff(steady), 0.25, atol=1e-6)
