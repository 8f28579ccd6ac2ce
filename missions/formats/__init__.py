"""Mission files by suffix: `.waypoints` (QGC WPL 110) and `.plan` (QGroundControl JSON).

A `.plan` holds mission, geofence and rally points in one file. WPL holds one list per file, so
fence and rally travel next to the mission as `NAME.fence.waypoints` and `NAME.rally.waypoints`
(the files MAVProxy's `fence save` / `rally save` write); reading `NAME.waypoints` picks them up,
and writing a set without one removes a side file left from an earlier set.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from missions.formats import wpl
from missions.formats.errors import MissionFileError
from missions.items import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, MissionSet, RawItem

__all__ = ["MissionFileError", "read_mission_file", "write_mission_file", "SUFFIXES"]

SUFFIXES = (".waypoints", ".plan")  # mission files, by the suffix other tools know them by


def read_mission_file(path: str | os.PathLike[str]) -> MissionSet:
    """Read a mission file (and its fence/rally side files); MissionFileError names line and field."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".waypoints":
        return _read_wpl_set(path)
    if suffix == ".plan":
        from missions.formats import qgc_plan

        try:
            return qgc_plan.parse(_read_text(path))
        except MissionFileError as exc:
            raise exc.with_source(str(path)) from None
    raise MissionFileError(f"unknown mission file type {suffix!r}; expected one of {', '.join(SUFFIXES)}",
                           field="suffix", source=str(path))


def write_mission_file(
    path: str | os.PathLike[str], mission_set: MissionSet, **options: object
) -> list[Path]:
    """Write mission_set to path (format from the suffix); returns every file written.

    Options go to the format's dump (for `.plan`: firmware_type, vehicle_type, cruise_speed_m_s,
    hover_speed_m_s, home). Each file is written to a temporary name and renamed, so a failure
    never leaves half a file behind.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".waypoints":
        if options:
            raise TypeError(f".waypoints takes no options, got {', '.join(options)}")
        written = [(path, wpl.dump(mission_set.mission))]
        stale = []
        for kind, items in (("fence", mission_set.fence), ("rally", mission_set.rally)):
            if items:
                written.append((_side_file(path, kind), wpl.dump(items)))
            elif _side_file(path, kind).exists():
                # reading NAME.waypoints picks its side files up: one left from an earlier set
                # would join this mission
                stale.append(_side_file(path, kind))
    elif suffix == ".plan":
        from missions.formats import qgc_plan

        written = [(path, qgc_plan.dump(mission_set, **options))]  # type: ignore[arg-type]
    else:
        raise MissionFileError(f"unknown mission file type {suffix!r}; expected one of {', '.join(SUFFIXES)}",
                               field="suffix", source=str(path))
    _write_all(written, remove=stale if suffix == ".waypoints" else [])
    return [target for target, _ in written]


def write_text_atomic(path: Path, text: str) -> None:
    _write_all([(path, text)])


def _write_all(files: list[tuple[Path, str]], remove: list[Path] | None = None) -> None:
    """All files or none: every one is staged beside its target before any is moved into place;
    the files in `remove` are moved aside first and only deleted once all the rest is in place."""
    staged: list[tuple[str, Path]] = []
    aside: list[tuple[str, Path]] = []
    try:
        for target, text in files:
            staged.append((_stage(target, text), target))
        for old in remove or []:
            parked = f"{old.parent / ('.' + old.name)}.{os.getpid()}.old"
            os.replace(old, parked)
            aside.append((parked, old))
        for tmp, target in staged:
            os.replace(tmp, target)
    except BaseException:
        for tmp, _target in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
        for parked, old in aside:
            os.replace(parked, old)
        raise
    for parked, _old in aside:
        os.unlink(parked)


def _stage(path: Path, text: str) -> str:
    """`text` in a temporary file beside `path` (same folder, so the rename is atomic)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent or ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        # mkstemp makes the file private (0600); a mission file gets the mode any new file would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
    except BaseException:
        os.unlink(tmp)
        raise
    return tmp


def _read_wpl_set(path: Path) -> MissionSet:
    lists: dict[str, tuple[RawItem, ...]] = {"mission": (), "fence": (), "rally": ()}
    main = _parse_wpl(path)
    lists[_slot(main)] = tuple(main)
    if not path.stem.lower().endswith((".fence", ".rally")):  # not a side file read on its own
        for kind in ("fence", "rally"):
            side = _side_file(path, kind)
            if side.exists():
                items = _parse_wpl(side)
                if items and _slot(items) != kind:
                    raise MissionFileError(f"holds {_slot(items)} items, not {kind} items",
                                           line=2, field="COMMAND", source=str(side))
                lists[kind] = tuple(items)
    return MissionSet(**lists)


def _parse_wpl(path: Path) -> list[RawItem]:
    try:
        return wpl.parse(_read_text(path))
    except MissionFileError as exc:
        raise exc.with_source(str(path)) from None


def _slot(items: list[RawItem]) -> str:
    kind = items[0].mission_type if items else 0
    return {MISSION_TYPE_FENCE: "fence", MISSION_TYPE_RALLY: "rally"}.get(kind, "mission")


def _side_file(path: Path, kind: str) -> Path:
    return path.with_name(f"{path.stem}.{kind}{path.suffix}")


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise MissionFileError(f"not UTF-8 text ({exc.reason})", source=str(path)) from None
