"""The distributed runtime on a real Zenoh router on loopback (issue 3).

Every test launches real processes (``swarm launch``: router, physics, camera, leader,
one process per robot, wire monitor), on a free port and a fresh namespace, with a
bounded time, and checks afterwards that none of them is left behind.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh
from conftest import wait_until
from launched import LaunchedSwarm

from swarm.net import keys
from swarm.net.transport import free_tcp_port, load_config

pytestmark = pytest.mark.zenoh

LAUNCH_TIMEOUT = 240.0  # s, a hard bound on any launched run here


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is dead for our purpose.
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"



def _launch(tmp_path: Path, *args: str, timeout: float = LAUNCH_TIMEOUT) -> dict:
    out = tmp_path / "summary.json"
    argv = [sys.executable, "-m", "swarm", "launch", *args, "--headless",
            "--summary-json", str(out)]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads(out.read_text())
    for name, info in summary["processes"].items():
        assert not _alive(info["pid"]), f"{name} (pid {info['pid']}) left behind"
    return summary


def test_pool_swarm_runs_one_process_per_robot_and_converges(tmp_path: Path) -> None:
    s = _launch(tmp_path, "paper_pool", "--duration", "20", "--speed", "1.5")
    procs = s["processes"]
    robot_pids = {procs[f"robot{r}"]["pid"] for r in s["robots"]}
    assert len(robot_pids) == len(s["robots"]) == 2
    assert os.getpid() not in robot_pids
    assert s["collisions"] == 0
    assert s["deaths"] == []
    for rid, r in s["robots"].items():
        # The listener's counts are the robot's own counters, exactly: the wire monitor
        # subscribes before any robot starts and stops after the last one ended, and
        # Zenoh over TCP loses nothing meanwhile. Kills: an off-by-one in either count
        # (the first or the last message not counted, a keep-alive counted twice).
        for kind in ("state", "cmd"):
            seen, own = r[f"{kind}_msgs"], r[f"own_{kind}_msgs"]
            assert own > 0, (rid, kind)
            assert seen == own, (rid, kind, seen, own)
        assert r["reduction"] > 0.5, (rid, r)
        assert r["final_error_m"] < 0.1, (rid, r)
    assert s["wire"]["camera"]["msgs"] > 0
    assert s["wire"]["truth"]["msgs"] > 0


def test_continuous_trigger_sends_state_every_tick(tmp_path: Path) -> None:
    s = _launch(tmp_path, "paper_pool", "--duration", "12", "--trigger", "continuous")
    for rid, r in s["robots"].items():
        # Against the control ticks the robot ran; a loaded machine may make a process
        # skip ticks it is late for, which the summary reports separately.
        # Ticks before its first camera fix and its parent's first state it only waits
        # (executed_ticks counts the ticks that ran control only). Every tick it ran, it
        # published (and the wire monitor saw each one).
        ran = r["executed_ticks"]
        assert r["waiting_ticks"] <= 0.05 * r["ticks"], (rid, r)
        assert r["state_msgs"] == r["own_state_msgs"] == ran, (rid, r)
        assert r["missed_ticks"] <= 0.1 * r["ticks"], (rid, r)
        assert r["reduction"] < 0.15


def test_predictive_plans_travel_on_the_wire_and_the_swarm_converges(tmp_path: Path) -> None:
    """``--trigger predictive`` (plans on by default, docs/PREDICTIVE.md §11) on real
    processes: states and commands go out as version 2 with their plans (a state without
    a plan is 128 B on the wire, one breakpoint adds 37), one command per state (the
    physics process follows the plan between them), the wire monitor's counts are the
    robots' own, and the robots converge with far fewer messages than ticks.

    Kills: the robot process sending states or commands without their plans, a command
    message at each breakpoint, the leader or the robots not given the trigger.
    """
    s = _launch(tmp_path, "paper_pool", "--duration", "20", "--speed", "1.5",
                "--trigger", "predictive")
    assert s["collisions"] == 0 and s["deaths"] == []
    for rid, r in s["robots"].items():
        for kind in ("state", "cmd"):
            assert r[f"{kind}_msgs"] == r[f"own_{kind}_msgs"] > 0, (rid, kind, r)
        assert r["cmd_msgs"] <= r["state_msgs"] + 2, (rid, r)
        assert r["bytes"]["state"] / r["state_msgs"] > 128 + 37 * 0.5, (rid, r["bytes"])
        assert r["bytes"]["cmd"] / r["cmd_msgs"] > 62 + 37 * 0.5, (rid, r["bytes"])
        assert r["reduction"] > 0.75, (rid, r)      # 20 s: mostly the start transient
        assert r["final_error_m"] < 0.1, (rid, r)


@pytest.mark.slow
# alone on the machine: beside another mission (and a loaded machine) robot 1 passed
# sphere_b just outside its avoidance range once, in a run where it passed alone
@pytest.mark.serial
def test_paper_sim_wire_reduction_with_camera_noise(tmp_path: Path) -> None:
    """The issue's acceptance run: paper_sim, real time, camera noise on."""
    s = _launch(tmp_path, "paper_sim")
    assert s["camera_noise"] is True
    assert s["collisions"] == 0
    assert set(s["obstacles_triggering_avoidance"]) == {"sphere_a", "sphere_b"}
    for rid, r in s["robots"].items():
        assert r["reduction"] >= 0.95, (rid, r)
        assert r["rms_error_last10pct_m"] < 0.1, (rid, r)


