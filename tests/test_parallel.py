"""How ``make test`` runs the suite on two pytest-xdist workers (docs/DEVELOPMENT.md):
the tests marked ``serial`` apart from the others, a module fixture built once.

These read the Makefile and the test files, and run pytest on a throw-away file; they
start no Zenoh process.
"""

from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"


def _checks_pytest_lines() -> list[str]:
    """The pytest command lines of the Makefile's CHECKS (what ``make test`` runs)."""
    make = (ROOT / "Makefile").read_text()
    m = re.search(r"^define CHECKS\n(.*?)^endef", make, re.M | re.S)
    assert m, "no CHECKS in the Makefile"
    return [line.strip() for line in m.group(1).splitlines()
            if "$(PYTEST)" in line and "--doctest-modules" not in line]


def test_make_test_runs_the_serial_tests_apart_from_the_workers() -> None:
    """The suite on the workers without the serial tests, then the serial tests without
    workers. Kills: the second run dropped (the serial tests would never run), the
    first run without ``-m "not serial"`` (they would run beside other tests), the
    serial run given ``-n`` too, the first run back on one process or on ``--dist load``
    (module fixtures of a group built once per worker)."""
    make = (ROOT / "Makefile").read_text()
    assert re.search(r"^TEST_WORKERS \?= 2$", make, re.M)
    assert re.search(r"^PYTEST = -m pytest -q -p no:cacheprovider$", make, re.M)
    parallel, alone = _checks_pytest_lines()
    assert "-n $(TEST_WORKERS)" in parallel and "--dist loadgroup" in parallel
    assert '-m "not serial"' in parallel
    assert "-m serial" in alone and "-n" not in alone.split()
    assert "serial:" in (ROOT / "pyproject.toml").read_text()      # the marker registered


def _module_fixtures_and_marks(path: Path) -> tuple[bool, set[str]]:
    """Whether ``path`` defines a fixture of module or session scope, and the names of
    the marks of its ``pytestmark``."""
    tree = ast.parse(path.read_text())
    wide = False
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and ast.unparse(node.func).endswith("fixture"):
            for kw in node.keywords:
                if kw.arg == "scope" and ast.unparse(kw.value) in ("'module'", "'session'"):
                    wide = True
    marks: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets):
            marks |= set(re.findall(r"pytest\.mark\.(\w+)", ast.unparse(node.value)))
    return wide, marks


def test_every_file_with_a_module_fixture_keeps_it_on_one_worker() -> None:
    """A file with a module-scoped fixture (a launched run, a whole engine run, network
    namespaces) puts its tests in one ``xdist_group`` or runs them ``serial``; otherwise
    loadgroup splits the file over both workers and the fixture is built twice, two runs
    side by side. Kills: a new file with a module fixture and neither mark, a mark lost
    from one of the files that have it."""
    wide = {p.name: _module_fixtures_and_marks(p) for p in sorted(TESTS.glob("test_*.py"))}
    assert len([n for n, (w, _) in wide.items() if w]) >= 10, "the scan finds no fixtures"
    loose = [n for n, (w, marks) in wide.items()
             if w and not marks & {"xdist_group", "serial"}]
    assert loose == []


def test_the_marks_read_from_a_file_are_its_pytestmark() -> None:
    """The scan itself: it sees a module fixture and the marks of ``pytestmark``, and
    nothing in a file without them. Kills: a scan that always answers 'grouped'."""
    wide, marks = _module_fixtures_and_marks(TESTS / "test_netns_zenoh.py")
    assert wide and {"zenoh", "slow", "xdist_group"} <= marks
    assert _module_fixtures_and_marks(TESTS / "test_trigger.py") == (False, set())


def test_a_serial_test_is_skipped_on_a_worker_and_runs_without(tmp_path: Path) -> None:
    """``pytest -n 2`` by hand must not run a serial test beside another: on a worker
    (one is enough to show it) it is skipped with the reason; without workers it runs.
    Kills: the skip on every run (the serial part of ``make test`` would pass without
    running anything), no skip on a worker."""
    shutil.copy(TESTS / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_alone.py").write_text(
        "import pytest\n\n\n@pytest.mark.serial\ndef test_alone():\n    pass\n\n\n"
        "def test_beside():\n    pass\n")
    base = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs",
            "-W", "ignore::pytest.PytestUnknownMarkWarning", "--rootdir", str(tmp_path),
            str(tmp_path)]
    # not this run's worker variables (under `make test` this test runs on one)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    on_workers = subprocess.run([*base, "-n", "1"], capture_output=True, text=True,
                                cwd=tmp_path, env=env, timeout=120)
    assert on_workers.returncode == 0, on_workers.stdout + on_workers.stderr
    assert "1 passed, 1 skipped" in on_workers.stdout, on_workers.stdout
    assert "serial: needs the machine to itself" in on_workers.stdout
    alone = subprocess.run(base, capture_output=True, text=True, cwd=tmp_path, env=env,
                           timeout=120)
    assert alone.returncode == 0, alone.stdout + alone.stderr
    assert "2 passed" in alone.stdout and "skipped" not in alone.stdout, alone.stdout


def test_no_helper_module_of_tests_shadows_a_bench_module() -> None:
    """tests/ and bench/ are both put on ``sys.path`` (pytest's rootdir-relative imports,
    ``sys.path.insert`` in the bench tests); a module name in both is imported once per
    process, so on an xdist worker whichever came first wins and the other's importers
    get the wrong module (``bench/report_blocks`` got tests' harness for ``netfaults``).
    Kills: a helper module added under tests/ with a bench script's name."""
    bench = {p.stem for p in (TESTS.parent / "bench").glob("*.py")}
    shared = sorted(bench & {p.stem for p in TESTS.glob("*.py")})
    assert shared == [], f"tests/ and bench/ both define {shared}: rename the one in tests/"
