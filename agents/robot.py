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
  command **only when its control changes**, telemetry on a mode change, on an infeasible
  safety solve or every 5 s (swarm/net/telemetry.py), and a liveliness token while it lives.
"""

from __future__ import annotations

import argparse
import contextlib
import threading
import time
from collections import deque
from contextlib import ExitStack
from dataclasses import asdict, dataclass, replace
from typing import Any, NamedTuple

import numpy as np
import zenoh

from agents.drivers.link import (
    DEFAULT_TIMEOUT_S,
    FramedDriver,
    PhysicsDriver,
    make_driver,
    parse_spec,
)
from swarm.config.scenario import DriverSpec, Scenario, load_scenario
from swarm.control.controller import Decision, NeighbourState
from swarm.control.estimator import PositionKalman
from swarm.control.follow import ancestors_of, choose_target, skipped
from swarm.control.linkage import wrap
from swarm.net import keys
from swarm.net.clock import SimClock, TickSchedule
from swarm.net.faults import LossInjector
from swarm.net.keepalive import KeepAlive
from swarm.net.link import RouterLink
from swarm.net.messages import CameraFix, Command, RobotState, Telemetry
from swarm.net.node import (
    Inbox,
    LatestState,
    Liveness,
    ProcessShell,
    SeqCounter,
    session_config,
    summary_line,
)
from swarm.net.telemetry import TelemetryGate
from swarm.ops.router import handle_stop_signals

__all__ = ["Following", "LatencyStats", "Localization", "Localizer", "RobotCounts",
           "RobotLink", "RobotOutputs", "RobotProcess", "RobotStats", "main",
           "neighbour_state", "run"]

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


@dataclass
class RobotCounts:
    """What a robot sent and saw, for its summary."""

    state_msgs: int = 0       # states published (events, avoidance ticks, keep-alives)
    cmd_msgs: int = 0         # actuation commands published
    telemetry_msgs: int = 0
    fixes: int = 0            # camera fixes fused
    keepalive_msgs: int = 0   # of state_msgs, the keep-alives
    waiting_ticks: int = 0    # ticks not localized, or without a parent state
    rejoin_msgs: int = 0      # of state_msgs, re-announced after a cut (swarm/net/link.py)


class Localization(NamedTuple):
    """One tick's localization: the estimate and what the camera saw around the robot."""

    p_hat: np.ndarray | None          # Kalman estimate (None until the first fix)
    near: tuple                       # (id, x, y, z) of the robots within sensing radius
    frame_t: float | None             # truth instant of this tick's last fix, if any


def neighbour_state(msg: RobotState) -> NeighbourState:
    """The controller's view of a decoded ``RobotState``."""
    return NeighbourState(msg.id, msg.t, np.array(msg.p), np.array(msg.u), msg.A, msg.B,
                          msg.mode, msg.plan or ())


def fetch_latest(session: zenoh.Session, key: str, inbox: Inbox, timeout: float = 1.0) -> None:
    """Ask a publisher's queryable for its latest state (a late joiner's catch-up)."""
    handler = inbox.handler("state")
    for reply in session.get(key, timeout=timeout):
        if reply.ok is not None:
            handler(reply.ok)


