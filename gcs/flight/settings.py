"""The policy a live flight re-plans by: sizes, margins and time budgets."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class ReplanSettings:
    enabled: bool = True
    contact_half_size: float = 50.0  # m, for a contact without a size (thesis 3.9: 100-m squares)
    # m added around each contact for planning (tracking error, wing span): at 5 m the simulated
    # ArduPlane's tracking entered 2 of 48 bench fields by up to 4 m; 8 m kept every rerun clear.
    margin: float = 8.0
    lead_s: float = 0.3  # wall seconds a first re-plan is expected to take (later: as measured)
    max_lead_s: float = 4.0  # vehicle seconds; beyond this a prediction is a guess
    retry_after_s: float = 2.0  # vehicle seconds before a failed re-plan (or a hold) is tried again
    budget_s: float = 0.8  # wall seconds the whole ladder may plan for one contact (latency goal 1 s)
    # From a hold the vehicle circles clear, so a busy computer may plan longer: wall s per rung
    # (the MILP that takes 0.3-0.45 s alone found no plan in 0.4 s with the CPU shared four ways),
    # and for the whole ladder.
    hold_plan_s: float = 2.0
    hold_budget_s: float = 6.0
    overrun_s: float = 0.1  # wall s a rung may run past its time limit (model build, checks, conversion)
    command_s: float = 0.3  # wall s set-current and a mode change are expected to take (then: measured)
    reserve_s: float = 1.5  # vehicle seconds before entering a contact by which a hold must be flown
    # m more a hold circle keeps clear (beyond the margin): a loiter is joined with an overshoot
    # (the simulator's swung 10 m out of a tangent entry; ArduPlane settles within 15 m)
    hold_extra_m: float = 10.0
    loiter_radius: float = 60.0  # m, the autopilot's loiter radius (ArduPlane WP_LOITER_RAD)
    max_bank_deg: float = 45.0  # the autopilot's bank limit (ArduPlane ROLL_LIMIT_DEG): hold turns
    # The bank a loiter may use (the autopilot's roll limit, as it reports it; None: max_bank_deg):
    # downwind a circle needs more of it, and swells where it has not enough.
    loiter_bank_deg: float | None = None
    loiter_ccw: bool = False  # the autopilot can be told to loiter counter-clockwise
    max_resumes: int = 8  # failed re-plans from a hold before the flight is left holding
    clock_rate: float | None = None  # vehicle s per wall s if known (1: a real vehicle); else measured
