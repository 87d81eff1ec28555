"""BENCHMARKS.md and docs/MUTATION.md are what bench/report.py renders from the recorded
results (bench/results/*.json) and the templates, and the renderer refuses a result that
lacks what it needs. No benchmark runs here: only the committed JSONs are read.

Each test names the mutation (bug) it kills.
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

import report  # noqa: E402
import report_blocks  # noqa: E402

pytestmark = pytest.mark.xdist_group("bench_report")   # the module fixture built once


@pytest.fixture(scope="module")
def rendered() -> dict[Path, str]:
    results = report.Results()
    return {doc: report.render(tpl, results) for doc, tpl in report.DOCUMENTS.items()}


@pytest.mark.parametrize("doc", sorted(report.DOCUMENTS), ids=lambda p: p.name)
def test_document_equals_its_render_from_the_committed_results(doc: Path,
                                                               rendered: dict[Path, str]) -> None:
    """Kills: a figure edited by hand in BENCHMARKS.md or docs/MUTATION.md, a result JSON
    re-recorded (or a template edited) without `make bench-report`, and a renderer that
    drops a table. Fix: `make bench-report` (python bench/report.py)."""
    assert doc.read_text(encoding="utf-8") == rendered[doc], (
        f"{doc.relative_to(ROOT)} is not what bench/report.py renders: run `make bench-report`")


def test_every_block_of_the_templates_is_rendered_and_every_block_is_used(
        rendered: dict[Path, str]) -> None:
    """Kills: a block line left unreplaced in a document (a typo in a template, or the
    substitution skipped), and a registered block no template uses (a table silently
    gone from the documents)."""
    used = set()
    for doc, text in rendered.items():
        assert "<!-- block:" not in text, doc
        used |= set(report.BLOCK.findall(report.DOCUMENTS[doc].read_text(encoding="utf-8")))
    assert used == set(report_blocks.BLOCKS)


def test_each_table_names_the_command_revision_and_machine_of_its_results(
        rendered: dict[Path, str]) -> None:
    """Kills: a provenance line without the command or revision (or none at all) under a
    block that reads results, and a frontier block reading another file than FRONTIER."""
    bench = rendered[ROOT / "BENCHMARKS.md"]
    results = report.Results()
    for name in ("scale_rt", "latency", "stress_verdict", report_blocks.FRONTIER):
        git, date = report.revision(results, name)
        dirty = len(results[name]["machine"].get("git_dirty_outside_bench") or ())
        mods = (f" with {dirty} file{'s' if dirty > 1 else ''} modified outside bench/"
                if dirty else "")
        line = f"→ `bench/results/{name}.json` (revision `{git}`{mods}, {date}"
        assert line in bench, name
        assert f"`{report.command(results, name)}` {line}" in bench, name
    assert "python bench/scale.py --sizes 64 16 --cooldown 45 --out scale_rt" in bench
    assert f"bench/results/{report_blocks.FRONTIER}.png" in bench


def test_the_survivor_list_has_every_survivor_of_the_mutation_results(
        rendered: dict[Path, str]) -> None:
    """Kills: a survivor list cut short (a hand-trimmed table, or a renderer listing only
    the first file's survivors) and a summary whose count disagrees with the JSON."""
    data = json.loads((ROOT / "bench" / "results" / "mutation.json").read_text())
    files = data.get("files", data)
    names = [row["name"] for f in files.values() for row in f["survivors"]]
    assert names
    doc = rendered[ROOT / "docs" / "MUTATION.md"]
    rows = [ln for ln in doc.splitlines() if ln.startswith("| `control.")
            or ln.startswith("| `net.")]
    assert len(rows) == len(names)
    assert f"{len(names)} survivors" in doc


def test_the_remeasure_script_runs_the_recorded_command_of_every_result_shown() -> None:
    """Kills: `bench/report.py --commands` leaving out a result a document shows, or
    writing a command that cannot run as is (a launch by hand, a temporary path) as a
    line of the script instead of a comment."""
    script = report.commands()
    results = report.Results()
    lines = script.splitlines()
    for name in ("scale_rt", "latency", report_blocks.FRONTIER, "stress_verdict"):
        assert f".venv/bin/{report.command(results, name)}" in lines, name
    for line in lines[3:]:
        assert line.startswith((".venv/bin/python bench/", "# ")), line
        if not line.startswith("#"):
            script_path = ROOT / line.split()[1]
            assert script_path.is_file(), line
    assert any(ln.startswith("# mutation: ") for ln in lines)


def test_run_all_runs_every_runnable_result_the_documents_show_and_lists_the_rest(
        capsys: pytest.CaptureFixture[str]) -> None:
    """Kills: `bench/run_all.py` running its own list instead of the documents' runs (a
    table then never re-measured by `make bench`), dropping a run, hiding a result it
    cannot re-measure, or accepting an unknown `--only` name (a run silently skipped)."""
    import run_all

    all_runs = report.runs()
    assert run_all.main(["--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(all_runs)
    for run, line in zip(all_runs, lines):
        if run.argv:
            assert line == f"{run.name}: python {' '.join(run_all.as_documented(run.argv))}"
            assert (ROOT / run.argv[0]).is_file(), line
        else:
            assert line == f"{run.name}: not re-measured here: {run.command}"
    assert {r.name for r in all_runs if not r.argv} == {"mutation"}
    assert "--no-plot" not in run_all.as_documented(
        ("bench/frontier.py", "--no-plot", "--out", "x"))
    assert run_all.main(["--only", "no_such_result"]) == 2
    assert "no_such_result" in capsys.readouterr().err


def test_a_rerun_keeps_each_survivors_classification_and_flags_a_new_one() -> None:
    """Kills: `make mutate` dropping the classes of the survivors it finds again (the
    reasons lost on every run), a class carried over to a mutant whose line changed, and a
    new survivor listed without saying it is unclassified."""
    import mutation_report

    old = {"a.py": {"survivors": [
        {"name": "swarm.a.x_f__mutmut_1", "line": "x = 1", "kind": "logic",
         "class": "Ties", "reason": "equal"},
        {"name": "swarm.a.x_f__mutmut_2", "line": "y = 2", "kind": "logic", "class": "Ties"}]}}
    new = {"a.py": {"survivors": [
        {"name": "swarm.a.x_f__mutmut_1", "line": "x = 1", "kind": "logic"},
        {"name": "swarm.a.x_f__mutmut_2", "line": "y = 3", "kind": "logic"},
        {"name": "swarm.a.x_f__mutmut_3", "line": "z = 0", "kind": "logic"}]}}
    mutation_report.carry_classes(new, old)
    rows = new["a.py"]["survivors"]
    assert (rows[0]["class"], rows[0]["reason"]) == ("Ties", "equal")
    assert "class" not in rows[1] and "class" not in rows[2]
    listed = mutation_report.survivor_list(new)
    assert "| `a.f 1` | logic | Ties: equal | `x = 1` |" in listed
    assert listed.count("**unclassified**") == 2


def _copy_results(tmp_path: Path, *names: str) -> Path:
    for name in names:
        shutil.copy(report.RESULTS / f"{name}.json", tmp_path / f"{name}.json")
    return tmp_path


def _edit(path: Path, fn: Callable[[dict[str, Any]], Any]) -> None:
    data = json.loads(path.read_text())
    fn(data)
    path.write_text(json.dumps(data))


def test_a_result_without_its_revision_fails_naming_the_file_and_field(tmp_path: Path) -> None:
    """Kills: a provenance line that prints "None" (or skips the revision) for a result
    whose machine block lacks its git revision, instead of stopping."""
    root = _copy_results(tmp_path, *report_blocks.SCALE_RUNS)
    _edit(root / "scale_rt.json", lambda d: d["machine"].pop("git"))
    with pytest.raises(report.ReportError, match=r"scale_rt\.json: no field 'machine\.git'"):
        report.render_block("scale", report.Results(root), report_blocks.BLOCKS)


def test_a_result_without_a_command_fails_unless_the_registry_gives_one(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Kills: a block rendered with no command under it (the provenance made optional),
    and a registry entry ignored for a result recorded before commands were."""
    root = _copy_results(tmp_path, "safety_solver", "messages")
    _edit(root / "safety_solver.json", lambda d: d.pop("command"))
    _edit(root / "messages.json", lambda d: d.pop("command", None))
    with pytest.raises(report.ReportError, match=r"safety_solver\.json: no field 'command'"):
        report.render_block("safety_solver", report.Results(root), report_blocks.BLOCKS)
    monkeypatch.setitem(report.REGISTRY, "messages", {"command": "python bench/messages.py"})
    out = report.render_block("messages", report.Results(root), report_blocks.BLOCKS)
    assert "`python bench/messages.py` → `bench/results/messages.json`" in out


def test_a_result_without_the_field_a_table_needs_fails_naming_it(tmp_path: Path) -> None:
    """Kills: a renderer that shows an empty table, or dies with a bare KeyError, when the
    result lacks the records it renders (a renamed field, a truncated file)."""
    root = _copy_results(tmp_path, "safety_cost", report_blocks.MUTATION)
    _edit(root / "safety_cost.json", lambda d: d.pop("best_us"))
    with pytest.raises(report.ReportError, match=r"safety_cost\.json: no field 'best_us'"):
        report.render_block("safety_cost", report.Results(root), report_blocks.BLOCKS)

    def drop_survivors(d: dict) -> None:
        files = d.get("files", d)
        next(iter(files.values())).pop("survivors")

    _edit(root / f"{report_blocks.MUTATION}.json", drop_survivors)
    with pytest.raises(report.ReportError, match=r"mutation\.json: no field 'survivors'"):
        report.render_block("mutation_survivors", report.Results(root), report_blocks.BLOCKS)


def test_a_record_without_a_field_read_directly_fails_naming_the_block(tmp_path: Path) -> None:
    """Kills: a bare KeyError traceback (or a silently shorter table) when a record deep in
    a result lacks a field the renderer reads without `need` (here a router run's digest)."""
    root = _copy_results(tmp_path, "routers")
    _edit(root / "routers.json", lambda d: d["runs"][1].pop("digest"))
    with pytest.raises(report.ReportError,
                       match=r"block 'routers': bench/results/routers\.json: .*'digest'"):
        report.render_block("routers", report.Results(root), report_blocks.BLOCKS)


def test_a_missing_result_or_unknown_block_fails_clearly(tmp_path: Path) -> None:
    """Kills: a missing result file rendered as an empty block, and a template naming a
    block that does not exist left in the document as is."""
    with pytest.raises(report.ReportError, match=r"routers\.json: cannot read"):
        report.render_block("routers", report.Results(tmp_path), report_blocks.BLOCKS)
    tpl = tmp_path / "t.md"
    tpl.write_text("# x\n\n<!-- block: no_such_block -->\n")
    with pytest.raises(report.ReportError, match="no generated block 'no_such_block'"):
        report.render(tpl, report.Results(tmp_path), report_blocks.BLOCKS)


def test_check_fails_on_a_stale_document_and_write_fixes_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Kills: `bench/report.py --check` exiting 0 on a document that differs from its
    render, and the write mode not rewriting it."""
    tpl = tmp_path / "t.template.md"
    tpl.write_text("# Engine\n\n<!-- block: engine -->\n")
    doc = tmp_path / "t.md"
    doc.write_text("# Engine\n\nhand-written 99.9× real time\n")
    monkeypatch.setattr(report, "DOCUMENTS", {doc: tpl})
    assert report.main(["--check"]) == 1
    assert report.main([]) == 0
    assert report.main(["--check"]) == 0
    assert "hand-written" not in doc.read_text()
    assert "`python bench/bench_engine.py` → `bench/results/engine.json`" in doc.read_text()


def test_write_results_records_the_command_line(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """Kills: a benchmark result written without the command that produced it (what the
    report shows under its table), and a recorded command overwritten by a later --save."""
    import _common

    monkeypatch.setattr(_common, "RESULTS", tmp_path)
    monkeypatch.setattr(sys, "argv", [str(ROOT / "bench" / "x.py"), "--sizes", "64", "1 6"])
    _common.write_results("x", {"machine": {"git": "abc"}})
    data = json.loads((tmp_path / "x.json").read_text())
    assert data["command"] == "python bench/x.py --sizes 64 '1 6'"
    _common.write_results("y", {"argv": ["--quick"], "machine": {}})
    assert "command" not in json.loads((tmp_path / "y.json").read_text())


def test_netfaults_delay_report_renders_runs_that_did_not_start(
        capsys: pytest.CaptureFixture[str]) -> None:
    """``bench/netfaults.py --report``'s delay table, on the committed sweep whose runs at
    the longest delays never started (their errors recorded as null): a row per run,
    "—" for the errors not measured, and those runs judged broken. Kills: formatting a
    null error (a TypeError, the report unusable on its own results), a run without
    errors judged fine."""
    import netfaults

    data = json.loads((ROOT / "bench" / "results" / "netfaults_delay.json").read_text())
    unmeasured = [r for r in data["runs"] if None in r["rms_last10pct_m"].values()]
    assert unmeasured, "the committed sweep no longer has a run that did not start"
    assert all(netfaults.broke(r) for r in unmeasured)
    netfaults.delay_report(data)
    rows = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| ")][2:]
    assert len(rows) == len(data["runs"])
    assert sum("— / —" in ln for ln in rows) >= len(unmeasured)


def test_the_revisions_line_names_every_result_not_at_the_common_revision(
        tmp_path: Path) -> None:
    """Kills: BENCHMARKS.md saying its tables are at one revision when one was measured
    at another (the odd result dropped from the sentence, or the count of all taken for
    the count at the common revision)."""
    names = list(dict.fromkeys(n for _, _, ns in report_blocks.QUESTIONS for n in ns))
    root = _copy_results(tmp_path, *names)
    assert all(isinstance(report.Results(root)[n].get("machine"), dict) for n in names)

    def at(rev: str) -> Callable[[dict[str, Any]], None]:
        def edit(d: dict[str, Any]) -> None:
            d["machine"]["git"], d["machine"]["date"] = rev, "2026-12-24"
        return edit

    for n in names:
        _edit(root / f"{n}.json", at("aaaaaaa"))
    line = report_blocks.revisions(report.Results(root))
    assert line == (f"All {len(names)} results below were measured at revision "
                    "`aaaaaaa` (2026-12-24).")
    _edit(root / f"{names[-1]}.json", at("bbbbbbb"))
    line = report_blocks.revisions(report.Results(root))
    assert line == (f"{len(names) - 1} of {len(names)} results below were measured at "
                    f"revision `aaaaaaa` (2026-12-24); `{names[-1]}` at `bbbbbbb` "
                    "(2026-12-24).")
