"""``swarm simulate`` as a subprocess: the JSON summary layout and clean error exits."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import swarm.config.scenario as scenario_mod

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("cli_simulate")

TIMEOUT = 120
TOP_KEYS = {"scenario", "trigger", "duration_s", "tick_hz", "wall_s", "collisions",
            "min_clearance_m", "obstacles_triggering_avoidance", "robots"}
ROBOT_KEYS = {"ticks", "events", "avoidance_ticks", "updates", "reduction", "final_error_m",
              "rms_error_last10pct_m"}


def swarm(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm", *args], capture_output=True,
                          text=True, timeout=TIMEOUT, cwd=cwd)


@pytest.fixture(scope="module")
def run_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """One ``swarm simulate`` run: its JSON summary and its per-tick trace."""
    d = tmp_path_factory.mktemp("cli")
    out, trace = d / "run.json", d / "trace.npz"
    proc = swarm("simulate", "paper_pool", "--json", str(out), "--trace", str(trace),
                 "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout.strip() == ""                      # --quiet: no table, no bar
    return out, trace


@pytest.fixture(scope="module")
def summary(run_files: tuple[Path, Path]) -> dict[str, Any]:
    return json.loads(run_files[0].read_text())


def test_json_layout(summary: dict[str, Any]) -> None:
    assert TOP_KEYS <= set(summary), TOP_KEYS - set(summary)
    assert summary["scenario"] == "paper_pool"
    assert summary["trigger"] == "event"
    assert isinstance(summary["duration_s"], float) and summary["duration_s"] > 0
    assert summary["tick_hz"] > 0
    assert summary["wall_s"] >= 0
    assert isinstance(summary["collisions"], int)
    assert isinstance(summary["min_clearance_m"], float)
    assert isinstance(summary["obstacles_triggering_avoidance"], list)
    assert all(isinstance(n, str) for n in summary["obstacles_triggering_avoidance"])
    robots = summary["robots"]
    assert isinstance(robots, dict) and robots
    for rid, r in robots.items():
        assert rid.isdigit()
        assert ROBOT_KEYS <= set(r), (rid, ROBOT_KEYS - set(r))
        for key in ("ticks", "events", "avoidance_ticks", "updates"):
            assert isinstance(r[key], int) and r[key] >= 0


def test_json_counts_match_the_runs_own_trace(summary: dict[str, Any],
                                              run_files: tuple[Path, Path]) -> None:
    """The counts of the JSON against the same run's per-tick trace, which records each
    tick's decision (event fired, avoidance mode) apart from the controller's counters.
    Kills: an inflated or deflated event / avoidance count in the summary, updates that
    are not the ticks on which the robot published, a tick count off by one."""
    tr = np.load(run_files[1])
    ids = [int(i) for i in tr["ids"]]
    n_ticks = round(summary["duration_s"] * summary["tick_hz"])
    assert len(tr["t"]) == n_ticks
    for rid, r in summary["robots"].items():
        col = ids.index(int(rid))
        event, mode = tr["event"][:, col].astype(bool), tr["mode"][:, col].astype(bool)
        assert r["ticks"] == n_ticks, rid
        assert r["events"] == int(event.sum()) > 0, rid
        assert r["avoidance_ticks"] == int(mode.sum()), rid
        assert r["updates"] == int((event | mode).sum()), rid
        assert r["reduction"] == pytest.approx(1.0 - (event | mode).sum() / n_ticks,
                                               abs=1e-12), rid


def test_json_matches_scenario(summary: dict[str, Any]) -> None:
    from swarm.config.scenario import load_scenario

    sc = load_scenario(summary["scenario"])
    assert set(summary["robots"]) == {str(i) for i in sc.robot_ids}
    assert summary["tick_hz"] == sc.tick_hz
    assert set(summary["obstacles_triggering_avoidance"]) <= set(sc.obstacle_names())


def _one_line_error(proc: subprocess.CompletedProcess[str]) -> str:
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1, proc.stderr
    return errors[0]


def test_bad_scenario_path(tmp_path: Path) -> None:
    proc = swarm("simulate", str(tmp_path / "nowhere.yaml"), "--quiet")
    line = _one_line_error(proc)
    assert proc.stderr.strip() == line
    assert "nowhere.yaml" in line


def test_unknown_scenario_name() -> None:
    proc = swarm("simulate", "no_such_scenario", "--quiet")
    line = _one_line_error(proc)
    assert proc.stderr.strip() == line
    assert "no_such_scenario" in line


def test_invalid_scenario_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ntick_hz: -5\n", encoding="utf-8")
    proc = swarm("simulate", str(bad), "--quiet")
    line = _one_line_error(proc)
    assert proc.stderr.strip() == line
    assert "bad.yaml.tick_hz" in line


def test_bogus_trigger() -> None:
    proc = swarm("simulate", "paper_sim", "--trigger", "bogus", "--quiet")
    line = _one_line_error(proc)                 # argparse adds its usage lines above it
    assert "--trigger" in line and "bogus" in line
    assert proc.stdout == ""


def test_degenerate_angle_in_file_is_a_clean_error(tmp_path: Path) -> None:
    src = Path(scenario_mod.__file__).resolve().parent / "scenarios" / "paper_sim.yaml"
    bad = tmp_path / "div0.yaml"
    bad.write_text(src.read_text(encoding="utf-8").replace("alpha: 5pi/4", "alpha: pi/0"),
                   encoding="utf-8")
    proc = swarm("simulate", str(bad), "--quiet")
    _one_line_error(proc)
