"""Node-ids over the bus: CiA 305 LSS with canopen's ``LssMaster``, for modules that are alike.

Two modules of one build come with the same node-id (33), or none: their LSS addresses differ
only in the serial number (0x1018:4, printed on each module). :func:`find_unconfigured` lists
the modules that have no node-id yet (LSS fastscan, one at a time); :func:`assign` gives the
module with a serial number its node-id and has it store it: a module without one takes it at
once, one with another takes it at the NMT reset communication sent to it.

The fastscan is this module's own (:func:`fastscan`): canopen's ``LssMaster.fast_scan`` takes the
first answer to each request, and with several modules answering the same request a slower
one's answer arrives after it and is taken for the answer to the next (on vcan0 in an emulated
guest no scan came through). The rest is canopen's ``LssMaster``: only one module answers those.
"""

from __future__ import annotations

import queue
import struct
import time

import canopen
from canopen.lss import LssError

from dbc.cia301 import Lss, NmtCommand

Address = tuple[int, int, int, int]  #: vendor, product, revision, serial (0x1018:1-4)


class LssRequestError(ValueError):
    """An LSS request that failed, with the reason for the user."""


def module_address(serial: int, eds: str) -> Address:
    """The LSS address of the module of ``eds`` with ``serial``: the EDS's vendor, product, revision."""
    identity = canopen.import_od(eds)[0x1018]
    return int(identity[1].default), int(identity[2].default), int(identity[3].default), int(serial)


def fastscan(network: canopen.Network, timeout: float = 0.2, settle: float | None = None) -> Address | None:
    """One LSS fastscan (CiA 305): the address of the module without a node-id that has the lowest,
    left in the configuration state; None when none answers.

    Each request waits ``timeout`` (s) for an answer (none means the bit asked is set); after an
    answer, ``settle`` (default a tenth of ``timeout``) for the other modules' answers to the
    same request, which are then dropped with anything else that came before the next request."""
    settle = timeout / 10 if settle is None else settle
    answers: queue.Queue[bytes] = queue.Queue()

    def on_answer(can_id: int, data: bytes, timestamp: float) -> None:
        answers.put(bytes(data))

    def ask(id_number: int, bit: int, part: int, next_part: int) -> bool:
        while not answers.empty():
            answers.get_nowait()
        request = struct.pack("<BIBBB", Lss.FASTSCAN, id_number, bit, part, next_part)
        network.send_message(Lss.MASTER_ID, request)
        try:
            got = answers.get(timeout=timeout)
        except queue.Empty:
            return False
        time.sleep(settle)
        return got[0] == Lss.IDENTIFIED

    network.subscribe(Lss.SLAVE_ID, on_answer)
    try:
        if not ask(0, 0x80, 0, 0):
            return None
        address = [0, 0, 0, 0]
        for part in range(4):
            for bit in range(31, -1, -1):  # a bit no module answers for is a set one
                if not ask(address[part], bit, part, part):
                    address[part] |= 1 << bit
            if not ask(address[part], 0, part, (part + 1) % 4):  # the part confirmed, on to the next
                return None
        return address[0], address[1], address[2], address[3]
    finally:
        network.unsubscribe(Lss.SLAVE_ID, on_answer)


def find_unconfigured(network: canopen.Network, timeout: float = 0.2, most: int = 16, tries: int = 2,
                      settle: float | None = None) -> list[Address]:
    """The LSS addresses of the modules with no node-id (:func:`fastscan`: each one found stays in
    the configuration state and answers no other scan); all back to the waiting state after. A
    scan that finds nothing is tried ``tries`` times before the search ends (an answer later than
    ``timeout`` spoils a scan; when there is nobody left, each try costs one ``timeout``)."""
    found: list[Address] = []
    misses = 0
    try:
        while len(found) < most and misses < tries:
            address = fastscan(network, timeout, settle)
            if address is not None:
                found.append(address)
            misses = 0 if address is not None else misses + 1
    finally:
        network.lss.send_switch_state_global(network.lss.WAITING_STATE)
    return found


def assign(network: canopen.Network, address: Address, node_id: int, timeout: float = 0.5) -> int:
    """Give the module at ``address`` the node-id ``node_id`` and have it store it; returns the
    node-id it had (:data:`Lss.UNCONFIGURED` for none). ``LssRequestError`` when no module has that
    address or the module refuses (a node-id outside 33 to 38, the ids a module may take)."""
    lss = network.lss
    lss.RESPONSE_TIMEOUT = timeout
    lss.send_switch_state_global(lss.WAITING_STATE)
    try:
        if not lss.send_switch_state_selective(*address):
            raise LssRequestError(f"no module with serial number {address[3]:#010x} answered")
    except LssError:
        raise LssRequestError(f"no module with serial number {address[3]:#010x} answered") from None
    try:
        old = lss.inquire_node_id()
        lss.configure_node_id(node_id)
        lss.store_configuration()
    except LssError as e:
        raise LssRequestError(f"module {address[3]:#010x}: node-id {node_id} refused ({e})") from None
    finally:
        lss.send_switch_state_global(lss.WAITING_STATE)  # a module without a node-id takes it now
    if old != Lss.UNCONFIGURED and old != node_id:
        network.send_message(0, bytes([NmtCommand.RESET_COMMUNICATION, old]))  # when it takes it
    return old


def lss_action(network: canopen.Network, names: list[str], timeout: float) -> tuple[list[str], bool]:
    """``rotmod config lss``: no names, the modules without a node-id; ``SERIAL NODE-ID``, that
    module given it. The lines to show and whether it succeeded."""
    import dbc

    if not names:
        found = find_unconfigured(network, timeout)
        lines = [f"module without a node-id: serial number {a[3]:#010x} (vendor {a[0]:#x}, "
                 f"product {a[1]:#x}, revision {a[2]:#x})" for a in found]
        return lines or ["every module has a node-id"], True
    if len(names) != 2:
        raise LssRequestError("lss needs a serial number and a node-id (or nothing, to list)")
    try:
        serial, node = int(names[0], 0), int(names[1], 0)
    except ValueError:
        raise LssRequestError(f"lss {' '.join(names)}: a serial number and a node-id are integers") from None
    old = assign(network, module_address(serial, str(dbc.EDS_PATH)), node, timeout)
    was = "none" if old == Lss.UNCONFIGURED else str(old)
    return [f"module {serial:#010x}: node-id {node} (was {was}), stored"], True
