"""Missions that look like what the planner produces: home, takeoff, waypoints with radii, speed changes;
a fence and rally points. What `--preload` puts on the simulated vehicle at boot, and what the
transfer tests and benchmark send it."""

from __future__ import annotations

from missions.items import RawItem


def survey_mission(n: int, lat: float = 67.28, lon: float = 14.40) -> tuple[RawItem, ...]:
    """n items (n >= 3): home, takeoff, waypoints (frame 6, fractional radii and altitudes), an
    occasional DO_CHANGE_SPEED, and RTL last."""
    if n < 3:
        raise ValueError("a survey mission needs at least 3 items")
    lat7, lon7 = round(lat * 1e7), round(lon * 1e7)
    out = [
        RawItem(seq=0, frame=0, command=16, current=1, x=lat7, y=lon7, z=0.0),
        RawItem(seq=1, frame=3, command=22, param1=15.0, x=lat7, y=lon7, z=40.0),
    ]
    for seq in range(2, n - 1):
        if seq % 50 == 0:
            out.append(RawItem(seq=seq, frame=2, command=178, param1=0.0, param2=18.5, param3=-1.0))
            continue
        out.append(RawItem(
            seq=seq, frame=6, command=16, param2=2.4 + (seq % 7) * 0.3, param3=0.0,
            x=lat7 + (seq // 20) * 900, y=lon7 + (seq % 20) * 2100 * (1 if (seq // 20) % 2 else -1),
            z=80.0 + (seq % 13) * 0.337,
        ))
    out.append(RawItem(seq=n - 1, frame=2, command=20))
    return tuple(out)


def square_fence(lat7: int = 672800000, lon7: int = 144000000) -> tuple[RawItem, ...]:
    """An inclusion polygon of 4 vertices, about 1.1 km by 0.8 km around (lat7, lon7)."""
    corners = [(-5000, -9000), (-5000, 9000), (5000, 9000), (5000, -9000)]
    return tuple(RawItem(seq=i, frame=5, command=5001, param1=4.0, x=lat7 + dx, y=lon7 + dy, mission_type=1)
                 for i, (dx, dy) in enumerate(corners))


def rally_points(n: int = 3, lat7: int = 672800000, lon7: int = 144000000) -> tuple[RawItem, ...]:
    """n rally points 100 m apart northwards, 90 m above home."""
    return tuple(RawItem(seq=i, frame=6, command=5100, x=lat7 + 1000 * i, y=lon7, z=90.0, mission_type=2)
                 for i in range(n))
