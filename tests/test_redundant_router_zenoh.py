"""A redundant router: every client lists two joined routers; the primary is killed.

Routers A and B run ``broker_configs/router-hostA.json5`` / ``router-hostB.json5``
(endpoints overridden to free loopback ports) and join each other. Every process of
the swarm has a client config whose ``connect/endpoints`` lists A then B, so it
connects to A; an observer (tests/netobserver.py) listens on B only. A is SIGKILLed
mid-run. Every client fails over to B by itself (no supervisor, no restart: the
processes are plain subprocesses here): the longest gap in any robot's camera fixes at
the observer and in physics' view of its liveliness token must stay below the lease.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from itertools import pairwise
from pathlib import Path

import pytest
import zenoh
from conftest import start_joined_routers
from netfault_swarm import finish_swarm, start_swarm

from swarm.net.transport import load_config

pytestmark = [pytest.mark.zenoh, pytest.mark.slow]

SCENARIO = "paper_pool"
DURATION = 12.0      # simulated s
KILL_AT = 6.0        # simulated s: robots converged
LEASE_S = 2.0        # broker_configs/client.json5
MAX_HELD_TICKS = 4   # 0.2 s at paper_pool's 20 Hz: the longest failover measured
OBSERVER = Path(__file__).with_name("netobserver.py")


def _clients_of(endpoint: str) -> int:
    """Client sessions the router at ``endpoint`` holds (its admin space)."""
    with zenoh.open(load_config(None, role="client", connect=[endpoint])) as s:
        zid = next(iter(s.info.routers_zid()))        # the router we are connected to
        for reply in s.get(f"@/{zid}/router", timeout=2.0):
            if reply.ok is not None:
                info = json.loads(reply.ok.payload.to_string())
                return sum(1 for x in info.get("sessions", []) if x["whatami"] == "client")
    return 0


def test_primary_router_killed_every_robot_keeps_running(procs, tmp_path: Path) -> None:
    """Kills: a client config with one endpoint only (no failover: the robots stop
    until the router is back, i.e. never here), a failover slower than the lease."""
    router_a, router_b = start_joined_routers(procs)
    ep_a, ep_b = router_a.endpoint, router_b.endpoint
    started = start_swarm(procs, scenario=SCENARIO, tmp=tmp_path, duration=DURATION,
                          endpoint=lambda name: [ep_a, ep_b])
    observed_json = tmp_path / "observed.json"
    observer = procs.start([sys.executable, str(OBSERVER), "--connect", ep_b, "--ns",
                            started["_ns"], "--scenario", SCENARIO, "--out",
                            str(observed_json)])
    epoch = float(observer.wait_line("observer clock ", stream="stderr").split()[2])
    time.sleep(max(0.0, epoch + KILL_AT - 1.0 - time.time()))
    clients_on_a = _clients_of(ep_a)
    # physics, camera, leader, 2 robots, wire (+ our probe) are on A, the primary
    assert clients_on_a >= 6, clients_on_a
    time.sleep(max(0.0, epoch + KILL_AT - time.time()))
    router_a.proc.signal(signal.SIGKILL)
    killed = time.time()
    result = finish_swarm(started, timeout=DURATION + 60.0)
    observer.signal(signal.SIGTERM)
    assert observer.wait() == 0
    observed = json.loads(observed_json.read_text())
    assert router_a.proc.popen.wait(5) == -signal.SIGKILL
    assert router_b.proc.popen.poll() is None

    physics = result["physics"]
    assert physics["collisions"] == 0, physics["contacts"]
    assert physics["watchdog_stops"] == 0, physics      # no robot was ever stopped
    for rid in ("1", "2"):
        assert physics["robots"][rid]["rms_error_last10pct_m"] < 0.1, physics["robots"]
        own = result[f"robot{rid}"]
        # its control went on through the failover: a tick that falls inside it (the
        # session between A and B, 0.05-0.2 s, RELIABILITY.md) holds, no more. One
        # endpoint only would hold every tick after the kill (120 here).
        assert own["held_ticks"] <= MAX_HELD_TICKS, own["router_cuts"]
    gaps = {}
    for rid in ("1", "2"):
        # its camera fixes (10 Hz, camera -> router -> robot): the robot's input stream
        times = observed["arrivals"][f"camera/{rid}"]
        around = [b - a for a, b in pairwise(times) if a <= killed + 3.0 and b >= killed]
        assert around, (rid, killed, times[-5:])
        gaps[rid] = max(around)
        assert gaps[rid] <= LEASE_S, (rid, gaps[rid])
    # what a robot published before the kill is in B's view too (nothing duplicated)
    for rid in ("1", "2"):
        own = result[f"robot{rid}"]
        assert result["wire"]["robots"][rid]["state"]["msgs"] <= own["state_msgs"]
    print(json.dumps({"camera_fix_gap_s": gaps, "clients_on_primary": clients_on_a}))
