"""The one simulation clock every process of a swarm shares.

Simulation time is ``t = (wall − epoch) · speed``: an epoch (a wall-clock instant, s
since 1970) and a speed factor, so ``--speed 4`` runs four times faster than real time
where the CPU allows. The launcher hands the same ``--epoch`` and ``--speed`` to every
process; a process started without them asks the physics process, which answers on
the clock queryable (``swarm/<ns>/sim/clock``). Across hosts the wall clocks must agree
(NTP), as for any distributed robot system.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from swarm.errors import ConfigError

__all__ = ["SimClock", "TickSchedule"]


@dataclass(frozen=True)
class SimClock:
    """Maps wall time to simulation time.

    Attributes
    ----------
    epoch : float
        Wall time of simulation time 0, s since 1970.
    speed : float
        Simulation seconds per wall second.
    """

    epoch: float
    speed: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.epoch) and self.epoch > 0):
            raise ConfigError(f"clock: epoch must be a wall time > 0, got {self.epoch}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ConfigError(f"clock: speed must be > 0, got {self.speed}")

    def now(self) -> float:
        """Current simulation time, s (negative before the epoch)."""
        return (time.time() - self.epoch) * self.speed

    def wall_of(self, t: float) -> float:
        """Wall time at which simulation time ``t`` comes, s since 1970."""
        return self.epoch + t / self.speed

    def sleep_until(self, t: float, stop: threading.Event | None = None) -> bool:
        """Sleep until simulation time ``t``; False if ``stop`` was set meanwhile."""
        delay = self.wall_of(t) - time.time()
        if delay <= 0:
            return not (stop is not None and stop.is_set())
        if stop is None:
            time.sleep(delay)
            return True
        return not stop.wait(delay)


class TickSchedule:
    """Fixed-rate ticks ``t_k = k · dt`` on a :class:`SimClock`, with missed-tick counting.

    A process that falls behind by more than one tick skips to the current tick (a
    late control is worse than none) and counts what it skipped.
    """

    def __init__(self, clock: SimClock, dt: float, start_tick: int = 0) -> None:
        if not dt > 0:
            raise ConfigError(f"tick: dt must be > 0, got {dt}")
        self.clock = clock
        self.dt = dt
        self.k = start_tick
        self.missed = 0

    @classmethod
    def from_now(cls, clock: SimClock, dt: float) -> TickSchedule:
        """Ticks from the first one not yet past on ``clock`` (a process joining a running
        swarm does not replay the ticks before it)."""
        return cls(clock, dt, start_tick=max(0, math.ceil(clock.now() / dt)))

    def run(self, end_t: float, tick: Callable[[float], None],
            stop: threading.Event | None = None) -> None:
        """Call ``tick(t)`` at every tick ``t < end_t`` (simulated s), until ``stop``."""
        while True:
            t = self.next(stop)
            if t is None or t >= end_t:
                return
            tick(t)

    def next(self, stop: threading.Event | None = None) -> float | None:
        """Wait for the next tick; return its time, or None if ``stop`` was set."""
        t = self.k * self.dt
        if not self.clock.sleep_until(t, stop):
            return None
        behind = int((self.clock.now() - t) / self.dt)
        if behind >= 1:
            self.missed += behind
            self.k += behind
            t = self.k * self.dt
        self.k += 1
        return t
