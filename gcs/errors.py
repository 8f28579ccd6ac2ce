"""The error type every `gcs` command turns into a one-sentence message and an exit status."""

from __future__ import annotations


class GcsError(Exception):
    """An expected failure, worded for the operator (no traceback is shown)."""

    exit_status = 1
