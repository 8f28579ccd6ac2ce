"""Argument types for the command line: a bad number is refused by the parser with a sentence
(`gcs upload: error: argument --attempts: 0 attempts would send nothing ...`), never accepted to
fail later or run forever (a time limit of nan, a timeout of -1)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def _number(text: str, kind: type) -> float:
    try:
        return kind(text)
    except ValueError:
        what = "a whole number" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None


def positive(unit: str) -> Callable[[str], float]:
    """A finite number above 0, e.g. seconds or metres."""
    def parse(text: str) -> float:
        value = _number(text, float)
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"{text} must be a finite number of {unit} above 0")
        return value
    return parse


def non_negative(unit: str) -> Callable[[str], float]:
    """A finite number of 0 or more."""
    def parse(text: str) -> float:
        value = _number(text, float)
        if not math.isfinite(value) or value < 0:
            raise argparse.ArgumentTypeError(f"{text} must be a finite number of {unit}, 0 or more")
        return value
    return parse


def whole(low: int, what: str) -> Callable[[str], int]:
    """A whole number of at least `low`."""
    def parse(text: str) -> int:
        value = int(_number(text, int))
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} {what} is too few; give at least {low}")
        return value
    return parse


SECONDS = positive("seconds")
MILLISECONDS = positive("milliseconds")


def add_transfer_timing(p: argparse.ArgumentParser, prefix: str = "") -> None:
    """The mission-transfer timing options every vehicle-facing command has."""
    p.add_argument("--timeout-ms", type=MILLISECONDS, default=1500,
                   help=f"{prefix}wait for a reply to COUNT/LIST/CLEAR")
    p.add_argument("--item-timeout-ms", type=MILLISECONDS, default=250,
                   help=f"{prefix}wait before re-sending an item step")
    p.add_argument("--retries", type=whole(0, "retries"), default=5,
                   help=f"{prefix}re-sends of one step before giving up")
    p.add_argument("--deadline", type=SECONDS, metavar="S",
                   help=f"{prefix}no single transfer, and no upload with its read-backs, takes longer; "
                        "a failed upload then restores the backup (default: from the item count, the "
                        "measured round trip and the retries)")
