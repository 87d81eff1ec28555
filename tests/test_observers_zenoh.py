"""Observers do not change what they observe (issue 4).

The same swarm runs twice: bare, then with a recorder, the live dashboard and the
Foxglove bridge attached.
Listening processes must leave the wire reduction and the formation error as they were,
within run-to-run noise (the camera's noise is seeded; process timing is not).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.net.transport import free_tcp_port
from swarm.ops.recording import RecordingReader

pytestmark = [pytest.mark.zenoh, pytest.mark.slow]

DURATION = "31.8"  # simulated s: paper_pool's whole mission, 10 s of settling included


def _run(tmp_path: Path, name: str, *extra: str) -> dict:
    out = tmp_path / f"{name}.json"
    proc = subprocess.run(
        [sys.executable, "-m", "swarm", "launch", "paper_pool", "--duration", DURATION,
         "--summary-json", str(out), *extra],
        capture_output=True, text=True, timeout=180,
        env={**_env(), "COLUMNS": "100", "LINES": "30"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text())


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}


def test_recording_dashboard_and_foxglove_leave_the_swarm_unchanged(tmp_path: Path) -> None:
    """Kills: an observer that declares a liveliness token the robots wait for, or
    that blocks the publishers (congestion), or a bridge that publishes on the swarm's
    keys: the reductions or the errors would move."""
    bare = _run(tmp_path, "bare", "--headless")
    bag = tmp_path / "run.mcap"
    observed = _run(tmp_path, "observed", "--record", str(bag),   # dashboard on (default)
                    "--foxglove", str(free_tcp_port()))
    assert {"dashboard", "record", "foxglove"} <= set(observed["processes"])
    assert observed["processes"]["foxglove"]["exit_code"] == 0
    assert bare["collisions"] == observed["collisions"] == 0
    for rid in bare["robots"]:
        a, b = bare["robots"][rid], observed["robots"][rid]
        assert abs(a["reduction"] - b["reduction"]) < 0.03, (rid, a, b)
        assert abs(a["rms_error_last10pct_m"] - b["rms_error_last10pct_m"]) < 0.03, (rid, a, b)
    # and the recording holds what the wire monitor saw
    with RecordingReader(bag) as reader:
        states = sum(1 for rec in reader if rec.key.endswith("/state"))
    assert states == observed["wire"]["state"]["msgs"]