class RobotLink:
    """The robot's link to its router (swarm/net/link.py) and what it owes after a cut.

    Tracks the cut / rejoined events of :class:`~swarm.net.link.RouterLink`, and two
    liveliness tokens that tell of a repair the session alone does not see: physics'
    token coming back (physics was cut from the router: it missed our commands and holds
    a stale one, so the command is re-announced) and the leader's token coming back
    (our session was replaced: a cut about as long as the lease, noticed and repaired
    between two ticks, is a rejoin too).

    Attributes
    ----------
    router : RouterLink
    announce : bool
        Back from a cut: re-send the last event's state and the next command.
    announce_cmd : bool
        Physics is back: re-send the next command.
    refetch_t : float
        After a rejoin, when to ask again for a neighbour state still missing (0 before
        any rejoin).
    """

    def __init__(self) -> None:
        self.router = RouterLink()
        self.announce = self.announce_cmd = False
        self.refetch_t = 0.0
        self._physics_back: list[int] = []     # one entry per PUT of physics' token
        self._physics_seen = 0
        self._leader_back: list[int] = []      # one entry per PUT of the leader's token
        self._leader_seen = 0

    def declare(self, live: Any, ns: str, leader_id: int, stack: ExitStack) -> None:
        """Watch the leader's and physics' tokens coming (back)."""
        stack.enter_context(live.declare_subscriber(
            keys.alive_key(ns, "leader", leader_id),
            lambda s: self._leader_back.append(1) if s.kind == zenoh.SampleKind.PUT else None,
            history=True))
        stack.enter_context(live.declare_subscriber(
            keys.alive_key(ns, "physics", keys.ANY),
            lambda s: self._physics_back.append(1) if s.kind == zenoh.SampleKind.PUT else None,
            history=True))

    @property
    def connected(self) -> bool:
        return self.router.connected

    def update(self, session: zenoh.Session, t: float, *, isolated: bool) -> str | None:
        """This tick's event: ``"cut"``, ``"rejoined"`` (then :attr:`announce` is set) or
        None; physics back sets :attr:`announce_cmd`."""
        event = self.router.check(session, t, isolated=isolated)
        if len(self._physics_back) > max(1, self._physics_seen):
            self.announce_cmd = True                   # physics is back from a cut
        self._physics_seen = len(self._physics_back)
        if len(self._leader_back) > max(1, self._leader_seen) and event is None and (
                self.router.connected):
            event = "rejoined"                         # a silent reconnect, or the leader back
        self._leader_seen = len(self._leader_back)
        if event == "rejoined":
            self.announce = True
        return event

    def refetch_due(self, t: float) -> bool:
        """After a rejoin only: time to ask again for a missing neighbour state."""
        return 0.0 < self.refetch_t <= t

    def command_owed(self) -> bool:
        """A command must go out this tick whatever it is (a re-announcement)."""
        return self.announce or self.announce_cmd

    def command_sent(self) -> None:
        self.announce = self.announce_cmd = False


class Localizer:
    """The robot's position estimate (docs/MATH.md, Appendix A): predict every
    tick with the held command (plus the current observer's estimate, docs/SAFETY.md
    §2), update at each camera fix moved forward by its latency with that command.

    Attributes
    ----------
    kf : PositionKalman or None
        None until the first fix.
    u_held : numpy.ndarray
        The command in force (zero while held for the link).
    localized_t : float or None
        Tick of the first fix.
    """

    def __init__(self, robot_id: int, dt: float, q: float) -> None:
        self.robot_id, self.dt, self.q = robot_id, dt, q
        self.kf: PositionKalman | None = None
        self.u_held = np.zeros(3)
        self.localized_t: float | None = None

    def step(self, t: float, inbox: Inbox, current: tuple[float, float, float] | None,
             counts: RobotCounts) -> Localization:
        """Predict with the held command, update with the camera's fixes (latency-corrected)."""
        if self.kf is not None:     # ṗ = u + ĉ: the current estimate (docs/SAFETY.md §2)
            self.kf.predict(self.u_held + current if current is not None else self.u_held,
                            self.dt)
        near: tuple = ()
        frame_t = None
        for fix in inbox.drain("camera", self.robot_id):
            assert isinstance(fix, CameraFix)
            counts.fixes += 1
            # latency compensation: move the fix forward with our own command
            z = np.array(fix.p) + self.u_held * max(0.0, t - fix.t)
            if self.kf is None:
                self.kf = PositionKalman(z, float(max(fix.std) ** 2 + 1e-6), self.q)
            else:
                self.kf.update(z, np.maximum(np.array(fix.std), 1e-4))
            near = fix.near
            frame_t = fix.t
            if self.localized_t is None:
                self.localized_t = t
        if not near:
            latest = inbox.get("camera", self.robot_id)
            near = latest.near if isinstance(latest, CameraFix) else ()
        return Localization(self.kf.x if self.kf is not None else None, near, frame_t)

    @property
    def uncertainty(self) -> float:
        """The estimate's standard deviation, m (0 before the first fix)."""
        return self.kf.uncertainty if self.kf is not None else 0.0


