"""swarm.net.clock: the tick schedule every process shell runs on (ProcessShell.run)."""

from __future__ import annotations

import threading
import time

from swarm.net.clock import SimClock, TickSchedule


def test_from_now_starts_at_the_first_tick_not_yet_past():
    """Kills: starting at tick 0 (a late joiner replaying the past), floor instead of
    ceil (a tick already past), and a negative start before the epoch."""
    clock = SimClock(time.time() - 10.05, 1.0)     # simulation time ~10.05 s
    assert TickSchedule.from_now(clock, 1.0).k == 11
    early = SimClock(time.time() + 60.0, 1.0)      # simulation time ~-60 s
    assert TickSchedule.from_now(early, 1.0).k == 0


def test_run_calls_tick_at_every_tick_before_the_end():
    """Kills: a loop that runs the tick at ``end_t`` (one too many), that drops ticks
    without counting them as missed, or that ignores ``stop``."""
    clock = SimClock(time.time(), 2000.0)          # 1 simulated s = 0.5 ms
    sched = TickSchedule(clock, 1.0)
    seen: list[float] = []
    sched.run(20.0, seen.append)
    assert seen == sorted(set(seen)) and seen[0] == 0.0 and max(seen) < 20.0
    assert len(seen) + sched.missed >= 20          # a late loop skips ticks, and counts them
    stop = threading.Event()
    stop.set()
    later: list[float] = []
    TickSchedule(SimClock(time.time() + 5.0, 1.0), 1.0).run(20.0, later.append, stop)
    assert later == []
