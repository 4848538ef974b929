"""The base of the GCS's errors an operator can act on.

A ``UserError`` means bad input or a setting of the machine (a file, a YAML key, a port in
use, an option value): its message names the place, and the CLI prints it as one or two lines
with exit status 2, never a traceback. Anything else reaching the CLI is a bug in this program.
It derives from ``spacetime.errors.InputError``, which the config loader's ``ConfigError``
(shared with the simulator) derives from too; the CLI reports every ``InputError``.
"""

from __future__ import annotations

from spacetime.errors import InputError


class UserError(InputError):
    """Bad input or environment; the message says what is wrong and where."""


class UsageError(UserError, ValueError):
    """An impossible option value or combination on the command line."""
