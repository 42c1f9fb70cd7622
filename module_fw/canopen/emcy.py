"""Emergency messages, the error register (0x1001) and the pre-defined error field (0x1003)."""

from __future__ import annotations

from enum import IntEnum

import canopen
from canopen.sdo.exceptions import SdoAbortedError

from dbc.cia301 import SdoAbort

HISTORY_DEPTH = 8  #: entries of 0x1003
GENERIC_AND_MANUFACTURER = 0x81  #: error register bits: generic error (0) and manufacturer-specific (7)


class EmcyCode(IntEnum):
    """The module's emergency error codes (CiA 301 classes; 0xFFxx manufacturer-specific)."""

    SATURATION = 0xFF01  #: a sample beyond the IMU's range
    STALL = 0xFF02  #: no index pulse within the stall timeout while rotating
    SENSOR = 0x5000  #: device hardware: a corrupt sample
    PARAMETER = 0x6320  #: software: a rejected configuration


class ErrorHistory:
    """Raised emergencies, newest first in 0x1003, and the error register they set."""

    def __init__(self, node: canopen.LocalNode) -> None:
        self.node = node
        self.codes: list[int] = []

    @property
    def register(self) -> int:
        return GENERIC_AND_MANUFACTURER if self.codes else 0

    def raise_error(self, code: int) -> None:
        """Record ``code`` and send the EMCY frame."""
        self.codes.append(int(code))
        self.node.emcy.send(int(code), self.register)

    def read(self, subindex: int) -> int:
        """0x1003: sub 0 the number of entries, sub n the n-th newest code (0 beyond)."""
        if subindex == 0:
            return len(self.codes[-HISTORY_DEPTH:])
        return self.codes[-subindex] if subindex <= len(self.codes) else 0

    def write(self, value: int) -> None:
        """0x1003 sub 0: only 0 may be written, and it clears the history."""
        if value != 0:
            raise SdoAbortedError(SdoAbort.OUT_OF_RANGE)
        self.codes.clear()
