"""The virtual leader's process: ``swarm leader SCENARIO``.

It follows the scenario's reference trajectory (:mod:`swarm.control.leader`) and publishes its
state only when its velocity changes; between two such events its children extrapolate
it exactly. A queryable answers late joiners with the latest state.
"""

from __future__ import annotations

import argparse
import math
import threading
from typing import Any

import zenoh

from swarm.config.scenario import Scenario, load_scenario
from swarm.control.leader import LeaderController
from swarm.net import keys
from swarm.net.clock import TickSchedule
from swarm.net.messages import RobotState
from swarm.net.node import LatestState, SeqCounter, resolve_clock, session_config, summary_line
from swarm.net.transport import open_session
from swarm.ops.router import handle_stop_signals

__all__ = ["main", "run"]


def main(conf: zenoh.Config, scenario: Scenario, *, ns: str = "default",
         epoch: float | None = None, speed: float | None = None,
         duration: float | None = None, stop: threading.Event | None = None) -> dict[str, Any]:
    """Run the leader until ``duration`` (simulated s) or ``stop``; return its summary."""
    stop = stop or threading.Event()
    lid = scenario.leader.id
    leader = LeaderController(scenario.leader.trajectory())
    dt = scenario.tick
    end_t = scenario.duration_s if duration is None else duration
    seq = SeqCounter()
    latest = LatestState(keys.state_key(ns, lid))
    sent = 0
    with open_session(conf) as session:
        pub = session.declare_publisher(keys.state_key(ns, lid))

        queryable = session.declare_queryable(keys.state_key(ns, lid), latest.answer)
        token = session.liveliness().declare_token(keys.alive_key(ns, "leader", lid))
        clock = resolve_clock(session, ns, epoch, speed, stop=stop)
        sched = TickSchedule(clock, dt, start_tick=max(0, math.ceil(clock.now() / dt)))
        while True:
            t = sched.next(stop)
            if t is None or t >= end_t:
                break
            d = leader.step(t)
            if d.publish:
                payload = RobotState(lid, seq(), t, tuple(d.p), tuple(d.u), 0.0, 0.0, 0,
                                     leader.events).encode()
                pub.put(payload)
                latest.set(payload)
                sent += 1
        token.undeclare()
        queryable.undeclare()
    return {"ticks": leader.ticks, "events": leader.events, "state_msgs": sent,
            "missed_ticks": sched.missed}


def run(args: argparse.Namespace) -> int:
    """``swarm leader SCENARIO``."""
    scenario = load_scenario(args.scenario)
    stop = threading.Event()
    with handle_stop_signals(stop):
        summary = main(session_config(args), scenario, ns=args.ns, epoch=args.epoch,
                       speed=args.speed, duration=args.duration, stop=stop)
    print(summary_line("leader", scenario.leader.id, summary), flush=True)
    return 0
