"""Reading a run summary back (swarm/ops/summary.py ``load_summary``): a file of
``swarm simulate --json`` / ``swarm launch --summary-json`` becomes a typed
:class:`~swarm.ops.summary.RunSummary`, or fails with a message naming the file and the
field. No reader defaults a missing or mistyped field to something that reads as a
result.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest

from simulator.engine import Engine
from swarm.config.scenario import load_scenario
from swarm.errors import SwarmError
from swarm.ops.summary import RunSummary, SummaryError, load_summary, to_data

pytestmark = pytest.mark.xdist_group("summary_load")   # the module fixture built once


@pytest.fixture(scope="module")
def engine_summary() -> dict[str, Any]:
    """A real engine summary (what ``swarm simulate --json`` writes), 3 s of paper_pool."""
    return Engine(load_scenario("paper_pool"), "event").run(3.0).summary


def _write(tmp_path: Path, data: dict[str, Any], name: str = "run.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data, indent=2) + "\n")     # as simulate --json does
    return path


def test_a_written_summary_reads_back_typed_and_unchanged(
        tmp_path: Path, engine_summary: dict[str, Any]) -> None:
    """The file, its bytes and the decoded data give the same RunSummary, whose plain
    data is the file's, bit for bit (NaN stays NaN). Kills: a reader that drops or
    renames a field on the way, or reads NaN as something else."""
    path = _write(tmp_path, engine_summary)
    typed = load_summary(path)
    assert isinstance(typed, RunSummary)
    assert typed.robots["1"].ticks == engine_summary["robots"]["1"]["ticks"]
    assert typed.safety.enabled is engine_summary["safety"]["enabled"]
    for other in (load_summary(path.read_bytes()), load_summary(json.loads(path.read_text())),
                  load_summary(str(path))):
        assert other == typed
    assert json.dumps(to_data(typed), indent=2) + "\n" == path.read_text()


def _broken(summary: dict[str, Any], how: str) -> dict[str, Any]:
    bad = copy.deepcopy(summary)
    if how == "robot field missing":
        del bad["robots"]["2"]["final_error_m"]
    elif how == "robot field mistyped":
        bad["robots"]["2"]["ticks"] = "many"
    elif how == "run field missing":
        del bad["failures"]
    elif how == "safety as a bool":
        bad["safety"] = True
    elif how == "undeclared key":
        bad["robots"]["2"]["finall_error_m"] = 0.0
    return bad


@pytest.mark.parametrize("how, names", [
    ("robot field missing", ["final_error_m", "robots", "'2'"]),
    ("robot field mistyped", ["ticks", "robots", "'2'", "int"]),
    ("run field missing", ["failures"]),
    ("safety as a bool", ["safety"]),
    ("undeclared key", ["finall_error_m"]),
])
def test_a_missing_or_mistyped_field_fails_naming_the_file_and_field(
        tmp_path: Path, engine_summary: dict[str, Any], how: str, names: list[str]) -> None:
    """Each broken summary fails to load with a :class:`SummaryError` (a SwarmError, so
    the CLI prints it without a traceback) whose message starts with the file and names
    the field. Mutation killed: a reader that silently defaults — e.g. a missing
    ``final_error_m`` read as NaN or 0, a robot's ``ticks`` of "many" passed on, the
    launcher's former ``"safety": true`` accepted, a misspelt key ignored."""
    path = _write(tmp_path, _broken(engine_summary, how), name="broken-run.json")
    with pytest.raises(SummaryError) as info:
        load_summary(path)
    message = str(info.value)
    assert isinstance(info.value, SwarmError)
    assert message.startswith(f"{path}: "), message
    for name in names:
        assert name in message, (name, message)


def test_unreadable_sources_fail_naming_them(tmp_path: Path) -> None:
    """A missing file, a file that is not JSON, a JSON list, and decoded data given a
    name each fail with that name. Kills: an unreadable summary read as an empty one
    (``{}``: no robot, so no failure)."""
    cases = [(tmp_path / "absent.json", "cannot read"),
             (_write_text(tmp_path / "half.json", '{"version": 1, "rob'), "not JSON"),
             (_write_text(tmp_path / "list.json", "[]"), "JSON object, found list")]
    for path, what in cases:
        with pytest.raises(SummaryError, match=what) as info:
            load_summary(path)
        assert str(info.value).startswith(f"{path}: ")
    with pytest.raises(SummaryError, match=r"^the baseline: .*`scenario`"):
        load_summary({}, name="the baseline")