@pytest.mark.parametrize("tolerate", [True, False], ids=["tolerated", "default"])
def test_launcher_reports_a_killed_robot_within_a_second(tmp_path: Path,
                                                         tolerate: bool) -> None:
    """A robot SIGKILLed mid-run: reported within 1 s, restarted, the swarm recovers.
    With ``--tolerate-restarts`` the run passes; by default the death fails it (exit 1,
    a FAIL line naming the process) although the restart recovered.

    Mutation killed: a recovered death forgiven by default (the former rule: only
    unrecovered deaths failed), or ``--tolerate-restarts`` not reaching the verdict."""
    swarm = LaunchedSwarm(["paper_pool", "--headless", "--duration", "25", "--summary-json",
                           str(tmp_path / "s.json"),
                           *(["--tolerate-restarts"] if tolerate else [])],
                          robots=["robot1", "robot2"])
    try:
        swarm.wait_sim(3.0)  # the swarm is running
        os.kill(swarm.pids["robot1"], signal.SIGKILL)
        killed = time.monotonic()
        while True:
            line = swarm.readline()
            assert line, "launcher ended without reporting the death"
            if "robot1" in line and "died" in line:
                break
        assert time.monotonic() - killed < 1.0
        assert swarm.proc.stdout is not None
        code = swarm.wait(timeout=90)
        stdout = swarm.proc.stdout.read()
        summary = json.loads((tmp_path / "s.json").read_text())
        died = [f for f in summary["failures"] if "died" in f["reason"]]
        if tolerate:
            assert code == 0, stdout
            assert died == []
        else:
            assert code == 1, stdout
            assert [f["robot"] for f in died] == [1], summary["failures"]
            assert "FAIL [event] robot1 (pid " in stdout
            assert "and was restarted" in died[0]["reason"]
        assert [d["name"] for d in summary["deaths"]] == ["robot1"]
        assert summary["watchdog_stops"] == 1  # physics stopped the orphaned robot
        # The supervisor brought it back (default policy on-failure), so the run passes.
        assert [r["name"] for r in summary["restarts"]] == ["robot1"]
        assert len(summary["processes"]["robot1"]["pids"]) == 2
        for name, info in summary["processes"].items():
            for pid in info["pids"]:
                assert not _alive(pid), f"{name} (pid {pid}) left behind"
    finally:
        swarm.kill()


def test_sigterm_to_launcher_stops_every_child(tmp_path: Path) -> None:
    # The test names the namespace and the router's endpoint itself: reading them from a
    # child's /proc/PID/cmdline failed in CI when that child had already exited.
    ns = f"sigterm{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    argv = [sys.executable, "-m", "swarm", "launch", "paper_pool", "--headless",
            "--duration", "60", "--ns", ns, "--listen", endpoint]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pids: dict[str, int] = {}
    try:
        assert proc.stderr is not None
        deadline = time.monotonic() + 60
        while "robot2" not in pids:
            assert time.monotonic() < deadline
            m = re.match(r"launch: started (\S+) \(pid (\d+)\)", proc.stderr.readline())
            if m:
                pids[m.group(1)] = int(m.group(2))
        # the robots run: their liveliness tokens are up (each declares its own)
        with zenoh.open(load_config(None, role="client", connect=[endpoint])) as session:
            wait_until(lambda: len(list(session.liveliness().get(
                keys.alive_key(ns, "robot", "*"), timeout=1.0))) == 2, 60.0,
                what="both robots' liveliness tokens")
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        # every child has exited by the time the launcher has (it waits for them)
        left = [n for n, p in pids.items() if _alive(p)]
        assert left == [], f"left behind: {left}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        for pid in pids.values():
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
