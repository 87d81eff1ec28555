"""The run summary, declared once: what ``swarm simulate --json`` and ``swarm launch
--summary-json`` write.

Both commands build their summary from their own sources (the in-process engine's
counters; the children's ``SUMMARY`` lines, physics' referee and the wire monitor) as a
draft, convert it to :class:`RunSummary` — checking every field's type and refusing a
key the type does not declare — judge the typed value (its ``failures``: ``judged`` in
swarm/ops/verdict.py) and write it as plain data (:func:`to_data`; :func:`normalize`
converts and back in one step). So both files have the same keys, in the same order,
with the same types: a field one of them cannot know is ``null`` there (the engine has
no wire, no processes, no start-up barrier; the launcher has no
``max_deflection_rad`` and no per-robot barrier minimum). ``version`` counts
incompatible changes of this layout; a new optional field does not change it.

Whoever reads a summary back — the launcher's table and ``--compare``, the benchmarks
reading ``--summary-json`` or ``simulate --json`` — reads it with :func:`load_summary`
(a file, its bytes, or the data already decoded) and gets a :class:`RunSummary`, or a
:class:`SummaryError` naming the file and the field: no reader defaults a missing or
mistyped field.

``docs/run-summary.schema.json`` is generated from these Structs (``python -m
swarm.ops.summary > docs/run-summary.schema.json``; a test keeps it current), as
``docs/scenario.schema.json`` is from the scenario's. The failure rules that read a
summary are in :mod:`swarm.ops.verdict`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import msgspec

from swarm.errors import SwarmError

__all__ = [
    "SUMMARY_VERSION",
    "Contact",
    "Death",
    "Failure",
    "Restart",
    "RobotSafety",
    "RobotSummary",
    "RunSummary",
    "SafetySummary",
    "SummaryError",
    "Violations",
    "json_schema",
    "json_schema_text",
    "load_summary",
    "normalize",
    "to_data",
]

SUMMARY_VERSION = 1
"""Version of the summary layout (:attr:`RunSummary.version`)."""


class _Strict(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """Every summary Struct: keyword fields, no undeclared key."""


class RobotSafety(_Strict, kw_only=True):
    """One robot's safety-filter counts (docs/SAFETY.md §3)."""

    interventions: int
    infeasible: int
    min_barrier_m: float | None = None       # engine only: smallest barrier value seen
    current_estimate: list[float] | None = None   # engine only: the current observer's


class SafetySummary(_Strict, kw_only=True):
    """The safety filter of the run: on or off, and what it did."""

    enabled: bool
    filter: bool
    current_rejection: bool
    interventions: int
    infeasible: int
    robots: dict[str, RobotSafety]


class Failure(_Strict, kw_only=True):
    """One failure line of the verdict (swarm/ops/verdict.py); ``robot`` None for a
    run-wide one (a process, the referee, the wire accounting)."""

    robot: int | str | None
    reason: str


class Contact(_Strict, kw_only=True):
    """One contact onset of the referee's log: at simulated time ``t`` (s), body ``a``
    touched body ``b`` (a robot ``"robot<id>"``, an obstacle's or a boundary's name)."""

    t: float
    a: str
    b: str


class Violations(_Strict, kw_only=True, omit_defaults=True):
    """The referee's violation accounting (docs/SAFETY.md §3), as physics writes it
    (``PoolPhysics.violations`` in simulator/physics.py).

    Every field is optional, default None, and a None field is left out of the data:
    a launched run whose physics left no summary has ``{}`` here (the verdict then says
    the contacts were not counted), and a present ``0`` or ``[]`` stays as it is.
    """

    contacts_total: int | None = None          # every onset, logged or not
    contacts: list[Contact] | None = None      # the logged onsets (at most the log's length)
    boundary_breaches: int | None = None
    boundaries: list[str] | None = None        # which names of ``contacts`` are the tank's
    actuator_limit_steps: dict[str, int] | None = None     # per robot id
    min_clearance_m: dict[str, float | None] | None = None  # per robot id; None: nothing near


class Death(_Strict, kw_only=True):
    """A process that died unexpectedly (swarm/ops/supervisor.py): its exit code and the
    wall time ``at`` (s since the epoch)."""

    name: str
    pid: int
    code: int
    at: float


class Restart(_Strict, kw_only=True):
    """A process the supervisor started again: the new ``pid``, at wall time ``at``."""

    name: str
    pid: int
    at: float


class RobotSummary(_Strict, kw_only=True):
    """One robot's row (swarm/ops/verdict.py has the meaning of the tick counts)."""

    ticks: int
    executed_ticks: int
    waiting_ticks: int
    missed_ticks: int
    localized_t: float | None
    events: int
    avoidance_ticks: int
    updates: int
    publishes: int | None = None               # engine: state messages the controller sent
    commands: int | None = None                # engine: command messages
    reduction: float | None
    final_error_m: float
    rms_error_last10pct_m: float
    max_deflection_rad: float | None = None    # engine: pendulum adaptation (15)–(16)
    # launcher only: its own SUMMARY line, and the wire monitor's counts (None: missing)
    update_reduction: float | None = None
    state_msgs: int | None = None
    cmd_msgs: int | None = None
    summary_missing: bool | None = None
    started_t: float | None = None
    unjudged_ticks: int | None = None
    own_state_msgs: int | None = None
    keepalive_msgs: int | None = None
    injected_loss: int | None = None
    own_cmd_msgs: int | None = None
    dropped: dict[str, Any] | None = None
    safety_interventions: int | None = None
    safety_infeasible: int | None = None
    telemetry_msgs: int | None = None
    bytes: dict[str, int] | None = None
    total_msgs: int | None = None
    total_bytes: int | None = None
    query_replies: int | None = None
    link_bytes_est: int | None = None
    # launch --compare: against the continuous run
    msg_saving: float | None = None
    byte_saving: float | None = None


