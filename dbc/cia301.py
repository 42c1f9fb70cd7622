"""CiA 301 codes both ends of the CANopen link name: SDO aborts, NMT commands and states.

Holds :class:`SdoAbort` (the abort codes the module uses, with what each means),
:class:`NmtCommand` and :class:`NmtState` (the NMT services and the states as the
heartbeat reports them), :class:`Signature` (the "save"/"load" words written to
0x1010/0x1011) and :class:`Lss` (CiA 305's layer setting services). No literal code appears
in the device or the master: they name these.
"""

from __future__ import annotations

from enum import IntEnum


class SdoAbort(IntEnum):
    """SDO abort codes (CiA 301, 7.2.4.3.17) and their meaning for a user."""

    INVALID_COMMAND = 0x05040001
    WRITE_ONLY = 0x06010001
    READ_ONLY = 0x06010002
    NO_OBJECT = 0x06020000
    WRONG_LENGTH = 0x06070010
    INCOMPATIBLE = 0x06040043
    NO_SUBINDEX = 0x06090011
    OUT_OF_RANGE = 0x06090030
    TOO_HIGH = 0x06090031
    TOO_LOW = 0x06090032
    WRONG_SIGNATURE = 0x08000020
    NOT_IN_THIS_STATE = 0x08000022

    @property
    def meaning(self) -> str:
        return _MEANING[self]


_MEANING = {
    SdoAbort.INVALID_COMMAND: "command not valid now (no such transfer in progress)",
    SdoAbort.WRITE_ONLY: "write-only",
    SdoAbort.READ_ONLY: "read-only",
    SdoAbort.NO_OBJECT: "no such object",
    SdoAbort.WRONG_LENGTH: "wrong length",
    SdoAbort.INCOMPATIBLE: "incompatible with another parameter",
    SdoAbort.NO_SUBINDEX: "no such sub-index",
    SdoAbort.OUT_OF_RANGE: "value out of range",
    SdoAbort.TOO_HIGH: "value too high",
    SdoAbort.TOO_LOW: "value too low",
    SdoAbort.WRONG_SIGNATURE: "wrong signature",
    SdoAbort.NOT_IN_THIS_STATE: "not allowed in the module's present state",
}


class NmtCommand(IntEnum):
    """NMT command specifiers (first byte of the NMT frame, identifier 0)."""

    START = 0x01
    STOP = 0x02
    ENTER_PREOPERATIONAL = 0x80
    RESET_NODE = 0x81
    RESET_COMMUNICATION = 0x82


class NmtState(IntEnum):
    """NMT states as the heartbeat carries them."""

    INITIALISING = 0x00
    STOPPED = 0x04
    OPERATIONAL = 0x05
    PRE_OPERATIONAL = 0x7F


class Signature(IntEnum):
    """The ASCII words CiA 301 writes to 0x1010 (store) and 0x1011 (restore defaults)."""

    SAVE = 0x65766173  # "save"
    LOAD = 0x64616F6C  # "load"


class Lss(IntEnum):
    """CiA 305 layer setting services: the identifiers, the command specifiers the module serves and
    the node-id an unconfigured device has."""

    MASTER_ID = 0x7E5  #: master to slaves
    SLAVE_ID = 0x7E4  #: slaves to master
    UNCONFIGURED = 0xFF  #: the node-id of a device that has none
    SWITCH_GLOBAL = 0x04
    CONFIGURE_NODE_ID = 0x11
    CONFIGURE_BIT_TIMING = 0x13
    ACTIVATE_BIT_TIMING = 0x15
    STORE = 0x17
    SELECT_VENDOR, SELECT_PRODUCT, SELECT_REVISION, SELECT_SERIAL, SELECTED = 0x40, 0x41, 0x42, 0x43, 0x44
    IDENTIFY_VENDOR, IDENTIFY_PRODUCT = 0x46, 0x47
    IDENTIFY_REVISION_LOW, IDENTIFY_REVISION_HIGH = 0x48, 0x49
    IDENTIFY_SERIAL_LOW, IDENTIFY_SERIAL_HIGH = 0x4A, 0x4B
    IDENTIFY_NON_CONFIGURED = 0x4C
    IDENTIFIED, NON_CONFIGURED = 0x4F, 0x50
    FASTSCAN = 0x51
    INQUIRE_VENDOR, INQUIRE_PRODUCT, INQUIRE_REVISION, INQUIRE_SERIAL = 0x5A, 0x5B, 0x5C, 0x5D
    INQUIRE_NODE_ID = 0x5E
