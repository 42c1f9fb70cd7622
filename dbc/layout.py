"""Bus layouts: several modules on one bus, each module's frames derived from its node-id.

The shipped ``rotmod.dbc`` is the template: the one-module layout, node 33. A module's sixteen
frames sit in a block of sixteen identifiers whose base follows from its node-id, as CANopen
derives a COB-ID from one (docs/network.md, "Several modules on one bus"):

- node 33: 0x110-0x11F (the template's own), the host's frames at 0x120-0x12F in every layout;
- node 34 to 38: 0x130, 0x140, ... 0x170, each block of sixteen.

Every block lies between CANopen's TIME (0x100) and its first TPDO (0x181): no identifier meets
CANopen's predefined set for any node on the bus. A frame's E2E Data ID moves with its identifier
(the template's ``E2EDataId`` minus its identifier, plus the new one), so a frame copied under
another module's identifier fails its CRC.

:func:`layout` is one bus's database (a module's frames named ``ROTMOD<node>_...`` when there are
several, the template's names when there is one), :func:`dbc_text` its DBC, and
:func:`frame_function` tells which module sent a frame and which of the template's frames it is.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from functools import cache

import cantools
from cantools.database.can import Bus, Node
from cantools.database.can.formats.dbc.dbc_attribute import DbcAttribute

TEMPLATE_NODE = 33  #: the node-id of the template's module
MODULE_NODES = tuple(range(33, 39))  #: the node-ids a module may take
TEMPLATE_BASE = 0x110  #: the template module's first identifier
HOST_BASE = 0x120  #: the host's block, the same in every layout
BLOCK = 0x10  #: identifiers a module's block holds
MODULE_SENDER = "ROTMOD"


def module_base(node: int) -> int:
    """The first identifier of module ``node``'s block."""
    if node not in MODULE_NODES:
        raise ValueError(f"node-id {node}: a module takes {MODULE_NODES[0]} to {MODULE_NODES[-1]}")
    slot = node - TEMPLATE_NODE
    return TEMPLATE_BASE if slot == 0 else HOST_BASE + BLOCK * slot


def module_frame_id(node: int, template_id: int) -> int:
    """The identifier module ``node`` sends the template's frame ``template_id`` under."""
    return module_base(node) + template_id - TEMPLATE_BASE


def _template() -> cantools.database.can.Database:
    """The shipped DBC, as :func:`dbc.database` loaded it (once)."""
    import dbc

    return dbc.database()


def template_messages() -> list[cantools.database.can.Message]:
    """The template's module frames (its ``ROTMOD`` sender's)."""
    return [m for m in _template().messages if MODULE_SENDER in m.senders]


@cache
def _functions() -> dict[int, tuple[int, str]]:
    return {module_frame_id(node, m.frame_id): (node, m.name)
            for node in MODULE_NODES for m in template_messages()}


def frame_function(frame_id: int) -> tuple[int, str] | None:
    """``(node, template name)`` of a module frame's identifier, or None when no module sends it."""
    return _functions().get(frame_id)


def module_data_id(node: int, template_id: int) -> int:
    """The E2E Data ID of the template's frame ``template_id`` as module ``node`` sends it."""
    msg = _template().get_message_by_frame_id(template_id)
    return int(msg.dbc.attributes["E2EDataId"].value) + module_frame_id(node, template_id) - template_id


def node_name(node: int, nodes: Sequence[int]) -> str:
    """The DBC name of module ``node`` in a layout of ``nodes``."""
    return MODULE_SENDER if len(nodes) == 1 else f"{MODULE_SENDER}{node}"


def _node_words(node: int) -> str:
    return f"node {node} (0x{node:02X})"


def _renamed(text: str | None, node: int, nodes: Sequence[int]) -> str | None:
    if text is None or len(nodes) == 1:
        return text
    return text.replace(f"{MODULE_SENDER}_", f"{MODULE_SENDER}{node}_")


def _module_message(m: cantools.database.can.Message, node: int,
                    nodes: Sequence[int]) -> cantools.database.can.Message:
    out = copy.deepcopy(m)
    out.frame_id = module_frame_id(node, m.frame_id)
    out.name = _renamed(m.name, node, nodes)
    out.senders[:] = [node_name(node, nodes)]  # cantools gives no setter
    out.comment = _renamed(m.comment, node, nodes)
    attr = out.dbc.attributes["E2EDataId"]
    out.dbc.attributes["E2EDataId"] = DbcAttribute(module_data_id(node, m.frame_id), attr.definition)
    return out


def layout(nodes: Sequence[int]) -> cantools.database.can.Database:
    """The database of a bus with the modules ``nodes`` (node-ids, each once) and the host."""
    nodes = list(nodes)
    if not nodes or len(set(nodes)) != len(nodes):
        raise ValueError(f"nodes {nodes}: give each module's node-id once")
    for node in nodes:
        module_base(node)
    template = _template()
    module_node = next(n for n in template.nodes if n.name == MODULE_SENDER)
    bus_nodes = []
    for node in nodes:
        specifics = copy.deepcopy(module_node.dbc)
        attr = specifics.attributes["CANopenNodeId"]
        specifics.attributes["CANopenNodeId"] = DbcAttribute(node, attr.definition)
        comment = module_node.comment.replace(_node_words(TEMPLATE_NODE), _node_words(node))
        bus_nodes.append(Node(node_name(node, nodes), comment, specifics))  # (Node.comment cannot be set)
    bus_nodes += [copy.deepcopy(n) for n in template.nodes if n.name != MODULE_SENDER]
    modules = [_module_message(m, node, nodes) for node in nodes for m in template_messages()]
    others = [copy.deepcopy(m) for m in template.messages if MODULE_SENDER not in m.senders]
    messages = sorted(modules + others, key=lambda m: m.frame_id)
    span = (f"0x{TEMPLATE_BASE:X}-0x{max(m.frame_id for m in template.messages):X}",
            f"0x{TEMPLATE_BASE:X}-0x{messages[-1].frame_id:X}")  # the bus comment names the span
    buses = [Bus(b.name, (b.comment or "").replace(*span), b.baudrate, b.fd_baudrate) for b in template.buses]
    db = cantools.database.can.Database(messages=messages, nodes=bus_nodes, buses=buses,
                                        version=template.version, dbc_specifics=copy.deepcopy(template.dbc),
                                        strict=True)
    db.refresh()
    return db


def dbc_text(nodes: Sequence[int]) -> str:
    """The DBC of :func:`layout` (``nodes``), as cantools writes it (LF line ends)."""
    return layout(nodes).as_dbc_string().replace("\r\n", "\n")
