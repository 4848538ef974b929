"""MAVLink 2 signing: keys that never show, signed packets that verify, SETUP_SIGNING never tapped."""

from __future__ import annotations

import asyncio
import base64
import logging
import os
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError
from pymavlink import mavutil

from gcs.config.signing import SigningConfig, SigningKey, SigningKeyError
from gcs.link import LinkManager
from gcs.link.signing import is_signed, signing_timestamp, verify_signature
from spacetime.clock import ScaledClock
from tests.test_link_peer import PeerVehicle, free_udp_port, running_peer

_mav = mavutil.mavlink
SECRET = bytes(range(100, 132))
HEX = SECRET.hex()


@given(st.binary(min_size=32, max_size=32))
def test_hex_and_base64_give_the_same_key(secret: bytes) -> None:
    a = SigningKey.from_text(secret.hex())
    b = SigningKey.from_text(base64.b64encode(secret).decode())
    c = SigningKey.from_text(base64.urlsafe_b64encode(secret).decode())
    assert a == b == c and a.secret() == secret
    for shown in (repr(a), str(a), f"{a}", f"{a!r}"):
        assert secret.hex() not in shown and "redacted" in shown


def test_bad_keys_say_why_without_the_key() -> None:
    for bad in ("zz" * 32, HEX[:-2], base64.b64encode(SECRET[:16]).decode()):
        with pytest.raises(SigningKeyError) as err:
            SigningKey.from_text(bad)
        assert bad not in str(err.value)
    with pytest.raises(TypeError):
        import pickle

        pickle.dumps(SigningKey(SECRET))


def test_signing_config_key_or_file(tmp_path: Path) -> None:
    cfg = SigningConfig(key=HEX)
    assert cfg.load_key() == SigningKey(SECRET)
    assert HEX not in repr(cfg) and HEX not in str(cfg) and HEX not in cfg.model_dump_json()
    (tmp_path / "swarm.key").write_text(base64.b64encode(SECRET).decode() + "\n")
    cfg2 = SigningConfig.model_validate({"key_file": "swarm.key"}, context={"base_dir": tmp_path})
    assert cfg2.load_key() == SigningKey(SECRET)
    (tmp_path / "raw.key").write_bytes(SECRET)
    assert SigningConfig(key_file=str(tmp_path / "raw.key")).load_key() == SigningKey(SECRET)
    with pytest.raises(ValidationError, match="exactly one of key or key_file"):
        SigningConfig()
    with pytest.raises(ValidationError, match="exactly one"):
        SigningConfig(key=HEX, key_file="x")
    with pytest.raises(ValidationError) as err:
        SigningConfig(key=HEX[:-4] + "zzzz")
    assert HEX[:-4] not in str(err.value)
    with pytest.raises(ValidationError, match=r"no-such\.key"):
        SigningConfig(key_file=str(tmp_path / "no-such.key"))


def test_signed_link_verifies_and_never_leaks_the_key(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG)
    key = SigningKey(SECRET)
    wrong = SigningKey(os.urandom(32))
    tapped: list[tuple[str, bytes]] = []

    async def main() -> None:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(10.0))
        mgr.add_tap(lambda d, raw, t: tapped.append((d, raw)))
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", 1, "px4")
        pv = PeerVehicle(1)
        pv.mav.signing.secret_key = SECRET  # the vehicle signs with the same key
        pv.mav.signing.sign_outgoing = True
        pv.mav.signing.link_id = 3
        pv.mav.signing.timestamp = signing_timestamp(time.time())
        async with mgr, running_peer([pv], connect_to=port) as peer:
            mgr.enable_signing(key, first_link_id=5)
            await veh.wait_heartbeat(10)
            veh.link.send_setup_signing(veh.state, key)
            veh.send_velocity((0.1, 0.0, 0.0))
            await veh.wait_until(lambda s: bool(pv.received_of("SETUP_SIGNING")), 10)
            await veh.wait_until(
                lambda s: bool(pv.received_of("SET_POSITION_TARGET_LOCAL_NED")), 10
            )
            (setup,) = pv.received_of("SETUP_SIGNING")
            assert bytes(setup.secret_key) == SECRET and setup.target_system == 1
            ours = [raw for raw in peer.raw_in if raw[5] == 255]
            assert ours and all(is_signed(raw) for raw in ours)
            assert all(verify_signature(raw, key) for raw in ours)
            assert not any(verify_signature(raw, wrong) for raw in ours)
            assert all(raw[-13] == 5 for raw in ours)  # link id
            assert veh.state.stats.signed > 0 and veh.state.stats.mavlink1 == 0
            for text in (repr(veh.link), repr(veh), repr(veh.state)):
                assert HEX not in text

    asyncio.run(main())
    out_types = {_mav.MAVLink(None).parse_char(raw).get_type() for d, raw in tapped if d == "out"}
    assert "SET_POSITION_TARGET_LOCAL_NED" in out_types and "SETUP_SIGNING" not in out_types
    assert not any(SECRET in raw for _, raw in tapped)  # the key bytes never reach a tap
    logged = "\n".join(r.getMessage() for r in caplog.records)
    assert HEX not in logged and repr(SECRET) not in logged


@pytest.mark.parametrize("accept_unsigned", [False, True])
def test_unsigned_vehicle_rejected_unless_allowed(accept_unsigned: bool) -> None:
    async def main() -> tuple[bool, int]:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(10.0))
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", 1)
        async with mgr, running_peer([PeerVehicle(1)], connect_to=port, heartbeat_hz=50):
            mgr.enable_signing(SigningKey(SECRET), accept_unsigned=accept_unsigned)
            heard = await veh.wait_until(lambda s: s.heartbeat is not None, 1.0)
            return heard, veh.link.unsigned_rejected

    heard, rejected = asyncio.run(main())
    assert heard == accept_unsigned
    assert (rejected > 0) != accept_unsigned


def test_start_signing_gives_each_vehicle_the_key_then_signs() -> None:
    async def main() -> None:
        pa, pb = free_udp_port(), free_udp_port()
        mgr = LinkManager(ScaledClock(10.0))
        a = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{pa}", 1)
        b = mgr.add_vehicle("bravo", f"udpin:127.0.0.1:{pb}", 2)
        va, vb = PeerVehicle(1), PeerVehicle(2)
        async with (
            mgr,
            running_peer([va], connect_to=pa) as peer_a,
            running_peer([vb], connect_to=pb) as peer_b,
        ):
            await mgr.wait_connected(10)
            cfg = SigningConfig(key=HEX, link_id=7, setup_vehicles=True, accept_unsigned=True)
            key = mgr.start_signing(cfg)
            assert key == SigningKey(SECRET)
            a.send_velocity((0, 0, 0))
            b.send_velocity((0, 0, 0))
            got_key = lambda s: all(pv.received_of("SETUP_SIGNING") for pv in (va, vb))  # noqa: E731
            assert await a.wait_until(got_key, 10)
            msgid = _mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED.to_bytes(3, "little")
            for peer in (peer_a, peer_b):
                # MAVLink 2 header: bytes 5, 7..9 are the sender's sysid and the message id
                setpoints = [r for r in peer.raw_in if r[5] == 255 and r[7:10] == msgid]
                assert setpoints and all(verify_signature(r, key) for r in setpoints)
            ids = {a.link.mav.signing.link_id, b.link.mav.signing.link_id}
            assert ids == {7, 8}  # one link id per link

    asyncio.run(main())
