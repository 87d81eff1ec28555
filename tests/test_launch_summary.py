"""The launcher's run summary from its children's outputs (swarm/ops/launch.py
``build_summary``): what it says when the wire monitor left nothing.

The children's ``SUMMARY`` lines are given (``Supervisor.summaries`` replaced); the wire
monitor's ``wire.json`` is written, or not, in the run's log directory, as the monitor
would. No process is started: the multi-process runs are in tests/*_zenoh.py.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from swarm.config.scenario import load_scenario
from swarm.ops.launch import Supervisor, build_summary, print_summary
from swarm.ops.summary import load_summary

NO_CONTACTS = {"contacts_total": 0, "contacts": [], "boundary_breaches": 0, "boundaries": []}


def _sup(logdir: Path) -> Supervisor:
    sup = Supervisor(logdir, quiet=True)
    own = {"ticks": 400, "executed_ticks": 400, "waiting_ticks": 0, "localized_t": 0.1,
           "updates": 12, "state_msgs": 10, "cmd_msgs": 8}
    sums: dict[str, Any] = {f"robot{i}": own for i in (1, 2)}
    sums["physics"] = {"violations": NO_CONTACTS, "collisions": 0, "robots": {
        str(i): {"final_error_m": 0.01, "rms_error_last10pct_m": 0.01} for i in (1, 2)}}
    sup.summaries = lambda: sums        # type: ignore[method-assign]
    return sup


def _summary(logdir: Path) -> dict[str, Any]:
    return build_summary(load_scenario("paper_pool"), "event", 20.0, 1.0, 21.0,
                         _sup(logdir), logdir, True)


@pytest.mark.parametrize("wire_json", [None, "", "{not json", '{"wire": {}, "robots": {}}'])
def test_no_wire_counts_fail_the_run_and_show_no_reduction(
        tmp_path: Path, wire_json: str | None, capsys: pytest.CaptureFixture[str]) -> None:
    """No ``wire.json`` (the monitor died or hung at shutdown and was killed), an
    unreadable one, or one that counted nothing: every reduction is None, shown "—",
    and the run fails with a line saying why.

    Mutation killed: the former fallback ``wire = {}`` read as zero messages — every
    robot at 100.0 % and no failure (exit 0)."""
    if wire_json is not None:
        (tmp_path / "wire.json").write_text(wire_json)
    s = _summary(tmp_path)
    assert s["wire_accounting"] in ("missing", "empty")
    for r in s["robots"].values():
        assert r["reduction"] is None and r["state_msgs"] is None and r["cmd_msgs"] is None
    reasons = [f["reason"] for f in s["failures"]]
    assert reasons == [f"wire accounting {s['wire_accounting']}: " + reasons[0].split(": ", 1)[1]]
    print_summary(load_summary(s))
    out = capsys.readouterr().out
    assert "100.0 %" not in out and "—" in out
    assert f"FAIL [event] wire accounting {s['wire_accounting']}" in out


def test_counted_wire_gives_reductions_and_no_wire_failure(tmp_path: Path) -> None:
    """The same run with the monitor's counts: reductions over the executed ticks, no
    failure. Mutation killed: the wire rule firing on a counted run."""
    per = {"state": {"msgs": 10, "bytes": 900}, "cmd": {"msgs": 8, "bytes": 500},
           "total": {"msgs": 18, "bytes": 1400}, "link_bytes_est": 2000}
    (tmp_path / "wire.json").write_text(json.dumps({
        "duration_s": 20.0, "wire": {"state": {"msgs": 20, "bytes": 1800}},
        "robots": {"1": per, "2": per}}))
    s = _summary(tmp_path)
    assert s["wire_accounting"] == "counted"
    assert s["failures"] == []
    assert s["robots"]["1"]["reduction"] == pytest.approx(1 - 18 / 800)
    assert s["blocked_goals"] == {} and s["tolerate_restarts"] is False


def test_compare_table_reads_both_typed_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """``swarm launch --compare``'s printout from the two typed summaries: each run's
    line below the table keeps its ``[trigger]`` tag, and the savings against the
    continuous run are shown. Mutation killed: the tag printed as rich markup (it
    vanished, so the two lines could not be told apart), savings read from the wrong
    run."""
    from swarm.ops.launch import add_savings

    per = {"state": {"msgs": 10, "bytes": 900}, "cmd": {"msgs": 8, "bytes": 500},
           "total": {"msgs": 18, "bytes": 1400}, "link_bytes_est": 2000}
    (tmp_path / "wire.json").write_text(json.dumps({
        "duration_s": 20.0, "wire": {"state": {"msgs": 20, "bytes": 1800}},
        "robots": {"1": per, "2": per}}))
    run = load_summary(_summary(tmp_path))
    base = load_summary({**_summary(tmp_path), "trigger": "continuous",
                         "trigger_spec": "continuous"})
    for r in base.robots.values():
        r.total_msgs, r.link_bytes_est = 72, 8000
    add_savings(run, base)
    assert run.robots["1"].msg_saving == pytest.approx(0.75)     # 1 - 18 / 72
    assert run.robots["1"].byte_saving == pytest.approx(0.75)    # 1 - 2000 / 8000
    monkeypatch.setenv("COLUMNS", "200")        # the whole table, no column cut short
    print_summary(run, base)
    out = capsys.readouterr().out
    assert "[continuous] collisions 0" in out and "[event] collisions 0" in out
    assert out.count("75.0 %") == 4, out        # two robots, messages and bytes
