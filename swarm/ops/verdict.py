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

and the run's ``violations`` (the referee's accounting, docs/SAFETY.md §3; a
:class:`~swarm.ops.summary.Violations`): every contact onset ``{"t", "a", "b"}`` (a
:class:`~swarm.ops.summary.Contact`) and the boundary breaches. A contact is a failure
whatever the final errors are, as in Robotarium's simulator: a robot that touched a
sphere, a wall or another robot and still ended in its place did not fly safely.

A launched run's summary also holds what only processes can get wrong, each a failure:

* ``wire_accounting``: ``"counted"``, or ``"missing"`` (the wire monitor left no
  ``wire.json``: it died, or hung at shutdown and was killed) or ``"empty"`` (it counted
  no message at all): without it nobody knows what the robots sent, so the run fails and
  every reduction is None (shown as "—"), never 100 %;
* ``deaths`` and ``restarts`` (:class:`~swarm.ops.summary.Death`,
  :class:`~swarm.ops.summary.Restart`): a process that died unexpectedly fails the run,
  even when the supervisor restarted it and the swarm recovered, unless the summary says
  ``tolerate_restarts`` (``swarm launch --tolerate-restarts``: the reliability tests
  kill processes on purpose); a death nobody recovered from fails in any case.

``blocked_goals`` (both summaries, :func:`blocked_goals`) names the robots whose desired
place at the end of the mission lies within an obstacle's reach: the repulsion keeps them
off it, so their "did not converge" line says the goal was blocked.

:func:`robot_failures` turns one robot's numbers into failure lines,
:func:`contact_failures` turns the contacts into one line per robot that touched,
:func:`failures` does both for a whole summary, and :func:`reduction` is the communication reduction
computed over the ticks that ran control only (None for a robot that never ran, shown
as "—"). The rules read the typed summary (:class:`~swarm.ops.summary.RunSummary` and
its :class:`~swarm.ops.summary.RobotSummary` rows), never the builders' dicts: a
builder passes its draft to :func:`judged`, which types it first (a misspelt or
mistyped key is an error naming the field, not a value read as absent) and then puts
the failures in. Pure: no I/O, no clock.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import msgspec

from swarm.config.scenario import DEFAULT_TOLERANCE_M as _DEFAULT_TOLERANCE_M
from swarm.config.scenario import Scenario
from swarm.ops.summary import (
    Death,
    Failure,
    Restart,
    RobotSummary,
    RunSummary,
    Violations,
    load_summary,
)

__all__ = [
    "DEFAULT_TOLERANCE_M",
    "MIN_EXECUTED_FRAC",
    "WIRE_COUNTED",
    "WIRE_EMPTY",
    "WIRE_MISSING",
    "blocked_goals",
    "contact_failures",
    "death_failures",
    "failures",
    "fmt_reduction",
    "judged",
    "reduction",
    "robot_failures",
    "wire_accounting",
    "wire_failure",
]

MIN_EXECUTED_FRAC = 0.90
"""A robot that ran control on fewer than this fraction of its ticks failed."""

#: Final formation error (m) a robot must end below, unless the scenario gives
#: ``tolerance_m``.
DEFAULT_TOLERANCE_M = _DEFAULT_TOLERANCE_M

WIRE_COUNTED, WIRE_MISSING, WIRE_EMPTY = "counted", "missing", "empty"
"""Values of a launched summary's ``wire_accounting`` (:func:`wire_accounting`)."""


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


def robot_failures(robot_id: int | str, r: RobotSummary, *, duration_s: float,
                   tolerance_m: float = DEFAULT_TOLERANCE_M,
                   min_executed: float = MIN_EXECUTED_FRAC,
                   blocked: str | None = None) -> list[str]:
    """The failure lines of one robot (empty: it flew).

    Parameters
    ----------
    robot_id : int or str
    r : RobotSummary
        The robot's typed row: ``ticks``, ``executed_ticks``, ``waiting_ticks``,
        ``missed_ticks``, ``localized_t`` (None: never localized), ``final_error_m``,
        ``summary_missing`` and ``unjudged_ticks`` (launcher only: ticks before the
        start of a restarted robot's last process).
    duration_s : float
        Simulated length of the run, s (for "no camera fix in 42 s").
    tolerance_m : float
        Final error a converged robot ends below, m.
    min_executed : float
        Smallest fraction of its ticks a robot must run control on.
    blocked : str, optional
        Why its goal is blocked (:func:`blocked_goals`): said in its "did not converge"
        line.

    Returns
    -------
    list of str
        At most one line per rule, e.g. ``"robot 7 never localized: no camera fix in
        42 s"``; a robot that never localized gets only that line (the others follow
        from it).
    """
    name = f"robot {robot_id}"
    if r.summary_missing:
        return [f"{name} left no summary: its process died or never started"]
    if r.localized_t is None:
        return [f"{name} never localized: no camera fix in {duration_s:.0f} s"]
    out = []
    # A robot the supervisor restarted is judged over its last process' ticks: the killed
    # one left no counts (its death and restart are in the summary, and printed).
    unjudged = r.unjudged_ticks or 0        # None: not applicable (engine)
    ticks = r.ticks - unjudged
    executed = r.executed_ticks
    if ticks > 0 and executed < min_executed * ticks:
        waiting = r.waiting_ticks
        missed = r.missed_ticks - unjudged
        why = []
        if waiting:
            why.append(f"{waiting} waiting for a fix or its parent's state")
        if missed:
            why.append(f"{missed} missed (late start or behind its tick rate)")
        out.append(f"{name} ran control on {100 * executed / ticks:.0f} % of its ticks "
                   f"({executed} of {ticks}; {', '.join(why) or 'no reason recorded'})")
    err = r.final_error_m
    if not math.isfinite(err):
        out.append(f"{name} has no final error: the referee never measured it")
    elif err > tolerance_m:
        cause = f" (goal blocked: {blocked})" if blocked else ""
        out.append(f"{name} did not converge{cause}: final error {err:.3f} m > "
                   f"tolerance {tolerance_m:g} m")
    return out


