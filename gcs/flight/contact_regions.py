"""The squares a radar contact stands for: as it is, as it counts for "in the way", and as it is
avoided by a re-plan (thesis 3.9: an obstacle of unknown shape is a square around the contact)."""

from __future__ import annotations

from collections.abc import Iterable

from gcs.contacts import Contact, square
from gcs.flight.ports import Polygon, State
from gcs.flight.settings import ReplanSettings


def half_size(c: Contact, settings: ReplanSettings) -> float:
    """The contact's own size when its sensor reports one, else the configured default."""
    return c.half_size if c.half_size is not None else settings.contact_half_size


def true_squares(contacts: Iterable[Contact], settings: ReplanSettings) -> list[Polygon]:
    return [square(k.position, half_size(k, settings)) for k in contacts]


def way_region(c: Contact, settings: ReplanSettings) -> Polygon:
    """In the way: the path comes within half the safety margin of the obstacle. A re-planned
    path keeps the whole margin, so it does not count as in the way of the same contact."""
    return square(c.position, half_size(c, settings) + settings.margin / 2)


def avoid_square(k: Contact, start: State, settings: ReplanSettings, margin: float | None = None) -> Polygon:
    """The contact enlarged by the margin, unless the vehicle will already be inside that margin:
    then only as much of it as leaves the start outside (never less than the obstacle itself,
    so a start inside the true obstacle still fails)."""
    want = settings.margin if margin is None else margin
    half = half_size(k, settings)
    gap = max(abs(start[0] - k.x), abs(start[1] - k.y)) - half  # Chebyshev: squares
    margin = want if gap > want else max(0.0, gap - 1.0)
    return square(k.position, half + margin)
