"""The increment codec and the candump format: both directions, one place."""

import can
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import dbc
from dbc import candump
from dbc.increment_codec import TOTAL_FRAMES, IncrementCodec, signed_difference
from rotmod.types import Increment


def _raw(codec, inc, rot, vel):
    db = dbc.database()
    out = {}
    for name, values, scaled in codec.encode(inc, rot, vel):
        msg = db.get_message_by_name(name)
        data = msg.encode({"CRC": 0, "Counter": 0, **values}, scaling=scaled)
        out[name] = msg.decode(data, scaling=False, decode_choices=False)
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-7.0, 7.0), min_size=6, max_size=6), st.integers(0, 600),
       st.floats(0.01, 3.0), st.floats(-6.3, 6.3))
def test_totals_difference_back_to_the_increment(vals, seq, duration, turn):
    codec = IncrementCodec()
    base = np.array([1e3, -2e3, 5e3, 40.0, -7.0, 3.0])  # totals far from zero, wrapped on the wire
    d = np.array(vals)
    a = Increment(seq=seq, t0=0.0, t1=100.0, turn=0.0, angle1=10.0, dtheta_m=np.zeros(3), dv_m=np.zeros(3),
                  sum_dtheta_s=np.zeros(3), sum_dv_s=np.zeros(3))
    b = Increment(seq=seq + 1, t0=100.0, t1=100.0 + duration, turn=turn, angle1=10.0 + turn, dtheta_m=d[:3],
                  dv_m=d[3:], sum_dtheta_s=np.array([0.01, -0.02, 0.0]), sum_dv_s=np.array([0.5, -0.25, 0.0]),
                  full=True, end_pulse=True)
    ta = codec.read(_raw(codec, a, base[:3], base[3:]))
    tb = codec.read(_raw(codec, b, base[:3] + d[:3], base[3:] + d[3:]))
    dth, dv, dturn, dur, n = codec.difference(tb, ta)
    assert n == 1 and abs(dur - duration) <= 1e-6
    assert np.abs(dth - d[:3]).max() <= 1e-8 and np.abs(dv - d[3:]).max() <= 1e-7
    assert abs(dturn - turn) <= codec.angle_lsb
    assert tb.flags["Full"] == 1 and np.allclose(tb.sums, [0.01, -0.02, 0.5, -0.25], atol=1e-4)


def test_signed_difference_wraps_both_ways():
    assert signed_difference(5 - 250, 256) == 11 and signed_difference(250 - 5, 256) == -11
    assert signed_difference(128, 256) == -128


def test_every_total_frame_is_in_the_dbc():
    names = {m.name for m in dbc.database().messages}
    assert set(TOTAL_FRAMES) <= names


@given(st.integers(0, 0x7FF), st.binary(max_size=8), st.booleans())
def test_candump_lines_round_trip(ident, data, remote):
    m = can.Message(arbitration_id=ident, data=b"" if remote else data, timestamp=12.5, is_extended_id=False,
                    is_remote_frame=remote)
    back = candump.parse_line(candump.format_line(m, "vcan0").strip())
    assert (back.arbitration_id, back.is_remote_frame, bytes(back.data), back.timestamp) == \
        (ident, remote, b"" if remote else data, 12.5)
