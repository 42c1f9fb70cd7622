"""NMT: boot-up, reset node, reset communication and the state that gates the application.

canopen's ``NmtSlave`` sets the state on a command but leaves a reset in
INITIALISING, and takes command specifiers CiA 301 does not define (0x50, 0x60) for
states; here the commands are taken by this service alone: an unknown one is ignored, a
reset runs its boot sequence: reset node reloads the application's parameters (the stored
set, or the defaults), reset communication the communication parameters (0x1000-0x1FFF)
to their power-on values; both send one boot-up message and enter PRE-OPERATIONAL with
the heartbeat of 0x1017. Where a reset makes a node-id LSS configured active (its callback
says so), this node sends nothing more: the device renumbers it and the new node boots.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import canopen

from dbc.cia301 import NmtCommand

NMT_ID = 0x000


class NmtSlaveService:
    """The device's NMT state machine on top of canopen's ``NmtSlave``."""

    def __init__(self, network: canopen.Network | None, node: canopen.LocalNode,
                 on_reset_node: Callable[[], bool], on_reset_communication: Callable[[], bool],
                 self_start: bool = False) -> None:
        """``network`` None: a node without a node-id, which takes no NMT command. The callbacks
        return True when the reset renumbers the node (the device then boots the new one)."""
        self.node = node
        self.network = network
        self.on_reset_node = on_reset_node
        self.on_reset_communication = on_reset_communication
        self.self_start = self_start  #: enter OPERATIONAL after every boot (CiA 302 NMT start-up)
        self.boots = 0
        if network is not None:
            network.unsubscribe(NMT_ID, node.nmt.on_command)  # canopen's obeys what CiA 301 does not define
            network.subscribe(NMT_ID, self._on_command)

    def close(self) -> None:
        """Take no more NMT commands (the node is renumbered or gone)."""
        if self.network is not None:
            self.network.unsubscribe(NMT_ID, self._on_command)
            self.network = None

    @property
    def operational(self) -> bool:
        return self.node.nmt.state == "OPERATIONAL"

    def boot(self, reset_application: bool = True) -> None:
        """Power-up or reset: parameters (on a node reset), boot-up, PRE-OPERATIONAL."""
        self.node.nmt.stop_heartbeat()  # a heartbeat of INITIALISING would be a second boot-up frame
        if (self.on_reset_node if reset_application else self.on_reset_communication)():
            return  # renumbered: the new node boots
        self.node.nmt.send_command(NmtCommand.RESET_NODE)  # INITIALISING: the boot-up message
        self.node.nmt.send_command(NmtCommand.ENTER_PREOPERATIONAL)  # the heartbeat starts
        self.boots += 1
        if self.self_start:
            self.node.nmt.send_command(NmtCommand.START)

    def _on_command(self, can_id: int, data: bytes, timestamp: float) -> None:
        if len(data) < 2:
            return
        cmd, node_id = struct.unpack_from("BB", data)
        if node_id not in (self.node.id, 0) or cmd not in NmtCommand.__members__.values():
            return
        if cmd == NmtCommand.RESET_NODE:
            self.boot(reset_application=True)
        elif cmd == NmtCommand.RESET_COMMUNICATION:
            self.boot(reset_application=False)
        else:
            self.node.nmt.send_command(cmd)
