"""Bad command-line values end with a clear message naming what is wrong, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

CASES = [
    (["simulate", "paper_sim", "--duration", "-1"], "--duration", "expected a finite number > 0"),
    (["simulate", "paper_sim", "--duration", "nan"], "--duration", "expected a finite number > 0"),
    (["simulate", "paper_sim", "--trigger", "periodic:0"], "--trigger", "periodic:SECONDS"),
    (["simulate", "paper_sim", "--trigger", "sometimes"], "--trigger", "expected event"),
    (["simulate", "paper_sim", "--seed", "x"], "--seed", "invalid int value"),
    (["simulate", "no_such_scenario"], "no_such_scenario", "no such scenario"),
    (["simulate", "/nonexistent/file.yaml"], "file.yaml", "cannot read the file"),
    (["agent", "paper_pool", "--id", "99"], "99", "no robot with id 99"),
    (["agent", "paper_pool", "--id", "1", "--connect", "bogus"], "bogus", "endpoint"),
    (["launch", "paper_pool", "--speed", "0"], "--speed", "expected a finite number > 0"),
    (["launch", "paper_pool", "--drop-state", "1.5"], "--drop-state", "probability"),
    (["launch", "paper_pool", "--restart", "always"], "--restart", "invalid choice"),
    (["router", "--listen", "tcp/127.0.0.1:notaport"], "notaport", ""),
    (["wire", "--ns", "a/b", "--duration", "1"], "a/b", "namespace"),
    (["report", "/nonexistent.bag", "--out", "/tmp/x"], "nonexistent.bag", ""),
]


@pytest.mark.parametrize(("argv", "names", "problem"), CASES,
                         ids=[" ".join(c[0][:3]) for c in CASES])
def test_bad_argument_is_a_one_line_error(argv: list[str], names: str, problem: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "swarm", *argv], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert "error" in last, proc.stderr
    assert names in last, last
    assert problem.lower() in last.lower(), last


def test_scenario_error_survives_pickling() -> None:
    """A ScenarioError raised in a process-pool worker reaches the parent with its field
    and problem. Kills: dropping ``ScenarioError.__reduce__`` (unpickling then calls
    ``ScenarioError(message)`` and fails, so the pool reports BrokenProcessPool)."""
    import pickle

    from swarm.errors import ScenarioError

    err = pickle.loads(pickle.dumps(ScenarioError("x.yaml.links[2]", "expected a parent")))
    assert (err.where, err.problem, str(err)) == (
        "x.yaml.links[2]", "expected a parent", "x.yaml.links[2]: expected a parent")