def blocked_goals(scenario: Scenario) -> dict[str, str]:
    """The robots whose desired place at the end of the mission is within an obstacle's
    reach: ``{"<id>": why}``, e.g. ``{"5": "its place (9.27, 4.00, 0.00) is 0.12 m from
    pier, within the repulsion's reach d_r = 0.5 m"}``.

    The desired place is the leader's reference at the end of the mission plus the
    robot's nominal offset (docs/MATH.md §2); the reach is the potential field's
    protection distance ``d_r`` (eq. (7), docs/MATH.md §4): within it the repulsion
    pushes the robot off its place, so the formation error cannot vanish there. Surface
    distances, with the robot's radius, as the controller measures them. Empty for every
    shipped scenario.
    """
    ref = scenario.leader.trajectory()
    offsets = scenario.desired_offsets()
    end = ref.position(scenario.duration_s)
    lead = offsets[scenario.leader.id]
    reach = scenario.apf.d_r
    out: dict[str, str] = {}
    for r in scenario.robots:
        place = end + offsets[r.id] - lead
        near = [(float(o.distance(place, r.radius)[0]), o.name) for o in scenario.obstacles]
        if not near:
            continue
        s, name = min(near)
        if s <= reach:
            where = "inside" if s <= 0 else f"{s:.2f} m from"
            out[str(r.id)] = (f"its place ({place[0]:.2f}, {place[1]:.2f}, {place[2]:.2f}) "
                              f"is {where} {name}, within the repulsion's reach "
                              f"d_r = {reach:g} m")
    return out


def wire_accounting(wire: Mapping[str, Any] | None) -> str:
    """How far a launched run's wire counts can be trusted, from the wire monitor's
    ``wire.json`` (None: no file, or not readable): :data:`WIRE_MISSING`, :data:`WIRE_EMPTY`
    (it counted no message of any class: the monitor never heard the swarm) or
    :data:`WIRE_COUNTED`.

    >>> wire_accounting(None), wire_accounting({"wire": {"state": {"msgs": 0}}})
    ('missing', 'empty')
    """
    if wire is None:
        return WIRE_MISSING
    classes = wire.get("wire")
    if not isinstance(classes, Mapping) or not any(
            isinstance(v, Mapping) and int(v.get("msgs", 0)) > 0 for v in classes.values()):
        return WIRE_EMPTY
    return WIRE_COUNTED


def wire_failure(accounting: str | None) -> str | None:
    """The failure line of a run whose wire accounting is missing or empty (None: it
    was counted, or the run had no wire: the in-process engine)."""
    if accounting == WIRE_MISSING:
        return ("wire accounting missing: the wire monitor left no counts (it died, or hung "
                "at shutdown and was killed); the robots' messages are not counted, their "
                "reduction is unknown")
    if accounting == WIRE_EMPTY:
        return ("wire accounting empty: the wire monitor counted no message at all; the "
                "robots' messages are not counted, their reduction is unknown")
    return None


def death_failures(deaths: Sequence[Death], restarts: Sequence[Restart], *,
                   tolerate_restarts: bool = False) -> list[tuple[int | None, str]]:
    """The failure lines of the processes that died: ``[(robot id or None, line), ...]``.

    A death the supervisor recovered from (a restart of that process after it) fails
    too, unless ``tolerate_restarts``; one it did not recover from always fails.

    >>> death_failures([Death(name="robot1", pid=7, code=-9, at=1.0)],
    ...                [Restart(name="robot1", pid=8, at=1.5)])[0][1].split(";")[0]
    'robot1 (pid 7) died with exit code -9 and was restarted'
    """
    out: list[tuple[int | None, str]] = []
    for d in deaths:
        name, at = d.name, d.at
        recovered = any(r.name == name and r.at >= at for r in restarts)
        head = f"{name} (pid {d.pid}) died with exit code {d.code}"
        if not recovered:
            line = f"{head} and was not restarted"
        elif tolerate_restarts:
            continue
        else:
            line = (f"{head} and was restarted; an unexpected death fails the run "
                    "(--tolerate-restarts forgives a recovered one)")
        out.append((_robot_id(name), line))
    return out


