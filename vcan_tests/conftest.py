"""What every SocketCAN test needs: vcan0 open (or a clear failure, or a skip asked for) and
can-utils; ``tests/`` importable, for the cases written once for both buses."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import can
import pytest

CHANNEL = "vcan0"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def _vcan_ready() -> str | None:
    """None when vcan0 can be opened, else why not."""
    try:
        bus = can.Bus(interface="socketcan", channel=CHANNEL)
    except Exception as e:
        return f"{type(e).__name__}: {e}"
    bus.shutdown()
    return None


@pytest.fixture(scope="session", autouse=True)
def vcan():
    why = _vcan_ready()
    if why is not None:
        if os.environ.get("ROTMOD_SKIP_VCAN") == "1":
            pytest.skip(f"no SocketCAN {CHANNEL} ({why}); ROTMOD_SKIP_VCAN=1 asks to skip")
        pytest.fail(f"no SocketCAN {CHANNEL} ({why}): run through vcan_tests/guest.py (make test does), "
                    f"or set ROTMOD_SKIP_VCAN=1 to skip these tests", pytrace=False)
    for tool in ("candump", "cansend", "canplayer", "cangen"):
        assert shutil.which(tool), f"{tool} missing: apt-get install can-utils"
