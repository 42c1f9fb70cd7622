"""The bus the network's frames travel on: a python-can bus opened with an error that says what to do.

Holds :func:`open_bus`, which every command that opens a bus uses (the module, the host, the
master, the demo): ``can.Bus`` with python-can's names (``--interface socketcan --channel vcan0``),
and where the kernel has no SocketCAN, an error that says where to get one.
"""

from __future__ import annotations

import errno

import can

NO_SOCKETCAN = ("this kernel has no SocketCAN: run the command in a guest that has, "
                "python vcan_tests/guest.py -- COMMAND, or use --interface virtual")


def open_bus(interface: str, channel: str, **options: object) -> can.BusABC:
    """``can.Bus(interface=..., channel=..., **options)``; ``OSError`` naming the remedy where the
    kernel has no CAN address family."""
    try:
        return can.Bus(interface=interface, channel=channel, **options)
    except OSError as e:
        if e.errno == errno.EAFNOSUPPORT and interface == "socketcan":
            raise OSError(e.errno, f"{e.strerror}; {NO_SOCKETCAN}") from None
        raise
