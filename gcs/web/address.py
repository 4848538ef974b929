"""Where the web view listens, and whether its page needs a token.

``--web 8765`` means 127.0.0.1:8765. Any other address must be written out
(``--web 0.0.0.0:8765``) and then the page, its WebSocket and its one command need a token
printed on the console: a page that can land the swarm is not left open to a network.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
from dataclasses import dataclass

from gcs.errors import UserError

DEFAULT_HOST = "127.0.0.1"


class WebError(UserError, RuntimeError):
    """The web view cannot start: a bad ``--web`` value, or an address that cannot be served."""


class AddressError(WebError, ValueError):
    """A ``--web`` value that is not ``[HOST:]PORT``."""


@dataclass(frozen=True)
class WebAddress:
    host: str
    port: int  # 0: any free port (tests)

    @property
    def loopback(self) -> bool:
        return is_loopback(self.host)


def parse_address(text: str) -> WebAddress:
    """``PORT``, ``HOST:PORT`` or ``[IPv6]:PORT``; raises AddressError naming what is wrong."""
    text = text.strip()
    host, sep, port_s = text.rpartition(":")
    if not sep:
        host, port_s = DEFAULT_HOST, text
    elif host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:
        raise AddressError(f"{text!r}: write an IPv6 address in brackets, [::1]:PORT")
    if not host:
        raise AddressError(f"{text!r}: no host before ':' (PORT alone means 127.0.0.1)")
    try:
        port = int(port_s)
    except ValueError:
        raise AddressError(f"{text!r}: expected [HOST:]PORT, and {port_s!r} is no port") from None
    if not 0 <= port <= 65535:
        raise AddressError(f"{text!r}: port {port} is outside 0-65535")
    return WebAddress(host, port)


def is_loopback(host: str) -> bool:
    """True only for addresses that cannot be reached from another machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to anything


def token_for(address: WebAddress) -> str | None:
    """A fresh random token when ``address`` is reachable from elsewhere, else None."""
    return None if address.loopback else secrets.token_urlsafe(18)


def authorised(required: str | None, given: str | None) -> bool:
    """Whether a request carrying ``given`` may see the page when ``required`` is the token."""
    if required is None:
        return True
    return given is not None and hmac.compare_digest(required.encode(), given.encode())
