"""The module's CiA 305 layer setting services (LSS) slave: its node-id set over the bus.

canopen has an LSS master (``canopen.lss.LssMaster``) and no slave; :class:`LssSlave` is one, on
the network's identifiers 0x7E5 (requests) and 0x7E4 (answers). Its LSS address is the identity
object 0x1018 (vendor, product, revision, serial: the serial is the device's own, so that two
modules of one build differ). It serves:

- switch state global (waiting or configuration) and switch state selective (the whole address
  in four requests, answered once it matches);
- configure node-id in the configuration state (33 to 38, the ids a module may take,
  :data:`dbc.layout.MODULE_NODES`, or 255 for none; another is refused with error 1), configure
  bit timing (500 kbit/s only: the bus's), activate bit timing (nothing to do), store
  configuration (the pending node-id into the device's non-volatile store);
- inquire the address's parts and the active node-id;
- identify remote slave (the address within ranges), identify non-configured remote slave and
  fastscan, the last two answered only while the device has no node-id (neither active nor
  pending): modules out of the box are found one by one, each then configured.

A pending node-id becomes active when an unconfigured device is switched back to the waiting
state, and otherwise at the next NMT reset communication or reset node (CiA 305); the device does
it (``on_activate``), from its own loop.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import canopen

from dbc.cia301 import Lss
from dbc.layout import MODULE_NODES

WAITING, CONFIGURATION = 0, 1
ERROR_NONE, ERROR_REFUSED = 0, 1
BIT_TIMING_500K = (0, 2)  #: CiA 305 table 0, index 2: 500 kbit/s
SELECT = (Lss.SELECT_VENDOR, Lss.SELECT_PRODUCT, Lss.SELECT_REVISION, Lss.SELECT_SERIAL)
IDENTIFY = (Lss.IDENTIFY_VENDOR, Lss.IDENTIFY_PRODUCT, Lss.IDENTIFY_REVISION_LOW, Lss.IDENTIFY_REVISION_HIGH,
            Lss.IDENTIFY_SERIAL_LOW, Lss.IDENTIFY_SERIAL_HIGH)
INQUIRE = (Lss.INQUIRE_VENDOR, Lss.INQUIRE_PRODUCT, Lss.INQUIRE_REVISION, Lss.INQUIRE_SERIAL)


class LssSlave:
    """The LSS slave of a device whose LSS address is ``address`` (vendor, product, revision, serial).

    ``node_id`` the active node-id (:data:`Lss.UNCONFIGURED` for none); ``store`` is called with the
    pending node-id by store configuration (False: it could not be stored); ``on_activate`` with a
    pending node-id that must become active now (an unconfigured device back in waiting).
    """

    def __init__(self, network: canopen.Network, address: tuple[int, int, int, int], node_id: int,
                 store: Callable[[int], bool], on_activate: Callable[[int], None]) -> None:
        self.network = network
        self.address = address
        self.active = node_id
        self.pending = node_id
        self.state = WAITING
        self._store, self._on_activate = store, on_activate
        self._selected = 0  #: parts of the address matched so far by switch state selective
        self._identify: list[int] = []  #: an identify remote slave's values so far
        self._scan_part = 0  #: the address part a fastscan compares now
        network.subscribe(Lss.MASTER_ID, self.on_request)

    @property
    def configured(self) -> bool:
        """True once the device has a node-id, active or pending."""
        return Lss.UNCONFIGURED not in (self.active, self.pending)

    def _answer(self, *fields: int, fmt: str = "<BBB") -> None:
        self.network.send_message(Lss.SLAVE_ID, struct.pack(fmt, *fields).ljust(8, b"\0"))

    def on_request(self, can_id: int, data: bytes, timestamp: float) -> None:
        data = bytes(data).ljust(8, b"\0")
        cs, value = data[0], struct.unpack_from("<I", data, 1)[0]
        if cs == Lss.SWITCH_GLOBAL:
            self._switch(CONFIGURATION if data[1] == 1 else WAITING)
        elif cs in SELECT and self.state == WAITING:
            part = SELECT.index(cs)
            matched = part == self._selected and value == self.address[part]
            self._selected = part + 1 if matched else 0
            if matched and part == 3:
                self._selected = 0
                self.state = CONFIGURATION
                self._answer(Lss.SELECTED, fmt="<B")
        elif cs in IDENTIFY:
            self._identify_request(IDENTIFY.index(cs), value)
        elif cs == Lss.IDENTIFY_NON_CONFIGURED and not self.configured:
            self._answer(Lss.NON_CONFIGURED, fmt="<B")
        elif cs == Lss.FASTSCAN and self.state == WAITING and not self.configured:
            self._fastscan(value, data[5], data[6], data[7])
        elif self.state == CONFIGURATION:
            self._configure(cs, data)

    def _switch(self, state: int) -> None:
        self.state, self._selected = state, 0
        if state == WAITING and self.active == Lss.UNCONFIGURED and self.pending != Lss.UNCONFIGURED:
            self._on_activate(self.take_pending())

    def take_pending(self) -> int | None:
        """The pending node-id made the active one (at a reset, or for a device without one back in
        the waiting state); returns it, or None when it is the active one already."""
        if self.pending == self.active:
            return None
        self.active = self.pending
        return self.active

    def _configure(self, cs: int, data: bytes) -> None:
        if cs == Lss.CONFIGURE_NODE_ID:
            ok = data[1] in MODULE_NODES or data[1] == Lss.UNCONFIGURED
            if ok:
                self.pending = data[1]
            self._answer(cs, ERROR_NONE if ok else ERROR_REFUSED, 0)
        elif cs == Lss.CONFIGURE_BIT_TIMING:
            self._answer(cs, ERROR_NONE if (data[1], data[2]) == BIT_TIMING_500K else ERROR_REFUSED, 0)
        elif cs == Lss.STORE:
            self._answer(cs, ERROR_NONE if self._store(self.pending) else ERROR_REFUSED, 0)
        elif cs in INQUIRE:
            self._answer(cs, self.address[INQUIRE.index(cs)], fmt="<BI")
        elif cs == Lss.INQUIRE_NODE_ID:
            self._answer(cs, self.active, fmt="<BB")

    def _identify_request(self, part: int, value: int) -> None:
        """Identify remote slave: vendor, product, revision low and high, serial low and high, in
        order; the slave answers when its address lies within them."""
        if part == 0:
            self._identify = []
        if len(self._identify) != part:
            self._identify = []
            return
        self._identify.append(value)
        if part == 5:
            vendor, product, rev_lo, rev_hi, ser_lo, ser_hi = self._identify
            v, p, r, s = self.address
            if v == vendor and p == product and rev_lo <= r <= rev_hi and ser_lo <= s <= ser_hi:
                self._answer(Lss.IDENTIFIED, fmt="<B")
            self._identify = []

    def _fastscan(self, id_number: int, bit_check: int, part: int, next_part: int) -> None:
        """One fastscan request: ``bit_check`` 0x80 starts a scan; else the address part ``part`` is
        compared with ``id_number`` from bit ``bit_check`` up, and a whole part (bit 0) moves the
        scan to ``next_part``: back to an earlier part once all four match, and then this device
        is the one found (configuration state)."""
        if bit_check == 0x80:
            self._scan_part = 0
            self._answer(Lss.IDENTIFIED, fmt="<B")
            return
        if part != self._scan_part or bit_check > 31 or part > 3:
            return
        mask = (0xFFFFFFFF << bit_check) & 0xFFFFFFFF
        if (self.address[part] ^ id_number) & mask:
            return
        self._answer(Lss.IDENTIFIED, fmt="<B")
        if bit_check == 0:
            if next_part < part:  # every part matched
                self.state = CONFIGURATION
            self._scan_part = next_part
