"""An autopilot the GCS cannot fly, and where a vehicle's strategy is attached.

``UnknownStrategy`` is the null object ``strategy_for`` returns instead of ``None``: its
capabilities are the safe ones (not flyable, every procedure refused before a packet is sent,
never PX4's conventions). The HEARTBEAT handler stores data only; ``attach_strategy`` puts the
strategy on the state where the vehicle is validated.
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.config.signing import SigningConfig
from gcs.link import (
    STRATEGIES,
    LinkError,
    LinkManager,
    PreconditionFailed,
    Px4Strategy,
    SigningFailed,
    UnknownStrategy,
    VehicleState,
    WrongAutopilot,
    attach_strategy,
    strategy_for,
)
from gcs.link.vehicle_state import UNIDENTIFIED
from spacetime.clock import ScaledClock
from tests.test_link_peer import PeerVehicle, free_udp_port, running_peer

_mav = mavutil.mavlink
GENERIC = _mav.MAV_AUTOPILOT_GENERIC
PX4 = _mav.MAV_AUTOPILOT_PX4
APM = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
CUSTOM = _mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
UNFLOWN = st.integers(0, 255).filter(lambda a: a not in STRATEGIES)


class _NoSendLink:
    """A link that fails the test if anything is sent or encoded through it."""

    clock = ScaledClock(1.0)

    @property
    def mav(self) -> Any:
        raise AssertionError("an unknown autopilot got a packet encoded for it")

    def send(self, msg: Any, state: Any) -> None:
        raise AssertionError(f"an unknown autopilot was sent {msg.get_type()}")

    def subscribe(self, *a: Any, **k: Any) -> Any:
        raise AssertionError("an unknown autopilot was asked for something")


def _heartbeat(state: VehicleState, autopilot: int, custom_mode: int = 0, t: float = 0.0) -> None:
    m = _mav.MAVLink_heartbeat_message(
        _mav.MAV_TYPE_QUADROTOR, autopilot, CUSTOM, custom_mode, _mav.MAV_STATE_STANDBY, 3
    )
    m._header = _mav.MAVLink_header(m.id, srcSystem=state.sysid, srcComponent=1)
    assert state.handle(m, t)


@given(autopilot=UNFLOWN, custom_mode=st.integers(0, 2**32 - 1))
@example(autopilot=GENERIC, custom_mode=Px4Strategy().custom_mode("OFFBOARD"))
def test_an_unknown_autopilot_refuses_every_procedure_before_sending(
    autopilot: int, custom_mode: int
) -> None:
    s = strategy_for(autopilot)
    assert isinstance(s, UnknownStrategy) and not s.flyable and s.autopilot == autopilot
    # its telemetry still reads, by number: a PX4 OFFBOARD number is not taken for OFFBOARD
    assert s.decode_mode(CUSTOM, custom_mode) == f"custom {custom_mode}"
    assert s.param_encoding == "c_cast" and not s.takeoff_param7_amsl
    assert s.external_mode not in Px4Strategy.MODES and s.land_mode not in Px4Strategy.MODES
    state = VehicleState("zulu", 9)
    _heartbeat(state, autopilot, custom_mode)
    link: Any = _NoSendLink()

    async def each() -> list[str]:
        said = []
        for call in (
            s.arm(link, state),
            s.arm(link, state, force=True),
            s.disarm(link, state),
            s.takeoff(link, state, 2.0),
            s.start_offboard(link, state),
            s.land(link, state),
            s.hold(link, state),
            s.return_to_launch(link, state),
            s.set_mode(link, state, "OFFBOARD"),
            s.refresh_setpoint_timeout(link, state),
        ):
            with pytest.raises(WrongAutopilot) as err:
                await call
            said.append(str(err.value))
        return said

    for text in asyncio.run(each()):
        assert "'zulu'" in text and "px4 or ardupilot" in text and "\n" not in text
    with pytest.raises(ValueError, match="OFFBOARD"):
        s.set_mode_params("OFFBOARD")


def test_the_heartbeat_handler_stores_data_only_and_validation_attaches() -> None:
    state = VehicleState("alpha", 1)
    with pytest.raises(PreconditionFailed, match=r"'alpha'.*no heartbeat"):
        attach_strategy(state)
    offboard = Px4Strategy().custom_mode("OFFBOARD")
    _heartbeat(state, PX4, offboard)
    assert state.strategy is UNIDENTIFIED and state.mode == f"custom {offboard}"
    first = attach_strategy(state)
    assert isinstance(first, Px4Strategy) and state.strategy is first
    assert state.mode == "OFFBOARD" and state.param_encoding == "bytewise"
    _heartbeat(state, PX4, offboard, t=1.0)
    assert attach_strategy(state) is first  # the same autopilot keeps what it has learnt
    _heartbeat(state, GENERIC, offboard, t=2.0)
    assert state.strategy is first  # the handler still does not choose ...
    unknown = attach_strategy(state)  # ... validation does, and it is not PX4 any more
    assert isinstance(unknown, UnknownStrategy) and state.strategy is unknown
    assert state.mode == f"custom {offboard}" and state.param_encoding == "c_cast"


@pytest.mark.parametrize("expected", [None, "px4"])
def test_an_unknown_autopilot_is_refused_at_connect_with_one_line(expected: str | None) -> None:
    pv = PeerVehicle(5, autopilot=GENERIC)

    async def main() -> None:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(10.0))
        veh = mgr.add_vehicle("echo", f"udpin:127.0.0.1:{port}", pv.sysid, expected)
        async with mgr, running_peer([pv], connect_to=port):
            with pytest.raises(WrongAutopilot) as err:
                await mgr.wait_connected(10)
            text = str(err.value)
            assert text.count("\n") == 0 and "'echo'" in text and "MAV_AUTOPILOT_GENERIC" in text
            with pytest.raises(WrongAutopilot):
                await veh.arm()
            with pytest.raises(WrongAutopilot):
                veh.setpoint_timeout  # noqa: B018 (the property is the check)
            assert not pv.received_of("COMMAND_LONG")  # nothing was ever asked of it

    asyncio.run(main())


def test_a_signing_key_gone_by_flight_time_is_a_link_error(tmp_path: Path) -> None:
    key_file = tmp_path / "swarm.key"
    key_file.write_text("ab" * 32)
    cfg = SigningConfig(key_file=str(key_file))  # read (and checked) with the mission
    key_file.unlink()
    mgr = LinkManager(ScaledClock(1.0))
    with pytest.raises(SigningFailed) as err:
        mgr.start_signing(cfg)
    assert isinstance(err.value, LinkError) and "swarm.key" in str(err.value)
    assert "ab" * 4 not in str(err.value)
