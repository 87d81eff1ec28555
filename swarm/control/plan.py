"""Broadcast plans: a sender's future velocity as breakpoints (docs/PREDICTIVE.md §11).

A state ``(t_k, p_k, u_k)`` says "I was at ``p_k`` at ``t_k`` and move with ``u_k``". A
*plan* adds what the sender already knows it will do next: a short list of breakpoints
``(t_i, v_i)``, strictly increasing in time and later than ``t_k``, meaning "from
``t_i`` on my velocity is ``v_i``". The receiver's extrapolation becomes the integral
of that piecewise-constant velocity:

    p(t) = p_k + u_k (t_1 − t_k) + v_1 (t_2 − t_1) + … + v_j (t − t_j),   t_j ≤ t < t_{j+1}.

An empty plan is the paper's extrapolation ``p_k + u_k (t − t_k)``. Pure functions on
plain floats (the per-tick arithmetic runs on them, not on numpy).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from swarm.control.vectors import Vec3

__all__ = ["MAX_BREAKPOINTS", "Breakpoint", "Plan", "advance", "check_plan", "velocity_at"]

Breakpoint = tuple[float, float, float, float]     # (t_i, vx, vy, vz)
Plan = tuple[Breakpoint, ...]

MAX_BREAKPOINTS = 8
"""At most this many breakpoints a plan carries (the wire schema's bound). A sender whose
future has more keeps the earliest; receivers then hold the last velocity, and the
sender's prediction rule (which integrates the same truncated plan) fires when that
stops being true."""


def velocity_at(u: Vec3, plan: Sequence[Breakpoint], t: float) -> Vec3:
    """The planned velocity at ``t``: ``u`` before the first breakpoint, m/s.

    >>> velocity_at((1.0, 0.0, 0.0), ((2.0, 0.0, 1.0, 0.0),), 1.5)
    (1.0, 0.0, 0.0)
    >>> velocity_at((1.0, 0.0, 0.0), ((2.0, 0.0, 1.0, 0.0),), 2.0)
    (0.0, 1.0, 0.0)
    """
    v = u
    for ti, vx, vy, vz in plan:
        if ti > t:
            break
        v = (vx, vy, vz)
    return v


def advance(t0: float, p: Vec3, u: Vec3, plan: Sequence[Breakpoint], t: float) -> Vec3:
    """Where the plan puts the sender at ``t``: ``p`` at ``t0`` integrated, m.

    Before ``t0`` (a receiver's clock behind the sender's) the state's own velocity is
    extrapolated backwards, as without a plan.

    >>> advance(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), ((2.0, 0.0, 1.0, 0.0),), 3.0)
    (2.0, 1.0, 0.0)
    >>> advance(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (), 3.0)
    (3.0, 0.0, 0.0)
    """
    x, y, z = p
    vx, vy, vz = u
    tc = t0
    for ti, wx, wy, wz in plan:
        if ti >= t:
            break
        if ti > tc:
            dt = ti - tc
            x, y, z = x + vx * dt, y + vy * dt, z + vz * dt
            tc = ti
        vx, vy, vz = wx, wy, wz
    dt = t - tc
    return x + vx * dt, y + vy * dt, z + vz * dt


def check_plan(t0: float, plan: Iterable[Sequence[float]]) -> Plan:
    """A plan as a tuple of float 4-tuples, or ``ValueError`` saying what is wrong.

    Every breakpoint has four finite numbers, times strictly increase and come after
    the state's own time ``t0``, and there are at most :data:`MAX_BREAKPOINTS`.

    >>> check_plan(1.0, [[2.0, 0, 0, 0]])
    ((2.0, 0.0, 0.0, 0.0),)
    >>> check_plan(1.0, [[0.5, 0, 0, 0]])
    Traceback (most recent call last):
    ...
    ValueError: plan breakpoint 0 at t=0.5 is not after the state's time 1.0
    """
    out: list[Breakpoint] = []
    last = t0
    for i, bp in enumerate(plan):
        if len(bp) != 4:
            raise ValueError(f"plan breakpoint {i} has {len(bp)} numbers, expected 4 "
                             f"(t, vx, vy, vz)")
        ti, vx, vy, vz = (float(v) for v in bp)
        if not all(math.isfinite(v) for v in (ti, vx, vy, vz)):
            raise ValueError(f"plan breakpoint {i} is not finite: {list(bp)}")
        if not ti > last:
            what = "the state's time" if i == 0 else "the previous breakpoint's"
            raise ValueError(f"plan breakpoint {i} at t={ti} is not after {what} {last}")
        out.append((ti, vx, vy, vz))
        last = ti
    if len(out) > MAX_BREAKPOINTS:
        raise ValueError(f"plan has {len(out)} breakpoints, at most {MAX_BREAKPOINTS}")
    return tuple(out)
