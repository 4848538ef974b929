"""The one error type of the recording package."""

from __future__ import annotations


class RecordingError(OSError):
    """A log or flight folder cannot be written or read; the message names the path."""
