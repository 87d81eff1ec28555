"""The start-up barrier's bookkeeping (swarm/ops/barrier.py), without processes."""

from __future__ import annotations

from swarm.ops.barrier import StartBarrier, barrier_timeout, process_name


def test_barrier_waits_for_every_started_worker_then_opens() -> None:
    """Kills: opening on the first token, waiting for a worker that died, no time limit."""
    b = StartBarrier(["physics", "leader", "robot1", "robot2"], started=100.0, timeout=30.0)
    b.ready("physics", 101.0)
    b.ready("robot1", 102.0)
    assert not b.done(103.0) and b.missing == ["leader", "robot2"]
    b.died("robot2")
    b.ready("leader", 104.0)
    assert b.done(104.5)
    r = b.report()
    assert r["ready"] == 3 and r["dead"] == ["robot2"] and not r["timed_out"]
    assert r["wait_s"] == 4.5 and r["last_ready_s"] == 4.0
    late = StartBarrier(["robot1"], started=0.0, timeout=10.0)
    assert not late.done(9.9) and late.done(10.0)
    assert late.report()["timed_out"] and late.report()["not_ready"] == ["robot1"]
    assert barrier_timeout(64) > 64 * 1.4      # a cold robot start, several times over


def test_token_keys_name_the_launchers_processes() -> None:
    assert process_name("swarm/ns1/alive/robot/7") == "robot7"
    assert process_name("swarm/ns1/alive/leader/0") == "leader"
    assert process_name("swarm/ns1/alive/physics/0") == "physics"
    assert process_name("swarm/ns1/alive/camera/0", {0: "camera"}) == "camera"
    assert process_name("swarm/ns1/alive/camera/3", {3: "camera3"}) == "camera3"
    assert process_name("swarm/ns1/alive/wire/main") is None
    assert process_name("swarm/ns1/robot/1/state") is None
