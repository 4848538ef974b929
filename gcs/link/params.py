"""The MAVLink parameter protocol: read, set (confirmed by PARAM_VALUE), list (gap-filling).

How a value fits in the protocol's one float field is ``gcs.link.param_codec``; the vehicle's
integer encoding is ``VehicleState.param_encoding`` (its capabilities, else its autopilot's).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from gcs.link.errors import ParamError
from gcs.link.param_codec import encode_param, same_value
from gcs.link.vehicle_state import ParamValue, VehicleState
from gcs.link.waiting import MessageWaiter

if TYPE_CHECKING:
    from gcs.link.connection import Link

Progress = Callable[[int, int], None]
"""``progress(received, total)``; ``total`` is 0 until the vehicle has said how many."""

PARAM_ID_LEN = 16


@dataclass(frozen=True)
class ParamPolicy:
    """Timeouts (clock seconds) and retries of the parameter protocol."""

    timeout: float = 1.0
    """Per-attempt wait for the PARAM_VALUE answering a read or a set."""
    attempts: int = 3
    list_quiet: float = 0.5
    """During a list: this long without a new parameter ends a round (then gaps are re-read)."""
    list_timeout: float = 60.0
    list_batch: int = 32
    """At most this many missing indices re-requested per round."""


DEFAULT_PARAM_POLICY = ParamPolicy()


def _check_name(state: VehicleState, name: str) -> bytes:
    b = name.encode("ascii", "strict")
    if not 0 < len(b) <= PARAM_ID_LEN:
        raise ParamError(state.name, name, f"names are 1..{PARAM_ID_LEN} ASCII characters")
    return b


async def param_read(
    link: Link, state: VehicleState, name: str, *, policy: ParamPolicy = DEFAULT_PARAM_POLICY
) -> ParamValue:
    """Read one parameter by name (PARAM_REQUEST_READ, retried)."""
    bname = _check_name(state, name)
    with MessageWaiter(link, state, "PARAM_VALUE", lambda m: _pid(m) == name) as waiter:
        for _ in range(policy.attempts):
            link.send(
                link.mav.param_request_read_encode(state.sysid, state.compid, bname, -1), state
            )
            if await waiter.wait(policy.timeout) is not None:
                return state.params[name]
    raise ParamError(
        state.name, name, f"no PARAM_VALUE after {policy.attempts} requests (unknown name?)"
    )


async def param_set(
    link: Link,
    state: VehicleState,
    name: str,
    value: float,
    *,
    param_type: int | None = None,
    allow_armed: bool = False,
    policy: ParamPolicy = DEFAULT_PARAM_POLICY,
) -> ParamValue:
    """Write a parameter and return the value the vehicle confirms in PARAM_VALUE.

    The type is the one the vehicle reported (read first when not cached) unless given.
    Refuses on an armed vehicle unless ``allow_armed``. Raises ``ParamError`` if the vehicle
    answers with another value (it refused or clamped the write).
    """
    bname = _check_name(state, name)
    if state.armed and not allow_armed:
        raise ParamError(state.name, name, "refusing to write a parameter on an armed vehicle")
    if param_type is None:
        cached = state.params.get(name)
        param_type = cached.type if cached else (await param_read(link, state, name)).type
    try:
        wire = encode_param(value, param_type, state.param_encoding)
    except ValueError as e:
        raise ParamError(state.name, name, str(e)) from None
    with MessageWaiter(link, state, "PARAM_VALUE", lambda m: _pid(m) == name) as waiter:
        for _ in range(policy.attempts):
            link.send(
                link.mav.param_set_encode(state.sysid, state.compid, bname, wire, param_type),
                state,
            )
            if await waiter.wait(policy.timeout) is None:
                continue
            got = state.params[name]
            if not same_value(float(got.value), float(value), param_type):
                raise ParamError(state.name, name, f"wrote {value!r}, vehicle holds {got.value!r}")
            return got
    raise ParamError(state.name, name, f"no PARAM_VALUE after {policy.attempts} writes")


async def param_list(
    link: Link,
    state: VehicleState,
    *,
    progress: Progress | None = None,
    policy: ParamPolicy = DEFAULT_PARAM_POLICY,
) -> dict[str, ParamValue]:
    """Every parameter of the vehicle (PARAM_REQUEST_LIST, then missing indices re-read).

    Raises ``ParamError`` naming how many indices are still missing at ``list_timeout``.
    """
    clock = link.clock
    by_index: dict[int, ParamValue] = {}
    total = 0
    last_new = clock.now()

    def on_value(_s: VehicleState, m: object) -> None:
        nonlocal total, last_new
        pv = state.params.get(_pid(m))
        if pv is None or not 0 <= pv.index < pv.count:
            return  # an answer to a set/read by name outside the list (index 65535)
        total = pv.count
        if pv.index not in by_index:
            by_index[pv.index] = pv
            last_new = clock.now()
            if progress is not None:
                progress(len(by_index), total)

    unsubscribe = link.subscribe("PARAM_VALUE", on_value, sysid=state.sysid)
    try:
        deadline = clock.now() + policy.list_timeout
        link.send(link.mav.param_request_list_encode(state.sysid, state.compid), state)
        requests = 1
        while clock.now() < deadline:
            if total and len(by_index) >= total:
                return {pv.name: pv for pv in sorted(by_index.values(), key=lambda p: p.index)}
            await clock.sleep(min(0.05, policy.list_quiet / 4))
            if clock.now() - last_new < policy.list_quiet:
                continue
            last_new = clock.now()  # a round: ask again, then give it list_quiet to answer
            if not total:
                if requests >= policy.attempts:
                    break
                link.send(link.mav.param_request_list_encode(state.sysid, state.compid), state)
                requests += 1
                continue
            missing = [i for i in range(total) if i not in by_index][: policy.list_batch]
            for i in missing:
                link.send(
                    link.mav.param_request_read_encode(state.sysid, state.compid, b"", i), state
                )
    finally:
        unsubscribe()
    if not total:
        raise ParamError(state.name, "*", f"no PARAM_VALUE after {requests} list requests")
    raise ParamError(
        state.name,
        "*",
        f"list incomplete: {total - len(by_index)} of {total} parameters missing "
        f"after {policy.list_timeout:g} s",
    )


def _pid(m: object) -> str:
    pid = getattr(m, "param_id", "")
    s = pid if isinstance(pid, str) else bytes(pid).decode("ascii", "replace")
    return s.rstrip("\x00")
