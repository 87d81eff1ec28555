"""One robot's process: ``swarm agent SCENARIO --id N``.

The robot runs the same :class:`~swarm.control.controller.RobotController` as the in-process
engine. Around it, this shell does the I/O of a real robot:

* localization: the overhead camera's fixes for this robot, each corrected for its
  latency with the robot's own commanded velocity, fused with the command in a
  :class:`~swarm.control.estimator.PositionKalman` (predict every tick, update at every fix);
* perception: the robots the camera reports within the sensing radius (the paper
  emulates onboard perception from the global view, section II-B);
* neighbours: the last state its parent broadcast (and its children's, which law (14)
  needs in avoidance mode); a late joiner asks the publishers' queryables for them;
* output: its state **only at an event** (every tick in avoidance mode), an actuation
  command **only when its control changes**, telemetry at a low rate, and a liveliness
  token while it lives.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from collections import deque
from typing import Any

import numpy as np
import zenoh

from swarm.config.scenario import Scenario, load_scenario
from swarm.control.controller import NeighbourState
from swarm.control.estimator import PositionKalman
from swarm.control.linkage import wrap
from swarm.net import keys
from swarm.net.clock import TickSchedule
from swarm.net.faults import LossInjector
from swarm.net.messages import CameraFix, Command, RobotState, Telemetry
from swarm.net.node import (
    Inbox,
    LatestState,
    Liveness,
    SeqCounter,
    resolve_clock,
    session_config,
    summary_line,
)
from swarm.net.transport import open_session
from swarm.ops.router import handle_stop_signals

__all__ = ["LatencyStats", "main", "neighbour_state", "run"]

TELEMETRY_HZ = 5.0  # Hz of simulated time
REJOIN_M = 0.1      # m: a (re)started robot has joined once its link error is below this


class LatencyStats:
    """A bounded sample of latencies (s) with p50 / p99 / max in milliseconds."""

    def __init__(self, maxlen: int = 20000) -> None:
        self.samples: deque[float] = deque(maxlen=maxlen)

    def add(self, seconds: float) -> None:
        self.samples.append(seconds)

    def summary(self) -> dict[str, float]:
        if not self.samples:
            return {"n": 0}
        a = np.sort(np.fromiter(self.samples, float)) * 1e3
        return {"n": len(a), "p50_ms": float(np.percentile(a, 50)),
                "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a[-1])}


def neighbour_state(msg: RobotState) -> NeighbourState:
    """The controller's view of a decoded ``RobotState``."""
    return NeighbourState(msg.id, msg.t, np.array(msg.p), np.array(msg.u), msg.A, msg.B,
                          msg.mode)


def fetch_latest(session: zenoh.Session, key: str, inbox: Inbox, timeout: float = 1.0) -> None:
    """Ask a publisher's queryable for its latest state (a late joiner's catch-up)."""
    handler = inbox.handler("state")
    for reply in session.get(key, timeout=timeout):
        if reply.ok is not None:
            handler(reply.ok)


