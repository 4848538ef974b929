"""Preflight audit of the autopilots' configuration (``gcs check``, and ``gcs fly``'s preflight).

``rules`` holds the table of parameter rules per autopilot (data), ``audit`` judges parameters
and identity (pure), ``context`` derives what the mission needs, ``run`` talks to the vehicles
through ``gcs.link`` and applies ``--fix``, ``report`` holds the result and ``audit_passes``.
"""

from gcs.check.report import CheckReport, audit_passes, exit_status

__all__ = ["CheckReport", "audit_passes", "exit_status"]
