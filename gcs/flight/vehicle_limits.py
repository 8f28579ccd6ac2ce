"""The vehicle's own speed and bank limits, read over MAVLink, and the planner's vehicle fitted to
them: a plan the autopilot cannot fly is worse than none.

ArduPlane keeps its airspeeds in AIRSPEED_CRUISE / AIRSPEED_MIN / AIRSPEED_MAX (m/s; before 4.5:
TRIM_ARSPD_CM in cm/s, ARSPD_FBW_MIN / ARSPD_FBW_MAX), its bank limit in ROLL_LIMIT_DEG
(LIM_ROLL_CD in centidegrees before) and its L1 guidance period in NAVL1_PERIOD; PX4 in
FW_AIRSPD_TRIM / FW_AIRSPD_MIN / FW_AIRSPD_MAX and FW_R_LIM. The autopilot clamps a commanded
speed into its own range and flies turns no tighter than its bank limit, whatever the mission says.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from planning.problem import Problem

# (name, scale to SI) in the order tried: the first one the vehicle knows is taken
NAMES: dict[str, dict[str, Sequence[tuple[str, float]]]] = {
    "ardupilot": {
        "cruise": (("AIRSPEED_CRUISE", 1.0), ("TRIM_ARSPD_CM", 0.01)),
        "v_min": (("AIRSPEED_MIN", 1.0), ("ARSPD_FBW_MIN", 1.0)),
        "v_max": (("AIRSPEED_MAX", 1.0), ("ARSPD_FBW_MAX", 1.0)),
        "bank_deg": (("ROLL_LIMIT_DEG", 1.0), ("LIM_ROLL_CD", 0.01)),
        "l1_period": (("NAVL1_PERIOD", 1.0),),
    },
    "px4": {
        "cruise": (("FW_AIRSPD_TRIM", 1.0),),
        "v_min": (("FW_AIRSPD_MIN", 1.0),),
        "v_max": (("FW_AIRSPD_MAX", 1.0),),
        "bank_deg": (("FW_R_LIM", 1.0),),
    },
}


@dataclass(frozen=True, kw_only=True)
class VehicleLimits:
    cruise: float | None = None  # m/s airspeed
    v_min: float | None = None
    v_max: float | None = None
    bank_deg: float | None = None
    l1_period: float | None = None  # s, ArduPlane's L1 guidance (how wide it swings at corners)

    def describe(self) -> str:
        parts = [f"{k} {v:g}" for k, v in dataclasses.asdict(self).items() if v is not None]
        return ", ".join(parts) if parts else "nothing"


# A level turn past this bank pulls more than 5.8 g: a larger reported limit is not planned with.
BANK_CAP_DEG = 80.0


def bank_of(limits: VehicleLimits | None, unknown: float) -> float:
    """The bank the vehicle reported it may fly (ROLL_LIMIT_DEG, FW_R_LIM), capped at
    BANK_CAP_DEG; `unknown` when it reported none (each caller's own safe guess)."""
    if limits is None or not limits.bank_deg:
        return unknown
    return min(limits.bank_deg, BANK_CAP_DEG)


class LimitsError(ValueError):
    """The scenario asks for what the vehicle cannot fly; the message says what and by how much."""


def read_param(send: Callable[[Any], None], recv: Callable[[float], Any | None], clock: Callable[[], float],
               target: tuple[int, int], name: str, *, timeout_s: float = 0.5, tries: int = 3,
               on_message: Callable[[Any], None] | None = None) -> float | None:
    """PARAM_REQUEST_READ by name until its PARAM_VALUE comes (None: the vehicle has no such one)."""
    for _ in range(tries):
        send(mavlink.MAVLink_param_request_read_message(target[0], target[1], name.encode(), -1))
        end = clock() + timeout_s
        while (left := end - clock()) > 0:
            msg = recv(min(left, 0.1))
            if msg is None:
                continue
            if msg.get_type() == "PARAM_VALUE" and msg.param_id == name:
                return float(msg.param_value)
            if on_message is not None:
                on_message(msg)
    return None


def read_limits(read: Callable[[str], float | None], autopilot: str) -> VehicleLimits:
    """Each limit from the first of its parameter names the vehicle answers."""
    found: dict[str, float] = {}
    for field_name, names in NAMES.get(autopilot, NAMES["ardupilot"]).items():
        for name, scale in names:
            value = read(name)
            if value is not None and math.isfinite(value) and value > 0:
                found[field_name] = value * scale
                break
    return VehicleLimits(**found)


@dataclass(frozen=True, kw_only=True)
class Fitted:
    problem: Problem
    notes: tuple[str, ...]


def fit_to_vehicle(problem: Problem, limits: VehicleLimits, who: str) -> Fitted:
    """The planner's speed range and turn within the vehicle's: v_min up to its minimum airspeed,
    v_max down to its maximum, f_max down to what its bank limit gives. LimitsError when nothing
    of the scenario's range is left."""
    v = problem.vehicle
    notes: list[str] = []
    v_min, v_max, f_max = v.v_min, v.v_max, v.f_max
    if limits.v_min is not None and v_min < limits.v_min:
        notes.append(f"{who}: the vehicle flies no slower than {limits.v_min:g} m/s (its minimum airspeed); "
                     f"the planner's v_min {v_min:g} is raised to it")
        v_min = limits.v_min
    if limits.v_max is not None and v_max > limits.v_max:
        notes.append(f"{who}: the vehicle flies no faster than {limits.v_max:g} m/s; the planner's v_max "
                     f"{v_max:g} is lowered to it")
        v_max = limits.v_max
    if v_min >= v_max:
        lo = f"{limits.v_min:g}" if limits.v_min is not None else "?"
        hi = f"{limits.v_max:g}" if limits.v_max is not None else "?"
        raise LimitsError(f"{who}: the scenario plans {v.v_min:g} to {v.v_max:g} m/s, but the vehicle flies "
                          f"{lo} to {hi} m/s (airspeed); no speed is in both. Nothing was uploaded; fit "
                          "[vehicle] v_min and v_max to the vehicle")
    if limits.bank_deg is not None and 0 < limits.bank_deg < 89:
        bank = v.bank_deg()  # a level turn with the planner's whole force sideways
        if bank > limits.bank_deg:
            f_max = v.force_for_bank(limits.bank_deg)
            notes.append(f"{who}: the planner's f_max {v.f_max:g} N asks for {bank:.0f} deg of bank, beyond "
                         f"the vehicle's limit of {limits.bank_deg:g} deg; f_max is lowered to {f_max:.1f} N")
    if limits.cruise is not None and not v_min <= limits.cruise <= v_max:
        notes.append(f"{who}: the vehicle's cruise airspeed {limits.cruise:g} m/s is outside the planned "
                     f"{v_min:g}-{v_max:g} m/s; the mission commands the planned speeds (DO_CHANGE_SPEED)")
    if (v_min, v_max, f_max) == (v.v_min, v.v_max, v.f_max):
        return Fitted(problem=problem, notes=tuple(notes))
    vehicle = dataclasses.replace(v, v_min=v_min, v_max=v_max, f_max=f_max)
    return Fitted(problem=dataclasses.replace(problem, vehicle=vehicle), notes=tuple(notes))
