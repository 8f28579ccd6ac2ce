"""Which formulation levers are on. The benchmark switches them one by one."""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True, kw_only=True)
class Formulation:
    prune: bool = True  # no binaries where reachability says they cannot matter
    tight_big_m: bool = True  # big-M per row from reachable sets; False: the thesis's M = 1000
    min_speed_encoding: str = "log"  # "log": ceil(log2 M) binaries per step; "direction": M (thesis)
    warm_start: bool = True  # MIP start from a time-parameterised visibility route
    # Window-by-window re-optimisation of the warm start (planning/milp/improve.py). Off by default:
    # it spends 40 % of the time limit before the full search, which live re-plans cannot afford;
    # `gcs plan` (offline, quality first) turns it on.
    improve: bool = False
    cuts: bool = True  # visit-fuel and visit-time cuts (planning/milp/cuts.py)
    tour_bound: bool = True  # with cuts: fuel >= the obstacle-free two-waypoint tour's least fuel
    # min fuel: rebuild with the warm start's fuel as a cap on the total velocity change
    fuel_cap: bool = True
    # HiGHS's own sub-MIP heuristics in the search even when a warm start is given
    solver_heuristics: bool = False
    # min time: bisect the horizon instead of searching the one long model (planning/milp/min_time.py)
    horizon_search: bool = True

    @classmethod
    def thesis(cls) -> Formulation:
        """The plain formulation of thesis ch. 3: no pruning, global big-M, one binary per direction."""
        return cls(prune=False, tight_big_m=False, min_speed_encoding="direction", warm_start=False,
                   cuts=False, tour_bound=False, fuel_cap=False, horizon_search=False)

    def describe(self) -> str:
        """Every switch: the levers on, in field order, then the min-speed encoding."""
        on = [f.name for f in fields(self) if f.type in ("bool", bool) and getattr(self, f.name)]
        return "+".join(on + [f"minspeed={self.min_speed_encoding}"])
