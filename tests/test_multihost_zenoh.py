"""Two routers joined to each other, half the swarm on each: the multi-host recipe
(docs/DEPLOYMENT.md, "Several hosts") on loopback.

Router A and router B run ``broker_configs/router-hostA.json5`` and
``router-hostB.json5`` with their endpoints overridden to free loopback ports (the
files name host-a.example / host-b.example); each connects to the other, and A starts
first, before B listens (a router retries its connect endpoints). Host A runs physics
(the clock master), the camera, the leader and robot 1; host B robot 2 and the wire
monitor, so robot 2's camera fixes, its parent's state and the clock all cross the
router link, and so do its commands to physics.
"""

from __future__ import annotations

import json
import time
import uuid
from pathlib import Path

import pytest
import zenoh
from conftest import start_joined_routers, wait_until

from swarm.net.transport import load_config
from swarm.ops import compose

pytestmark = pytest.mark.zenoh

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "broker_configs"
SCENARIO = "paper_pool"
DURATION = 20.0  # simulated s: past robot 1's pass by the obstacle
HOST_A = ("physics", "camera", "leader", "robot1")
HOST_B = ("robot2", "wire")


def wait_for_link(ep_a: str, ep_b: str, timeout: float = 20.0) -> None:
    """Until a put on router B reaches a subscriber on router A."""
    got: list[str] = []
    key = f"probe{uuid.uuid4().hex[:8]}/x"
    with zenoh.open(load_config(None, role="client", connect=[ep_a])) as a, \
            zenoh.open(load_config(None, role="client", connect=[ep_b])) as b:
        a.declare_subscriber(key, lambda s: got.append(s.payload.to_string()))

        def pinged() -> bool:
            b.put(key, "ping")
            return bool(got)

        wait_until(pinged, timeout, interval=0.1,
                   what=f"routers {ep_a} and {ep_b} joining (a ping from B reaching A)")


def test_router_configs_join_each_other() -> None:
    for host, other in (("A", "b"), ("B", "a")):
        conf = zenoh.Config.from_file(str(CONFIGS / f"router-host{host}.json5"))
        assert json.loads(conf.get_json("mode")) == "router"
        assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/0.0.0.0:7447"]
        assert json.loads(conf.get_json("connect/endpoints")) == [f"tcp/host-{other}.example:7447"]
        assert json.loads(conf.get_json("scouting/multicast/enabled")) is False


def test_routers_join_and_route(procs) -> None:
    ep_a, ep_b = (r.endpoint for r in start_joined_routers(procs))
    wait_for_link(ep_a, ep_b)
    wait_for_link(ep_b, ep_a)



@pytest.mark.slow
def test_swarm_split_over_two_routers_converges(procs, tmp_path: Path) -> None:
    ep_a, ep_b = (r.endpoint for r in start_joined_routers(procs))
    wait_for_link(ep_a, ep_b)
    ns = f"multi{uuid.uuid4().hex[:8]}"
    wire_json = tmp_path / "wire.json"
    client = str(CONFIGS / "client.json5")
    table = {}
    for host, ep in (("A", ep_a), ("B", ep_b)):
        for svc in compose.services(SCENARIO, ns=ns, endpoint=ep, client_config=client):
            if svc.name in (HOST_A if host == "A" else HOST_B):
                table[svc.name] = svc
    assert set(table) == set(HOST_A) | set(HOST_B)
    started = {}
    wire_args = [*table["wire"].args, "--json", str(wire_json)]
    started["wire"] = procs.swarm(*wire_args)
    started["wire"].wait_line("wire listening", stream="stderr")
    for name in (*HOST_A, "robot2"):        # physics first: the clock master
        started[name] = procs.swarm(*table[name].args, "--duration", repr(DURATION))
    deadline = time.monotonic() + DURATION + 60.0
    for name in (*HOST_A, "robot2"):
        rc = started[name].wait(timeout=max(1.0, deadline - time.monotonic()))
        assert rc == 0, f"{name} exited {rc}:\n{started[name].output()}"
    started["wire"].stop()
    physics = started["physics"].summary()
    assert physics["collisions"] == 0, physics
    for rid in (1, 2):
        rms = physics["robots"][str(rid)]["rms_error_last10pct_m"]
        assert rms < 0.1, f"robot {rid}: rms error {rms:.3f} m"
    # Traffic crossed the link both ways: the wire on B saw everything host A published,
    # and physics on A got robot 2's commands (it moved to its place, above).
    wire = json.loads(wire_json.read_text())
    robot1 = started["robot1"].summary()
    robot2 = started["robot2"].summary()
    assert wire["robots"]["1"]["state"]["msgs"] == robot1["state_msgs"] > 0
    assert wire["robots"]["1"]["cmd"]["msgs"] == robot1["cmd_msgs"] > 0
    assert wire["robots"]["2"]["cmd"]["msgs"] == robot2["cmd_msgs"] > 0
    assert wire["wire"]["truth"]["msgs"] > 0.99 * physics["truth_msgs"]
    # Robot 2 kept its tick rate once running (the ticks before its start, the clock
    # master's epoch being earlier, count as missed too).
    late = round(robot2["started_t"] * 20.0)  # paper_pool ticks at 20 Hz
    assert robot2["fixes"] > 0 and robot2["missed_ticks"] - late <= 0.05 * robot2["ticks"]
