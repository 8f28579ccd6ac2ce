"""The planners a live flight re-plans with, and the ladder's rungs (gcs/flight/ladder.py climbs them).

Each takes the vehicle's state and the contacts' polygons and returns a one-UAV plan whose visits
keep the scenario's waypoint ids, or raises ReplanFailed saying why (the ports.Replanner protocol):
the thesis's MILP from the measured state (4.2), the geometric detour, and the receding-horizon
chain (ch. 8) from a hold.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from gcs.flight.ports import Polygon, ReplanFailed, ReplanStatus, Rung, State
from gcs.flight.settings import ReplanSettings
from planning.geometric_detour import detour_plan
from planning.milp import solve
from planning.plan import Plan
from planning.problem import Obstacle, PlannerSettings, Problem
from planning.receding import replan_from_state
from planning.visibility import NoPathError


def _for_start(planner: PlannerSettings, speed: float, v_min: float) -> PlannerSettings:
    """Airborne the vehicle holds its minimum speed from the first step; still on the ground (a
    contact before take-off) it gets the scenario's take-off phase."""
    return dataclasses.replace(planner, takeoff_steps=0 if speed >= v_min else planner.takeoff_steps)


def _remaining(problem: Problem, visited: frozenset[int]) -> list[int]:
    """Scenario ids of the waypoints still to visit, in scenario order."""
    return [i for i in range(len(problem.waypoints)) if i not in visited]


def _with_scenario_ids(plan: Plan, ids: Sequence[int]) -> Plan:
    """A one-UAV plan over the remaining waypoints, its visits renamed to scenario waypoint ids."""
    (path,) = plan.uavs
    visits = tuple(dataclasses.replace(v, waypoint=ids[v.waypoint]) for v in path.visits)
    return dataclasses.replace(plan, uavs=(dataclasses.replace(path, visits=visits),))


class MilpReplanner:
    """Re-plan one UAV from a given state around extra polygons, as thesis 4.2 does: the same MILP,
    the vehicle's state as the new start, and the detected obstacles added.

    `bank_deg`: the emergency rung of the fallback ladder plans with the turn the autopilot can
    really fly (its bank limit) instead of the scenario's f_max, which is a comfort limit: a
    contact seen late may leave room only for the harder turn."""

    def __init__(self, problem: Problem, uav_index: int, *, time_limit: float = 5.0,
                 bank_deg: float | None = None) -> None:
        self.problem = problem
        self.uav_index = uav_index
        self.time_limit = time_limit
        if bank_deg is not None:
            v = problem.vehicle
            f = v.force_for_bank(bank_deg)
            self.problem = dataclasses.replace(problem, vehicle=dataclasses.replace(v, f_max=max(v.f_max, f)))

    def __call__(self, start: State, avoid: Sequence[Polygon], time_limit: float | None = None,
                 visited: frozenset[int] = frozenset()) -> Plan:
        """`visited`: scenario waypoint ids already flown past; the plan's visits keep those ids."""
        limit = self.time_limit if time_limit is None else time_limit
        x, y, vx, vy = start
        v = self.problem.vehicle
        # The autopilot may fly faster than the planner's model allows (its own cruise speed);
        # the MILP's speed polygon must contain the start, so scale into it.
        inner = 0.98 * v.v_max_inner
        speed = math.hypot(vx, vy)
        if speed > inner:
            vx, vy = vx * inner / speed, vy * inner / speed
        uav = dataclasses.replace(self.problem.uavs[self.uav_index], start=(x, y, vx, vy))
        obstacles = (*self.problem.known_obstacles,
                     *(Obstacle(polygon=tuple(p), name=f"contact {i}") for i, p in enumerate(avoid)))
        planner = dataclasses.replace(_for_start(self.problem.planner, speed, v.v_min),
                                      time_limit=self.time_limit)
        ids = _remaining(self.problem, visited)
        sub = dataclasses.replace(self.problem, uavs=(uav,), obstacles=obstacles, planner=planner,
                                  waypoints=tuple(self.problem.waypoints[i] for i in ids))
        inside = sub.obstacle_containing((x, y))
        if inside is not None:
            raise ReplanFailed(ReplanStatus.INFEASIBLE,
                               f"the vehicle at ({x:.0f}, {y:.0f}) is already inside the "
                               f"safety region of {obstacles[inside].name or 'an obstacle'}")
        # The incumbent at the time limit is taken: a feasible plan now beats an optimal one late.
        plan = solve(sub, time_limit=limit)
        if not plan.status.usable or not plan.uavs:
            why = plan.extra.get("infeasible_reason") or f"solver status {plan.status}"
            raise ReplanFailed(ReplanStatus(plan.status), why)
        return _with_scenario_ids(plan, ids)


