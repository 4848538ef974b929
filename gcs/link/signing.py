"""MAVLink 2 message signing on a link: signature and replay checks of incoming packets.

The key and the mission's ``signing:`` section are configuration (``gcs.config.signing``);
SETUP_SIGNING, which carries the key, never reaches a tap (so never a flight log).
"""

from __future__ import annotations

import enum
import hashlib
import hmac

from gcs.config.signing import SigningKey

SIGNATURE_LEN = 13
"""link_id (1) + timestamp (6) + signature (6) appended to a signed MAVLink 2 packet."""
_EPOCH_2015 = 1420070400
_IFLAG_SIGNED = 0x01
_NEW_STREAM_LAG = 60 * 100_000
"""A new signed stream may start one minute behind our clock (10 us units), as in pymavlink."""


class Verdict(enum.Enum):
    OK = "ok"
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAY = "replayed timestamp"


class SignatureVerifier:
    """Checks incoming packets against the mission key, with MAVLink's replay protection.

    A timestamp must grow per (link id, system, component) stream, and a new stream may start at
    most a minute behind our clock. Unlike pymavlink's own check, a stream's timestamp moves only
    on a good signature: a forged packet with a far-future timestamp cannot lock a vehicle out.
    """

    def __init__(self, key: SigningKey) -> None:
        self._key = key.secret()
        self._last: dict[tuple[int, int, int], int] = {}

    def check(self, raw: bytes, t_wall: float) -> Verdict:
        if not is_signed(raw) or len(raw) < 12 + SIGNATURE_LEN:
            return Verdict.UNSIGNED
        if not hmac.compare_digest(hashlib.sha256(self._key + raw[:-6]).digest()[:6], raw[-6:]):
            return Verdict.BAD_SIGNATURE
        stream = (raw[-13], raw[5], raw[6])
        stamp = int.from_bytes(raw[-12:-6], "little")
        last = self._last.get(stream)
        if last is None:
            if stamp + _NEW_STREAM_LAG < signing_timestamp(t_wall):
                return Verdict.REPLAY
        elif stamp <= last:
            return Verdict.REPLAY
        self._last[stream] = stamp
        return Verdict.OK


def signing_timestamp(t_wall: float) -> int:
    """MAVLink signing timestamp: 10 µs units since 2015-01-01 UTC."""
    return max(0, int((t_wall - _EPOCH_2015) * 100_000))


def is_signed(raw: bytes) -> bool:
    return len(raw) > 2 and raw[0] == 0xFD and bool(raw[2] & _IFLAG_SIGNED)


def verify_signature(raw: bytes, key: SigningKey) -> bool:
    """Whether the MAVLink 2 packet ``raw`` carries a valid signature made with ``key``.

    signature = SHA-256(key + header + payload + crc + link_id + timestamp)[:6]
    """
    if not is_signed(raw) or len(raw) < 12 + SIGNATURE_LEN:
        return False
    digest = hashlib.sha256(key.secret() + raw[:-6]).digest()[:6]
    return hmac.compare_digest(digest, raw[-6:])
