"""The committed docker-compose.yml, run for real by a Docker engine.

The image is built from the repository's Dockerfile, then the committed file runs with
``docker compose up`` twice (paper_pool, 31.8 s each): once untouched, once with one
robot's process killed (SIGKILL) mid-run, so that Compose restarts its container
(``restart: on-failure:3``) and the robot rejoins. Every verdict comes from the
services' own output (their ``SUMMARY`` lines in ``docker compose logs``), as
``swarm launch`` judges a run: every robot converged, no contact, and the wire
monitor's counts equal what each sender says it sent.

The only change to the committed file is an override that publishes the router on a free
loopback port (so two runs can go side by side) under a project name of the test's own.

Where no engine answers the tests are skipped with the reason, except where
``SWARM_REQUIRE_DOCKER=1`` or ``CI=true`` is set: there (``.ci/run``, which prepares the
engine with ``scripts/docker-engine.sh``) a missing engine fails them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from swarm.net.node import parse_summary_line

# the image build and two whole compose runs: alone on the machine, after the parallel
# part of `make test` (marker `serial`, docs/DEVELOPMENT.md)
pytestmark = [pytest.mark.docker, pytest.mark.slow, pytest.mark.serial]

ROOT = Path(__file__).resolve().parents[1]
COMPOSE_FILE = ROOT / "docker-compose.yml"
IMAGE = "swarm-linkage:0.1.0"
WORKERS = ("physics", "camera", "leader", "robot1", "robot2")
ROBOTS = ("1", "2")
LEADER_ID = "3"
MISSION_S = 31.8                # paper_pool's duration_s
TOLERANCE_M = 0.05              # RMS formation error over the last 10 % (as test_netns_zenoh)
KILL_AFTER_READY_S = 9.0        # s after physics' barrier: robot 2 is killed then (t ≈ 8 s)
BUILD_TIMEOUT_S = 900.0
REQUIRED = os.environ.get("SWARM_REQUIRE_DOCKER") == "1" or os.environ.get("CI") == "true"


def _docker_unavailable() -> str | None:
    """Why this machine cannot run the test, or None."""
    docker = shutil.which("docker")
    if docker is None:
        return "no docker client on PATH (scripts/docker-engine.sh start prepares one)"
    try:
        info = subprocess.run([docker, "info", "--format", "{{.ServerVersion}}"],
                              capture_output=True, text=True, timeout=20)
        if info.returncode != 0:
            return f"no Docker engine answers: {info.stderr.strip()[:200]}"
        ver = subprocess.run([docker, "compose", "version", "--short"],
                             capture_output=True, text=True, timeout=20)
    except subprocess.TimeoutExpired:
        return "the Docker engine did not answer within 20 s"
    if ver.returncode != 0:
        return "Docker Compose v2 is not installed (docker compose version failed)"
    have = tuple(int(x) for x in re.findall(r"\d+", ver.stdout)[:2])
    if have < (2, 24):
        return f"Docker Compose {ver.stdout.strip()} is older than 2.24 (the file's overrides)"
    return None


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def engine() -> str:
    why = _docker_unavailable()
    if why:
        if REQUIRED:
            pytest.fail(f"a Docker engine is required here (CI): {why}")
        pytest.skip(why)
    docker = shutil.which("docker")
    assert docker is not None
    # Host network for the build: where egress from container bridges is closed (as in
    # CI), only the host reaches PyPI.
    build = subprocess.run([docker, "build", "--quiet", "--network", "host", "-t", IMAGE,
                            str(ROOT)], capture_output=True, text=True,
                           timeout=BUILD_TIMEOUT_S)
    assert build.returncode == 0, build.stderr[-4000:]
    return docker


@dataclass
class ComposeResult:
    """What one ``docker compose up`` left: each service's log and last SUMMARY."""

    logs: dict[str, str]
    summaries: dict[str, dict[str, Any]]
    exit_codes: dict[str, int]
    restarts: dict[str, int]
    killed_at: float | None = None      # physics clock (s) when robot 2 was killed


