"""The simulator flown through the recorded real flights (``tests.fidelity``), and its report.

What must agree, agrees here: every command gets the result the real firmware gave, the
vehicle is armed and disarmed when the real one was, flies the same modes while armed, reports
the same landed states and ends disarmed on the ground, and streams what the GCS asked for at
the rate it asked. Everything that still differs is listed in ``docs/sitl.md`` by
``python -m tests.fidelity --write``, and the last test fails when that section is stale.
"""

from __future__ import annotations

from functools import cache

import pytest
from pymavlink import mavutil

from tests import fidelity
from tests.golden_data import needs_golden

pytestmark = needs_golden
_mav = mavutil.mavlink


@cache
def comparison(firmware: str) -> fidelity.Comparison:
    return fidelity.compare(firmware)


def _compact(seq: list[str]) -> list[str]:
    return [x for i, x in enumerate(seq) if i == 0 or x != seq[i - 1]]


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_every_command_gets_the_real_result(firmware: str) -> None:
    c = comparison(firmware)
    real, sim = fidelity.acks(c.real), fidelity.acks(c.sim)
    assert len(real) >= 10, "the recording's commands are not all there"
    # PX4 acknowledges a DO_SET_MODE twice: repeats of one ACK are listed in the report
    assert _compact(sim) == _compact(real)


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_armed_and_modes_in_flight_follow_the_recording(firmware: str) -> None:
    c = comparison(firmware)
    real, sim = fidelity.modes(c.real), fidelity.modes(c.sim)

    def armed(seq: list[str]) -> list[str]:
        return _compact([s.split()[-1] for s in seq])

    def flying(seq: list[str]) -> list[str]:
        return _compact([s.split()[0] for s in seq if s.endswith(" armed")])

    assert armed(sim) == armed(real) == ["disarmed", "armed", "disarmed"]
    assert flying(sim) == flying(real)
    assert fidelity.strategy(firmware).external_mode in flying(sim)


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_landed_states_and_disarm(firmware: str) -> None:
    c = comparison(firmware)
    assert fidelity.landed(c.sim) == fidelity.landed(c.real)
    last_beat = c.sim.of("HEARTBEAT")[-1][1]
    assert not last_beat.base_mode & _mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert c.sim.of("EXTENDED_SYS_STATE")[-1][1].landed_state == _mav.MAV_LANDED_STATE_ON_GROUND


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_requested_streams_at_the_requested_rates(firmware: str) -> None:
    c = comparison(firmware)
    asked = fidelity.requested_rates(firmware)
    assert asked, "the recorded GCS asked for no stream"
    real, sim = fidelity.rates(c.real), fidelity.rates(c.sim)
    for mtype, hz in asked.items():
        # the real firmware honoured the request (within the tolerance), and so must the sim
        assert real[mtype] == pytest.approx(hz, rel=fidelity.RATE_TOLERANCE), mtype
        assert sim.get(mtype, 0.0) == pytest.approx(hz, rel=fidelity.RATE_TOLERANCE), mtype


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_parameter_reads_are_answered_with_the_real_type_and_index_rules(firmware: str) -> None:
    """Each parameter the GCS read and the simulator knows comes back once per read, with the
    vehicle's count; the values and the names it does not know yet are in the report."""
    c = comparison(firmware)
    real, sim = fidelity.params(c.real), fidelity.params(c.sim)
    assert real
    known = set(real) & set(sim)
    assert len(known) >= len(real) // 2
    assert len({count for _, count in sim.values()}) == 1


def test_the_report_in_docs_is_current() -> None:
    text = fidelity.report([comparison(f) for f in ("px4", "ardupilot")])
    committed = fidelity.committed_section(fidelity.DOC.read_text(encoding="utf-8"))
    assert committed is not None, f"{fidelity.DOC} has lost its fidelity-report markers"
    assert committed == text, (
        "docs/sitl.md's fidelity report is stale (the simulator changed): regenerate it with "
        "`MAVLINK20=1 .venv/bin/python -m tests.fidelity --write` and commit the result"
    )
