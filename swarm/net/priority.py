"""Real-time scheduling for the world processes (physics, cameras).

Physics steps the pool every 10 ms and the cameras take frames at 10 Hz; on a host
shared with many robot processes the kernel's fair scheduler can wake them more than
a tick late, and the step or frame is then skipped (counted as missed). Under
``SCHED_RR`` they run as soon as they are runnable. :func:`use_realtime` sets it for
the calling process *before* it opens its Zenoh session, so the session's threads
inherit it (Linux applies a policy per thread; threads created later inherit it).

It needs root or ``CAP_SYS_NICE`` (in docker compose: ``cap_add: [SYS_NICE]``). A
refusal is not silent: the process says so on stderr and in its summary
(``scheduling``), and runs on at normal priority. docs/SCALING.md §2.
"""

from __future__ import annotations

import os
import sys
from typing import Any

from swarm.errors import ConfigError

__all__ = ["use_realtime"]


def use_realtime(priority: int, who: str) -> dict[str, Any]:
    """Put this process (and the threads it creates from now on) under ``SCHED_RR``.

    Parameters
    ----------
    priority : int
        Real-time priority, 1..99 (higher runs first); 0 leaves the scheduling alone.
    who : str
        Process name for the stderr line.

    Returns
    -------
    dict
        ``{"policy": "rr", "priority": p}`` when granted, ``{"policy": "normal"}`` when
        not asked, ``{"policy": "normal", "refused": reason}`` when the kernel refused.
    """
    if priority == 0:
        return {"policy": "normal"}
    lo, hi = os.sched_get_priority_min(os.SCHED_RR), os.sched_get_priority_max(os.SCHED_RR)
    if not lo <= priority <= hi:
        raise ConfigError(f"--rt-priority: expected 0 (off) or {lo}..{hi}, got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
    except PermissionError as exc:
        reason = f"{exc.strerror} (needs root or CAP_SYS_NICE)"
        print(f"{who}: real-time priority {priority} refused: {reason}; running at normal "
              "priority, steps may be missed under load", file=sys.stderr, flush=True)
        return {"policy": "normal", "refused": reason}
    print(f"{who}: real-time priority SCHED_RR {priority}", file=sys.stderr, flush=True)
    return {"policy": "rr", "priority": priority}
