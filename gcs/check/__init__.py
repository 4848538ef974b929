"""Preflight audit of the autopilots' configuration (``gcs check``, and ``gcs fly``'s preflight).

``rules`` holds the table of parameter rules per autopilot (data); ``audit`` judges parameters
and ``identity`` what each vehicle says about itself (both pure, over the types of ``model``,
with ``names`` for enum names and firmware versions); ``context`` derives what the mission
needs; ``run`` talks to the vehicles through ``gcs.link`` and applies ``--fix``; ``report``
holds the result and ``audit_passes``; ``keys_doc`` renders the mission-key table of the
operator's guide.

Preflight use: ``report = await run_check(mission, clock, manager=open_manager)``, then
``audit_passes(report)`` (False on any ``fail`` row) and ``failure_rows(report)``.
"""

from gcs.check.fix import apply_fix
from gcs.check.report import CheckReport, audit_passes, exit_status, failure_rows
from gcs.check.run import CheckSession, run_check

__all__ = [
    "CheckReport",
    "CheckSession",
    "apply_fix",
    "audit_passes",
    "exit_status",
    "failure_rows",
    "run_check",
]
