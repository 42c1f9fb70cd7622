"""Authenticated increments, both ends: the key, the freshness value and the authenticator.

AUTOSAR SecOC on classic CAN, as the module and the host use it (docs/network.md,
"Authenticated increments"). The module sends one ``ROTMOD_AUTH`` frame after each increment's
frames and after each sector's: the leading :data:`MAC_BITS` bits of an AES-128-CMAC
(``cryptography``'s, RFC 4493) over

- the authenticator's identifier (2 bytes, big-endian: it names the module),
- the freshness value (:class:`Freshness`, 7 bytes),
- each covered frame, by ascending identifier: its identifier (2 bytes) and its 8 data bytes.

The freshness value is (boots since the key was provisioned, the increment's sequence number
since that boot, the part: a sector's number or :data:`INCREMENT_PART`); it grows with every
authenticator a module sends and never repeats for a key. The frames carry its parts truncated
(the boots whole in ``FreshnessBoot``, the sequence number's low 12 bits in ``ROTMOD_ROT_X``, its
low 8 in ``ROTMOD_SECTOR_TIME`` and ``ROTMOD_AUTH``): the receiver completes it from the last one it
accepted (:func:`sequence_candidates`).
"""

from __future__ import annotations

import re
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

KEY_BYTES = 16  #: AES-128
MAC_BITS = 24  #: the truncated MAC's length (SecOC profile 1 on classic CAN)
INCREMENT_PART = 15  #: ``Part`` of an increment's authenticator; 0-14 a sector's
BOOT_LIMIT = 1 << 16  #: boots a key serves (``FreshnessBoot`` is 16 bits): then a new key
SEQ_LIMIT = 1 << 32  #: increments a boot may authenticate
#: epochs of the truncated sequence number tried where the last accepted one does not tell it
#: (a new boot, or none accepted yet): 64 x 4096 increments, 18 hours of a platform at 4 rev/s
EPOCHS_SEARCHED = 64


def load_key(path: str | Path) -> bytes:
    """The 128-bit key in the file ``path``: 32 hex digits (white space and a trailing newline
    allowed). ``ValueError`` names the file and what is wrong with it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="ascii")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: a key file holds 32 hex digits, not binary data") from None
    digits = re.sub(r"\s+", "", text)
    if not re.fullmatch(r"[0-9a-fA-F]*", digits):
        raise ValueError(f"{path}: a key file holds 32 hex digits; found other characters")
    if len(digits) != 2 * KEY_BYTES:
        raise ValueError(f"{path}: a key file holds 32 hex digits (128 bits); found {len(digits)}")
    return bytes.fromhex(digits)


@dataclass(frozen=True, order=True)
class Freshness:
    """The freshness value of one authenticator; ordered as the module sends them."""

    boot: int  #: boots of the module since its key was provisioned, 0 to ``BOOT_LIMIT - 1``
    seq: int  #: the increment's sequence number since that boot (a sector's: its increment's)
    part: int  #: a sector's number, or :data:`INCREMENT_PART` for the increment itself

    def to_bytes(self) -> bytes:
        return struct.pack(">HIB", self.boot, self.seq, self.part)


class Authenticator:
    """The truncated AES-CMAC of a set of frames under one key."""

    def __init__(self, key: bytes) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a key is {KEY_BYTES} bytes, not {len(key)}")
        self._cipher = algorithms.AES(bytes(key))

    def mac(self, auth_id: int, fv: Freshness, frames: Iterable[tuple[int, bytes]]) -> int:
        """The MAC (its leading :data:`MAC_BITS` bits, an integer) of the ``(identifier, 8 data bytes)``
        ``frames`` under the authenticator identifier ``auth_id`` and freshness ``fv``."""
        parts = [auth_id.to_bytes(2, "big"), fv.to_bytes()]
        for i, d in sorted(frames):
            parts += (i.to_bytes(2, "big"), bytes(d).ljust(8, b"\0"))
        c = CMAC(self._cipher)
        c.update(b"".join(parts))
        return int.from_bytes(c.finalize()[: MAC_BITS // 8], "big")


def sequence_candidates(low: int, modulo: int, part: int, boot: int, last: Freshness | None
                        ) -> Iterator[tuple[Freshness, bool]]:
    """The freshness values an authenticator may carry, given the low bits ``low`` (modulo
    ``modulo``) of its sequence number, its ``part`` and ``boot``, and the ``last`` one accepted
    (None: none yet): ``(value, fresh)``, the likeliest first.

    In the boot last accepted: the first value after it with these low bits (fresh), then the ones
    before it (a replay: not fresh). In another boot, whose sequence the host has not followed:
    :data:`EPOCHS_SEARCHED` epochs of ``modulo`` from 0, fresh only if the boot is newer.
    """
    if last is not None and boot == last.boot:
        seq = last.seq + (low - last.seq) % modulo
        if Freshness(boot, seq, part) <= last:
            seq += modulo
        yield Freshness(boot, seq, part), True
        for k in range(1, EPOCHS_SEARCHED + 1):
            if seq - k * modulo < 0:
                return
            yield Freshness(boot, seq - k * modulo, part), False
        return
    fresh = last is None or boot > last.boot
    for k in range(EPOCHS_SEARCHED):
        yield Freshness(boot, low + k * modulo, part), fresh