def main(conf: zenoh.Config, scenario: Scenario, robot_id: int, *, ns: str = "default",
         trigger: str = "event", epoch: float | None = None, speed: float | None = None,
         duration: float | None = None, stop: threading.Event | None = None,
         keepalive_s: float = 0.0, loss: LossInjector | None = None) -> dict[str, Any]:
    """Run robot ``robot_id`` until ``duration`` (simulated s) or ``stop``; return its summary.

    Parameters
    ----------
    keepalive_s : float
        If > 0, re-publish the last broadcast state whenever the robot has been silent
        for this long (simulated s), so a child that lost an event recovers it. Off by
        default: on a reliable link the robot publishes only at its events. The
        keep-alives are state messages on the wire and count in its budget.
    loss : LossInjector, optional
        Receive-side fault injection on the incoming samples.
    """
    stop = stop or threading.Event()
    ctrl = scenario.controller(robot_id, trigger)
    spec = scenario.robot(robot_id)
    radius = {r.id: r.radius for r in scenario.robots}
    dt = scenario.tick
    end_t = scenario.duration_s if duration is None else duration
    inbox = Inbox(loss=loss, arena=scenario.tank)
    # One contiguous sequence per key, so a receiver can tell a lost sample from a gap.
    state_seq, cmd_seq, tel_seq = SeqCounter(), SeqCounter(), SeqCounter()
    counts = {"state_msgs": 0, "cmd_msgs": 0, "telemetry_msgs": 0, "fixes": 0,
              "keepalive_msgs": 0, "waiting_ticks": 0}
    last_event: list[tuple] = []      # the fields of the last state broadcast at an event
    served = LatestState(keys.state_key(ns, robot_id))   # for late joiners' queries
    triggering: set[str] = set()
    robot_names = {f"robot{i}" for i in scenario.robot_ids}

    # Latencies, measured against the shared clock: a parent's state from its publish
    # tick to our reception, and a camera frame (truth instant) to our command.
    state_latency = LatencyStats()
    frame_latency = LatencyStats()
    clock_ref: list = []

    last_parent_t: list[float] = []

    def on_parent_state(msg: Any) -> None:
        if clock_ref and (not last_parent_t or msg.t != last_parent_t[0]):  # not a keep-alive
            state_latency.add(time.time() - clock_ref[0].wall_of(msg.t))
        last_parent_t[:] = [msg.t]

    # Ancestors up to (not including) the leader, parent first: whom to follow if the
    # parent's process is gone (its liveliness token disappears).
    leader_id = scenario.leader.id
    ancestors: list[int] = []
    node: int | None = ctrl.nominal_parent_id
    while node is not None and node != leader_id:
        ancestors.append(node)
        node = scenario.graph.parent(node)
    liveness = Liveness()
    lost = liveness.lost                 # ancestor id -> wall time its token went away
    reattachments: list[dict[str, Any]] = []

    with open_session(conf) as session:
        state_subs = {ctrl.parent_id: session.declare_subscriber(
            keys.state_key(ns, ctrl.parent_id),
            inbox.handler("state", on_message=on_parent_state))}
        subs = [session.liveliness().declare_subscriber(
            keys.alive_key(ns, "robot", a), liveness.callback, history=True)
            for a in ancestors]
        # The leader's token too: when it goes together with the parent's, it is our own
        # link to the router that is down (every remote token vanishes), not the parent.
        subs.append(session.liveliness().declare_subscriber(
            keys.alive_key(ns, "leader", leader_id), liveness.callback, history=True))
        subs += [session.declare_subscriber(keys.state_key(ns, c), inbox.handler("state"))
                 for c in ctrl.children]

        def follow(target: int) -> None:
            """Follow ``target`` (the parent, or the nearest live ancestor)."""
            if target == ctrl.nominal_parent_id:
                ctrl.restore()
                return
            if target not in state_subs:
                state_subs[target] = session.declare_subscriber(
                    keys.state_key(ns, target), inbox.handler("state"))
                fetch_latest(session, keys.state_key(ns, target), inbox)
            k = ancestors.index(target) if target in ancestors else len(ancestors)
            ctrl.reattach(target, [scenario.link_of(a) for a in reversed(ancestors[:k])])
        subs.append(session.declare_subscriber(keys.camera_key(ns, robot_id),
                                               inbox.handler("camera", queue=16)))
        pub_state = session.declare_publisher(keys.state_key(ns, robot_id))
        pub_cmd = session.declare_publisher(keys.cmd_key(ns, robot_id))
        pub_tel = session.declare_publisher(keys.telemetry_key(ns, robot_id))

        queryable = session.declare_queryable(keys.state_key(ns, robot_id), served.answer)
        token = session.liveliness().declare_token(keys.alive_key(ns, "robot", robot_id))
        clock = resolve_clock(session, ns, epoch, speed, stop=stop)
        clock_ref.append(clock)
        inbox.now = clock.now           # from now on, messages from the future are dropped
        for source in (ctrl.parent_id, *ctrl.children):
            fetch_latest(session, keys.state_key(ns, source), inbox)

        kf: PositionKalman | None = None
        u_prev = np.zeros(3)
        loc = scenario.localization
        first_tick = max(0, math.ceil(clock.now() / dt))
        sched = TickSchedule(clock, dt, start_tick=first_tick)
        sched.missed = first_tick       # a late start misses the ticks before it
        next_tel = 0.0
        last_event_t = last_sent_t = -1.0
        rejoined_t: float | None = None
        while True:
            t = sched.next(stop)
            if t is None or t >= end_t:
                break
            # -- localization: predict with the held command, update with the fixes
            fixes = inbox.drain("camera", robot_id)
            if kf is not None:
                kf.predict(u_prev, dt)
            near: tuple = ()
            frame_t = None
            for fix in fixes:
                assert isinstance(fix, CameraFix)
                counts["fixes"] += 1
                # latency compensation: move the fix forward with our own command
                z = np.array(fix.p) + u_prev * max(0.0, t - fix.t)
                if kf is None:
                    kf = PositionKalman(z, float(max(fix.std) ** 2 + 1e-6), loc.q)
                else:
                    kf.update(z, np.maximum(np.array(fix.std), 1e-4))
                near = fix.near
                frame_t = fix.t
            if not near:
                latest = inbox.get("camera", robot_id)
                near = latest.near if isinstance(latest, CameraFix) else ()
            p_hat = kf.x if kf is not None else None
            # -- a lost parent: follow the nearest live ancestor through the composed link
            target = next((a for a in ancestors if a not in lost), leader_id)
            if leader_id in lost:
                target = ctrl.parent_id     # cut off from the router: keep what we have
            if target == ctrl.nominal_parent_id and ctrl.parent_id != target and (
                    inbox.get("state", target) is None):
                target = ctrl.parent_id     # back, but no fresh state from it yet
            if target != ctrl.parent_id:
                gone = ctrl.nominal_parent_id
                if gone in lost:
                    inbox.forget("state", gone)   # its next state is the restarted one
                follow(target)
                reattachments.append({"t": t, "follow": target, "wall": time.time(),
                                      "parent_lost_wall": lost.get(gone)})
            parent_msg = inbox.get("state", ctrl.parent_id)
            parent = neighbour_state(parent_msg) if isinstance(parent_msg, RobotState) else None
            children = {}
            for c in ctrl.children:
                m = inbox.get("state", c)
                if isinstance(m, RobotState):
                    children[c] = neighbour_state(m)
            neighbours = [(f"robot{i}", np.array((x, y, z)), radius.get(i, spec.radius))
                          for i, x, y, z in near if i != robot_id]
            if p_hat is None or parent is None:
                counts["waiting_ticks"] += 1      # not localized, or no parent state yet
            if p_hat is None:
                d = ctrl.step(t, np.array(spec.initial), None, children, neighbours)
            else:
                d = ctrl.step(t, p_hat, parent, children, neighbours)
            if rejoined_t is None and not d.waiting and p_hat is not None and (
                    float(np.linalg.norm(d.delta_e)) < REJOIN_M):
                rejoined_t = t
            if d.avoidance and d.repulsion is not None:
                triggering.update(s for s in d.repulsion.sources if s not in robot_names)
            # -- output: state at events / in avoidance, command when it changes
            if d.publish and p_hat is not None:
                fields = (t, tuple(p_hat), tuple(d.u), d.A, d.B, int(d.avoidance),
                          ctrl.counters.events)
                payload = RobotState(robot_id, state_seq(), *fields).encode()
                pub_state.put(payload)
                served.set(payload)
                last_event[:] = [fields]
                counts["state_msgs"] += 1
                last_event_t = last_sent_t = t
            elif keepalive_s > 0 and last_event and t - last_sent_t >= keepalive_s:
                # keep-alive: the same state again (same t, p, u), a new sequence number
                pub_state.put(RobotState(robot_id, state_seq(), *last_event[0]).encode())
                counts["state_msgs"] += 1
                counts["keepalive_msgs"] += 1
                last_sent_t = t
            if d.command_changed:
                pub_cmd.put(Command(robot_id, cmd_seq(), t, tuple(d.u)).encode())
                counts["cmd_msgs"] += 1
                if frame_t is not None:
                    frame_latency.add(time.time() - clock.wall_of(frame_t))
            u_prev = np.array(d.u)
            if t >= next_tel and p_hat is not None and parent is not None:
                next_tel = t + 1.0 / TELEMETRY_HZ
                c = ctrl.counters
                link = ctrl.link_display(p_hat, parent, t)
                pub_tel.put(Telemetry(
                    robot_id, tel_seq(), t, int(d.avoidance), c.ticks, c.events, c.avoidance_ticks,
                    ctrl.updates, counts["state_msgs"], counts["cmd_msgs"],
                    float(np.linalg.norm(d.delta_e)), link,
                    (ctrl.adapt.alpha_d, ctrl.adapt.beta_d, ctrl.link.d), tuple(p_hat),
                    tuple(d.p_des), kf.uncertainty if kf is not None else 0.0,
                    inbox.drops.as_dict(), sched.missed, last_event_t).encode())
                counts["telemetry_msgs"] += 1
        token.undeclare()
        queryable.undeclare()
        for s in [*subs, *state_subs.values()]:
            s.undeclare()
    c = ctrl.counters
    scheduled = int(round(end_t * scenario.tick_hz))
    return {
        "ticks": c.ticks, "scheduled_ticks": scheduled, "missed_ticks": sched.missed,
        "events": c.events, "avoidance_ticks": c.avoidance_ticks, "updates": ctrl.updates,
        **counts, "dropped": inbox.drops.as_dict(), "seq_resyncs": inbox.resync_counts(),
        "injected_loss": loss.dropped if loss is not None else 0,
        "obstacles_triggering_avoidance": sorted(triggering),
        "link_deflection_rad": [wrap(a) for a in ctrl.adapt.deflection],
        "reattachments": reattachments,
        "started_t": first_tick * dt,
        "rejoined_t": rejoined_t,
        "latency": {"parent_state": state_latency.summary(),
                    "camera_frame_to_command": frame_latency.summary()},
    }


def run(args: argparse.Namespace) -> int:
    """``swarm agent SCENARIO --id N``."""
    scenario = load_scenario(args.scenario)
    scenario.robot(args.id)  # a clear error for an unknown id, before any I/O
    stop = threading.Event()
    with handle_stop_signals(stop):
        loss = (LossInjector(args.drop_state, {"state"}, seed=args.seed * 1000 + args.id)
                if args.drop_state > 0 else None)
        summary = main(session_config(args), scenario, args.id, ns=args.ns,
                       trigger=args.trigger, epoch=args.epoch, speed=args.speed,
                       duration=args.duration, stop=stop, keepalive_s=args.keepalive,
                       loss=loss)
    print(summary_line("robot", args.id, summary), flush=True)
    return 0
