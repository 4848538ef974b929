"""The mission's ``signing:`` section and the MAVLink 2 signing key it names.

The key comes from the mission file (``key:``, 64 hex digits or base64 of 32 bytes) or a key
file (``key_file:``, the same text, or exactly 32 raw bytes). It is never printed or logged: the
``SigningKey`` repr and str are masked, and config errors name the field but not the value.
Configuration only: checking signatures on a link is ``gcs.link.signing``, and loading a mission
imports nothing of the link layer.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import hmac
from pathlib import Path

from pydantic import Field, SecretStr, ValidationInfo, field_validator, model_validator
from pymavlink import mavutil

from spacetime.loader import ConfigError, FrozenModel, relative_to_file

KEY_LEN = 32
ALWAYS_UNSIGNED = frozenset({"RADIO_STATUS"})
"""Accepted unsigned on every signing link: MAVLink's own exception (radios inject it)."""
_MESSAGE_NAMES = frozenset(
    name[len("MAVLINK_MSG_ID_") :]
    for name in dir(mavutil.mavlink)
    if name.startswith("MAVLINK_MSG_ID_")
)


class SigningKeyError(ConfigError):
    """A signing key could not be read; the message never contains the key itself."""


class SigningKey:
    """A 32-byte MAVLink signing secret that does not show itself."""

    __slots__ = ("_secret",)

    def __init__(self, secret: bytes) -> None:
        if len(secret) != KEY_LEN:
            raise SigningKeyError(f"a signing key is {KEY_LEN} bytes, this one has {len(secret)}")
        self._secret = bytes(secret)

    @classmethod
    def from_text(cls, text: str) -> SigningKey:
        """64 hex digits, or base64 (standard or URL-safe) of 32 bytes."""
        t = text.strip()
        if len(t) == 2 * KEY_LEN:
            try:
                return cls(bytes.fromhex(t))
            except ValueError:
                pass
        try:
            raw = base64.b64decode(t, altchars=b"-_" if ("-" in t or "_" in t) else None)
        except (binascii.Error, ValueError):
            raw = b""
        if len(raw) == KEY_LEN:
            return cls(raw)
        raise SigningKeyError(
            f"signing key: expected {2 * KEY_LEN} hex digits or base64 of {KEY_LEN} bytes "
            f"(got {len(t)} characters; the key itself is not shown)"
        )

    @classmethod
    def from_file(cls, path: str | Path) -> SigningKey:
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as e:
            raise SigningKeyError(f"signing key file {p}: {e.strerror or e}") from None
        if len(data) == KEY_LEN:
            return cls(data)
        try:
            return cls.from_text(data.decode("ascii"))
        except (UnicodeDecodeError, SigningKeyError):
            raise SigningKeyError(
                f"signing key file {p}: expected {KEY_LEN} raw bytes, {2 * KEY_LEN} hex digits "
                f"or base64 of {KEY_LEN} bytes"
            ) from None

    def secret(self) -> bytes:
        """The raw key bytes (only for the MAVLink encoder)."""
        return self._secret

    def fingerprint(self) -> str:
        """A short non-reversible id to tell keys apart in logs (first 8 hex of SHA-256)."""
        return hashlib.sha256(b"rl-boids-gcs key id" + self._secret).hexdigest()[:8]

    def __repr__(self) -> str:
        return f"SigningKey(<redacted>, id={self.fingerprint()})"

    __str__ = __repr__

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SigningKey) and hmac.compare_digest(self._secret, other._secret)

    def __hash__(self) -> int:
        return hash(self.fingerprint())

    def __reduce__(self) -> tuple[object, ...]:
        raise TypeError("a SigningKey is not serialisable")


class SigningConfig(FrozenModel):
    """``signing:`` section: MAVLink 2 signing for every link of the mission."""

    key: SecretStr | None = Field(
        default=None, description="64 hex digits or base64 of 32 bytes (prefer key_file)"
    )
    key_file: str | None = Field(
        default=None, description="file holding the key; relative to the mission file"
    )
    link_id: int = Field(default=0, ge=0, le=255, description="first link id; +1 per link")
    accept_unsigned: bool | list[str] = Field(
        default=False,
        description="unsigned packets still accepted from vehicles: true (all: migration), or a "
        "list of message names; RADIO_STATUS always is",
    )
    setup_vehicles: bool = Field(
        default=False, description="send SETUP_SIGNING to every vehicle when connecting"
    )

    @field_validator("key_file")
    @classmethod
    def _key_file_relative(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None:
            return None
        return str(relative_to_file(v, info))

    @field_validator("accept_unsigned")
    @classmethod
    def _message_names(cls, v: bool | list[str]) -> bool | list[str]:
        if isinstance(v, bool):
            return v
        unknown = [n for n in v if n.upper() not in _MESSAGE_NAMES]
        if unknown:
            raise ValueError(f"not MAVLink message names: {', '.join(unknown)}")
        return [n.upper() for n in v]

    def unsigned_ok(self) -> frozenset[str] | None:
        """Message names accepted unsigned (None: every one)."""
        return unsigned_allowance(self.accept_unsigned)

    @model_validator(mode="after")
    def _one_source(self) -> SigningConfig:
        if (self.key is None) == (self.key_file is None):
            raise ValueError("give exactly one of key or key_file")
        # read the key now, so a bad one fails with the config (never showing the value)
        try:
            self.load_key()
        except SigningKeyError as e:
            raise ValueError(str(e)) from None
        return self

    def load_key(self, base_dir: str | Path | None = None) -> SigningKey:
        if self.key is not None:
            return SigningKey.from_text(self.key.get_secret_value())
        assert self.key_file is not None
        p = Path(self.key_file)
        if base_dir is not None and not p.is_absolute():
            p = Path(base_dir) / p
        return SigningKey.from_file(p)


def unsigned_allowance(accept_unsigned: bool | list[str] | frozenset[str]) -> frozenset[str] | None:
    """The message names a signing link accepts unsigned: None for all (``True``), else
    RADIO_STATUS (MAVLink's own exception: radios inject it unsigned) plus those named."""
    if accept_unsigned is True:
        return None
    named = frozenset() if accept_unsigned is False else frozenset(accept_unsigned)
    return ALWAYS_UNSIGNED | named
