"""A listen-only observer for network-fault tests: the formation error against time.

``python tests/netobserver.py --connect E --ns NS --scenario S --out FILE [--config F]``
subscribes to physics' ground truth, the robots' states and the liveliness tokens, and
computes, for every truth sample, each robot's true formation error exactly as physics'
referee does (:class:`simulator.physics_node.FormationReferee`). On SIGTERM it writes
``FILE`` (JSON)::

    {"samples": [[t, [err per robot], [speed per robot]], ...],
     "ids": [robot ids], "tokens": [[wall, key, "PUT"|"DELETE"], ...],
     "arrivals": {"<class>/<id>": [wall, ...]}}

It prints ``observer clock EPOCH SPEED`` once it has the clock and ``observer alive KEY
WALL`` for every robot token that appears (stderr). ``arrivals`` holds the wall times
at which each robot's telemetry, commands and camera fixes reached the observer (for the
longest-gap measurement of the redundant-router test).
It runs inside a network namespace next to the services, or on loopback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from simulator.physics_node import FormationReferee
from swarm.config.scenario import load_scenario
from swarm.net import keys
from swarm.net.messages import RobotState, Truth, decode
from swarm.net.node import resolve_clock
from swarm.net.transport import handle_stop_signals, load_config, open_session


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", action="append", default=[])
    parser.add_argument("--config", default=None)
    parser.add_argument("--ns", required=True)
    parser.add_argument("--scenario", required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    sc = load_scenario(args.scenario)
    referee = FormationReferee(sc)
    ids = list(sc.robot_ids)
    lid = sc.leader.id
    states: dict[int, RobotState] = {}
    samples: list[list] = []
    tokens: list[list] = []
    arrivals: dict[str, list[float]] = {}
    lock = threading.Lock()

    def on_state(sample: zenoh.Sample) -> None:
        try:
            msg = decode(sample.payload.to_bytes(), "state")
        except Exception:
            return
        with lock:
            old = states.get(msg.id)
            if old is None or msg.seq > old.seq:
                states[msg.id] = msg

    def on_truth(sample: zenoh.Sample) -> None:
        try:
            msg = decode(sample.payload.to_bytes(), "truth")
        except Exception:
            return
        assert isinstance(msg, Truth)
        truth = {rid: np.array(p) for rid, p in zip(msg.ids, msg.p)}
        speeds = [float(np.linalg.norm(v)) for v in msg.v]
        with lock:
            st = dict(states)
        if lid in st:
            s = st[lid]
            truth[lid] = np.array(s.p) + np.array(s.u) * (msg.t - s.t)
        errs = referee.errors(truth, st)
        samples.append([msg.t, [None if math.isnan(e) else float(e) for e in errs], speeds])

    def on_token(sample: zenoh.Sample) -> None:
        kind = str(sample.kind).split(".")[-1]
        tokens.append([time.time(), str(sample.key_expr), kind])
        if kind == "PUT":   # for the caller's schedule: faults once the robots run
            print(f"observer alive {sample.key_expr} {time.time()!r}", file=sys.stderr,
                  flush=True)

    def on_any(sample: zenoh.Sample) -> None:
        info = keys.parse(str(sample.key_expr))
        if info.robot_id is not None and info.klass in ("telemetry", "cmd", "camera"):
            arrivals.setdefault(f"{info.klass}/{info.robot_id}", []).append(time.time())

    conf = load_config(args.config, role="client", connect=args.connect)
    stop = threading.Event()
    with handle_stop_signals(stop), open_session(conf) as session:
        subs = [
            session.declare_subscriber(keys.state_key(args.ns, keys.ANY), on_state),
            session.declare_subscriber(keys.truth_key(args.ns), on_truth),
            session.declare_subscriber(keys.all_keys(args.ns), on_any),
            session.liveliness().declare_subscriber(
                keys.alive_key(args.ns, "robot", keys.ANY), on_token, history=True),
        ]
        def refresh() -> None:
            # the latest states from their publishers' queryables, twice a second: an
            # event missed during a cut would otherwise skew the error until the next
            while not stop.wait(0.5):
                try:
                    for reply in session.get(keys.state_key(args.ns, keys.ANY), timeout=1.0):
                        if reply.ok is not None:
                            on_state(reply.ok)
                except Exception:
                    pass

        clock = resolve_clock(session, args.ns, None, None, stop=stop)
        threading.Thread(target=refresh, daemon=True).start()
        print(f"observer clock {clock.epoch!r} {clock.speed!r}", file=sys.stderr, flush=True)
        stop.wait()
        for s in subs:
            s.undeclare()
    Path(args.out).write_text(json.dumps({"ids": ids, "samples": samples, "tokens": tokens,
                                          "arrivals": arrivals}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
