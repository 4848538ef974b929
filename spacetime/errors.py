"""The base of every error an operator can act on, shared by the station and the simulator.

An ``InputError`` means bad input or a setting of the machine (a file, a YAML key): its
message names the place. The GCS's ``gcs.errors.UserError`` derives from it, and the CLI's one
error path reports any ``InputError`` as one or two lines with exit status 2.
"""

from __future__ import annotations


class InputError(Exception):
    """Bad input or environment; the message says what is wrong and where."""
