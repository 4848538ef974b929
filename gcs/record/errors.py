"""The one error type of the recording package."""

from __future__ import annotations

from gcs.errors import UserError


class RecordingError(UserError, OSError):
    """A log or flight folder cannot be written or read; the message names the path."""
