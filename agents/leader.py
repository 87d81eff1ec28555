"""The virtual leader's process: ``swarm leader SCENARIO``.

It follows the scenario's reference trajectory (:mod:`swarm.control.leader`) and publishes its
state only when its velocity changes; between two such events its children extrapolate
it exactly. A queryable answers late joiners with the latest state.
"""

from __future__ import annotations

import argparse
import threading
from contextlib import ExitStack
from typing import Any

import zenoh

from swarm.config.scenario import Scenario, load_scenario
from swarm.control.leader import LeaderController
from swarm.net import keys
from swarm.net.clock import TickSchedule
from swarm.net.messages import RobotState
from swarm.net.node import (
    LatestState,
    ProcessShell,
    SeqCounter,
    session_config,
    summary_line,
)
from swarm.ops.router import handle_stop_signals

__all__ = ["LeaderProcess", "main", "run"]


class LeaderProcess(ProcessShell):
    """The virtual leader's process: :meth:`declare`, :meth:`tick`, :meth:`summary`."""

    def __init__(self, scenario: Scenario, *, ns: str = "default") -> None:
        self.scenario = scenario
        self.ns = ns
        self.lid = scenario.leader.id
        self.leader = LeaderController(scenario.leader.trajectory())
        self.dt = scenario.tick
        self.seq = SeqCounter()
        self.latest = LatestState(keys.state_key(ns, self.lid))
        self.sent = 0
        self.pub: zenoh.Publisher | None = None
        self.sched: TickSchedule | None = None

    def declare(self, session: zenoh.Session, stack: ExitStack) -> None:
        """Declare the state publisher, its queryable and the liveliness token into ``stack``."""
        key = keys.state_key(self.ns, self.lid)
        self.pub = stack.enter_context(session.declare_publisher(key))
        stack.enter_context(session.declare_queryable(key, self.latest.answer))
        stack.enter_context(session.liveliness().declare_token(
            keys.alive_key(self.ns, "leader", self.lid)))

    def tick(self, t: float) -> None:
        """Step the trajectory; publish the state at a velocity change."""
        d = self.leader.step(t)
        if not d.publish:
            return
        assert self.pub is not None
        payload = RobotState(self.lid, self.seq(), t, tuple(d.p), tuple(d.u), 0.0, 0.0, 0,
                             self.leader.events).encode()
        self.pub.put(payload)
        self.latest.set(payload)
        self.sent += 1

    def summary(self, end_t: float) -> dict[str, Any]:
        """The leader's summary (the ``SUMMARY`` line's fields)."""
        return {"ticks": self.leader.ticks, "events": self.leader.events,
                "state_msgs": self.sent, "missed_ticks": self.missed_ticks}


def main(conf: zenoh.Config, scenario: Scenario, *, ns: str = "default",
         epoch: float | None = None, speed: float | None = None,
         duration: float | None = None, stop: threading.Event | None = None) -> dict[str, Any]:
    """Run the leader until ``duration`` (simulated s) or ``stop``; return its summary."""
    end_t = scenario.duration_s if duration is None else duration
    return LeaderProcess(scenario, ns=ns).run(conf, end_t, epoch=epoch, speed=speed, stop=stop)


def run(args: argparse.Namespace) -> int:
    """``swarm leader SCENARIO``."""
    scenario = load_scenario(args.scenario)
    stop = threading.Event()
    with handle_stop_signals(stop):
        summary = main(session_config(args), scenario, ns=args.ns, epoch=args.epoch,
                       speed=args.speed, duration=args.duration, stop=stop)
    print(summary_line("leader", scenario.leader.id, summary), flush=True)
    return 0
