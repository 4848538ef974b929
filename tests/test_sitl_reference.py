"""The simulator's reference tables: committed, equal to what the recordings give, and served.

The tables (``sitl/reference/*.json.gz``) are built by ``sitl/reference/build.py`` from
``../shared/golden`` (beside the repository, as CI has it); the simulator reads only them.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
from pymavlink import mavutil

from sitl import reference
from sitl.params import ARDUPILOT_PARAMS, PX4_PARAMS, ParamSpec, ParamStore
from sitl.reference import build
from sitl.reference.overrides import OVERRIDES

M = mavutil.mavlink
GOLDEN = Path(__file__).resolve().parents[1].parent / "shared" / "golden"
needs_golden = pytest.mark.skipif(
    not GOLDEN.is_dir(), reason=f"recordings not present at {GOLDEN} (../shared/golden)"
)


@needs_golden
@pytest.mark.parametrize("firmware", reference.FIRMWARES)
def test_committed_tables_equal_what_the_recordings_give(firmware: str) -> None:
    built = build.build_table(build.find_folder(GOLDEN, firmware), firmware)
    assert built == reference.table(firmware), (
        f"sitl/reference/{firmware}.json.gz is stale: run "
        "python -m sitl.reference.build ../shared/golden"
    )
    # and byte for byte: the build is deterministic (no timestamps in the gzip)
    committed = Path(build.__file__).parent / f"{firmware}.json.gz"
    assert build.encode(built) == committed.read_bytes()


@needs_golden
def test_the_build_refuses_a_folder_without_recordings(tmp_path: Path) -> None:
    (tmp_path / "px4-1.16.0-sih").mkdir()
    assert build.main([str(tmp_path), "--check"]) == 2
    assert build.main([str(tmp_path / "nowhere")]) == 2


@pytest.mark.parametrize(
    ("firmware", "table", "count"),
    [("px4", PX4_PARAMS, 904), ("ardupilot", ARDUPILOT_PARAMS, 1349)],
)
def test_personality_tables_are_the_recorded_ones(
    firmware: str, table: tuple[ParamSpec, ...], count: int
) -> None:
    t = reference.table(firmware)
    assert t["params"]["count"] == count == len(reference.params(firmware))
    overridden = {o.name for o in OVERRIDES[firmware]}
    served = {s.name: s for s in table}
    for name, value, ptype in reference.params(firmware):
        if name in overridden:
            continue
        spec = served[name]
        assert spec.type == ptype
        assert spec.default == value or (math.isnan(spec.default) and math.isnan(value))
    for o in OVERRIDES[firmware]:
        assert o.reason.strip(), f"override {o.name} needs a reason"
        assert served[o.name].default == o.value
    assert len(served) == count + sum(1 for o in OVERRIDES[firmware] if o.type is not None)


def test_provenance_names_the_recordings() -> None:
    px4, ap = reference.table("px4"), reference.table("ardupilot")
    assert px4["provenance"]["version"] == "1.16.0"
    assert ap["provenance"]["version"] == "4.7.0"
    for t in (px4, ap):
        files = t["provenance"]["files"]
        assert "flight-one-vehicle.tlog" in files and len(files["connect-vehicle-1.tlog"]) == 64
        assert t["params"]["source"] in files and t["sequence"]["source"] in files
    # PX4 encodes integers byte-wise, ArduPilot casts them (the tables say which)
    assert px4["params"]["encoding"] == "bytewise" and ap["params"]["encoding"] == "c_cast"
    assert (
        "MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE"
        in px4["autopilot_version"]["capability_flags"]
    )
    # the sequence holds arm and disarm, each ACKed
    for t in (px4, ap):
        acks = [e for e in t["sequence"]["events"] if e["msg"] == "COMMAND_ACK"]
        arm = [e for e in acks if e["command"] == M.MAV_CMD_COMPONENT_ARM_DISARM]
        assert len(arm) >= 2 and all(e["result"] == M.MAV_RESULT_ACCEPTED for e in arm)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, -1e38, 1e38, -5.0])
def test_px4_stores_what_param_set_sends_and_ardupilot_refuses_non_finite(value: float) -> None:
    px4 = ParamStore(PX4_PARAMS, bytewise=True, stores_nonfinite=True)
    got = px4.set("COM_OF_LOSS_T", value)
    f32 = struct.unpack("<f", struct.pack("<f", value))[0]  # what the firmware's float holds
    assert got == f32 or (math.isnan(got) and math.isnan(value))
    ap = ParamStore(ARDUPILOT_PARAMS, bytewise=False, stores_nonfinite=False)
    before = ap.get("GUID_TIMEOUT")
    if math.isfinite(value):
        assert ap.set("GUID_TIMEOUT", value) == pytest.approx(value, rel=1e-6)
    else:
        with pytest.raises(ValueError, match="finite"):
            ap.set("GUID_TIMEOUT", value)
        assert ap.get("GUID_TIMEOUT") == before


def test_ardupilot_integers_convert_as_ap_param_set_float() -> None:
    ap = ParamStore(ARDUPILOT_PARAMS, bytewise=False)
    # AP_Param::set_float: add 0.01 away from zero, clamp to the type, truncate
    assert ap.set("FS_GCS_ENABLE", 2.7) == 2.0
    assert ap.set("FS_GCS_ENABLE", 2.995) == 3.0
    assert ap.set("FS_GCS_ENABLE", -1.5) == -1.0
    assert ap.set("FS_GCS_ENABLE", 1e38) == 127.0  # INT8
    with pytest.raises(ValueError):
        ap.set("FS_GCS_ENABLE", math.nan)


@pytest.mark.parametrize("autopilot", reference.FIRMWARES)
def test_parameter_list_goes_at_the_recorded_pace(autopilot: str) -> None:
    from sitl.config import VehicleSim
    from sitl.fleet import Fleet, VehicleSpec
    from sitl.testing import as_received, run_for
    from spacetime.clock import ManualClock

    spec = VehicleSpec("v", autopilot, 1, "udpin:127.0.0.1:1", sim=VehicleSim())
    f = Fleet([spec], clock=ManualClock(), network=False)
    run_for(f, 0.5)
    f.take_sent("v")
    rate = reference.param_list_rate(autopilot)
    f.deliver("v", as_received(M.MAVLink_param_request_list_message(1, 1)))
    run_for(f, 0.2)
    first = [m for m in f.take_sent("v") if m.get_type() == "PARAM_VALUE"]
    assert abs(len(first) - 0.2 * rate) <= 0.02 * rate + 1  # within one physics step
    run_for(f, 3.0)
    rest = [m for m in f.take_sent("v") if m.get_type() == "PARAM_VALUE"]
    indices = [m.param_index for m in first + rest]
    # all, once, in order: the recorded ones and those an override adds (each says why)
    added = [o for o in OVERRIDES[autopilot] if o.type is not None]
    assert indices == list(range(len(reference.params(autopilot)) + len(added)))
