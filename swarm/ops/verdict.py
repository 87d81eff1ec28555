"""Did each robot fly? The failure rules of a run, shared by the engine and the launcher.

A run summary must never call a failure a success (docs/SCALING.md, "Honest
summaries"). For each robot the summaries of ``swarm simulate`` and ``swarm launch``
hold

* ``ticks``: the control ticks of the mission (duration × tick rate);
* ``executed_ticks``: the ticks on which the robot ran its control law (localized and
  with its parent's state); ``waiting_ticks``: ticks it ran without a fix or without its
  parent's state (it holds still); the rest were missed (a late start, or skipped by a
  process that fell behind);
* ``localized_t``: simulated time of its first camera fix (None: never);
* ``final_error_m``: its true formation error at the end.

and the run's ``violations`` (the referee's accounting, docs/SAFETY.md §3): every contact
onset ``{"t", "a", "b"}`` and the boundary breaches. A contact is a failure whatever the
final errors are, as in Robotarium's simulator: a robot that touched a sphere, a wall or
another robot and still ended in its place did not fly safely.

:func:`robot_failures` turns one robot's numbers into failure lines,
:func:`contact_failures` turns the contacts into one line per robot that touched,
:func:`failures` does both for a whole summary, and :func:`reduction` is the communication reduction
computed over the ticks that ran control only (None for a robot that never ran, shown
as "—"). Pure: no I/O, no clock.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from swarm.config.scenario import DEFAULT_TOLERANCE_M as _DEFAULT_TOLERANCE_M

__all__ = [
    "DEFAULT_TOLERANCE_M",
    "MIN_EXECUTED_FRAC",
    "contact_failures",
    "failures",
    "fmt_reduction",
    "reduction",
    "robot_failures",
]

MIN_EXECUTED_FRAC = 0.90
"""A robot that ran control on fewer than this fraction of its ticks failed."""

#: Final formation error (m) a robot must end below, unless the scenario gives
#: ``tolerance_m``.
DEFAULT_TOLERANCE_M = _DEFAULT_TOLERANCE_M


def reduction(messages: float, executed_ticks: int, per_tick: int = 1) -> float | None:
    """Communication reduction ``1 − messages / (per_tick × executed_ticks)``.

    Only the ticks that ran control count: a robot that waited the whole run without
    sending anything has saved nothing. None when it never ran (``executed_ticks == 0``).

    >>> reduction(10, 1000)
    0.99
    >>> reduction(0, 0) is None
    True
    """
    if executed_ticks <= 0:
        return None
    return 1.0 - messages / (per_tick * executed_ticks)


def fmt_reduction(value: float | None) -> str:
    """``"98.6 %"``, or ``"—"`` for a robot that never ran control."""
    return "—" if value is None or not math.isfinite(value) else f"{100 * value:.1f} %"


def robot_failures(robot_id: int | str, r: Mapping[str, Any], *, duration_s: float,
                   tolerance_m: float = DEFAULT_TOLERANCE_M,
                   min_executed: float = MIN_EXECUTED_FRAC) -> list[str]:
    """The failure lines of one robot (empty: it flew).

    Parameters
    ----------
    robot_id : int or str
    r : Mapping
        The robot's summary: ``ticks``, ``executed_ticks``, ``waiting_ticks``,
        ``missed_ticks`` (optional), ``localized_t`` (optional: absent means localized,
        as in an engine run without a camera), ``final_error_m``; ``unjudged_ticks``
        (optional): ticks before the start of a restarted robot's last process.
    duration_s : float
        Simulated length of the run, s (for "no camera fix in 42 s").
    tolerance_m : float
        Final error a converged robot ends below, m.
    min_executed : float
        Smallest fraction of its ticks a robot must run control on.

    Returns
    -------
    list of str
        At most one line per rule, e.g. ``"robot 7 never localized: no camera fix in
        42 s"``; a robot that never localized gets only that line (the others follow
        from it).
    """
    name = f"robot {robot_id}"
    if r.get("summary_missing"):
        return [f"{name} left no summary: its process died or never started"]
    if "localized_t" in r and r["localized_t"] is None:
        return [f"{name} never localized: no camera fix in {duration_s:.0f} s"]
    out = []
    # A robot the supervisor restarted is judged over its last process' ticks: the killed
    # one left no counts (its death and restart are in the summary, and printed).
    unjudged = int(r.get("unjudged_ticks", 0))
    ticks = int(r.get("ticks", 0)) - unjudged
    executed = int(r.get("executed_ticks", 0))
    if ticks > 0 and executed < min_executed * ticks:
        waiting = int(r.get("waiting_ticks", 0))
        missed = int(r.get("missed_ticks", max(0, ticks - executed - waiting))) - unjudged
        why = []
        if waiting:
            why.append(f"{waiting} waiting for a fix or its parent's state")
        if missed:
            why.append(f"{missed} missed (late start or behind its tick rate)")
        out.append(f"{name} ran control on {100 * executed / ticks:.0f} % of its ticks "
                   f"({executed} of {ticks}; {', '.join(why) or 'no reason recorded'})")
    err = r.get("final_error_m")
    if err is None or not math.isfinite(float(err)):
        out.append(f"{name} has no final error: the referee never measured it")
    elif float(err) > tolerance_m:
        out.append(f"{name} did not converge: final error {float(err):.3f} m > tolerance "
                   f"{tolerance_m:g} m")
    return out


def _robot_id(name: str) -> int | None:
    """``"robot12"`` → 12; None for an obstacle or boundary name."""
    return int(name[5:]) if name.startswith("robot") and name[5:].isdigit() else None


def contact_failures(violations: Mapping[str, Any]) -> list[tuple[int | None, str]]:
    """The contact failure lines of a run: ``[(robot id, line), ...]``.

    One line per robot that touched anything, at its first contact, with how many onsets
    it had and what it touched, e.g. ``"robot 1 touched robot 2 at t=2.55 s (1
    contact)"``; a boundary (a name in the referee's ``boundaries``: the tank's planes) is
    called a breach. When the
    referee's log was full (``contacts_total`` above the logged onsets) a last line with
    robot None says how many contacts are not itemised. A robot–robot contact gives a line
    to each of the two robots.

    >>> contact_failures({"contacts_total": 1,
    ...                   "contacts": [{"t": 2.55, "a": "robot1", "b": "sphere"}]})
    [(1, 'robot 1 touched sphere at t=2.55 s (1 contact in all: sphere)')]
    """
    log = list(violations.get("contacts", []))
    boundaries = set(violations.get("boundaries", ()))
    per_robot: dict[int, list[tuple[float, str]]] = {}
    for c in log:
        a, b, t = str(c["a"]), str(c["b"]), float(c["t"])
        for me, other in ((a, b), (b, a)):
            rid, other_id = _robot_id(me), _robot_id(other)
            if rid is not None:
                shown = other if other_id is None else f"robot {other_id}"
                per_robot.setdefault(rid, []).append((t, shown))
    out: list[tuple[int | None, str]] = []
    for rid, hits in per_robot.items():
        t0, first = min(hits)
        what = "breached the boundary" if first in boundaries else "touched"
        others = ", ".join(dict.fromkeys(o for _, o in sorted(hits)))
        n = len(hits)
        out.append((rid, f"robot {rid} {what} {first} at t={t0:.2f} s "
                         f"({n} contact{'s' if n != 1 else ''} in all: {others})"))
    total = int(violations.get("contacts_total", len(log)))
    if total > len(log):
        out.append((None, f"{total - len(log)} more contacts after the {len(log)} logged "
                          "(the referee's contact log is full)"))
    return out


def failures(summary: Mapping[str, Any], *, tolerance_m: float = DEFAULT_TOLERANCE_M,
             min_executed: float = MIN_EXECUTED_FRAC) -> list[dict[str, Any]]:
    """Every failure of a run summary: ``[{"robot": id, "reason": line}, ...]``.

    Robots in the summary's order (:func:`robot_failures`), then the contacts
    (:func:`contact_failures` on ``summary["violations"]``). A summary whose referee
    counted no contacts (``violations`` absent or without ``contacts_total``: physics
    left no summary) gets a line with robot None, since nobody can say the robots never
    touched.
    """
    out = []
    duration = float(summary.get("duration_s", 0.0))
    for rid, r in summary.get("robots", {}).items():
        for line in robot_failures(rid, r, duration_s=duration, tolerance_m=tolerance_m,
                                   min_executed=min_executed):
            out.append({"robot": int(rid) if str(rid).isdigit() else rid, "reason": line})
    violations = summary.get("violations")
    if not violations or "contacts_total" not in violations:
        out.append({"robot": None, "reason": "contacts not counted: the referee (physics) "
                                             "left no violation accounting"})
    else:
        for rid_, line in contact_failures(violations):
            out.append({"robot": rid_, "reason": line})
    return out
