"""Flying a plan: telemetry in, radar contacts in, re-plans out (thesis 4.2-4.3, fig. 4.8).

A contact that is news and in the way of the path still to be flown triggers the receding-horizon
MILP from the vehicle's state a little ahead in time (it keeps flying while we plan), with every
active contact enlarged by the safety margin. The new remaining mission is uploaded transactionally
and the current item set to the first one ahead of the vehicle. Latency is measured from the
contact's arrival to the verified upload and logged with every re-plan.

When that re-plan is not verified (infeasible, no solution in time, unsafe, unflyable, upload
refused) the vehicle must not fly on into the contact. A ladder follows, each rung logged with its
reason: a geometric detour, then the MILP again with the autopilot's full bank and a metre of margin
while there is time before the vehicle reaches the contact; then a hold without any upload -- a
loiter clear of every known obstacle (MAV_CMD_DO_REPOSITION in GUIDED) or RTL when the way home is
clear -- with the operator told in a sentence, and re-plans from the hold until one is verified and
AUTO resumes. Every plan is also flown through a bank-limited model of the autopilot's guidance
before upload, since clear samples do not make clear turns.

Modules, one concern each:
  live.py            LiveFlight: the state machine fed the vehicle's messages; `follow` drives it
  progress.py        mission items against plan samples: what is left, what is passed, what is next
  contact_regions.py the squares a contact stands for (as is, in the way, avoided)
  prediction.py      where the vehicle will be when a re-plan is ready, and how it flies the items
  ladder.py          the re-plan ladder: rungs, checks, upload, records
  replanners.py      the planners re-plans use (MILP from the measured state, detour, receding), rungs()
  hold.py            the last rung: hold clear of everything and tell the operator
  hold_circle.py     where to hold: a loiter circle clear of the obstacles, or RTL
  inflight.py        a re-planned mission that keeps the items the vehicle is flying (ArduPilot)
  as_flown_check.py  a first mission checked as the autopilot's L1 guidance flies it, before upload
  join.py            a flying vehicle put on a loiter and waited for until it joins its plan
  ports.py           what a flight is given (vehicle port, planner, converter, safety check), rungs, records
  flight_view.py     FlightView: what ladder, hold and prediction read of a LiveFlight and ask of it
  replan_timings.py  what re-plans took (upload, commands, lead), for where the next one starts
  vehicle_events.py  the vehicle's messages as typed events; vehicle_state.py: its state before a plan
  vehicle_clock.py   the vehicle's clock (time_boot_ms run on at the measured rate)
  settings.py        ReplanSettings; event_log.py: the JSON-lines flight log
  fleet.py           which vehicle flies which UAV; the first upload to all of them
  link_vehicle.py    the real vehicle port over gcs.link

Everything that touches the world is injected (vehicle port, planner, converter, geodesy, clock),
so a flight is driven in unit tests by fakes and in the CLI by the real link.
"""

from gcs.flight.event_log import EventLog
from gcs.flight.fleet import UavTarget, UploadOutcome, require_all, uav_targets, upload_all
from gcs.flight.link_vehicle import LinkVehicle
from gcs.flight.live import LiveFlight, follow
from gcs.flight.ports import (
    Converter,
    FlightError,
    Polygon,
    ReplanFailed,
    Replanner,
    ReplanRecord,
    ReplanStatus,
    Rung,
    SafetyCheck,
    State,
    ToGlobal,
    VehiclePort,
)
from gcs.flight.settings import ReplanSettings

__all__ = [
    "Converter", "EventLog", "FlightError", "LinkVehicle", "LiveFlight", "Polygon", "ReplanFailed",
    "ReplanRecord", "ReplanSettings", "ReplanStatus", "Replanner", "Rung", "SafetyCheck", "State", "ToGlobal",
    "UavTarget", "UploadOutcome", "VehiclePort", "follow", "require_all", "uav_targets", "upload_all",
]
