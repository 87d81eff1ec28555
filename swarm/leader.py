"""The virtual leader (the paper's virtual ASR): the root of the formation tree.

It follows a prescribed reference trajectory and is never controlled by the formation
law (SPEC §1). The reference is piecewise linear through waypoints at a constant speed,
so its velocity is piecewise constant and the leader publishes its state only when the
velocity changes (SPEC §7): between two such events its children extrapolate it exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarm.errors import ConfigError

__all__ = ["LeaderController", "LeaderDecision", "ReferenceTrajectory"]


class ReferenceTrajectory:
    """Piecewise-linear reference through ``waypoints`` at ``speed``, after ``start_s``.

    Parameters
    ----------
    waypoints : sequence of (3,) positions, m
        At least one; the leader holds the first until ``start_s``, then the last at the end.
    speed : float
        Cruise speed along the path, m/s.
    start_s : float
        Hold time before moving, s.
    """

    def __init__(self, waypoints: Sequence[Sequence[float]], speed: float,
                 start_s: float = 0.0) -> None:
        pts = np.asarray(waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 1:
            raise ConfigError(f"leader.waypoints: expected a list of [x, y, z], got {waypoints!r}")
        if not speed > 0:
            raise ConfigError(f"leader.speed: expected > 0, got {speed}")
        if not start_s >= 0:
            raise ConfigError(f"leader.start_s: expected >= 0, got {start_s}")
        self.points = pts
        self.speed = float(speed)
        self.start_s = float(start_s)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else np.zeros(0)
        self._seg_len = seg
        self._t_knots = self.start_s + np.concatenate([[0.0], np.cumsum(seg) / self.speed])

    @property
    def length(self) -> float:
        """Path length, m."""
        return float(self._seg_len.sum())

    @property
    def end_time(self) -> float:
        """Time at which the leader reaches its last waypoint, s."""
        return float(self._t_knots[-1])

    def velocity_changes(self) -> list[float]:
        """Times at which the velocity changes (start, each corner, the end), s."""
        return [float(t) for t in self._t_knots]

    def _segment(self, t: float) -> int:
        """Index of the segment active at time t, or −1 (before start / after end)."""
        if t < self.start_s or len(self._seg_len) == 0 or t >= self._t_knots[-1]:
            return -1
        return int(np.searchsorted(self._t_knots, t, side="right") - 1)

    def position(self, t: float) -> np.ndarray:
        """Reference position at time t, m."""
        if t <= self.start_s or len(self._seg_len) == 0:
            return self.points[0].copy()
        if t >= self._t_knots[-1]:
            return self.points[-1].copy()
        k = self._segment(t)
        frac = (t - self._t_knots[k]) * self.speed / self._seg_len[k]
        return self.points[k] + frac * (self.points[k + 1] - self.points[k])

    def velocity(self, t: float) -> np.ndarray:
        """Reference velocity at time t (piecewise constant), m/s."""
        k = self._segment(t)
        if k < 0 or self._seg_len[k] == 0:
            return np.zeros(3)
        return (self.points[k + 1] - self.points[k]) * (self.speed / self._seg_len[k])


@dataclass(frozen=True)
class LeaderDecision:
    """Outcome of a leader tick: its state, and whether it is an event (publish)."""

    p: np.ndarray
    u: np.ndarray
    publish: bool


class LeaderController:
    """Event-triggered broadcaster of the reference: publishes when its velocity changes."""

    def __init__(self, trajectory: ReferenceTrajectory) -> None:
        self.trajectory = trajectory
        self.u_sent: np.ndarray | None = None
        self.events = 0
        self.ticks = 0

    def step(self, t: float) -> LeaderDecision:
        """One tick at time t."""
        self.ticks += 1
        p = self.trajectory.position(t)
        u = self.trajectory.velocity(t)
        sent = self.u_sent
        publish = sent is None or any(math.fabs(u[k] - sent[k]) > 1e-12 for k in range(3))
        if publish:
            self.u_sent = u
            self.events += 1
        return LeaderDecision(p, u, publish)
