"""Emergency messages, their inhibit time (0x1015), the error register (0x1001) and the pre-defined
error field (0x1003)."""

from __future__ import annotations

import time
from enum import IntEnum

import canopen
from canopen.sdo.exceptions import SdoAbortedError

from dbc.cia301 import SdoAbort

INHIBIT_TIME = 0x1015  #: the inhibit time of the EMCY, 100 us

HISTORY_DEPTH = 8  #: entries of 0x1003
GENERIC, MANUFACTURER = 0x01, 0x80  #: error register bits 0 and 7 (CiA 301)
ERROR_RESET = 0x0000  #: the EMCY code of "error reset or no error"
INHIBIT_UNIT_S = 100e-6  #: 0x1015 counts in 100 us
#: s: a condition (saturated or corrupt samples) is over once this long passes without a new one
CLEAR_AFTER_S = 1.0


class EmcyCode(IntEnum):
    """The module's emergency error codes (CiA 301 classes; 0xFFxx manufacturer-specific)."""

    SATURATION = 0xFF01  #: a sample beyond the IMU's range
    STALL = 0xFF02  #: no index pulse within the stall timeout while rotating
    SENSOR = 0x5000  #: device hardware: a corrupt sample
    PARAMETER = 0x6320  #: software: a rejected configuration


#: the codes that are conditions (active until they clear, then an error reset); the others are
#: events: sent and recorded, never active
CONDITIONS = (EmcyCode.SATURATION, EmcyCode.STALL, EmcyCode.SENSOR)


class ErrorHistory:
    """Emergencies as CiA 301 has them: the EMCY frame when an error occurs and an error-reset
    EMCY (code 0) when a condition clears, no two frames within the inhibit time (0x1015: later
    ones wait for it, in order), 0x1001 following the active conditions, 0x1003 the codes
    raised, newest first."""

    def __init__(self, node: canopen.LocalNode) -> None:
        self.node = node
        self.codes: list[int] = []
        self.active: set[int] = set()
        self._queue: list[tuple[int, int]] = []  #: (code, register) waiting for the inhibit time
        self._last_sent = -float("inf")  #: monotonic s

    @property
    def register(self) -> int:
        """0x1001: generic error while any condition is active, manufacturer-specific for 0xFFxx."""
        if not self.active:
            return 0
        return GENERIC | (MANUFACTURER if any(c >= 0xFF00 for c in self.active) else 0)

    def raise_error(self, code: int) -> None:
        """``code`` occurred: recorded in 0x1003, active if a condition, its EMCY frame sent (or
        queued behind the inhibit time). A condition already active is not raised again."""
        code = int(code)
        if code in self.active:
            return
        if code in CONDITIONS:
            self.active.add(code)
        self.codes.append(code)
        if len(self._queue) < HISTORY_DEPTH:  # a flood waits no longer than the history holds
            self._queue.append((code, self.register))
        self.flush()

    def clear_error(self, code: int) -> None:
        """The condition ``code`` is over: 0x1001 follows, and the error-reset EMCY goes out."""
        if int(code) in self.active:
            self.active.discard(int(code))
            self._queue.append((ERROR_RESET, self.register))
            self.flush()

    def flush(self) -> None:
        """Send what the inhibit time allows now (the frames waiting, in order)."""
        now = time.monotonic()
        inhibit = float(self.node.sdo[INHIBIT_TIME].raw) * INHIBIT_UNIT_S if self._queue else 0.0
        while self._queue and now - self._last_sent >= inhibit:
            code, register = self._queue.pop(0)
            self.node.emcy.send(code, register)
            self._last_sent = now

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