class ComposeProject:
    """The committed file under a project name of its own; ``down`` on exit, whatever
    happened (containers, network and volumes removed)."""

    def __init__(self, docker: str, tmp: Path) -> None:
        self.docker = docker
        self.name = f"swarmtest{uuid.uuid4().hex[:8]}"
        self.override = tmp / "ports.override.yml"
        self.override.write_text(
            "services:\n  router:\n"
            f"    ports: !override ['127.0.0.1:{_free_port()}:7447']\n")

    def compose(self, *args: str, timeout: float = 120.0,
                check: bool = True) -> subprocess.CompletedProcess[str]:
        cmd = [self.docker, "compose", "-p", self.name, "-f", str(COMPOSE_FILE),
               "-f", str(self.override), *args]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                             cwd=ROOT)
        if check:
            assert out.returncode == 0, f"{' '.join(args)}: {out.stderr[-3000:]}"
        return out

    def container(self, service: str) -> str:
        cid = self.compose("ps", "-a", "-q", service).stdout.strip()
        assert cid, f"no container for {service}"
        return cid

    def inspect(self, service: str, fmt: str) -> str:
        out = subprocess.run([self.docker, "inspect", "-f", fmt, self.container(service)],
                             capture_output=True, text=True, timeout=30, check=True)
        return out.stdout.strip()

    def log(self, service: str) -> str:
        return self.compose("logs", "--no-color", "--no-log-prefix", service).stdout

    def wait_exited(self, services: tuple[str, ...], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            states = {s: self.inspect(s, "{{.State.Status}}") for s in services}
            if all(v == "exited" for v in states.values()):
                return
            time.sleep(1.0)
        raise AssertionError(f"not finished within {timeout} s: {states}")

    def __enter__(self) -> ComposeProject:
        return self

    def __exit__(self, *exc: object) -> None:
        self.compose("down", "--volumes", "--remove-orphans", "--timeout", "5",
                     timeout=120.0, check=False)


def _summary(log: str, service: str) -> dict[str, Any]:
    for line in reversed(log.splitlines()):
        data = parse_summary_line(line.strip())
        if data is not None:
            return data
    raise AssertionError(f"{service}: no SUMMARY line in its log:\n{log[-3000:]}")


def _wait_workers_ready(project: ComposeProject, timeout: float = 90.0) -> None:
    """Until physics says every worker joined (its barrier; t = 0 follows shortly)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if "workers ready" in project.log("physics"):
            return
        time.sleep(0.5)
    raise AssertionError("physics never saw its workers:\n" + project.log("physics")[-2000:])


def _kill_robot_process(project: ComposeProject, service: str) -> None:
    """SIGKILL the robot's own process (not the container's init), by its host PID:
    the container then exits 137 and Compose's restart policy brings it back."""
    top = subprocess.run([project.docker, "top", project.container(service),
                          "-eo", "pid,args"], capture_output=True, text=True, timeout=30,
                         check=True).stdout.splitlines()[1:]
    pids = [int(line.split()[0]) for line in top
            if "swarm agent" in line and "docker-init" not in line and "tini" not in line]
    assert len(pids) == 1, top
    os.kill(pids[0], signal.SIGKILL)


def _run(docker: str, tmp: Path, *, kill: str | None = None) -> ComposeResult:
    with ComposeProject(docker, tmp) as project:
        project.compose("up", "-d", "--no-build", timeout=180.0)
        killed_wall = None
        if kill is not None:
            _wait_workers_ready(project)
            time.sleep(KILL_AFTER_READY_S)
            _kill_robot_process(project, kill)
            killed_wall = time.time()
        project.wait_exited(WORKERS, timeout=MISSION_S + 120.0)
        # the wire and the dashboard run until stopped: SIGTERM, then read the logs
        # (``down`` would remove them)
        project.compose("stop", "--timeout", "20", "wire", "dashboard", "router")
        services = (*WORKERS, "wire")
        logs = {s: project.log(s) for s in services}
        summaries = {s: _summary(logs[s], s) for s in services}
        return ComposeResult(
            logs=logs,
            summaries=summaries,
            exit_codes={s: int(project.inspect(s, "{{.State.ExitCode}}")) for s in WORKERS},
            restarts={s: int(project.inspect(s, "{{.RestartCount}}")) for s in services},
            killed_at=(None if killed_wall is None
                       else killed_wall - float(summaries["physics"]["epoch"])))


def _show(capsys: pytest.CaptureFixture[str], title: str, result: ComposeResult) -> None:
    """The robots' summaries from the containers, in the test log (CI shows them)."""
    physics = result.summaries["physics"]
    with capsys.disabled():
        print(f"\n[compose] {title}: collisions {physics['collisions']}, "
              f"restarts {result.restarts}")
        for rid in ROBOTS:
            own = result.summaries[f"robot{rid}"]
            wire = result.summaries["wire"]["robots"].get(rid, {})
            print(f"[compose]   robot {rid}: rms last 10 % "
                  f"{physics['robots'][rid]['rms_error_last10pct_m']:.4f} m, "
                  f"state {own['state_msgs']} own / {wire.get('state', {}).get('msgs')} wire, "
                  f"cmd {own['cmd_msgs']} own / {wire.get('cmd', {}).get('msgs')} wire, "
                  f"started_t {own.get('started_t')}")


