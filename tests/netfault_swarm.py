"""Running the services of a deployment (compose.services) as local processes, each
with its own router endpoint(s): the swarm behind delay proxies, or on two routers.

Shared by tests/test_delay_zenoh.py, tests/test_redundant_router_zenoh.py and
bench/netfaults.py.
"""

from __future__ import annotations

import json
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from swarm.ops import compose

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "broker_configs"
WORKERS = ("physics", "camera", "leader", "robot1", "robot2")
START_GRACE_S = 8.0   # s between the start of the processes and simulated t = 0


def client_config_with(tmp: Path, name: str, endpoints: Sequence[str]) -> Path:
    """broker_configs/client.json5 with ``connect/endpoints`` = ``endpoints`` (a
    redundant client lists two routers there; ``--connect`` takes one only per use)."""
    text = (CONFIGS / "client.json5").read_text()
    old = '["tcp/127.0.0.1:7447"]'
    assert old in text
    path = tmp / f"client-{name}.json5"
    path.write_text(text.replace(old, json.dumps(list(endpoints))))
    return path


def start_swarm(procs, *, scenario: str, endpoint: Callable[[str], Sequence[str]],
                tmp: Path, duration: float | None, extra: Mapping[str, Sequence[str]] = {},
                ns: str | None = None) -> dict[str, Any]:
    """Start wire + physics + camera + leader + robots; ``endpoint(name)`` gives each
    process its router endpoints (one: ``--connect``; several: a client config
    listing them). Returns the started processes by name (and ``"_wire_json"``)."""
    ns = ns or f"net{uuid.uuid4().hex[:8]}"
    wire_json = tmp / f"wire-{ns}.json"
    # One clock for all, a start-up grace ahead, as `swarm launch` gives it: on a busy
    # machine a process that started seconds late would otherwise miss that much of
    # the mission (physics, the clock master, starts first).
    clock = ["--epoch", repr(time.time() + START_GRACE_S), "--speed", "1.0"]
    started: dict[str, Any] = {"_wire_json": wire_json, "_ns": ns}
    for svc in compose.services(scenario, ns=ns, client_config=None):
        if svc.role in ("router", "dashboard"):
            continue
        eps = list(endpoint(svc.name))
        args = list(svc.args)
        i = args.index("--connect")
        if len(eps) == 1:
            args[i + 1] = eps[0]
        else:
            del args[i:i + 2]
            args += ["--config", str(client_config_with(tmp, svc.name, eps))]
        args += list(extra.get(svc.name, ()))
        if svc.role in ("physics", "camera", "leader", "robot"):
            args += clock
        if svc.role == "wire":
            args += ["--json", str(wire_json)]
        elif duration is not None:
            args += ["--duration", repr(duration)]
        started[svc.name] = procs.swarm(*args)
        if svc.role == "wire":
            started["wire"].wait_line("wire listening", stream="stderr")
    return started


def finish_swarm(started: dict[str, Any], timeout: float) -> dict[str, Any]:
    """Wait for the workers, stop the wire monitor; the summaries and the wire counts."""
    deadline = time.monotonic() + timeout
    out: dict[str, Any] = {}
    for name in WORKERS:
        rc = started[name].wait(timeout=max(1.0, deadline - time.monotonic()))
        assert rc == 0, f"{name} exited {rc}:\n{started[name].output()}"
        out[name] = started[name].summary()
    started["wire"].stop()
    out["wire"] = json.loads(Path(started["_wire_json"]).read_text())
    return out


def wire_equals_own(result: dict[str, Any]) -> None:
    """The wire monitor's state/cmd counts equal each robot's own (nothing lost)."""
    for rid in ("1", "2"):
        own = result[f"robot{rid}"]
        seen = result["wire"]["robots"][rid]
        assert seen["state"]["msgs"] == own["state_msgs"] > 0, (rid, seen, own)
        assert seen["cmd"]["msgs"] == own["cmd_msgs"] > 0, (rid, seen, own)