def _robot_id(name: str) -> int | None:
    """``"robot12"`` → 12; None for an obstacle or boundary name."""
    return int(name[5:]) if name.startswith("robot") and name[5:].isdigit() else None


def contact_failures(violations: Violations) -> list[tuple[int | None, str]]:
    """The contact failure lines of a run: ``[(robot id, line), ...]``.

    One line per robot that touched anything, at its first contact, with how many onsets
    it had and what it touched, e.g. ``"robot 1 touched robot 2 at t=2.55 s (1
    contact)"``; a boundary (a name in the referee's ``boundaries``: the tank's planes) is
    called a breach. When the
    referee's log was full (``contacts_total`` above the logged onsets) a last line with
    robot None says how many contacts are not itemised. A robot–robot contact gives a line
    to each of the two robots.

    >>> from swarm.ops.summary import Contact
    >>> contact_failures(Violations(contacts_total=1,
    ...                             contacts=[Contact(t=2.55, a="robot1", b="sphere")]))
    [(1, 'robot 1 touched sphere at t=2.55 s (1 contact in all: sphere)')]
    """
    log = list(violations.contacts or [])
    boundaries = set(violations.boundaries or ())
    per_robot: dict[int, list[tuple[float, str]]] = {}
    for c in log:
        a, b, t = c.a, c.b, c.t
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
    total = len(log) if violations.contacts_total is None else violations.contacts_total
    if total > len(log):
        out.append((None, f"{total - len(log)} more contacts after the {len(log)} logged "
                          "(the referee's contact log is full)"))
    return out


def failures(summary: RunSummary, *, tolerance_m: float = DEFAULT_TOLERANCE_M,
             min_executed: float = MIN_EXECUTED_FRAC) -> list[Failure]:
    """Every failure of a run summary, as the summary's :class:`Failure` lines.

    ``summary`` is the typed :class:`~swarm.ops.summary.RunSummary` (its builder's draft
    converted by :func:`judged`, which puts these failures in; its own ``failures`` are
    not read): ``duration_s``, ``robots`` and each robot's ``ticks`` and
    ``executed_ticks`` are required fields of the type, so a draft without them never
    reaches the verdict — no default judges a robot on no ticks.

    Robots in the summary's order (:func:`robot_failures`, a blocked goal from
    ``summary.blocked_goals`` said in its line), then the contacts
    (:func:`contact_failures` on ``summary.violations``). A summary whose referee
    counted no contacts (``violations`` empty or without ``contacts_total``: physics
    left no summary) gets a line with robot None, since nobody can say the robots never
    touched. Then, for a launched run, missing or empty wire accounting
    (``wire_accounting``, :func:`wire_failure`) and the deaths (:func:`death_failures`
    on ``deaths``, ``restarts``, ``tolerate_restarts``).
    """
    out = []
    for rid, r in summary.robots.items():
        for line in robot_failures(rid, r, duration_s=summary.duration_s,
                                   tolerance_m=tolerance_m, min_executed=min_executed,
                                   blocked=summary.blocked_goals.get(str(rid))):
            out.append(Failure(robot=int(rid) if str(rid).isdigit() else rid, reason=line))
    violations = summary.violations
    if violations.contacts_total is None:      # {}: physics left no accounting
        out.append(Failure(robot=None, reason="contacts not counted: the referee (physics) "
                                              "left no violation accounting"))
    else:
        for rid_, line in contact_failures(violations):
            out.append(Failure(robot=rid_, reason=line))
    wire_line = wire_failure(summary.wire_accounting)
    if wire_line is not None:
        out.append(Failure(robot=None, reason=wire_line))
    for rid_, line in death_failures(summary.deaths or [], summary.restarts or [],
                                     tolerate_restarts=bool(summary.tolerate_restarts)):
        out.append(Failure(robot=rid_, reason=line))
    return out


def judged(draft: Mapping[str, Any], *, tolerance_m: float,
           name: str = "run summary") -> RunSummary:
    """A builder's draft summary (the engine's, the launcher's) typed, then judged.

    The draft is converted to :class:`~swarm.ops.summary.RunSummary` first (with no
    failures; :func:`swarm.ops.summary.load_summary`: a missing, mistyped or undeclared
    key is a :class:`~swarm.ops.summary.SummaryError` naming ``name`` and the field),
    then :func:`failures` reads the typed value and its lines are put in. So the verdict
    never judges an untyped draft, where a misspelt key would read as absent.
    """
    typed = load_summary({**draft, "failures": []}, name=name)
    return msgspec.structs.replace(typed, failures=failures(typed, tolerance_m=tolerance_m))
