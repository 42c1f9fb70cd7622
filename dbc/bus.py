"""The bus the network's frames travel on: a python-can bus opened with an error that says what to do.

Holds :func:`open_bus`, which every command that opens a bus uses (the module, the host, the
master, the demo): ``can.Bus`` with python-can's names (``--interface socketcan --channel vcan0``),
and where the kernel has no SocketCAN, an error that says where to get one; and :func:`bus_load`,
the share of the bus some traffic takes.
"""

from __future__ import annotations

import errno

import can

BITRATE = 500_000  #: bit/s, the DBC's ``Baudrate``


def frame_bits(dlc: int) -> int:
    """Bits of a classic frame with an 11-bit identifier and ``dlc`` data bytes: 47 of frame and 8 a
    byte, plus the worst case of bit stuffing (one bit after every four of the 34 + 8 per byte it
    applies to, after the first): 135 for eight bytes."""
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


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


def bus_load(frames: list[can.Message], t0: float, t1: float, bitrate: int = BITRATE) -> float:
    """The share of a ``bitrate`` bus the ``frames`` stamped in ``[t0, t1)`` (s) take, each at its
    worst-case stuffed length (:func:`frame_bits`)."""
    bits = sum(frame_bits(m.dlc) for m in frames if t0 <= m.timestamp < t1)
    return bits / (t1 - t0) / bitrate
