"""The faults a simulated motion-capture system can put on a rigid body, shared by its servers.

Both servers (QTM's and OptiTrack's) keep a list of bodies with their own wire state; each body
can be reported untracked (``dropout``) or repeat its last values bit for bit (``frozen``).
"""

from __future__ import annotations

from typing import Generic, Protocol, TypeVar


class FaultableBody(Protocol):
    name: str
    dropout: bool
    frozen: bool


B = TypeVar("B", bound=FaultableBody)


class BodyFaults(Generic[B]):
    """``set_dropout`` and ``set_frozen`` by body name over a server's ``_bodies``."""

    _bodies: list[B]

    def _body(self, name: str) -> B:
        for b in self._bodies:
            if b.name == name:
                return b
        raise KeyError(f"no rigid body {name!r} (bodies: {[b.name for b in self._bodies]})")

    def set_dropout(self, name: str, dropped: bool = True) -> None:
        """Report ``name`` as untracked until cleared (each protocol says so its own way)."""
        self._body(name).dropout = dropped

    def set_frozen(self, name: str, frozen: bool = True) -> None:
        """Repeat ``name``'s last values bit for bit until cleared."""
        self._body(name).frozen = frozen
