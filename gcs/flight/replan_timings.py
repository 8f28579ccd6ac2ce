"""How long the steps of a re-plan took, so the next one is started where the vehicle will be.

The vehicle flies on while a re-plan plans, uploads and makes its mission current (thesis 4.2):
its start is predicted that far ahead. Before any re-plan has been measured the guesses are the
settings' and the first upload's; after each, the slower of the new figure and the running mean,
since a lossy link's retries come in bursts.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.flight.settings import ReplanSettings


@dataclass
class ReplanTimings:
    upload_s: float = 0.0  # wall s an upload is expected to take
    command_s: float | None = None  # wall s for set-current (and AUTO); None: not measured yet
    lead_s: float | None = None  # vehicle s the last re-plan took, planning and upload

    def uploaded(self, seconds: float) -> None:
        self.upload_s = max(seconds, 0.5 * (self.upload_s + seconds))

    def commanded(self, seconds: float) -> None:
        was = self.command_s
        self.command_s = seconds if was is None else max(seconds, 0.5 * (was + seconds))

    def replanned(self, vehicle_s: float) -> None:
        self.lead_s = vehicle_s

    def lead(self, settings: ReplanSettings, clock_rate: float) -> float:
        """Vehicle seconds a re-plan is expected to take, planning and upload: as the last one
        took, else the planning guess plus the expected upload (over a lossy link the upload, not
        the planner, takes most of it: 1-2.5 s at 20 % loss)."""
        guess = (settings.lead_s + self.upload_s) * clock_rate
        return min(self.lead_s if self.lead_s is not None else guess, settings.max_lead_s)

    def command(self, settings: ReplanSettings) -> float:
        """Wall seconds the commands that change what the vehicle flies (set-current and a mode,
        or a hold) are expected to take."""
        return settings.command_s if self.command_s is None else self.command_s