class RobotOutputs:
    """What the robot puts on the wire: its state and telemetry publishers, the driver
    its commands go through (agents/drivers/link.py), one contiguous sequence per key
    (so a receiver can tell a lost sample from a gap), the latest state served to late
    joiners' queries, and the keep-alive of the last event's state.
    """

    def __init__(self, ns: str, robot_id: int, keepalive_s: float, driver: str,
                 driver_timeout_s: float) -> None:
        self.driver_spec, self.driver_timeout_s = driver, driver_timeout_s
        self.state: zenoh.Publisher | None = None
        self.telemetry: zenoh.Publisher | None = None
        self.driver: PhysicsDriver | FramedDriver | None = None
        self.state_seq, self.cmd_seq, self.tel_seq = SeqCounter(), SeqCounter(), SeqCounter()
        self.served = LatestState(keys.state_key(ns, robot_id))
        self.keep = KeepAlive(keepalive_s)   # the last event's state, and when to repeat it
        self.last_event_t = -1.0

    def declare(self, session: zenoh.Session, ns: str, robot_id: int,
                enter: Any) -> None:
        """The state, command (through the driver) and telemetry publishers."""
        self.state = enter(session.declare_publisher(keys.state_key(ns, robot_id)))
        pub_cmd = enter(session.declare_publisher(keys.cmd_key(ns, robot_id)))
        self.driver = enter(make_driver(self.driver_spec, pub_cmd, self.driver_timeout_s))
        self.telemetry = enter(session.declare_publisher(keys.telemetry_key(ns, robot_id)))


class Following:
    """Whom the robot follows when its parent's process is gone: its ancestors up to
    (not including) the leader, parent first, their and the leader's liveliness, the
    subscriptions to ancestors followed later, and the re-attachments made."""

    def __init__(self, scenario: Scenario, robot_id: int) -> None:
        self.leader_id = scenario.leader.id
        self.ancestors = ancestors_of(scenario.graph, robot_id)
        self.liveness = Liveness()
        self.subs: ExitStack | None = None     # set by declare(): undeclared after the token
        self.state_subs: set[int] = set()      # the robots whose states we subscribe to
        self.reattachments: list[dict[str, Any]] = []

    def isolated(self) -> bool:
        """The leader's and every ancestor's tokens gone at once: our router lost the
        rest of the swarm (a router-to-router link is down), not our parent."""
        lost = self.liveness.lost
        return self.leader_id in lost and all(a in lost for a in self.ancestors)


class RobotStats:
    """What the robot measures of itself for its ``SUMMARY``: message counts, the
    latencies against the shared clock (a parent's state from its publish tick to our
    reception; a camera frame's truth instant to our command), the obstacles that put
    it in avoidance mode, and when it joined the formation (``rejoined_t``)."""

    def __init__(self) -> None:
        self.counts = RobotCounts()
        self.state_latency = LatencyStats()
        self.frame_latency = LatencyStats()
        self.last_parent_t: float | None = None
        self.triggering: set[str] = set()
        self.rejoined_t: float | None = None

    def parent_state(self, msg_t: float, clock: SimClock | None) -> None:
        """A parent's state received (a keep-alive repeats its ``t``: not a latency)."""
        if clock is not None and msg_t != self.last_parent_t:
            self.state_latency.add(time.time() - clock.wall_of(msg_t))
        self.last_parent_t = msg_t

    def latency(self) -> dict[str, Any]:
        return {"parent_state": self.state_latency.summary(),
                "camera_frame_to_command": self.frame_latency.summary()}


