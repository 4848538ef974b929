"""sitl: a pure-Python MAVLink 2 quadcopter simulator with PX4 and ArduPilot personalities."""

import os

os.environ.setdefault("MAVLINK20", "1")
