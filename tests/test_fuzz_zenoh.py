"""Fuzz a running swarm: 10,000+ malformed payloads across every key class (issue 6).

Every process must survive, every malformed payload must be counted and dropped by each
process that decodes its key (so none reached a controller or the physics), and the
formation must still converge without contact.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zenoh
from launched import LaunchedSwarm

from swarm.errors import MessageError
from swarm.net import keys
from swarm.net.messages import Command, RobotState, decode
from swarm.net.transport import free_tcp_port

pytestmark = [pytest.mark.zenoh, pytest.mark.slow]

PER_KEY = 1200  # malformed payloads per key; 9 keys → 10,800


def malformed(rng: np.random.Generator, k: int) -> bytes:
    """A payload that no schema accepts, of one of several kinds."""
    good = RobotState(1, 10**15 + k, 1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0,
                      0).encode()
    kind = k % 8
    if kind == 0:
        return rng.bytes(int(rng.integers(1, 200)))                     # random bytes
    if kind == 1:
        return good[: int(rng.integers(1, len(good) - 1))]              # truncated
    if kind == 2:
        m = msgpack.unpackb(good)
        m["p"] = [math.nan, 0.0, 0.0]
        return msgpack.packb(m)                                          # NaN
    if kind == 3:
        m = msgpack.unpackb(good)
        m["v"] = 99
        return msgpack.packb(m)                                          # unknown version
    if kind == 4:
        return b"\x00" * 20000                                           # oversize
    if kind == 5:
        m = msgpack.unpackb(good)
        m["k"] = "nonsense"
        return msgpack.packb(m)                                          # unknown kind
    if kind == 6:
        m = msgpack.unpackb(good)
        del m["u"]
        return msgpack.packb(m)                                          # missing field
    m = msgpack.unpackb(good)
    m["p"] = [1e9, 0.0, 0.0]
    return msgpack.packb(m)                                              # out of range


def test_malformed_payloads_are_counted_dropped_and_harmless(tmp_path: Path) -> None:
    port = free_tcp_port()
    ns = f"fuzz{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{port}"
    summary_file = tmp_path / "s.json"
    swarm = LaunchedSwarm(["paper_pool", "--headless", "--listen", endpoint, "--ns", ns,
                           "--summary-json", str(summary_file)], robots=["robot1", "robot2"])
    proc, pids = swarm.proc, swarm.pids
    try:
        swarm.wait_sim(4.0)  # the swarm is up and swimming
        targets = [keys.state_key(ns, 1), keys.state_key(ns, 2), keys.state_key(ns, 3),
                   keys.cmd_key(ns, 1), keys.cmd_key(ns, 2), keys.camera_key(ns, 1),
                   keys.camera_key(ns, 2), keys.truth_key(ns), keys.telemetry_key(ns, 1)]
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        rng = np.random.default_rng(1)
        sent = 0
        cmds_seen: list[bytes] = []
        with zenoh.open(conf) as session:
            sub = session.declare_subscriber(keys.cmd_key(ns, keys.ANY),
                                             lambda s: cmds_seen.append(s.payload.to_bytes()))
            pubs = [session.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
                    for k in targets]
            for k in range(PER_KEY):
                for pub in pubs:
                    pub.put(malformed(rng, k))
                    sent += 1
                if k % 100 == 99:
                    time.sleep(0.05)
            time.sleep(1.0)
            sub.undeclare()
        assert sent >= 10_000
        # Every process is still alive while the run goes on.
        dead = [n for n, p in pids.items() if proc.poll() is None and not _alive(p)]
        assert dead == [], dead
        swarm.wait(timeout=120)
    finally:
        swarm.kill()
    s = json.loads(summary_file.read_text())
    assert s["deaths"] == [], s["deaths"]
    assert s["collisions"] == 0
    for rid, r in s["robots"].items():
        assert r["final_error_m"] < 0.1, (rid, r)
    # The robots' commands meanwhile (the valid ones on the cmd keys: the others are the
    # fuzzer's own) are finite and within the speed limit: none was driven by bad data.
    robots_cmds = []
    for payload in cmds_seen:
        try:
            robots_cmds.append(decode(payload, "cmd"))
        except MessageError:
            continue
    assert len(cmds_seen) - len(robots_cmds) == 2 * PER_KEY
    for cmd in robots_cmds:
        assert isinstance(cmd, Command)
        assert all(math.isfinite(v) and abs(v) <= 0.6 + 1e-9 for v in cmd.u)
    # Drops add up: each process that decodes a key dropped exactly what was injected.
    logdir = Path(s["logdir"])
    drops = {name: _summary(logdir / f"{name}.log").get("dropped", {})
             for name in ("robot1", "robot2", "physics", "camera")}
    assert drops["robot1"].get("state.invalid") == 2 * PER_KEY      # robot 2's and leader's
    assert drops["robot2"].get("state.invalid") == PER_KEY          # robot 1's
    assert drops["robot1"].get("camera.invalid") == PER_KEY
    assert drops["robot2"].get("camera.invalid") == PER_KEY
    assert drops["physics"].get("state.invalid") == 3 * PER_KEY
    assert drops["physics"].get("cmd.invalid") == 2 * PER_KEY
    assert drops["camera"].get("truth.invalid") == PER_KEY


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _summary(log: Path) -> dict:
    for line in reversed(log.read_text().splitlines()):
        if line.startswith("SUMMARY "):
            return json.loads(line[len("SUMMARY "):])
    raise AssertionError(f"no SUMMARY line in {log}")
