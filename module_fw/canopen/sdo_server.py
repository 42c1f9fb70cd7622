"""The module's SDO server as CiA 301 has it, in front of canopen's ``SdoServer``.

canopen's server (``canopen.sdo.server.SdoServer``) answers some requests otherwise than CiA 301
says; :class:`Cia301SdoServer` (the same class with its request handling checked first; the
installed library is left as it is) makes it:

- check the sub-index of every initiate request: a plain variable has only sub-index 0, a record
  or an array only its own (abort 0x06090011), and an index not in the dictionary is 0x06020000;
- hold one transfer at a time: a new initiate request ends a segmented transfer in progress, and
  a segment request with no transfer of its kind in progress is aborted (0x05040001), never
  applied to another object;
- abort with the request's own multiplexer (canopen's carries the previous transfer's);
- take an expedited download without a size indication (command 0x22) at the object's own size.
"""

from __future__ import annotations

import struct

import canopen
from canopen.objectdictionary import ODArray, ODRecord, ODVariable
from canopen.sdo.server import SdoServer

from dbc.cia301 import SdoAbort

INITIATE_DOWNLOAD, DOWNLOAD_SEGMENT = 0x20, 0x00
INITIATE_UPLOAD, UPLOAD_SEGMENT = 0x40, 0x60
ABORT, EXPEDITED, SIZE_GIVEN, LAST_SEGMENT = 0x80, 0x02, 0x01, 0x01
#: bytes of the fixed-size data types (CiA 301 data type codes)
TYPE_SIZE = {0x01: 1, 0x02: 1, 0x03: 2, 0x04: 4, 0x05: 1, 0x06: 2, 0x07: 4, 0x08: 4}


class Cia301SdoServer(SdoServer):
    """canopen's SDO server with CiA 301's checks before it (see the module docstring)."""

    def __init__(self, node: canopen.LocalNode) -> None:
        super().__init__(node.sdo.rx_cobid, node.sdo.tx_cobid, node)
        self.pending: tuple[int, int, int] | None = None  #: a segmented transfer: (kind, index, sub)
        #: the last segmented transfer's multiplexer: a stray segment belongs to it, its abort carries it
        self._last = (0, 0)
        self._answer: int | None = None  #: the command byte of the last response sent

    def send_response(self, response) -> None:
        self._answer = response[0]
        super().send_response(response)

    def refuse(self, index: int, sub: int, code: int) -> None:
        """An abort frame for ``index:sub`` with ``code``."""
        self.send_response(struct.pack("<BHBL", ABORT, index, sub, code))

    def _entry(self, index: int, sub: int) -> ODVariable | int:
        """The variable ``index:sub`` names, or the abort code when there is none."""
        try:
            obj = self.od[index]
        except KeyError:
            return SdoAbort.NO_OBJECT
        if isinstance(obj, ODVariable):
            return obj if sub == 0 else SdoAbort.NO_SUBINDEX
        if isinstance(obj, (ODRecord, ODArray)):  # the sub-indices the EDS gives (canopen makes up others)
            return obj.subindices.get(sub, SdoAbort.NO_SUBINDEX)
        return SdoAbort.NO_OBJECT

    def on_request(self, can_id: int, data, timestamp: float) -> None:
        data = bytes(data).ljust(8, b"\0")
        command = data[0]
        ccs = command & 0xE0
        if ccs in (INITIATE_UPLOAD, INITIATE_DOWNLOAD):
            index, sub = struct.unpack_from("<HB", data, 1)
            self.pending = None  # one transfer at a time: a new request ends the one in progress
            self._buffer = None
            var = self._entry(index, sub)
            if isinstance(var, int):
                self.refuse(index, sub, var)
                return
            self._index, self._subindex = index, sub  # canopen's aborts then carry this request's
            if ccs == INITIATE_DOWNLOAD and command & EXPEDITED and not command & SIZE_GIVEN:
                size = TYPE_SIZE.get(var.data_type, 4)
                data = bytes([command | SIZE_GIVEN | ((4 - size) << 2)]) + data[1:]
            super().on_request(can_id, bytearray(data), timestamp)
            if self._answer != ABORT and not (ccs == INITIATE_DOWNLOAD and command & EXPEDITED):
                answer = self._answer or 0
                segmented = ccs == INITIATE_DOWNLOAD or not answer & EXPEDITED
                if segmented:
                    kind = DOWNLOAD_SEGMENT if ccs == INITIATE_DOWNLOAD else UPLOAD_SEGMENT
                    self.pending, self._last = (kind, index, sub), (index, sub)
            return
        if ccs in (DOWNLOAD_SEGMENT, UPLOAD_SEGMENT):
            if self.pending is None or self.pending[0] != ccs:
                self.refuse(*self._last, SdoAbort.INVALID_COMMAND)
                return
            _, self._index, self._subindex = self.pending
            super().on_request(can_id, bytearray(data), timestamp)
            done = command & LAST_SEGMENT if ccs == DOWNLOAD_SEGMENT else (self._answer or 0) & LAST_SEGMENT
            if self._answer == ABORT or done:
                self.pending = None
            return
        if ccs == ABORT:
            self.pending = None
            return
        # block transfers are not served, and 0xE0 is no command: refused with the request's multiplexer
        self.refuse(*struct.unpack_from("<HB", data, 1), SdoAbort.INVALID_COMMAND)
