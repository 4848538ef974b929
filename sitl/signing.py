"""MAVLink 2 message signing, checked per vehicle (several vehicles may share one socket).

Signature = first 6 bytes of SHA-256(secret_key + header + payload + CRC + link_id +
timestamp); a timestamp must increase per (system, component, link) stream.
"""

from __future__ import annotations

import enum
import hashlib

_MAGIC_V2 = 0xFD
_SIGNED_FLAG = 0x01
_SIG_LEN = 13


class SignatureVerdict(enum.Enum):
    OK = "ok"
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAY = "replayed timestamp"


def is_signed(raw: bytes) -> bool:
    return len(raw) > 2 and raw[0] == _MAGIC_V2 and bool(raw[2] & _SIGNED_FLAG)


class SignatureChecker:
    """Verifies incoming packets against one secret key."""

    def __init__(self, key: bytes) -> None:
        if len(key) != 32:
            raise ValueError(f"signing key must be 32 bytes, got {len(key)}")
        self.key = key
        self._last: dict[tuple[int, int, int], int] = {}
        self.counts = {v: 0 for v in SignatureVerdict}

    def check(self, raw: bytes) -> SignatureVerdict:
        verdict = self._check(bytes(raw))
        self.counts[verdict] += 1
        return verdict

    def _check(self, raw: bytes) -> SignatureVerdict:
        if not is_signed(raw) or len(raw) < 12 + _SIG_LEN:
            return SignatureVerdict.UNSIGNED
        body, sig = raw[:-6], raw[-6:]
        if hashlib.sha256(self.key + body).digest()[:6] != sig:
            return SignatureVerdict.BAD_SIGNATURE
        link_id = raw[-13]
        stamp = int.from_bytes(raw[-12:-6], "little")
        stream = (raw[5], raw[6], link_id)
        if stamp <= self._last.get(stream, -1):
            return SignatureVerdict.REPLAY
        self._last[stream] = stamp
        return SignatureVerdict.OK
