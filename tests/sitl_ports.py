"""The ports real PX4 and ArduPilot SITL use on a lab machine, held while the suite runs.

A lab machine often runs PX4 SITL (the GCS end on UDP 14540+i, PX4's own on 14580+i) or
ArduPilot SITL (TCP 5760+10i) while someone runs the tests. Holding those ports for the whole
session makes any test that still binds one of them fail here, as it would there. A port that is
already taken is left alone: whoever has it stands in for the SITL instance just as well.
``GCS_TEST_HOLD_SITL_PORTS=0`` turns the holding off.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator

UDP_PORTS = (*range(14540, 14550), *range(14580, 14590))
TCP_PORTS = (5760, 5770, 5780)


def enabled() -> bool:
    return os.environ.get("GCS_TEST_HOLD_SITL_PORTS", "1") != "0"


class PortHolder:
    """The SITL ports this process holds; ``refresh`` takes any that became free since."""

    def __init__(self) -> None:
        self._socks: dict[tuple[str, int], socket.socket] = {}

    def refresh(self) -> None:
        """Bind every SITL port on 127.0.0.1 that is free now (another test run on the machine
        may have held one when this session started and let it go since)."""
        for kind, ports in (("udp", UDP_PORTS), ("tcp", TCP_PORTS)):
            for port in ports:
                if (kind, port) in self._socks:
                    continue
                s = socket.socket(
                    socket.AF_INET, socket.SOCK_DGRAM if kind == "udp" else socket.SOCK_STREAM
                )
                try:
                    s.bind(("127.0.0.1", port))
                    if kind == "tcp":
                        s.listen(1)
                except OSError:
                    s.close()  # taken: by a real SITL, or another test run
                    continue
                self._socks[(kind, port)] = s

    def held(self, kind: str) -> list[int]:
        return sorted(p for k, p in self._socks if k == kind)

    def close(self) -> None:
        for s in self._socks.values():
            s.close()
        self._socks.clear()


@contextlib.contextmanager
def hold_sitl_ports() -> Iterator[PortHolder]:
    """Hold every free SITL port for the duration (see ``PortHolder``)."""
    holder = PortHolder()
    holder.refresh()
    try:
        yield holder
    finally:
        holder.close()


def port_is_taken(kind: str, port: int) -> bool:
    """Whether binding ``port`` on 127.0.0.1 now fails (held by us or by anyone else)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM if kind == "udp" else socket.SOCK_STREAM)
    try:
        s.bind(("127.0.0.1", port))
    except OSError:
        return True
    finally:
        s.close()
    return False
