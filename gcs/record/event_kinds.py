"""What a flight event means, for the replay timeline's colours: failsafe, safety, recovery, phase.

The texts are the mission runner's notes (``events.log`` lines from ``gcs``), the controller's
tick events and the vehicles' STATUSTEXT (``STATUSTEXT <SEVERITY>: text``).
"""

from __future__ import annotations

import re

FAILSAFE = "failsafe"  # a vehicle held, landed or dropped by a failsafe; a failed mission
SAFETY = "safety"  # the safety filter stepped in, a warning, a retried command
RECOVERED = "recovered"  # a failsafe lifted
PHASE = "phase"  # the flight going as planned: armed, took off, formed up, landed

# (colour, legend text), in legend order
STYLE: dict[str, tuple[str, str]] = {
    FAILSAFE: ("tab:red", "failsafe / abort"),
    SAFETY: ("tab:orange", "safety filter / warning"),
    RECOVERED: ("tab:green", "failsafe lifted"),
    PHASE: ("dimgray", "phase change"),
}

_FAILSAFE = re.compile(
    r": (HOLD|LAND|DROP|TAKEN OVER): |^mission failed|^not landed within|LAND not confirmed"
    r"|: landing \((?!mission end\))|\babort"  # a landing for any other reason is a failsafe's
)
_SAFETY = re.compile(
    r"geofence breach|separation below|temporarily rejected|; trying again|setpoint not sent"
    r"|audit \(not enforced"
)
_STATUSTEXT = re.compile(r"^STATUSTEXT (?P<severity>[A-Z]+): ")
_SEVERE = frozenset({"EMERGENCY", "ALERT", "CRITICAL", "ERROR"})


def event_kind(text: str) -> str:
    """The kind of one event text (see the module docstring for where the texts come from)."""
    m = _STATUSTEXT.match(text)
    if m:
        sev = m.group("severity")
        return FAILSAFE if sev in _SEVERE else SAFETY if sev == "WARNING" else PHASE
    if ": RESUME: " in text:
        return RECOVERED
    if _FAILSAFE.search(text):
        return FAILSAFE
    if _SAFETY.search(text):
        return SAFETY
    return PHASE


def on_timeline(who: str, text: str) -> bool:
    """Whether an events.log line belongs on the timeline: the ground's notes, and STATUSTEXT
    of WARNING or worse (routine vehicle chatter, one line per vehicle, would bury the rest)."""
    if who == "gcs":
        return True
    return event_kind(text) in (FAILSAFE, SAFETY)
