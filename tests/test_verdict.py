"""Honest run summaries (swarm/ops/verdict.py): failure lines, reduction over executed ticks."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import msgspec
import pytest
import yaml

from simulator.engine import Engine
from swarm.config.scenario import load_scenario, parse_scenario
from swarm.ops.summary import RobotSummary, RunSummary, Violations
from swarm.ops.verdict import (
    WIRE_COUNTED,
    WIRE_EMPTY,
    WIRE_MISSING,
    blocked_goals,
    contact_failures,
    failures,
    fmt_reduction,
    reduction,
    robot_failures,
    wire_accounting,
)

GOOD = {"ticks": 840, "executed_ticks": 835, "waiting_ticks": 5, "missed_ticks": 0,
        "localized_t": 0.1, "final_error_m": 0.01}
# The other required fields of a robot's row, which no rule reads.
_UNJUDGED_ROW = {"events": 0, "avoidance_ticks": 0, "updates": 0, "reduction": None,
                 "rms_error_last10pct_m": 0.01}


def _row(r: dict[str, Any]) -> RobotSummary:
    """The typed row the verdict reads (swarm/ops/summary.py), from the fields a test
    sets."""
    return msgspec.convert({**_UNJUDGED_ROW, **r}, RobotSummary)


def _run(**fields: Any) -> RunSummary:
    """A typed summary around ``fields`` (``robots`` as dicts of :func:`_row`); what a
    test leaves out is as a builder without it writes it: ``violations`` empty (physics
    left none), no blocked goal, and no wire, deaths or restarts (the engine)."""
    robots = {rid: {**_UNJUDGED_ROW, **r} for rid, r in fields.pop("robots").items()}
    base = {"scenario": "test", "trigger": "event", "trigger_spec": "event",
            "duration_s": 1.0, "tick_hz": 20.0, "wall_s": 0.0, "collisions": 0,
            "min_clearance_m": 1.0, "obstacles_triggering_avoidance": [], "leader": {},
            "tolerance_m": 0.1, "violations": {}, "blocked_goals": {}, "failures": [],
            "safety": {"enabled": False, "filter": False, "current_rejection": False,
                       "interventions": 0, "infeasible": 0, "robots": {}}}
    return msgspec.convert({**base, **fields, "robots": robots}, RunSummary)


def test_a_robot_that_flew_has_no_failure() -> None:
    assert robot_failures(3, _row(GOOD), duration_s=42.0) == []


def test_never_localized_is_one_line_naming_the_robot_and_why() -> None:
    """Kills: a robot without fixes passing (the issue: 21 robots at '99.9 %'), or one
    line per consequence instead of the cause."""
    r = {**GOOD, "localized_t": None, "executed_ticks": 0, "waiting_ticks": 840,
         "final_error_m": 9.0}
    assert robot_failures(7, _row(r), duration_s=42.0) == [
        "robot 7 never localized: no camera fix in 42 s"]


def test_too_few_executed_ticks_and_no_convergence_are_reported() -> None:
    """Kills: the 90 % rule off by the waiting or missed ticks, a tolerance compared the
    wrong way round."""
    r = {**GOOD, "executed_ticks": 700, "waiting_ticks": 40, "missed_ticks": 100}
    (line,) = robot_failures(2, _row(r), duration_s=42.0)
    assert line.startswith("robot 2 ran control on 83 % of its ticks (700 of 840;")
    assert "40 waiting" in line and "100 missed" in line
    assert robot_failures(2, _row({**GOOD, "executed_ticks": 756}), duration_s=42.0) == []
    lines = robot_failures(2, _row({**GOOD, "final_error_m": 0.3}), duration_s=42.0,
                           tolerance_m=0.2)
    assert lines == ["robot 2 did not converge: final error 0.300 m > tolerance 0.2 m"]
    assert robot_failures(2, _row({**GOOD, "final_error_m": 0.15}), duration_s=42.0,
                          tolerance_m=0.2) == []
    # as the launcher writes a robot whose process left no SUMMARY line
    missing = {**GOOD, "summary_missing": True, "localized_t": None, "executed_ticks": 0,
               "waiting_ticks": 0, "final_error_m": math.nan}
    assert "left no summary" in robot_failures(4, _row(missing), duration_s=1.0)[0]
    # restarted at tick 100: judged over its last process' 740 ticks (700 run: 95 %)
    restarted = {**GOOD, "executed_ticks": 700, "missed_ticks": 100, "unjudged_ticks": 100,
                 "waiting_ticks": 40}
    assert robot_failures(2, _row(restarted), duration_s=42.0) == []


def test_reduction_counts_only_ticks_that_ran_control() -> None:
    """Kills: reduction over scheduled ticks (a robot that never ran would show ~100 %)."""
    assert reduction(20, 100, per_tick=2) == pytest.approx(0.9)
    assert reduction(0, 0) is None
    assert fmt_reduction(None) == "—"
    assert fmt_reduction(0.986) == "98.6 %"


NO_CONTACTS = {"contacts_total": 0, "contacts": [], "boundary_breaches": 0}


def test_failures_of_a_summary_in_robot_order() -> None:
    summary = {"duration_s": 10.0, "violations": NO_CONTACTS, "robots": {
        "1": GOOD, "2": {**GOOD, "localized_t": None}, "3": {**GOOD, "final_error_m": 1.0}}}
    assert [f.robot for f in failures(_run(**summary))] == [2, 3]


def test_a_contact_fails_the_robots_that_touched_even_when_they_converged() -> None:
    """Robotarium's rule: a contact is a failure whatever the final errors. One line per
    robot at its first onset, both robots of a robot–robot pair, walls called breaches.
    Kills: contacts ignored by the verdict (the crossing run with safety off exited 0
    for robots that touched and converged), only side ``a`` of a pair blamed, the
    earliest onset not the one named, boundaries not told apart from obstacles."""
    viol = {"contacts_total": 3, "boundary_breaches": 1, "boundaries": ["wall_x+"],
            "contacts": [
        {"t": 4.0, "a": "robot3", "b": "pier"},
        {"t": 2.5, "a": "robot1", "b": "robot3"},
        {"t": 7.25, "a": "robot2", "b": "wall_x+"}]}
    summary = {"duration_s": 10.0, "violations": viol,
               "robots": {"1": GOOD, "2": GOOD, "3": GOOD}}
    got = [(f.robot, f.reason) for f in failures(_run(**summary))]
    assert got == [
        (3, "robot 3 touched robot 1 at t=2.50 s (2 contacts in all: robot 1, pier)"),
        (1, "robot 1 touched robot 3 at t=2.50 s (1 contact in all: robot 3)"),
        (2, "robot 2 breached the boundary wall_x+ at t=7.25 s (1 contact in all: wall_x+)"),
    ]


def test_contacts_beyond_the_log_and_an_uncounted_run_are_failures() -> None:
    """Kills: a full contact log hiding later contacts, and a summary without the
    referee's accounting (physics died: ``violations`` empty, as the launcher writes it
    then, or without ``contacts_total``) read as "no contacts"."""
    viol = {"contacts_total": 5, "contacts": [{"t": 1.0, "a": "robot1", "b": "s"}]}
    lines = contact_failures(msgspec.convert(viol, Violations))
    assert lines[-1] == (None, "4 more contacts after the 1 logged (the referee's contact "
                               "log is full)")
    for missing in ({}, {"boundary_breaches": 0}):
        (f,) = failures(_run(duration_s=1.0, robots={"1": GOOD}, violations=missing))
        assert f.robot is None and "contacts not counted" in f.reason


def test_crossing_without_safety_fails_on_its_contacts(tmp_path: Path) -> None:
    """The engine's summary: with the filter off, the two crossing formations touch
    (robots 1–2 at t≈2.55 s) and robots 1 and 2 still converge — their only failure is
    the contact. Kills: the engine not passing violations to the verdict."""
    sc = load_scenario("crossing").without_safety()
    s = Engine(sc).run(10.0).summary
    reasons = {f["robot"]: f["reason"] for f in s["failures"]}
    assert reasons[1].startswith("robot 1 touched robot 2 at t=2.5")
    assert reasons[2].startswith("robot 2 touched robot 1 at t=2.5")
    safe = Engine(load_scenario("crossing")).run(10.0).summary
    assert [f for f in safe["failures"] if "touched" in f["reason"]] == []


def test_engine_summary_and_simulate_exit_code_follow_the_tolerance(tmp_path: Path) -> None:
    """The engine's summary carries executed/waiting ticks and failures; ``swarm
    simulate`` exits 1 with a FAIL line when a robot ends above the scenario's
    tolerance_m, 0 otherwise. Kills: a summary or exit code that ignores the verdict."""
    sc = load_scenario("paper_sim")
    s = Engine(sc).run(20.0).summary
    r = s["robots"]["1"]
    assert r["executed_ticks"] + r["waiting_ticks"] + r["missed_ticks"] == r["ticks"] == 2000
    assert r["localized_t"] == 0.0
    raw = copy.deepcopy(dict(sc.raw))
    raw["tolerance_m"] = 1e-6
    path = tmp_path / "strict.yaml"
    path.write_text(yaml.safe_dump(raw))
    strict = parse_scenario(raw, "strict.yaml")
    assert {f["robot"] for f in Engine(strict).run(20.0).summary["failures"]} == {1, 2, 3}
    out = tmp_path / "s.json"
    proc = subprocess.run([sys.executable, "-m", "swarm", "simulate", str(path), "--quiet",
                           "--duration", "20", "--json", str(out)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "FAIL robot 1 did not converge" in proc.stderr
    assert len(json.loads(out.read_text())["failures"]) == 3


# -- what only processes get wrong: wire accounting, deaths; blocked goals --------------

def test_missing_or_empty_wire_accounting_fails_the_run() -> None:
    """Kills: no wire.json read as zero messages (every robot at 100 %, exit 0), an
    empty count accepted, or the rule firing on a counted run or an engine summary."""
    assert wire_accounting(None) == WIRE_MISSING
    assert wire_accounting({}) == WIRE_EMPTY
    assert wire_accounting({"wire": {"state": {"msgs": 0, "bytes": 0}}}) == WIRE_EMPTY
    assert wire_accounting({"wire": {"truth": {"msgs": 3, "bytes": 9}}}) == WIRE_COUNTED
    base = {"duration_s": 1.0, "robots": {"1": GOOD}, "violations": NO_CONTACTS}
    assert failures(_run(**base)) == []                      # the engine: no wire
    assert failures(_run(**{**base, "wire_accounting": WIRE_COUNTED})) == []
    for acc in (WIRE_MISSING, WIRE_EMPTY):
        (f,) = failures(_run(**{**base, "wire_accounting": acc}))
        assert f.robot is None and f.reason.startswith(f"wire accounting {acc}")


def test_a_recovered_death_fails_unless_restarts_are_tolerated() -> None:
    """Kills: the old rule (a death forgiven when the supervisor restarted the process),
    ``--tolerate-restarts`` forgiving an unrecovered death too, and a restart *before*
    the death counted as its recovery."""
    death = {"name": "robot1", "pid": 41, "code": -9, "at": 10.0}
    later = {"name": "robot1", "pid": 42, "at": 10.6}
    earlier = {"name": "robot1", "pid": 40, "at": 5.0}
    base = {"duration_s": 1.0, "robots": {"1": GOOD}, "violations": NO_CONTACTS,
            "deaths": [death]}
    (f,) = failures(_run(**{**base, "restarts": [later]}))
    assert f.robot == 1
    assert f.reason.startswith("robot1 (pid 41) died with exit code -9 and was restarted")
    assert failures(_run(**{**base, "restarts": [later], "tolerate_restarts": True})) == []
    for restarts in ([], [earlier]):
        for tolerate in (False, True):
            (f,) = failures(_run(**{**base, "restarts": restarts,
                                    "tolerate_restarts": tolerate}))
            assert f.reason.endswith("and was not restarted"), f
    (f,) = failures(_run(**{**base, "deaths": [{**death, "name": "router"}], "restarts": []}))
    assert f.robot is None


def _blocked_pool(tmp_path: Path) -> tuple[Path, dict]:
    """paper_pool with a sphere on robot 1's place at the end of the mission."""
    sc = load_scenario("paper_pool")
    place = (sc.leader.trajectory().position(sc.duration_s) + sc.desired_offsets()[1]
             - sc.desired_offsets()[sc.leader.id])
    raw = copy.deepcopy(dict(sc.raw))
    raw["obstacles"] = [*raw.get("obstacles", []), {
        "name": "rock", "type": "sphere", "center": [float(x) for x in place],
        "radius": 0.1}]
    path = tmp_path / "blocked.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path, raw


