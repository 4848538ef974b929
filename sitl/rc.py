"""A safety pilot's transmitter: when the pilot flips the mode switch, moves the sticks, hits
the kill switch, or the radio link drops (``vehicles.NAME.sim.rc``).

The pilot's actions are scheduled in sim time; ``RcModel.due`` hands each to the vehicle once,
and the vehicle's personality decides what the firmware does with it (``sitl.vehicle``):

- ``mode_switch``: the pilot selects Position (PX4) / Loiter (ArduPilot) on the transmitter.
- ``sticks``: the pilot moves the sticks. PX4 leaves Offboard for Position when
  ``COM_RC_OVERRIDE`` bit 1 is set; ArduPilot ignores the sticks in Guided.
- ``kill``: the kill switch stops the motors in the air (the vehicle disarms and falls).
- ``loss``: the transmitter goes silent. PX4 runs ``NAV_RCL_ACT`` after ``COM_RC_LOSS_T``
  unless ``COM_RCL_EXCEPT`` bit 2 exempts Offboard; ArduPilot runs ``FS_THR_ENABLE`` unless
  ``FS_OPTIONS`` bit 2 lets Guided continue.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from spacetime.loader import FrozenModel

RcAction = Literal["mode_switch", "sticks", "kill", "loss"]
ACTIONS: tuple[RcAction, ...] = ("mode_switch", "sticks", "kill", "loss")


class RcSim(FrozenModel):
    """A transmitter bound to the vehicle and what its pilot does, in sim seconds (none = never)."""

    mode_switch_at_s: float | None = Field(
        default=None, ge=0, description="the pilot switches to Position/Loiter, s"
    )
    sticks_at_s: float | None = Field(
        default=None, ge=0, description="the pilot moves the sticks, s"
    )
    kill_at_s: float | None = Field(default=None, ge=0, description="the kill switch is hit, s")
    loss_at_s: float | None = Field(
        default=None, ge=0, description="the transmitter's signal is lost, s"
    )


class RcModel:
    """The pilot's scheduled actions; each is due once."""

    def __init__(self, cfg: RcSim) -> None:
        self.cfg = cfg
        self.lost_since: float | None = None  # sim time the signal went, while lost
        self._done: set[RcAction] = set()

    def due(self, now: float) -> list[RcAction]:
        out: list[RcAction] = []
        for action in ACTIONS:
            at = getattr(self.cfg, f"{action}_at_s")
            if at is not None and now >= at and action not in self._done:
                self._done.add(action)
                out.append(action)
        if "loss" in out:
            self.lost_since = now
        return out