@pytest.fixture(scope="module")
def clean_run(engine: str, tmp_path_factory: pytest.TempPathFactory) -> ComposeResult:
    return _run(engine, tmp_path_factory.mktemp("compose"))


@pytest.fixture(scope="module")
def kill_run(engine: str, tmp_path_factory: pytest.TempPathFactory) -> ComposeResult:
    return _run(engine, tmp_path_factory.mktemp("compose-kill"), kill="robot2")


def test_compose_up_converges_without_contact(clean_run: ComposeResult,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """Every robot within tolerance, 0 contacts, every worker exits 0 and none restarted.
    Kills: an image that cannot start a service (a broken entry point or config path), a
    compose command that cannot reach tcp/router:7447, a Dockerfile that installs other
    versions than the lock and breaks the controller."""
    _show(capsys, "docker compose up", clean_run)
    assert clean_run.exit_codes == {s: 0 for s in WORKERS}
    assert all(n == 0 for n in clean_run.restarts.values()), clean_run.restarts
    physics = clean_run.summaries["physics"]
    assert physics["collisions"] == 0, physics["contacts"]
    for rid in ROBOTS:
        assert physics["robots"][rid]["rms_error_last10pct_m"] < TOLERANCE_M, rid


def test_compose_wire_counts_equal_the_senders(clean_run: ComposeResult) -> None:
    """The wire monitor's container counted exactly what each robot and the leader say
    they sent. Kills: a wire service that listens on another namespace or router (it
    would count 0), a robot that publishes without counting (or the reverse)."""
    wire = clean_run.summaries["wire"]["robots"]
    assert wire[LEADER_ID]["state"]["msgs"] == clean_run.summaries["leader"]["state_msgs"] > 0
    for rid in ROBOTS:
        own = clean_run.summaries[f"robot{rid}"]
        assert (wire[rid]["state"]["msgs"], wire[rid]["cmd"]["msgs"]) \
            == (own["state_msgs"], own["cmd_msgs"]), rid
        assert own["state_msgs"] > 0


def test_killed_robot_container_restarts_rejoins_and_converges(
        kill_run: ComposeResult, capsys: pytest.CaptureFixture[str]) -> None:
    """Robot 2's process killed at t ≈ 8 s: Compose restarts its container once, the new
    incarnation starts after the kill (a late joiner), and robot 2 still ends within
    tolerance with no contact. Kills: a robot service without a restart policy, a
    restarted robot that cannot rejoin (clock or parent state not fetched), physics
    keeping the dead robot's last command."""
    _show(capsys, f"robot2 killed at t = {kill_run.killed_at:.1f} s", kill_run)
    assert kill_run.restarts["robot2"] == 1, kill_run.restarts
    assert kill_run.restarts["robot1"] == 0
    assert kill_run.exit_codes == {s: 0 for s in WORKERS}      # the last incarnation's
    second = kill_run.summaries["robot2"]
    assert kill_run.killed_at is not None
    assert second["started_t"] is not None and second["started_t"] > kill_run.killed_at
    physics = kill_run.summaries["physics"]
    assert physics["collisions"] == 0, physics["contacts"]
    for rid in ROBOTS:
        assert physics["robots"][rid]["rms_error_last10pct_m"] < TOLERANCE_M, rid


def test_killed_robot_both_incarnations_counted_on_the_wire(kill_run: ComposeResult) -> None:
    """The wire monitor saw the first incarnation's messages as well as the second's:
    more than the second says it sent; robot 1 and the leader exactly their own.
    Kills: a restarted robot on another key or namespace (the wire would count only one
    incarnation), a wire service restarted with the robot (its counts would restart)."""
    wire = kill_run.summaries["wire"]["robots"]
    second = kill_run.summaries["robot2"]
    assert wire["2"]["state"]["msgs"] > second["state_msgs"] > 0
    assert wire["2"]["cmd"]["msgs"] > second["cmd_msgs"] > 0
    own1 = kill_run.summaries["robot1"]
    assert (wire["1"]["state"]["msgs"], wire["1"]["cmd"]["msgs"]) \
        == (own1["state_msgs"], own1["cmd_msgs"])
    assert wire[LEADER_ID]["state"]["msgs"] == kill_run.summaries["leader"]["state_msgs"]
    print(json.dumps({"robot2_wire_state": wire["2"]["state"]["msgs"],
                      "robot2_second_incarnation_state": second["state_msgs"]}))
