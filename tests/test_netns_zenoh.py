"""The committed docker-compose.yml, networked as compose would network it, and cut.

Every service of ``docker-compose.yml`` runs in its own network namespace on one bridge
(:mod:`swarm.ops.netns`), resolving ``router`` through its own hosts file, with its
exact ``command``, the image's entry point (``swarm``) and the image's
``/etc/zenoh/`` files. One whole mission (paper_pool, 31.8 s) is run, with two
partitions (a veth link set down) on the way:

* robot 2 cut for 10 s at t = 6 s: the lease (2 s) expires on both sides, physics'
  watchdog stops robot 2, robot 2 holds (``swarm/net/link.py``), and after the link
  returns it reconnects, fetches its parent's latest state and is back at its place;
* robot 1 cut for 2 s at t = 20 s, by the obstacle (its parent is the leader; robot 2
  follows it).

(Both later if the robots started late on a loaded machine: the first cut comes 5 s
after both robots' tokens appeared.)

The tests share that run (module fixture) and check different things of it. They need
root and ``ip netns``; elsewhere they are skipped with the reason.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from swarm.net.node import parse_summary_line
from swarm.ops.netns import ComposeRun, Topology, load_compose, netns_unavailable

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = [pytest.mark.zenoh, pytest.mark.slow, pytest.mark.xdist_group("netns_zenoh")]

ROOT = Path(__file__).resolve().parents[1]
COMPOSE_FILE = ROOT / "docker-compose.yml"
OBSERVER = Path(__file__).with_name("netobserver.py")
WORKERS = ("physics", "camera", "leader", "robot1", "robot2")
MISSION_S = 31.8                     # paper_pool's duration_s
CUTS = (("robot2", 6.0, 10.0), ("robot1", 20.0, 2.0))   # (service, sim t, seconds)
LEASE_S = 2.0                        # broker_configs/client.json5
WATCHDOG_S = 0.2                     # physics' default --watchdog
K_GAIN = 0.5                         # paper_pool's control gain k (1/s)
CONVERGE_S = 5.0                     # s of running before the first cut (robots converged)

_WHY = netns_unavailable()


@dataclass
class NetnsRun:
    topo_names: list[str]
    summaries: dict[str, dict[str, Any]]
    codes: dict[str, int]
    wire: dict[str, Any]
    observed: dict[str, Any]
    epoch: float
    cut_wall: dict[str, tuple[float, float]]   # service -> (cut, restored) wall times
    leftover: list[str]
    restarts: dict[str, int]


def _summary(log: Path) -> dict[str, Any]:
    for line in reversed(log.read_text(errors="replace").splitlines()):
        data = parse_summary_line(line)
        if data is not None:
            return data
    raise AssertionError(f"no SUMMARY line in {log}:\n{log.read_text()[-3000:]}")


def _wait_line(path: Path, prefix: str, proc: subprocess.Popen, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists():
            for line in path.read_text(errors="replace").splitlines():
                if line.startswith(prefix):
                    return line
        if proc.poll() is not None:
            raise AssertionError(f"exited {proc.returncode}:\n{path.read_text()}")
        time.sleep(0.05)
    raise AssertionError(f"no {prefix!r} in {path} within {timeout} s")


@pytest.fixture(scope="module")
def netns_run(tmp_path_factory) -> NetnsRun:
    if _WHY:
        pytest.skip(f"compose topology in network namespaces: {_WHY}")
    logdir = tmp_path_factory.mktemp("netns")
    names = [*load_compose(COMPOSE_FILE), "observer"]
    run_id = uuid.uuid4().hex[:6]
    wire_json = logdir / "wire.json"
    observed_json = logdir / "observed.json"
    cut_wall: dict[str, tuple[float, float]] = {}
    topo = Topology(names, run_id=run_id)
    with topo:
        with ComposeRun(COMPOSE_FILE, topo, logdir,
                        extra_args={"wire": ["--json", str(wire_json)]}) as run:
            run.up()
            obs_log = logdir / "observer.log"
            argv = run.exec_argv("observer", [
                sys.executable, str(OBSERVER), "--config", "/etc/zenoh/client.json5",
                "--connect", "tcp/router:7447", "--ns", "paper_pool",
                "--scenario", "paper_pool", "--out", str(observed_json)])
            with obs_log.open("wb") as out:
                observer = subprocess.Popen(argv, stdout=out, stderr=out,
                                            start_new_session=True)
            try:
                line = _wait_line(obs_log, "observer clock ", observer, 30.0)
                epoch = float(line.split()[2])
                # on a loaded machine the robots may start late: cut each robot only
                # once both have run (and converged) for a while
                running = max(float(_wait_line(obs_log, f"observer alive {key}", observer,
                                               60.0).split()[3])
                              for key in ("swarm/paper_pool/alive/robot/1",
                                          "swarm/paper_pool/alive/robot/2"))
                shift = max(0.0, running + CONVERGE_S - (epoch + CUTS[0][1]))
                for svc, at, seconds in CUTS:
                    delay = epoch + at + shift - time.time()
                    if delay > 0:
                        time.sleep(delay)
                    topo.cut(svc)
                    t0 = time.time()
                    time.sleep(seconds)
                    topo.restore(svc)
                    cut_wall[svc] = (t0, time.time())
                codes = run.wait(WORKERS, timeout=MISSION_S + 60.0)
                run.stop("wire")
                run.stop("dashboard")
            finally:
                if observer.poll() is None:
                    observer.terminate()
                    try:
                        observer.wait(10)
                    except subprocess.TimeoutExpired:
                        observer.kill()
                        observer.wait(5)
            summaries = {n: _summary(logdir / f"{n}.log") for n in WORKERS}
            restarts = {n: r.restarts for n, r in run.running.items()}
    leftover = topo.exists() + [p.name for p in Path("/etc/netns").glob(f"sw{run_id}-*")]
    return NetnsRun(names, summaries, codes, json.loads(wire_json.read_text()),
                    json.loads(observed_json.read_text()), epoch, cut_wall, leftover,
                    restarts)


def test_compose_file_runs_in_namespaces_and_converges(netns_run: NetnsRun) -> None:
    """Every service's exact command, networked by name only, converges (kills: a
    compose command that cannot reach tcp/router:7447, a broken image config path, a
    service that needs a --epoch the compose file does not give)."""
    assert netns_run.codes == {n: 0 for n in WORKERS}
    assert all(n == 0 for n in netns_run.restarts.values()), netns_run.restarts
    physics = netns_run.summaries["physics"]
    assert physics["collisions"] == 0, physics["contacts"]
    for rid in ("1", "2"):
        rms = physics["robots"][rid]["rms_error_last10pct_m"]
        assert rms < 0.05, (rid, rms)


def test_everything_was_cleaned_up(netns_run: NetnsRun) -> None:
    """No namespace or /etc/netns entry of the run is left (kills a missing clean-up)."""
    assert netns_run.leftover == []


def test_wire_counts_equal_the_robots_own_but_for_the_cuts(netns_run: NetnsRun) -> None:
    """What the wire monitor saw is what each process sent, except what a robot sent
    during a cut before its lease expired (lost in the partition, never re-sent)."""
    wire = netns_run.wire["robots"]
    leader = netns_run.summaries["leader"]
    assert wire["3"]["state"]["msgs"] == leader["state_msgs"] > 0
    for rid in ("1", "2"):
        own = netns_run.summaries[f"robot{rid}"]
        for cls, key in (("state", "state_msgs"), ("cmd", "cmd_msgs")):
            lost = own[key] - wire[rid][cls]["msgs"]
            assert 0 <= lost <= 10, (rid, cls, own[key], wire[rid][cls])
        lost = own["telemetry_msgs"] - wire[rid]["telemetry"]["msgs"]
        assert 0 <= lost <= (LEASE_S + 0.5) * 5, (rid, lost)   # 5 Hz telemetry


def _errors(observed: dict[str, Any], rid: int) -> list[tuple[float, float, float]]:
    k = observed["ids"].index(rid)
    return [(t, e[k], v[k]) for t, e, v in observed["samples"] if e[k] is not None]


@pytest.mark.parametrize("svc,rid", [("robot1", 1), ("robot2", 2)])
def test_partitioned_robot_held_then_back_at_its_place(netns_run: NetnsRun, svc: str,
                                                      rid: int) -> None:
    """While cut: the robot holds (controller not run after the lease) and physics'
    watchdog stops it; after the link returns it is within 0.1 m of its place within
    5 s; no contact (kills: a robot acting on its pre-cut parent state, a client that
    reconnects only after its 4 s back-off, physics keeping the last command)."""
    seconds = next(s for n, _, s in CUTS if n == svc)
    cut_w, back_w = netns_run.cut_wall[svc]
    cut_t, back_t = cut_w - netns_run.epoch, back_w - netns_run.epoch
    own = netns_run.summaries[svc]
    physics = netns_run.summaries["physics"]
    assert physics["collisions"] == 0
    trace = _errors(netns_run.observed, rid)
    if seconds > LEASE_S + 1.0:
        # the session noticed the cut at the lease, held, and rejoined after the link
        cuts = own["router_cuts"]
        assert len(cuts) == 1, cuts
        assert cut_t < cuts[0]["cut_t"] <= cut_t + LEASE_S + 1.0, (cut_t, cuts)
        assert back_t <= cuts[0]["rejoined_t"] <= back_t + 2.0, (back_t, cuts)
        assert own["held_ticks"] >= (seconds - LEASE_S - 0.5) * 20
        # physics' watchdog: the robot stands still once the lease + 0.2 s are over
        # (paper_pool's current is weak: < 0.02 m/s)
        held = [v for t, _, v in trace if cut_t + LEASE_S + WATCHDOG_S + 0.5 < t < back_t]
        assert held and max(held) < 0.03, max(held)
        assert physics["watchdog_stops"] >= 1
    after = [(t, e) for t, e, _ in trace if t >= back_t]
    back = next((t for t, e in after if e < 0.1), math.inf)
    # The network's part is at most the reconnect (retry <= 1 s); the rest is the
    # control law's: the robot fell behind while held (the formation kept moving) and
    # closes the error e0 at the paper's exponential rate k = 0.5 /s (saturated at
    # 0.6 m/s above 0.9 m): ln(e0 / 0.1) / k, plus 0.5 s of thruster lag and
    # saturation. Measured figures are in RELIABILITY.md.
    assert after, f"no sample after the {svc} cut ended (t = {back_t:.1f}): robots late?"
    e0 = after[0][1]
    if e0 <= 0.8:      # within the law's linear range: the 5 s, strictly
        bound = 5.0    # (rejoin <= 0.5 s + ln(8) / k = 4.2 s)
    else:              # the formation moved further while it was held: the law's bound
        bound = 1.0 + math.log(e0 / 0.1) / K_GAIN + 0.5
    assert back - back_t <= bound, (svc, back - back_t, e0, bound)
    print(json.dumps({svc: {"cut_s": seconds, "error_at_return_m": e0, "back_within_0.1m_s":
                    back - back_t, "router_cuts": own["router_cuts"]}}))



def test_harness_restarts_a_killed_service_per_the_plans_rule(tmp_path: Path) -> None:
    """The deployment's plan in namespaces (router, physics, wire): the wire monitor
    (restartable, ``on-failure:3``) killed with SIGKILL is restarted after the plan's
    delay, three times, then left dead; physics (not restartable) killed stays dead. The
    harness runs the plan's rule with the launcher's supervisor.

    Mutation killed: the harness keeping a restart rule of its own (restarting without
    the plan's limit, or restarting physics, the referee and clock master), a restart
    without the lifeline (the restarted process would outlive the harness)."""
    if _WHY:
        pytest.skip(f"compose topology in network namespaces: {_WHY}")
    import os
    import signal

    from swarm.ops import compose
    from swarm.ops.launch import READY_LINES
    from swarm.ops.lifeline import ENV as LIFELINE_ENV

    plan = compose.deployment_plan("paper_pool", router_ready=READY_LINES["router"]).only(
        ["router", "physics", "wire"])
    assert plan.restart.max_restarts == 3 and plan["wire"].restartable
    assert not plan["physics"].restartable
    with Topology(plan.names()) as topo, ComposeRun(plan, topo, tmp_path) as run:
        run.up()
        wire, physics = run.running["wire"], run.running["physics"]
        for k in range(1, 4):
            os.kill(wire.proc.pid, signal.SIGKILL)
            deadline = time.monotonic() + 20.0
            while wire.restarts < k or wire.proc.poll() is not None:
                assert time.monotonic() < deadline, (k, wire.restarts, wire.pids)
                run.poll()
                time.sleep(0.05)
            environ = Path(f"/proc/{wire.proc.pid}/environ").read_bytes().split(b"\0")
            assert any(e.startswith(f"{LIFELINE_ENV}=".encode()) for e in environ)
        os.kill(wire.proc.pid, signal.SIGKILL)
        os.kill(physics.proc.pid, signal.SIGKILL)
        codes = run.wait(["wire", "physics"], timeout=20.0)
        assert codes == {"wire": -signal.SIGKILL, "physics": -signal.SIGKILL}
        assert (wire.restarts, len(wire.pids)) == (3, 4)
        assert (physics.restarts, len(physics.pids)) == (0, 1)
        assert sorted(d["name"] for d in run.sup.deaths) == ["physics"] + ["wire"] * 4
