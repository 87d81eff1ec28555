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
