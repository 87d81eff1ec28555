"""One forged sequence number must never silence a publisher (issue 16).

The experiment of the issue, on a real router: into a running ``paper_pool`` another
client publishes once an exact copy of robot 1's last real state with only ``seq``
changed to 9·10^18 (valid in the schema). Before the fix, robot 2 then dropped every
later real state of robot 1 as stale (328 of them in the issue's run) and the formation
fell apart (worst RMS error 3.2 m). Now the sequence guard resynchronises on robot 1's
real stream at its first state newer than the forged one, and after ``RESYNC_AFTER``
refused samples at the latest (docs/ARCHITECTURE.md, "Hostile-but-valid messages").
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import zenoh
from conftest import wait_matching, wait_until
from launched import LaunchedSwarm

from swarm.net import keys
from swarm.net.messages import RobotState, decode
from swarm.net.receive import RESYNC_AFTER
from swarm.net.transport import free_tcp_port

pytestmark = [pytest.mark.zenoh, pytest.mark.slow]

FORGED_SEQ = 9 * 10**18


def _summary(log: Path) -> dict:
    for line in reversed(log.read_text().splitlines()):
        if line.startswith("SUMMARY "):
            return json.loads(line[len("SUMMARY "):])
    raise AssertionError(f"no SUMMARY line in {log}")


def test_one_forged_sequence_number_does_not_silence_robot1(tmp_path: Path) -> None:
    """Kills: a SeqGuard that refuses every ``seq <= last`` forever (the old rule: robot 2
    drops all of robot 1's later states, the formation breaks, robots collide), and one
    that ignores the message time (then ``RESYNC_AFTER - 1`` real states are refused)."""
    port = free_tcp_port()
    ns = f"poison{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{port}"
    out = tmp_path / "s.json"
    swarm = LaunchedSwarm(["paper_pool", "--headless", "--duration", "20", "--speed", "1.5",
                           "--listen", endpoint, "--ns", ns, "--summary-json", str(out)],
                          robots=["robot1", "robot2"])
    real: list[RobotState] = []
    try:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        key = keys.state_key(ns, 1)
        # an observer, and the hostile client: another session, another Zenoh id
        with zenoh.open(conf) as observer, zenoh.open(conf) as hostile:
            sub = observer.declare_subscriber(
                key, lambda s: real.append(decode(s.payload.to_bytes(), "state")))
            pub = hostile.declare_publisher(key)
            wait_matching(pub, 60.0, what="robot 2 / physics subscribed to robot 1's state")
            swarm.wait_sim(6.0)                   # the swarm swims, robot 1 has published
            last = wait_until(lambda: real[-1] if real else None, 30.0,
                              what="a real state of robot 1")
            forged = RobotState(last.id, FORGED_SEQ, last.t, last.p, last.u, last.A, last.B,
                                last.mode, last.events)
            pub.put(forged.encode())
            wait_until(lambda: any(m.seq == FORGED_SEQ for m in real), 10.0,
                       what="the forged state through the router")
            n_forged = next(k for k, m in enumerate(real) if m.seq == FORGED_SEQ)
            # robot 1 goes on publishing its real states, far below the forged number
            wait_until(lambda: len(real) >= n_forged + RESYNC_AFTER + 3, 30.0,
                       what="robot 1's real states after the forged one")
            sub.undeclare()
        assert swarm.wait(timeout=120) == 0
    finally:
        swarm.kill()
    assert all(m.seq < last.seq + 1000 for m in real[n_forged + 1:])   # real ones, far below
    s = json.loads(out.read_text())
    assert s["deaths"] == [] and s["collisions"] == 0
    for rid, r in s["robots"].items():
        assert r["final_error_m"] < 0.1, (rid, r)
        assert r["rms_error_last10pct_m"] < 0.1, (rid, r)
    logdir = Path(s["logdir"])
    r1, r2 = (_summary(logdir / f"robot{i}.log") for i in (1, 2))
    physics = _summary(logdir / "physics.log")
    # Robot 2 and physics resynchronised once on robot 1's real stream, at its first
    # state newer than the forged copy (SeqGuard rule 2a): no real state refused.
    assert r2["seq_resyncs"] == {"state.1": 1}, r2
    assert physics["seq_resyncs"] == {"state.1": 1}, physics
    assert r2["dropped"].get("state.stale", 0) == 0, r2["dropped"]
    assert physics["dropped"].get("state.stale", 0) == 0, physics["dropped"]
    # Robot 2's parent-state latency sample has one entry per real state of robot 1 it
    # accepted (a state with the same t as the previous one is not counted: the forged
    # copy is not). Robot 1 published state_msgs of them; the catch-up query at start
    # may add one.
    n_accepted = r2["latency"]["parent_state"]["n"]
    assert r1["state_msgs"] - (RESYNC_AFTER - 1) <= n_accepted <= r1["state_msgs"] + 1, (
        n_accepted, r1["state_msgs"])