def _write_text(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_the_verdict_judges_the_typed_summary_never_a_defaulted_draft(
        engine_summary: dict[str, Any]) -> None:
    """The builders' drafts reach the verdict (swarm/ops/verdict.py) only through
    :func:`~swarm.ops.verdict.judged`, which types them first: without ``duration_s``,
    ``robots`` or a robot's ``ticks``/``executed_ticks``, or with a misspelt key, it
    raises a :class:`SummaryError` naming the field instead of judging; a whole draft
    is judged to the same failures and the same file. Mutation killed: a default for
    what the verdict judges on (``ticks: int = 0`` in RobotSummary: a robot without
    ticks escapes the 90 % rule; ``robots`` defaulting to ``{}``: a run that reported
    nothing passes), or judging the untyped draft, where ``unjudged_tick`` (misspelt)
    read as absent."""
    from swarm.ops.verdict import failures, judged

    draft = {k: v for k, v in engine_summary.items() if k != "failures"}
    typed = judged(draft, tolerance_m=engine_summary["tolerance_m"])
    assert json.dumps(to_data(typed)) == json.dumps(engine_summary)
    assert failures(typed) == typed.failures
    for key in ("ticks", "executed_ticks", "unjudged_tick"):
        bad = copy.deepcopy(draft)
        row = bad["robots"]["2"]
        if key in row:
            del row[key]
        else:
            row[key] = 0
        with pytest.raises(SummaryError, match=rf"^the draft: .*{key}.*robots\['2'\]"):
            judged(bad, tolerance_m=0.1, name="the draft")
    for key in ("duration_s", "robots"):
        bad = {k: v for k, v in draft.items() if k != key}
        with pytest.raises(SummaryError, match=f"`{key}`"):
            judged(bad, tolerance_m=0.1)


# -- the typed blocks: the referee's violations, the deaths and restarts ---------------

@pytest.mark.parametrize("where, block, names", [
    ("violations", {"contacts_total": 0, "contacts": [], "contact_total": 0},
     ["unknown field `contact_total`", "$.violations"]),
    ("violations", {"contacts_total": 1, "contacts": [{"a": "robot1", "b": "pier"}]},
     ["missing required field `t`", "$.violations.contacts[0]"]),
    ("violations", {"contacts_total": 1,
                    "contacts": [{"t": 1.0, "a": "robot1", "b": "pier", "n": 2}]},
     ["unknown field `n`", "$.violations.contacts[0]"]),
    ("violations", {"contacts_total": "3"}, ["`$.violations.contacts_total`", "int"]),
    ("deaths", [{"name": "robot1", "pid": 7, "code": -9}],
     ["missing required field `at`", "$.deaths[0]"]),
    ("restarts", [{"name": "robot1", "pid": 8, "at": 1.0, "code": 0}],
     ["unknown field `code`", "$.restarts[0]"]),
])
def test_a_bad_violations_death_or_restart_block_fails_naming_the_field(
        tmp_path: Path, engine_summary: dict[str, Any], where: str, block: Any,
        names: list[str]) -> None:
    """The referee's ``violations`` (and each contact in it), the ``deaths`` and the
    ``restarts`` are typed: an undeclared key, a contact without its time, a count as a
    string, a death without its time fail to load with a SummaryError naming the file
    and the field. Mutation killed: any of them back to a plain ``dict[str, Any]`` (a
    misspelt ``contact_total`` read as absent, i.e. "contacts not counted"; a contact
    without ``t`` crashing the verdict), ``forbid_unknown_fields`` off on the new
    Structs, or a default for ``Contact.t`` / ``Death.at``."""
    bad = {**copy.deepcopy(engine_summary), where: block}
    path = _write(tmp_path, bad, name="bad-block.json")
    with pytest.raises(SummaryError) as info:
        load_summary(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    for name in names:
        assert name in message, (name, message)


FULL_VIOLATIONS = {
    "contacts_total": 2, "contacts": [{"t": 2.55, "a": "robot1", "b": "robot2"}],
    "boundary_breaches": 0, "boundaries": ["floor", "wall_x+"],
    "actuator_limit_steps": {"1": 43, "2": 0}, "min_clearance_m": {"1": -0.05, "2": None}}


@pytest.mark.parametrize("block", [
    {},                                                   # physics left no summary
    FULL_VIOLATIONS,
    {"contacts_total": 0, "contacts": [], "boundary_breaches": 0, "boundaries": [],
     "actuator_limit_steps": {}, "min_clearance_m": {}},  # zeros and empties, not absent
])
def test_a_violations_block_round_trips_unchanged(
        engine_summary: dict[str, Any], block: dict[str, Any]) -> None:
    """``{}`` (a launched run whose physics left nothing) reads back as ``{}``, a full
    block as the full block — key for key, in physics' order — and a present ``0`` or
    ``[]`` stays (it is not the default None); the verdict says "not counted" only for
    the empty one. Mutation killed: ``omit_defaults`` off on Violations (``{}`` written
    back as six nulls: the layout changes), a default of ``0``/``[]`` instead of None
    (``{}`` would read as "no contacts" and pass, and a present ``0`` be dropped), or a
    field order that reorders the block."""
    from swarm.ops.verdict import failures

    data = {**copy.deepcopy(engine_summary), "violations": copy.deepcopy(block)}
    typed = load_summary(data)
    back = to_data(typed)
    assert back == data
    assert json.dumps(back["violations"]) == json.dumps(block)
    not_counted = [f for f in failures(typed) if "contacts not counted" in f.reason]
    assert bool(not_counted) is (block == {}), not_counted


def test_the_physics_process_violations_load_and_are_judged() -> None:
    """What the physics process writes: ``PoolPhysics.violations()`` (a robot pair in
    contact, one robot nothing came near: its clearance None) inside its ``SUMMARY``
    line (JSON, keys sorted) loads as the summary's Violations, and the verdict names
    the contact. Mutation killed: a key physics writes left undeclared (an unknown-field
    error for every launched run), ``min_clearance_m`` typed without None, or a key
    order that depends on the writer (the sorted line read back in another order)."""
    from simulator.physics import PoolPhysics
    from swarm.net.node import parse_summary_line, summary_line
    from swarm.ops.summary import Violations, normalize
    from swarm.ops.verdict import contact_failures

    ph = PoolPhysics(ids=[1, 2, 3], radii=[0.1] * 3, max_speeds=[1.0] * 3)
    state = ph.initial_state(np.array([[0.0, 0.0, 0.0], [0.15, 0.0, 0.0], [50.0, 0.0, 0.0]]))
    ph.step(state, np.zeros((3, 3)), 0.05)
    line = parse_summary_line(summary_line("physics", None, {"violations": ph.violations()}))
    assert line is not None
    written = line["violations"]
    assert written["min_clearance_m"]["3"] is None and written["contacts_total"] == 1
    typed = msgspec.convert(written, Violations)
    assert msgspec.to_builtins(typed) == written
    assert list(msgspec.to_builtins(typed)) == list(ph.violations())   # one order
    assert [rid for rid, _ in contact_failures(typed)] == [1, 2]
    assert normalize({**_minimal_launch(), "violations": written})["violations"] == written


def _minimal_launch() -> dict[str, Any]:
    """The required fields of a summary around no robot."""
    return {"scenario": "t", "trigger": "event", "trigger_spec": "event", "duration_s": 1.0,
            "tick_hz": 20.0, "wall_s": 0.0, "collisions": 0, "min_clearance_m": 1.0,
            "obstacles_triggering_avoidance": [], "leader": {}, "tolerance_m": 0.1,
            "robots": {}, "blocked_goals": {}, "failures": [], "violations": {},
            "safety": {"enabled": False, "filter": False, "current_rejection": False,
                       "interventions": 0, "infeasible": 0, "robots": {}}}


def test_deaths_and_restarts_read_as_attributes_by_the_launch_printout(
        capsys: pytest.CaptureFixture[str]) -> None:
    """A launched summary's deaths and restarts load as Death/Restart, round-trip
    unchanged, and ``swarm launch``'s printout names the death from the typed value.
    Mutation killed: the printout still subscripting ``d['name']`` (a TypeError on a
    Death), or a death's pid/code not reaching its line."""
    from swarm.ops.launch import print_summary
    from swarm.ops.summary import Death, Restart

    deaths = [{"name": "robot1", "pid": 41, "code": -9, "at": 10.0}]
    restarts = [{"name": "robot1", "pid": 42, "at": 10.6}]
    data = {**_minimal_launch(), "violations": {"contacts_total": 0, "contacts": []},
            "deaths": deaths, "restarts": restarts}
    typed = load_summary(data)
    assert typed.deaths == [Death(name="robot1", pid=41, code=-9, at=10.0)]
    assert typed.restarts == [Restart(name="robot1", pid=42, at=10.6)]
    assert to_data(typed)["deaths"] == deaths and to_data(typed)["restarts"] == restarts
    print_summary(typed)
    assert "robot1 (pid 41) died with code -9" in capsys.readouterr().out