class DetourPlanner:
    """The geometric rung of the ladder: no MILP, the visibility-graph shortest route to the goal
    around the (enlarged) polygons, entered by the hard turn the vehicle can fly now, at its
    present speed; the autopilot turns the route's corners (away from the obstacles)."""

    def __init__(self, problem: Problem, uav_index: int, *, max_bank_deg: float = 45.0) -> None:
        self.problem = problem
        self.uav_index = uav_index
        self.max_bank_deg = max_bank_deg

    def __call__(self, start: State, avoid: Sequence[Polygon], time_limit: float | None = None,
                 visited: frozenset[int] = frozenset()) -> Plan:
        uav = self.problem.uavs[self.uav_index]
        if uav.target is None or len(visited) < len(self.problem.waypoints):
            raise ReplanFailed(ReplanStatus.INFEASIBLE,
                               "a detour needs a goal and no waypoints left to visit")
        polys = [*(o.polygon for o in self.problem.known_obstacles), *avoid]
        try:
            plan = detour_plan(start, uav.target, polys, dt=self.problem.planner.dt, home=self.problem.home,
                               altitude=self.problem.vehicle.altitude, name=uav.name,
                               max_bank_deg=self.max_bank_deg)
        except NoPathError as exc:
            raise ReplanFailed(ReplanStatus.INFEASIBLE, f"no detour: {exc}") from None
        # The operating area is the vehicle's inclusion fence: a detour out of it would end in a
        # fence breach (ArduPlane: RTL straight home, through whatever the radar found).
        b = self.problem.bounds
        samples = plan.uavs[0].samples if b is not None else ()
        outside = next((s for s in samples if not b.contains((s.x, s.y))), None)
        if outside is not None:
            raise ReplanFailed(ReplanStatus.INFEASIBLE,
                               f"the detour leaves the operating area (the inclusion fence) at "
                               f"({outside.x:.0f}, {outside.y:.0f})")
        return plan


class RecedingReplanner:
    """Chained short-horizon MILPs with a visibility-graph cost-to-go (thesis ch. 8,
    planning/receding.py): a route to the goal of any length, where one MILP over the whole way
    would need a longer horizon than it can solve in time. Too slow to race a contact, so the
    ladder uses it from a hold."""

    def __init__(self, problem: Problem, uav_index: int, *, horizon_steps: int = 12, execute_steps: int = 4,
                 time_limit_per_solve: float = 1.0) -> None:
        self.problem = dataclasses.replace(problem, uavs=(problem.uavs[uav_index],))
        self.horizon_steps = horizon_steps
        self.execute_steps = execute_steps
        self.time_limit_per_solve = time_limit_per_solve

    def __call__(self, start: State, avoid: Sequence[Polygon], time_limit: float | None = None,
                 visited: frozenset[int] = frozenset()) -> Plan:
        planner = _for_start(self.problem.planner, math.hypot(start[2], start[3]), self.problem.vehicle.v_min)
        problem = dataclasses.replace(self.problem, planner=planner)
        contacts = [Obstacle(polygon=tuple(p), name=f"contact {i}") for i, p in enumerate(avoid)]
        plan = replan_from_state(problem, start, contacts, visited=sorted(visited),
                                 horizon_steps=self.horizon_steps, execute_steps=self.execute_steps,
                                 time_limit_per_solve=self.time_limit_per_solve)
        if not plan.status.usable or not plan.uavs:
            raise ReplanFailed(ReplanStatus(plan.status),
                               plan.extra.get("infeasible_reason") or f"status {plan.status}")
        return _with_scenario_ids(plan, _remaining(self.problem, visited))


def rungs(problem: Problem, uav_index: int, settings: ReplanSettings) -> list[Rung]:
    """The fallback rungs after the MILP re-plan: first the geometric detour with a wide margin
    (milliseconds; the autopilot cuts no corner towards the obstacle, but its first turn needs
    room), then the MILP again with the autopilot's full bank and only a metre of margin, for
    the tight places where the wide margin leaves no way; from a hold, also the receding-horizon
    chain."""
    return [
        Rung(name="detour", margin=max(3 * settings.margin, 15.0), time_cap_s=0.2, quick=True,
             planner=DetourPlanner(problem, uav_index, max_bank_deg=settings.max_bank_deg)),
        Rung(name="milp_full_bank", margin=1.0, time_cap_s=0.5 * settings.budget_s,
             planner=MilpReplanner(problem, uav_index, bank_deg=settings.max_bank_deg)),
        # From a hold only: routes longer than one horizon (or the MILP's time) can reach.
        Rung(name="receding", time_cap_s=10.0, from_hold=True,
             planner=RecedingReplanner(problem, uav_index)),
    ]
