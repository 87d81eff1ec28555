"""The pool-physics process: ``swarm physics SCENARIO``.

It steps the same :class:`~simulator.physics.PoolPhysics` as the in-process engine at a
fixed rate of simulated time, holding each robot's last actuation command (zero-order
hold, as the robot's motor controller would), and publishes the ground truth the camera
renders. It is also the clock master (it answers ``swarm/<ns>/sim/clock``) and the
referee: it counts contacts and measures each robot's true formation error
``‖(p_i − p_parent) − e_l^d‖`` with the desired angles the robots broadcast.

Watchdog: a robot whose process died or hangs is brought to a stop after
``watchdog_s`` of simulated time, as a real robot's motor controller would. Commands
are legitimately sparse under event-triggered control (seconds apart in cruise mode),
so their age says nothing; the robot's liveliness token does: it disappears at once
when the process dies and after the Zenoh lease (``transport/link/tx/lease``) when it
hangs.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from typing import Any

import numpy as np
import zenoh

from simulator.physics import build_physics
from swarm.config.scenario import Scenario, load_scenario
from swarm.control.linkage import cumulative_angles, desired_edge
from swarm.net import keys
from swarm.net.clock import SimClock, TickSchedule
from swarm.net.messages import POS_MAX, ClockInfo, Command, RobotState, Truth
from swarm.net.node import Inbox, Liveness, SeqCounter, session_config, summary_line
from swarm.net.transport import open_session
from swarm.ops.router import handle_stop_signals

__all__ = ["FormationReferee", "main", "run"]

WATCHDOG_S = 0.2  # s of simulated time after a robot's liveliness loss before it is stopped


class FormationReferee:
    """True formation error of every robot from ground truth and broadcast angles.

    The error of robot i is ``‖(p_i − p_parent) − e^d(A_i, B_i, d_i)‖`` (SPEC §3), with
    the leader's position extrapolated from its broadcast (exact between its events)
    and ``A_i, B_i`` the desired angles robot i last broadcast (nominal until then).
    """

    def __init__(self, scenario: Scenario) -> None:
        self.sc = scenario
        self.nominal = cumulative_angles(scenario.graph, scenario.links)
        self.samples: list[tuple[float, np.ndarray]] = []

    def errors(self, truth: dict[int, np.ndarray], states: dict[int, RobotState]) -> np.ndarray:
        """Errors of the robots (scenario order), m; NaN while the leader is unknown."""
        sc = self.sc
        out = np.full(len(sc.robots), math.nan)
        for k, r in enumerate(sc.robots):
            parent = sc.graph.parent(r.id)
            if parent is None:
                continue
            pp = truth.get(parent)
            if pp is None:
                continue
            st = states.get(r.id)
            A, B = (st.A, st.B) if st is not None else self.nominal[r.id]
            ed = desired_edge(A, B, sc.link_of(r.id).d)
            out[k] = float(np.linalg.norm(truth[r.id] - pp - ed))
        return out

    def record(self, t: float, errors: np.ndarray) -> None:
        """Keep one sample of the errors at time t."""
        self.samples.append((t, errors))

    def summary(self, duration: float) -> dict[str, dict[str, float]]:
        """Per robot: final error and RMS error over the last 10 % of the run, m."""
        out: dict[str, dict[str, float]] = {}
        if not self.samples:
            return out
        ts = np.array([s[0] for s in self.samples])
        errs = np.array([s[1] for s in self.samples])
        tail = ts >= 0.9 * duration
        if not tail.any():
            tail[-1] = True
        for k, r in enumerate(self.sc.robots):
            col = errs[:, k]
            good = ~np.isnan(col)
            last = col[good][-1] if good.any() else math.nan
            tcol = col[tail & good]
            rms = float(np.sqrt(np.mean(tcol ** 2))) if len(tcol) else math.nan
            out[str(r.id)] = {"final_error_m": float(last), "rms_error_last10pct_m": rms}
        return out


def main(conf: zenoh.Config, scenario: Scenario, *, ns: str = "default",
         epoch: float | None = None, speed: float | None = None, seed: int = 0,
         duration: float | None = None, watchdog_s: float = WATCHDOG_S,
         stop: threading.Event | None = None) -> dict[str, Any]:
    """Run the pool until ``duration`` (simulated s) or ``stop``; return its summary."""
    stop = stop or threading.Event()
    clock = SimClock(epoch if epoch is not None else time.time() + 1.0,
                     speed if speed is not None else 1.0)
    physics = build_physics(scenario, seed)
    state = physics.initial_state(np.array([r.initial for r in scenario.robots]))
    ids = list(scenario.robot_ids)
    lid = scenario.leader.id
    row = {rid: k for k, rid in enumerate(ids)}
    end_t = scenario.duration_s if duration is None else duration
    dt = 1.0 / scenario.physics.rate_hz
    inbox = Inbox(now=clock.now, arena=scenario.tank)   # drops the future, the impossible
    referee = FormationReferee(scenario)
    seq = SeqCounter()
    clock_payload = ClockInfo(clock.epoch, clock.speed).encode()
    liveness = Liveness()
    lost = liveness.lost                # robot id -> wall time its token disappeared
    stopped: set[int] = set()
    watchdog_stops = 0
    truth_msgs = 0
    contact_log: list[dict[str, Any]] = []    # the first contacts, for diagnosis
    with open_session(conf) as session:
        subs = [
            session.declare_subscriber(keys.cmd_key(ns, keys.ANY), inbox.handler("cmd")),
            session.declare_subscriber(keys.state_key(ns, keys.ANY), inbox.handler("state")),
        ]

        def answer_clock(query: zenoh.Query) -> None:
            query.reply(keys.clock_key(ns), clock_payload)

        subs.append(session.liveliness().declare_subscriber(
            keys.alive_key(ns, "robot", keys.ANY), liveness.callback, history=True))
        queryable = session.declare_queryable(keys.clock_key(ns), answer_clock)
        pub = session.declare_publisher(keys.truth_key(ns))
        token = session.liveliness().declare_token(keys.alive_key(ns, "physics", 0))
        sched = TickSchedule(clock, dt, start_tick=max(0, math.ceil(clock.now() / dt)))
        u = np.zeros((len(ids), 3))
        while True:
            t = sched.next(stop)
            if t is None or t >= end_t:
                break
            now = time.time()
            for rid in ids:
                k = row[rid]
                since = lost.get(rid)
                if since is not None and (now - since) * clock.speed >= watchdog_s:
                    if rid not in stopped:
                        stopped.add(rid)
                        watchdog_stops += 1
                    u[k] = 0.0          # watchdog: the robot's process is gone
                    continue
                stopped.discard(rid)
                cmd = inbox.get("cmd", rid)
                if isinstance(cmd, Command):
                    u[k] = cmd.u        # zero-order hold of the last command
            report = physics.step(state, u, dt)
            for a, b in report.new_contacts:
                if len(contact_log) < 50:
                    contact_log.append({"t": t + dt, "a": a, "b": b})
            pub.put(Truth(seq(), t + dt, ids, [tuple(p) for p in state.p],
                          [tuple(v) for v in state.v], physics.contacts,
                          float(min(physics.min_clearance, POS_MAX))).encode())
            truth_msgs += 1
            truth = {rid: state.p[row[rid]] for rid in ids}
            states: dict[int, RobotState] = {}
            for rid in [lid, *ids]:
                m = inbox.get("state", rid)
                if isinstance(m, RobotState):
                    states[rid] = m
            if lid in states:
                st = states[lid]
                truth[lid] = np.array(st.p) + np.array(st.u) * (t + dt - st.t)
            referee.record(t + dt, referee.errors(truth, states))
        token.undeclare()
        queryable.undeclare()
        for s in subs:
            s.undeclare()
    return {
        "collisions": physics.contacts,
        "contacts": contact_log,
        "min_clearance_m": float(physics.min_clearance),
        "truth_msgs": truth_msgs,
        "missed_ticks": sched.missed,
        "watchdog_stops": watchdog_stops,
        "dropped": inbox.drops.as_dict(), "seq_resyncs": inbox.resync_counts(),
        "robots": referee.summary(end_t),
        "epoch": clock.epoch,
        "speed": clock.speed,
    }


def run(args: argparse.Namespace) -> int:
    """``swarm physics SCENARIO``."""
    scenario = load_scenario(args.scenario)
    stop = threading.Event()
    with handle_stop_signals(stop):
        summary = main(session_config(args), scenario, ns=args.ns, epoch=args.epoch,
                       speed=args.speed, seed=args.seed, duration=args.duration,
                       watchdog_s=args.watchdog, stop=stop)
    print(summary_line("physics", None, summary), flush=True)
    return 0