class RunSummary(_Strict, kw_only=True):
    """A whole run, engine or launched (module docstring)."""

    version: int = SUMMARY_VERSION
    scenario: str
    trigger: str
    trigger_spec: str
    duration_s: float
    tick_hz: float
    wall_s: float
    collisions: int
    min_clearance_m: float
    obstacles_triggering_avoidance: list[str]
    leader: dict[str, Any]
    noise: bool | None = None                  # engine: its measurement noise
    missed_fixes: int | None = None            # engine: fixes lost (localization.miss_prob)
    tolerance_m: float
    robots: dict[str, RobotSummary]
    safety: SafetySummary
    violations: Violations
    blocked_goals: dict[str, str]
    failures: list[Failure]
    # launcher only
    speed: float | None = None
    camera_noise: bool | None = None
    contacts: list[Any] | None = None
    watchdog_stops: int | None = None
    wire: dict[str, dict[str, int]] | None = None
    wire_accounting: Literal["counted", "missing", "empty"] | None = None
    cameras: dict[str, Any] | None = None
    scheduling: dict[str, Any] | None = None
    processes: dict[str, Any] | None = None
    deaths: list[Death] | None = None
    restarts: list[Restart] | None = None
    tolerate_restarts: bool | None = None
    interrupted: bool | None = None
    logdir: str | None = None
    barrier: dict[str, Any] | None = None
    secure: dict[str, Any] | None = None
    baseline: RunSummary | None = None         # launch --compare: the continuous run


def normalize(summary: dict[str, Any]) -> dict[str, Any]:
    """``summary`` as :class:`RunSummary` lays it out: every field, in order, ``None``
    for what this kind of run cannot know; values unchanged (NaN stays NaN).

    Raises
    ------
    msgspec.ValidationError
        A field of the wrong type, a missing required one, or a key not declared.
    """
    return to_data(msgspec.convert(summary, RunSummary))


class SummaryError(SwarmError, ValueError):
    """A run summary that is not one: unreadable, not JSON, or a field missing, of the
    wrong type, or not declared. The message names the source and the field."""


def load_summary(source: str | Path | bytes | Mapping[str, Any], *,
                 name: str | None = None) -> RunSummary:
    """A run summary read back as :class:`RunSummary`, validated field by field.

    Parameters
    ----------
    source : str, Path, bytes or Mapping
        A file written by ``swarm simulate --json`` / ``swarm launch --summary-json``
        (a path), its content (bytes), or the summary already decoded (a mapping, e.g.
        the last line of ``simulate --json -``'s output after ``json.loads``).
    name : str, optional
        What to call the source in an error (default: the path, or "summary").

    Raises
    ------
    SummaryError
        The file cannot be read, is not JSON, or a field is missing, mistyped or not
        declared, e.g. ``run.json: Object missing required field `final_error_m` - at
        `$.robots['2']```.
    """
    where = name or (str(source) if isinstance(source, (str, Path)) else "summary")
    data: Any = source
    if isinstance(source, (str, Path)):
        try:
            data = Path(source).read_bytes()
        except OSError as exc:
            raise SummaryError(f"{where}: cannot read the run summary: {exc}") from None
    if isinstance(data, (bytes, bytearray)):
        try:    # the stdlib's decoder: a summary writes "no measurement" as NaN
            data = json.loads(data)
        except ValueError as exc:
            raise SummaryError(f"{where}: not JSON: {exc}") from None
    if not isinstance(data, Mapping):
        raise SummaryError(f"{where}: a run summary is a JSON object, "
                           f"found {type(data).__name__}")
    try:
        return msgspec.convert(dict(data), RunSummary)
    except msgspec.ValidationError as exc:
        raise SummaryError(f"{where}: {_which_robot(data, str(exc))}") from None


def _which_robot(data: Mapping[str, Any], message: str) -> str:
    """msgspec's ``message`` with the robot named: its path says ``$.robots[...]`` for
    any key of a dict; the first robot whose row does not convert is the one."""
    for prefix, rows, row_type in (
            ("$.robots[...]", data.get("robots"), RobotSummary),
            ("$.safety.robots[...]", (data.get("safety") or {}).get("robots")
             if isinstance(data.get("safety"), Mapping) else None, RobotSafety)):
        if prefix not in message or not isinstance(rows, Mapping):
            continue
        for rid, row in rows.items():
            try:
                msgspec.convert(row, row_type)
            except msgspec.ValidationError:
                return message.replace(prefix, f"{prefix[:-5]}[{str(rid)!r}]")
    return message


def to_data(summary: RunSummary) -> dict[str, Any]:
    """``summary`` as plain data, in the layout of the files (what :func:`normalize`
    returns): the inverse of :func:`load_summary`."""
    out: dict[str, Any] = msgspec.to_builtins(summary)
    return out


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a run summary, generated from the Structs."""
    schema = msgspec.json.schema(RunSummary)
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "swarm run summary",
        "description": "The summary of `swarm simulate --json` and `swarm launch "
                       "--summary-json` (swarm/ops/summary.py). Non-finite numbers "
                       "(no measurement) are written as NaN.",
        **schema,
    }


def json_schema_text() -> str:
    """:func:`json_schema` as the text shipped in ``docs/run-summary.schema.json``."""
    return json.dumps(json_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


if __name__ == "__main__":  # pragma: no cover - python -m swarm.ops.summary
    print(json_schema_text(), end="")