def test_a_blocked_goal_is_named_at_load_and_in_the_fail_line(tmp_path: Path) -> None:
    """Kills: no check of the goals against the obstacles (a blocked robot only "did not
    converge"), the check flagging free goals (every shipped scenario has none), and the
    reason not reaching the robot's FAIL line."""
    for name in ("paper_pool", "paper_sim", "crossing", "lagoon", "narrow_passage"):
        assert blocked_goals(load_scenario(name)) == {}, name
    path, raw = _blocked_pool(tmp_path)
    blocked = blocked_goals(parse_scenario(raw, str(path)))
    assert list(blocked) == ["1"] and "inside rock" in blocked["1"], blocked
    r = {**GOOD, "final_error_m": 0.4}
    summary = {"duration_s": 1.0, "robots": {"1": r, "2": r}, "violations": NO_CONTACTS,
               "blocked_goals": blocked}
    lines = {f.robot: f.reason for f in failures(_run(**summary))}
    assert lines[1].startswith("robot 1 did not converge (goal blocked: its place (")
    assert lines[2].startswith("robot 2 did not converge: final error")
    proc = subprocess.run([sys.executable, "-m", "swarm", "simulate", str(path), "--quiet",
                           "--duration", "5"], capture_output=True, text=True, timeout=120)
    assert "warning: robot 1's goal is blocked: its place (" in proc.stderr, proc.stderr
    assert "robot 2's goal" not in proc.stderr
