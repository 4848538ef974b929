"""Flight recording and replay: the flight folder, the MAVLink tlog, the controller log.

``folder_layout`` names the files of a flight folder; ``flight_folder`` writes one and owns the
preflight disk checks; ``tlog`` the standard telemetry log of all MAVLink traffic;
``controller_log`` the per-tick record of the control loop (``records.TickRecord``); ``replay``,
``rerun``, ``plots`` and the ``*_metrics`` modules turn those files back into numbers, figures
and what-if comparisons.
"""

from gcs.record.controller_log import ControllerLogWriter, load_controller_log, read_controller_log
from gcs.record.errors import RecordingError
from gcs.record.flight_folder import FlightFolder, check_writable, required_bytes
from gcs.record.records import TickRecord
from gcs.record.tlog import TlogWriter, read_tlog, read_tlog_raw

__all__ = [
    "ControllerLogWriter",
    "FlightFolder",
    "RecordingError",
    "TickRecord",
    "TlogWriter",
    "check_writable",
    "load_controller_log",
    "read_controller_log",
    "read_tlog",
    "read_tlog_raw",
    "required_bytes",
]
