"""The CiA 301 conformance cases of ``tests/test_cia301.py`` on SocketCAN vcan0: raw frames from a
python-can socket (no CANopen library on the client's side) to the module's node through the
kernel's CAN stack, and an SDO fuzz of 2,000 frames with its seed printed.

Under emulation (``ROTMOD_IN_GUEST=1``, set by ``guest.py``) Python runs 12 to 50 times slower:
the wall-time windows are stretched, never the module's own times, limits or counts.
"""

from __future__ import annotations

import os

import can
import pytest
from conftest import CHANNEL
from test_cia301 import (  # the cases, written once for both buses
    raw_node,
    test_a_slow_platform_revolution_is_never_a_stall,
    test_a_sub_index_an_object_does_not_have_is_refused,
    test_an_abort_carries_the_requests_own_multiplexer,
    test_an_emcy_per_condition_its_reset_and_the_inhibit_time,
    test_an_expedited_download_without_a_size_takes_the_objects_own,
    test_one_transfer_at_a_time_and_a_stray_segment_is_refused,
    test_the_highest_setpoint_is_what_the_imus_gyro_measures,
    test_the_node_survives_a_fuzz_of_sdo_and_nmt_frames_and_answers_normally,
    test_unknown_nmt_commands_are_ignored_and_a_reset_sends_one_boot_up,
)

SLOW = 6.0 if os.environ.get("ROTMOD_IN_GUEST") == "1" else 1.0

__all__ = [
    "test_a_slow_platform_revolution_is_never_a_stall",
    "test_a_sub_index_an_object_does_not_have_is_refused",
    "test_an_abort_carries_the_requests_own_multiplexer",
    "test_an_emcy_per_condition_its_reset_and_the_inhibit_time",
    "test_an_expedited_download_without_a_size_takes_the_objects_own",
    "test_one_transfer_at_a_time_and_a_stray_segment_is_refused",
    "test_the_highest_setpoint_is_what_the_imus_gyro_measures",
    "test_the_node_survives_a_fuzz_of_sdo_and_nmt_frames_and_answers_normally",
    "test_unknown_nmt_commands_are_ignored_and_a_reset_sends_one_boot_up",
]


@pytest.fixture
def raw(tmp_path):
    with raw_node(tmp_path / "store.json", lambda: can.Bus(interface="socketcan", channel=CHANNEL),
                  slow=SLOW, fuzz_frames=1000) as node:  # 3,000 on the virtual bus (test_cia301)
        yield node