class RobotProcess(ProcessShell):
    """One robot's process: the controller with its inputs and outputs on Zenoh.

    Build it, then :meth:`run`; one method per concern: :meth:`declare` (every Zenoh
    declaration, in the caller's ``ExitStack``), :meth:`localize` (a :class:`Localizer`),
    :meth:`hold_for_link` (the router link's state is a :class:`RobotLink`),
    :meth:`choose_parent` (whom to follow: a :class:`Following`), :meth:`neighbours`,
    :meth:`tick`, :meth:`publish_state`, :meth:`publish_command` (sent through the
    robot's driver, agents/drivers/link.py), :meth:`publish_telemetry` (the wire side is
    a :class:`RobotOutputs`) and :meth:`summary` (its counts: a :class:`RobotStats`).
    See :func:`main` for the parameters.
    """

    def __init__(self, scenario: Scenario, robot_id: int, *, ns: str = "default",
                 trigger: str = "event", keepalive_s: float = 0.0,
                 loss: LossInjector | None = None, driver: str = "physics",
                 driver_timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        self.scenario = scenario
        self.robot_id = robot_id
        self.ns = ns
        self.loss = loss
        self.ctrl = scenario.controller(robot_id, trigger)
        self.spec = scenario.robot(robot_id)
        self.radius = {r.id: r.radius for r in scenario.robots}
        self.robot_names = {f"robot{i}" for i in scenario.robot_ids}
        self.dt = scenario.tick
        self.inbox = Inbox(loss=loss, arena=scenario.tank)   # drops what the tank cannot hold
        self.loc = Localizer(robot_id, self.dt, scenario.localization.q)
        self.out = RobotOutputs(ns, robot_id, keepalive_s, driver, driver_timeout_s)
        self.follow = Following(scenario, robot_id)
        self.stats = RobotStats()
        self.tel_gate = TelemetryGate()      # on a mode change, else a 5 s heartbeat
        # The router link: hold while cut, re-fetch and re-announce once back.
        self.link = RobotLink()
        # Set by declare() / run():
        self.session: zenoh.Session | None = None
        self.clock: SimClock | None = None
        self.sched: TickSchedule | None = None
        self.first_tick = 0

    # -- Zenoh --------------------------------------------------------------------------
    def _on_parent_state(self, msg: Any) -> None:
        self.stats.parent_state(msg.t, self.clock)

    def declare(self, session: zenoh.Session, stack: ExitStack) -> None:
        """Declare every subscriber, publisher, queryable and token into ``stack``."""
        ns, rid, inbox, ctrl, follow = self.ns, self.robot_id, self.inbox, self.ctrl, self.follow
        live = session.liveliness()
        self.session = session
        enter = stack.enter_context
        enter(session.declare_subscriber(
            keys.state_key(ns, ctrl.parent_id),
            inbox.handler("state", on_message=self._on_parent_state)))
        follow.state_subs.add(ctrl.parent_id)
        for a in follow.ancestors:
            enter(live.declare_subscriber(keys.alive_key(ns, "robot", a),
                                          follow.liveness.callback, history=True))
        # The leader's token too: when it goes together with the parent's, it is our own
        # link to the router that is down (every remote token vanishes), not the parent.
        enter(live.declare_subscriber(keys.alive_key(ns, "leader", follow.leader_id),
                                      follow.liveness.callback, history=True))
        for c in ctrl.children:
            enter(session.declare_subscriber(keys.state_key(ns, c), inbox.handler("state")))
        # The leader's and physics' tokens coming back: a repaired cut (RobotLink).
        self.link.declare(live, ns, follow.leader_id, stack)
        enter(session.declare_subscriber(keys.camera_key(ns, rid),
                                         inbox.handler("camera", queue=16)))
        self.out.declare(session, ns, rid, enter)
        # The subscriptions to ancestors followed later, undeclared after the token.
        follow.subs = enter(ExitStack())
        enter(session.declare_queryable(keys.state_key(ns, rid), self.out.served.answer))
        enter(live.declare_token(keys.alive_key(ns, "robot", rid)))

    # -- the concerns of one tick -------------------------------------------------------
    def localize(self, t: float) -> Localization:
        """The position estimate this tick and the robots seen near (:class:`Localizer`)."""
        obs = self.ctrl.observer
        return self.loc.step(t, self.inbox, obs.c if obs is not None else None,
                             self.stats.counts)

    def hold_for_link(self, t: float) -> bool:
        """The router link this tick (swarm/net/link.py): True = cut, hold (no control).

        A cut is no router, or a router that lost the rest of the swarm (the leader's
        and every ancestor's tokens gone at once: a router-to-router link is down). On
        rejoin: forget the neighbours' states, fetch the latest from their queryables
        (never act on a pre-cut state), re-announce state and command.
        """
        ctrl, session, link = self.ctrl, self.session, self.link
        assert session is not None
        if link.update(session, t, isolated=self.follow.isolated()) == "rejoined":
            for source in (ctrl.parent_id, *ctrl.children):
                self.inbox.forget("state", source)     # pre-cut: never acted on again
                fetch_latest(session, keys.state_key(self.ns, source), self.inbox)
            link.refetch_t = t + 0.5
        if not link.connected:
            return True
        missing = [s for s in dict.fromkeys((ctrl.parent_id, ctrl.nominal_parent_id))
                   if self.inbox.get("state", s) is None]
        # after a rejoin only (refetch_t > 0): its queryable may not be routed yet. (Not
        # at start-up: there the first fetch and the parent's next event suffice, and
        # extra replies would shift the seeded --drop-state loss pattern.)
        if missing and link.refetch_due(t):
            for source in missing:
                fetch_latest(session, keys.state_key(self.ns, source), self.inbox, 0.25)
            link.refetch_t = t + 0.5
        return False

    def choose_parent(self, t: float) -> None:
        """A lost parent: follow the nearest live ancestor through the composed link."""
        ctrl, follow, lost = self.ctrl, self.follow, self.follow.liveness.lost
        target = choose_target(
            follow.ancestors, follow.leader_id, lost, ctrl.parent_id,
            nominal_has_state=self.inbox.get("state", ctrl.nominal_parent_id) is not None)
        if target == ctrl.parent_id:
            return
        gone = ctrl.nominal_parent_id
        if gone in lost:
            self.inbox.forget("state", gone)   # its next state is the restarted one
        self._follow(target)
        follow.reattachments.append({"t": t, "follow": target, "wall": time.time(),
                                     "parent_lost_wall": lost.get(gone)})

    def _follow(self, target: int) -> None:
        """Follow ``target`` (the nominal parent, or an ancestor through the composed link)."""
        ctrl, follow = self.ctrl, self.follow
        if target == ctrl.nominal_parent_id:
            ctrl.restore()
            return
        if target not in follow.state_subs:
            assert self.session is not None and follow.subs is not None
            key = keys.state_key(self.ns, target)
            follow.subs.enter_context(
                self.session.declare_subscriber(key, self.inbox.handler("state")))
            follow.state_subs.add(target)
            fetch_latest(self.session, key, self.inbox)
        ctrl.reattach(target, [self.scenario.link_of(a)
                               for a in skipped(follow.ancestors, target)])

    def neighbours(self, near: tuple) -> tuple[NeighbourState | None,
                                               dict[int, NeighbourState],
                                               list[tuple[str, np.ndarray, float]]]:
        """The parent's and children's last states, and the robots the camera sees near."""
        inbox = self.inbox
        msg = inbox.get("state", self.ctrl.parent_id)
        parent = neighbour_state(msg) if isinstance(msg, RobotState) else None
        children = {}
        for c in self.ctrl.children:
            m = inbox.get("state", c)
            if isinstance(m, RobotState):
                children[c] = neighbour_state(m)
        near_robots = [(f"robot{i}", np.array((x, y, z)), self.radius.get(i, self.spec.radius))
                       for i, x, y, z in near if i != self.robot_id]
        return parent, children, near_robots

    def tick(self, t: float) -> None:
        """One control tick: localize, choose whom to follow, step the controller, publish."""
        loc = self.localize(t)
        if self.hold_for_link(t):
            self.loc.u_held = np.zeros(3)              # held; physics' watchdog agrees
            if self.out.driver is not None:
                self.out.driver.hold()                 # a hardware robot stops too
            return
        self.choose_parent(t)
        parent, children, near = self.neighbours(loc.near)
        p_hat, stats = loc.p_hat, self.stats
        if p_hat is None or parent is None:
            stats.counts.waiting_ticks += 1     # not localized, or no parent state yet
        if p_hat is None:       # not localized: hold still (never steer blind)
            d = self.ctrl.step(t, np.array(self.spec.initial), None, children, near)
        else:
            d = self.ctrl.step(t, p_hat, parent, children, near, self.loc.uncertainty)
        if stats.rejoined_t is None and not d.waiting and p_hat is not None and (
                float(np.linalg.norm(d.delta_e)) < REJOIN_M):
            stats.rejoined_t = t
        if d.avoidance and d.repulsion is not None:
            stats.triggering.update(s for s in d.repulsion.sources if s not in self.robot_names)
        self.publish_state(t, d, p_hat)
        self.publish_command(t, d, loc.frame_t)
        self.loc.u_held = np.array(d.u)
        if (p_hat is not None and parent is not None
                and self.tel_gate.due(t, int(d.avoidance), self.ctrl.counters.infeasible)):
            self.publish_telemetry(t, d, p_hat, parent)

    # -- output -------------------------------------------------------------------------
    def publish_state(self, t: float, d: Decision, p_hat: np.ndarray | None) -> None:
        """The state at an event (every tick in avoidance mode), else maybe a keep-alive."""
        out, counts = self.out, self.stats.counts
        assert out.state is not None
        if d.publish and p_hat is not None:
            fields = (t, d.p_broadcast(p_hat), tuple(d.u_broadcast), d.A, d.B,
                      int(d.avoidance), self.ctrl.counters.events, d.plan or None)
            payload = RobotState(self.robot_id, out.state_seq(), *fields).encode()
            out.state.put(payload)
            out.served.set(payload)
            out.keep.event(t, fields)
            counts.state_msgs += 1
            out.last_event_t = t
        elif out.keep.due(t):
            # keep-alive: the same state again (same t, p, u), a new sequence number
            out.state.put(
                RobotState(self.robot_id, out.state_seq(), *out.keep.fields).encode())
            counts.state_msgs += 1
            counts.keepalive_msgs += 1
            out.keep.resent(t)
        if self.link.announce and out.keep.fields is not None and not d.publish:
            # back from a cut: children and physics missed what we sent meanwhile
            out.state.put(
                RobotState(self.robot_id, out.state_seq(), *out.keep.fields).encode())
            counts.state_msgs += 1
            counts.rejoin_msgs += 1

    def publish_command(self, t: float, d: Decision, frame_t: float | None) -> None:
        """The actuation command, only when the control changed (or to re-announce it)."""
        if not (d.command_changed or self.link.command_owed()):
            return
        self.link.command_sent()
        driver = self.out.driver
        assert driver is not None and self.clock is not None
        driver.send(Command(self.robot_id, self.out.cmd_seq(), t, tuple(d.u),
                            d.cmd_plan or None))
        self.stats.counts.cmd_msgs += 1
        if frame_t is not None:
            self.stats.frame_latency.add(time.time() - self.clock.wall_of(frame_t))

    def publish_telemetry(self, t: float, d: Decision, p_hat: np.ndarray,
                          parent: NeighbourState) -> None:
        """The low-rate diagnostics (:class:`~swarm.net.messages.Telemetry`)."""
        out, counts = self.out, self.stats.counts
        assert out.telemetry is not None and self.sched is not None
        ctrl, c = self.ctrl, self.ctrl.counters
        out.telemetry.put(Telemetry(
            id=self.robot_id, seq=out.tel_seq(), t=t, mode=int(d.avoidance),
            ticks=c.ticks, events=c.events, avoidance_ticks=c.avoidance_ticks,
            updates=ctrl.updates, state_msgs=counts.state_msgs,
            cmd_msgs=counts.cmd_msgs, err=float(np.linalg.norm(d.delta_e)),
            link=ctrl.link_display(p_hat, parent, t),
            link_d=(ctrl.adapt.alpha_d, ctrl.adapt.beta_d, ctrl.link.d),
            p_hat=tuple(p_hat), p_des=tuple(d.p_des), kf_std=self.loc.uncertainty,
            dropped=self.inbox.drops.as_dict(), missed_ticks=self.sched.missed,
            last_event_t=out.last_event_t, safety_interventions=c.interventions,
            safety_infeasible=c.infeasible).encode())
        counts.telemetry_msgs += 1

    # -- the process --------------------------------------------------------------------
    def schedule(self, session: zenoh.Session, clock: SimClock) -> TickSchedule:
        """Catch up on the parent's and children's latest states, then tick from now; a
        late start counts the ticks before it as missed."""
        self.inbox.now = clock.now     # from now on, messages from the future drop
        for source in (self.ctrl.parent_id, *self.ctrl.children):
            fetch_latest(session, keys.state_key(self.ns, source), self.inbox)
        sched = TickSchedule.from_now(clock, self.dt)
        self.first_tick = sched.missed = sched.k
        return sched

    def summary(self, end_t: float) -> dict[str, Any]:
        """The robot's summary (the ``SUMMARY`` line's fields)."""
        c, ctrl, stats, out = self.ctrl.counters, self.ctrl, self.stats, self.out
        return {
            "ticks": c.ticks, "scheduled_ticks": int(round(end_t * self.scenario.tick_hz)),
            "missed_ticks": self.missed_ticks,
            "executed_ticks": c.ticks - stats.counts.waiting_ticks,
            "localized_t": self.loc.localized_t,
            "events": c.events, "avoidance_ticks": c.avoidance_ticks, "updates": ctrl.updates,
            **asdict(stats.counts), "dropped": self.inbox.drops.as_dict(),
            # catch-up replies to late joiners: on the link, unseen by the wire monitor
            "query_replies": out.served.replies, "query_reply_bytes": out.served.reply_bytes,
            "seq_resyncs": self.inbox.resync_counts(),
            "injected_loss": self.loss.dropped if self.loss is not None else 0,
            "obstacles_triggering_avoidance": sorted(stats.triggering),
            "safety_interventions": c.interventions, "safety_infeasible": c.infeasible,
            "link_deflection_rad": [wrap(a) for a in ctrl.adapt.deflection],
            "reattachments": self.follow.reattachments,
            "started_t": self.first_tick * self.dt,
            "rejoined_t": stats.rejoined_t,
            "router_cuts": self.link.router.cuts,
            "held_ticks": self.link.router.held_ticks,
            "driver": out.driver.summary() if out.driver is not None else None,
            "latency": stats.latency(),
        }


def main(conf: zenoh.Config, scenario: Scenario, robot_id: int, *, ns: str = "default",
         trigger: str = "event", epoch: float | None = None, speed: float | None = None,
         duration: float | None = None, stop: threading.Event | None = None,
         keepalive_s: float = 0.0, loss: LossInjector | None = None,
         driver: str = "physics", driver_timeout_s: float = DEFAULT_TIMEOUT_S
         ) -> dict[str, Any]:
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
    robot = RobotProcess(scenario, robot_id, ns=ns, trigger=trigger, keepalive_s=keepalive_s,
                         loss=loss, driver=driver, driver_timeout_s=driver_timeout_s)
    end_t = scenario.duration_s if duration is None else duration
    return robot.run(conf, end_t, epoch=epoch, speed=speed, stop=stop)


def run(args: argparse.Namespace) -> int:
    """``swarm agent SCENARIO --id N``."""
    scenario = load_scenario(args.scenario)
    if getattr(args, "no_safety", False):
        scenario = scenario.without_safety()     # the paper's controller (docs/SAFETY.md)
    scenario.robot(args.id)  # a clear error for an unknown id, before any I/O
    stop = threading.Event()
    with handle_stop_signals(stop):
        loss = (LossInjector(args.drop_state, {"state"}, seed=args.seed * 1000 + args.id)
                if args.drop_state > 0 else None)
        driver = robot_driver(args, scenario)
        fake = None
        if getattr(args, "fake_firmware", False):
            from agents.drivers.fake import FakeFirmware

            fake = FakeFirmware(args.id, driver, connect=list(args.connect or []),
                                ns=args.ns, config=getattr(args, "config", None),
                                epoch=args.epoch)
        with fake or contextlib.nullcontext():
            spec = fake.spec if fake is not None else driver.cli()
            summary = main(session_config(args), scenario, args.id, ns=args.ns,
                           trigger=args.trigger or scenario.default_trigger,
                           epoch=args.epoch, speed=args.speed,
                           duration=args.duration, stop=stop, keepalive_s=args.keepalive,
                           loss=loss, driver=spec, driver_timeout_s=driver.timeout_s)
        if fake is not None and summary.get("driver") is not None:
            summary["driver"]["firmware"] = fake.summary()   # after it read the STOP
    print(summary_line("robot", args.id, summary), flush=True)
    return 0


def robot_driver(args: argparse.Namespace, scenario: Scenario) -> DriverSpec:
    """The robot's driver: ``--driver`` (and ``--driver-timeout``) if given, else the
    scenario's ``robots[i].driver`` (physics if it gives none)."""
    own = scenario.robot(args.id).driver
    spec = getattr(args, "driver", None)
    timeout = getattr(args, "driver_timeout", None)
    driver = own if spec is None else parse_spec(spec, own.timeout_s)
    return driver if timeout is None else replace(driver, timeout_s=timeout)
