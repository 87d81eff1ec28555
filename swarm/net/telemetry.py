"""When a robot sends its telemetry: on change, with a slow heartbeat (docs/PREDICTIVE.md §8).

Telemetry (mode, counters, link error and angles, Kalman σ, drops) feeds the dashboard
and recordings; no robot reads it. At a fixed 5 Hz it was most of a robot's bytes under
an event trigger (about 70–80 %); at 1 Hz it still was under the predictive trigger
(a telemetry message is ~330 B, 2.4 times a state; ~375 B since version 2 added the
safety filter's two counters), so it now goes out

* at the first opportunity (the dashboard learns of the robot at once);
* when the robot's mode changes (cruise ↔ avoidance), but never twice within
  ``min_gap_s`` (a robot flickering at an obstacle's edge does not flood the link: the
  change is sent when the gap has passed);
* when the robot's safety filter found no safe command (its infeasible count grew,
  docs/SAFETY.md §3), with the same ``min_gap_s`` bound (at most 5 Hz), so the
  dashboard's alert is not up to a heartbeat late;
* otherwise every ``heartbeat_s`` (5 s, 0.2 Hz, by default), so every column of the
  dashboard is at most that old (its mode column follows the states, which are sent at
  every event, and the pool view the ground truth).

Pure: the caller passes simulated time; no clock, no I/O.
"""

from __future__ import annotations

import math

from swarm.errors import ConfigError

__all__ = ["TELEMETRY_HEARTBEAT_S", "TELEMETRY_MIN_GAP_S", "TelemetryGate"]

TELEMETRY_HEARTBEAT_S = 5.0   # s of simulated time: the slowest telemetry rate, 0.2 Hz
TELEMETRY_MIN_GAP_S = 0.2     # s: the fastest is 5 Hz (the former fixed rate)


class TelemetryGate:
    """Decides, tick by tick, whether a robot sends its telemetry.

    Parameters
    ----------
    heartbeat_s : float
        Longest time between two telemetry messages, s (> 0).
    min_gap_s : float
        Shortest time between two, s (0 ≤ min_gap_s ≤ heartbeat_s).

    Attributes
    ----------
    sent : int
        Messages allowed so far.
    """

    def __init__(self, heartbeat_s: float = TELEMETRY_HEARTBEAT_S,
                 min_gap_s: float = TELEMETRY_MIN_GAP_S) -> None:
        if not (heartbeat_s > 0 and math.isfinite(heartbeat_s)):
            raise ConfigError(f"telemetry heartbeat: expected a finite value > 0 s, "
                              f"got {heartbeat_s}")
        if not 0 <= min_gap_s <= heartbeat_s:
            raise ConfigError(f"telemetry min gap: expected 0 <= gap <= heartbeat "
                              f"({heartbeat_s} s), got {min_gap_s}")
        self.heartbeat_s = heartbeat_s
        self.min_gap_s = min_gap_s
        self.t_last = -math.inf
        self.mode: int | None = None
        self.infeasible: int | None = None
        self.pending = False
        self.sent = 0

    def due(self, t: float, mode: int, infeasible: int = 0) -> bool:
        """True when the telemetry of time ``t`` (robot in ``mode``, ``infeasible``
        safety-filter solves so far) must go out; if so, it counts as sent."""
        if self.mode is not None and mode != self.mode:
            self.pending = True
        if self.infeasible is not None and infeasible > self.infeasible:
            self.pending = True
        self.mode = mode
        self.infeasible = infeasible
        since = t - self.t_last
        if since >= self.heartbeat_s or (self.pending and since >= self.min_gap_s):
            self.t_last = t
            self.pending = False
            self.sent += 1
            return True
        return False
