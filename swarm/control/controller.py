"""One robot's formation controller: dual event trigger, control laws and adaptation.

This is the code that runs unchanged in the in-process engine (``swarm simulate``) and in
each robot's process (``swarm agent``). It holds no clock and does no I/O: every tick
the shell passes the time, the robot's position estimate, the last states its parent
and children broadcast, and what the robot perceives; it gets back a :class:`Decision`
that says what to actuate and whether to publish.

Per tick (section III-B, Fig. 5), :meth:`RobotController.step` runs
estimate → mode → trigger → law → safety:

1. estimate: the position estimate and, with current rejection, ``ĉ`` (docs/SAFETY.md §2);
2. mode: monitored state ``F_i^o`` (7) and mode trigger (8)–(9);
3. pendulum adaptation of the incoming link's desired angles (15)–(16), and the link
   error ``Δe_l = e_l − e_l^d`` with the parent's position extrapolated from its last
   broadcast (``p + u (t − t_k)``: between its events a cruising parent moves with its
   held control, so the extrapolation is what it actually does);
4. trigger and law: avoidance mode, law (13)–(14) every tick, its output adopted and
   published as the schedule says (the paper: every tick); cruise mode, the schedule's
   trigger, and at an event ``Δê_l := Δe_l`` and law (12), state published; otherwise
   nothing is sent and the control is held (or follows its plan);
5. safety: the safety filter on the law's command (docs/SAFETY.md).

The trigger step is a :class:`~swarm.control.schedule.Schedule`: the paper's trigger
(10)–(11) and its ``continuous`` / ``periodic`` baselines, the predictive family
(docs/PREDICTIVE.md: a broadcast when the receivers' prediction of the robot is off,
when its link error moved relative to its size, or on a heartbeat, and in avoidance
mode only when the command moved by a dead band), or ``periodic-plans``, the predictive
family's content on a fixed period (docs/PREDICTIVE.md §12).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from swarm.control.disturbance import CurrentObserver
from swarm.control.laws import ControlParams, avoidance_control, cruise_control
from swarm.control.linkage import LinkSpec, desired_edge_xyz, link_state, wrap
from swarm.control.pendulum import PendulumLink, PendulumParams
from swarm.control.plan import Plan, advance, velocity_at
from swarm.control.potential import APFParams, Obstacle, Repulsion, repulsion_xyz
from swarm.control.safety import (
    SafetyParams,
    SafetyResult,
    barrier_rows,
    effective_gamma,
    solve_rows,
)
from swarm.control.schedule import (
    PaperSchedule,
    PredictiveSchedule,
    Schedule,
    TickView,
    make_schedule,
)
from swarm.control.trigger import ModeTrigger, Policy, TriggerParams
from swarm.control.vectors import FloatArray, Vec3

__all__ = ["Decision", "NeighbourState", "RobotController"]

_ZERO = np.zeros(3)
_ZERO_XYZ = (0.0, 0.0, 0.0)
_NO_FORCE = np.zeros(3)             # F_i^o of the (usual) tick with nothing within d_r
_NO_FORCE.flags.writeable = False


def _floats(v: np.ndarray | Sequence[float]) -> Vec3:
    """A 3-vector as plain floats (the per-tick arithmetic runs on them, not on numpy)."""
    x, y, z = v.tolist() if isinstance(v, np.ndarray) else v
    return float(x), float(y), float(z)


@dataclass(frozen=True)
class NeighbourState:
    """What a robot last broadcast (a ``RobotState`` message, decoded).

    Attributes
    ----------
    id : int
    t : float
        Simulation time of ``p``, s.
    p : ndarray, shape (3,)
        Position, m.
    u : ndarray, shape (3,)
        Commanded (held) velocity, m/s.
    A, B : float
        Cumulative desired angles of its incoming link, rad (0 for the leader).
    mode : int
        0 cruise, 1 avoidance.
    plan : tuple of (t, vx, vy, vz)
        The sender's planned velocity changes after ``t`` (docs/PREDICTIVE.md §11;
        :mod:`swarm.control.plan`); empty: it keeps ``u``.

    A state is immutable: ``p`` and ``u`` are read as plain floats once and cached.
    """

    id: int
    t: float
    p: np.ndarray
    u: np.ndarray
    A: float = 0.0
    B: float = 0.0
    mode: int = 0
    plan: Plan = ()

    def position_at(self, t: float) -> np.ndarray:
        """Extrapolated position ``p + u (t − t_k)`` (with a plan: its integral), m."""
        if self.plan:
            return np.array(self.position_at_xyz(t))
        return self.p + self.u * (t - self.t)

    def position_at_xyz(self, t: float) -> Vec3:
        """:meth:`position_at` as three plain floats."""
        (x, y, z), (ux, uy, uz) = self._pu
        if self.plan:
            return advance(self.t, (x, y, z), (ux, uy, uz), self.plan, t)
        dt = t - self.t
        return x + ux * dt, y + uy * dt, z + uz * dt

    def velocity_at_xyz(self, t: float) -> Vec3:
        """The sender's velocity at ``t`` by its state and plan, m/s."""
        return velocity_at(self._pu[1], self.plan, t) if self.plan else self._pu[1]

    @property
    def u_xyz(self) -> Vec3:
        """``u`` as three plain floats."""
        return self._pu[1]

    @cached_property
    def _pu(self) -> tuple[Vec3, Vec3]:
        # p and u as plain floats, read every tick by the children (a state is immutable)
        return _floats(self.p), _floats(self.u)


@dataclass
class Decision:
    """The outcome of one control tick.

    Attributes
    ----------
    u : ndarray, shape (3,)
        Velocity command to actuate (held or new), m/s.
    publish : bool
        Broadcast the robot's state this tick (an event, or avoidance mode).
    command_changed : bool
        ``u`` differs from the last command sent: send it to the actuators.
    avoidance : bool
        Mode after the mode trigger.
    event : bool
        A cruise-mode communication event occurred (includes the switch back to cruise).
    waiting : bool
        No state from the parent yet: the robot holds still.
    delta_e : ndarray, shape (3,)
        Current link error ``Δe_l``, m.
    p_des : ndarray, shape (3,)
        Current desired position ``p_parent + e_l^d``, m.
    A, B : float
        Cumulative desired angles of the incoming link after adaptation, rad.
    repulsion : Repulsion | None
    u_state : ndarray, shape (3,) or None
        Velocity to broadcast in the state, when it is not ``u`` (the predictive policy's
        velocity over ground, docs/PREDICTIVE.md §7); None: broadcast ``u``.
    safety : SafetyResult | None
        What the safety filter did this tick (None when it is off, the robot waits, or
        nothing is near enough for a barrier to bind); ``u`` is its output and
        ``u_nominal`` the law's.
    u_nominal : ndarray or None
        The control law's command before the safety filter (None: ``u`` is the law's).
    plan : tuple of (t, vx, vy, vz)
        The plan a state published this tick carries (docs/PREDICTIVE.md §11); empty
        without plans.
    p_state : tuple of 3 float or None
        Position to broadcast when it is not the estimate (the predictive policy's lag
        anchor ``p_k``, docs/PREDICTIVE.md §2); None: broadcast the estimate.
    cmd_plan : tuple of (t, vx, vy, vz)
        The command's planned changes after this tick (docs/PREDICTIVE.md §11), sent
        with it so the actuators follow them without another message; empty without
        plans or when the safety filter changed the command.
    """

    u: np.ndarray
    publish: bool
    command_changed: bool
    avoidance: bool
    event: bool
    waiting: bool
    delta_e: np.ndarray
    p_des: np.ndarray
    A: float
    B: float
    repulsion: Repulsion | None = None
    u_state: np.ndarray | None = None
    safety: SafetyResult | None = None
    u_nominal: np.ndarray | None = None
    plan: Plan = ()
    p_state: Vec3 | None = None
    cmd_plan: Plan = ()

    def p_broadcast(self, p: Sequence[float]) -> Vec3:
        """The position a state published this tick carries: the predictive policy's
        lag anchor (docs/PREDICTIVE.md §2), else the estimate ``p`` it was given."""
        return self.p_state if self.p_state is not None else _floats(p)

    @property
    def u_broadcast(self) -> np.ndarray:
        """The velocity a state published this tick carries."""
        return self.u if self.u_state is None else self.u_state


@dataclass
class _Counters:
    ticks: int = 0
    events: int = 0
    avoidance_ticks: int = 0
    commands: int = 0
    publishes: int = 0
    violations: int = 0
    interventions: int = 0      # ticks the safety filter changed the command
    infeasible: int = 0         # ticks no safe command existed (safest stop actuated)
    min_barrier: float = math.inf   # smallest barrier value h seen, m


class _Mode(NamedTuple):
    """The monitored state ``F_i^o`` (7) and the mode trigger's outcome (8)–(9)."""

    force: Vec3                 # F_i^o
    violations: int
    clearance: float
    sources: tuple[str, ...]
    avoid: bool
    to_cruise: bool
    switched: bool              # a switch into avoidance this tick


class RobotController:
    """Formation controller of one (non-root) robot.

    Parameters
    ----------
    robot_id : int
    parent_id : int
        The parent of the robot's incoming link.
    link : LinkSpec
        Nominal desired incoming link ``(α^{d,0}, β^{d,0}, d)``.
    children : mapping of int to float
        Each child's id and its link length ``d`` (for eq. (14) in avoidance mode).
    radius : float
        Robot radius, m.
    control, trigger, apf, pendulum :
        Parameters of (12)–(14), (10)–(11), (7)–(9) and (15)–(16).
    obstacles : sequence of Obstacle
        Static obstacles (the scenario's, tank walls included).
    tick : float
        Control period, s.
    policy : {"event", "continuous", "periodic", "predictive", "periodic-plans"}
        The schedule of broadcasts (:func:`swarm.control.schedule.make_schedule`).
    period : float
        Period of the periodic policies, s.
    planar : bool
        Keep elevation adaptation off (a robot swimming at a fixed depth).
    safety : SafetyParams, optional
        Safety filter and current rejection (docs/SAFETY.md); None or disabled: the
        paper's controller.
    actuator_tau : float
        Thruster lag τ, s (the safety filter's γ cap and the current observer's model).
    virtual_ids : collection of int
        Ids that are not in the water (the virtual leader): the current does not move
        them.

    Attributes
    ----------
    schedule : Schedule
        The trigger step (swarm/control/schedule.py).
    comm : CommTrigger or None
        The paper's trigger under ``event`` / ``continuous`` / ``periodic``, else None.
    pred : PredictiveTrigger or None
        The predictive family's trigger under ``predictive`` / ``periodic-plans``.
    """

    def __init__(
        self,
        robot_id: int,
        parent_id: int,
        link: LinkSpec,
        children: Mapping[int, float],
        radius: float,
        control: ControlParams,
        trigger: TriggerParams,
        apf: APFParams,
        pendulum: PendulumParams,
        obstacles: Sequence[Obstacle],
        tick: float,
        policy: Policy = "event",
        period: float = 0.0,
        planar: bool = False,
        safety: SafetyParams | None = None,
        actuator_tau: float = 0.0,
        virtual_ids: frozenset[int] | set[int] | tuple[int, ...] = (),
    ) -> None:
        self.id = robot_id
        self.parent_id = parent_id
        self.link = link
        self.children = dict(children)
        self.radius = radius
        self.control = control
        self.apf = apf
        self.obstacles = tuple(obstacles)
        self.tick = tick
        self.mode = ModeTrigger(apf.delta)
        self.schedule: Schedule = make_schedule(
            trigger, policy, period, d=link.d, child_d=max(self.children.values(), default=0.0),
            max_speed=control.max_speed, feedforward=control.feedforward)
        self.comm = self.schedule.comm if isinstance(self.schedule, PaperSchedule) else None
        self.pred = (self.schedule.pred if isinstance(self.schedule, PredictiveSchedule)
                     else None)
        self.adapt = PendulumLink(link.alpha, link.beta, link.d, pendulum, planar=planar)
        self.u: FloatArray = np.zeros(3)
        self.u_sent: np.ndarray | None = None
        self.plan_sent: Plan = ()            # the planned changes sent with u_sent (§11)
        self.counters = _Counters()
        self.last: Decision | None = None
        self.nominal_parent_id = parent_id
        self.via: tuple[LinkSpec, ...] = ()
        self.safety = safety if safety is not None else SafetyParams(enabled=False)
        self.virtual_ids = frozenset(virtual_ids)
        self._filter = self.safety.filter_on
        self._gamma = effective_gamma(self.safety.gamma, actuator_tau)
        self._reach = 2.0 * control.max_speed / self._gamma   # robot barriers (γ/2)
        self._u_act: Vec3 | None = None     # actuated last tick, not yet given the observer
        self.observer = (CurrentObserver(tick, actuator_tau, control.max_speed,
                                         self.safety.current_bandwidth,
                                         self.safety.current_max)
                         if self.safety.current_on else None)

    # -- re-attachment (a lost parent) ------------------------------------------------
    def reattach(self, ancestor_id: int, via: Sequence[LinkSpec]) -> None:
        """Follow ``ancestor_id`` through the composed desired link while a parent is gone.

        ``via`` are the nominal links from the ancestor down to the lost parent, root
        side first. The desired edge becomes the sum of their desired edges and the
        robot's own (the linkage's kinematics, docs/MATH.md §2: angles keep accumulating along
        the path), so the robot keeps its place in the formation and the angles it
        broadcasts to its own children do not change.
        """
        self.parent_id = ancestor_id
        self.via = tuple(via)

    def restore(self) -> None:
        """Back to the nominal tree: follow the nominal parent again."""
        self.parent_id = self.nominal_parent_id
        self.via = ()

    # -- read-only views ------------------------------------------------------------
    @property
    def delta_e_hat(self) -> np.ndarray:
        """``Δê_l``: link error held since the last event, m."""
        return self.schedule.delta_e_hat

    @property
    def current_estimate(self) -> Vec3:
        """``ĉ``: the water current this robot estimates, m/s (0 when rejection is off)."""
        return self.observer.c if self.observer is not None else _ZERO_XYZ

    @property
    def updates(self) -> int:
        """Control updates: cruise events + ticks in avoidance mode (docs/MATH.md §9).

        Under the predictive family, which does not publish every avoidance tick, the
        broadcasts (docs/PREDICTIVE.md §7).
        """
        return self.schedule.updates(self.counters)

    def link_display(self, p: np.ndarray, parent: NeighbourState, t: float) -> tuple[float, ...]:
        """Actual ``L_l = (α, β, d)`` relative to the parent's angles (display, docs/MATH.md §3)."""
        A, B, d = link_state(p - parent.position_at(t))
        return wrap(A - parent.A), B - parent.B, d

    # -- the tick -------------------------------------------------------------------
    def step(
        self,
        t: float,
        p: np.ndarray,
        parent: NeighbourState | None,
        children: Mapping[int, NeighbourState],
        neighbours: Sequence[tuple[str, np.ndarray, float]] = (),
        sigma: float | None = None,
    ) -> Decision:
        """Run one control tick: estimate → mode → trigger → law → safety.

        Parameters
        ----------
        t : float
            Simulation time, s.
        p : array_like, shape (3,)
            The robot's position estimate, m (an array or three floats).
        parent : NeighbourState or None
            Parent's last broadcast (None until one arrived: the robot waits).
        children : mapping of int to NeighbourState
            Children's last broadcasts (those received so far).
        neighbours : sequence of (name, position (3,), radius)
            Other robots perceived within the sensing radius.
        sigma : float or None
            The position estimate's standard deviation, m (its Kalman filter's
            ``uncertainty``; None: unknown), for the schedule (docs/PREDICTIVE.md §15).
        """
        self.counters.ticks += 1
        if parent is None:
            return self._wait(t, p)
        pos, current = self._estimate(p)                # p and ĉ (docs/SAFETY.md §2)
        mode = self._mode(t, pos, neighbours)           # (7)-(9)
        view = self._link(t, pos, current, parent, mode, sigma)   # (15)-(16), Δe_l, v_ff
        if mode.avoid:                                  # trigger and law (13)-(14)
            publish, event = self._avoid(view, children, mode), False
        else:                                           # trigger (10)-(11), law (12)
            publish = event = self._cruise(view)
        u_act, safe, u_nom = self._safety(pos, mode.clearance, neighbours)
        return self._decide(view, mode, publish, event, u_act, safe, u_nom)

    def _wait(self, t: float, p: np.ndarray) -> Decision:
        """No state from the parent yet: hold still."""
        self.u = np.zeros(3)
        if self.observer is not None:
            self.observer.command(_ZERO_XYZ)
            self._u_act = None
        return self._finish(Decision(
            u=self.u, publish=False, command_changed=self._changed(None, t),
            avoidance=False, event=False, waiting=True, delta_e=_ZERO,
            p_des=np.array(p, dtype=float), A=0.0, B=0.0))

    def _estimate(self, p: np.ndarray) -> tuple[Vec3, Vec3]:
        """The position estimate as floats and ``ĉ`` from fixes vs commands (docs/SAFETY.md
        §2; zero without current rejection), given to the schedule (its receivers add it)."""
        pos = _floats(p)
        obs = self.observer
        if obs is None:
            return pos, _ZERO_XYZ
        cx, cy, cz = obs.step(self._u_act, pos)
        current = (cx, cy, cz)
        self.schedule.set_current(current)
        return pos, current

    def _mode(self, t: float, pos: Vec3, neighbours: Sequence[tuple[str, np.ndarray, float]]
              ) -> _Mode:
        """Monitored state ``F_i^o`` (7) and the mode trigger (8)–(9)."""
        fx, fy, fz, violations, clearance, sources = repulsion_xyz(
            pos[0], pos[1], pos[2], self.radius, self.obstacles, neighbours, self.apf)
        self.counters.violations += violations
        switches = self.mode.switches
        avoid, to_cruise = self.mode.update(t, math.sqrt(fx * fx + fy * fy + fz * fz))
        return _Mode((fx, fy, fz), violations, clearance, sources, avoid, to_cruise,
                     self.mode.switches != switches)

    def _link(self, t: float, pos: Vec3, current: Vec3, parent: NeighbourState,
              mode: _Mode, sigma: float | None = None) -> TickView:
        """Adapt the incoming link (15)–(16), then the link error ``Δe_l = e_l − e_l^d``
        (docs/MATH.md §3) against the parent's extrapolated position and the law's
        feedforward (``sigma``, the estimate's standard deviation, passed on in the view)."""
        # Re-attached to an ancestor: the desired edges of the lost links come first.
        A0, B0 = parent.A, parent.B
        vx = vy = vz = 0.0
        for link in self.via:
            A0 += link.alpha
            B0 += link.beta
            lx, ly, lz = desired_edge_xyz(A0, B0, link.d)
            vx, vy, vz = vx + lx, vy + ly, vz + lz
        self.adapt.step(self.tick, mode.force, A0, B0, self.control.omega)
        A = A0 + self.adapt.alpha_d
        B = B0 + self.adapt.beta_d
        edx, edy, edz = desired_edge_xyz(A, B, self.link.d)
        edx, edy, edz = edx + vx, edy + vy, edz + vz
        ppx, ppy, ppz = parent.position_at_xyz(t)
        v_ff = (self.schedule.feedforward(parent, t) if self.control.feedforward
                else _ZERO_XYZ)
        in_water = self.parent_id not in self.virtual_ids
        cx, cy, cz = current
        ax = ay = az = 0.0                      # what the feedforward takes off the parent's
        if self.observer is not None:
            # The parent swims in the same current: it moves with u + c between its
            # events, and the child's own u + c must match that; the virtual leader
            # moves with u alone, so following it the child cancels c itself.
            if in_water:
                dtp = t - parent.t
                ppx, ppy, ppz = ppx + cx * dtp, ppy + cy * dtp, ppz + cz * dtp
            else:
                ax, ay, az = cx, cy, cz
        px, py, pz = pos
        e = (px - ppx, py - ppy, pz - ppz)
        delta_e = (e[0] - edx, e[1] - edy, e[2] - edz)  # Δe_l = e_l − e_l^d   (docs/MATH.md §3)
        drift = self.schedule.drift
        if drift is not None:
            # docs/PREDICTIVE.md §7: states carry velocities over ground; cancel our drift
            ax, ay, az = ax + drift[0], ay + drift[1], az + drift[2]
        if ax or ay or az:
            v_ff = (v_ff[0] - ax, v_ff[1] - ay, v_ff[2] - az)
        # positional: this runs every tick (TickView's field order)
        return TickView(t, pos, A, B, delta_e, v_ff, (ax, ay, az), parent, in_water, current,
                        mode.to_cruise, self.mode.t_cruise, self.tick, e,
                        (ppx + edx, ppy + edy, ppz + edz), sigma)

    def _avoid(self, view: TickView, children: Mapping[int, NeighbourState],
               mode: _Mode) -> bool:
        """Avoidance mode: law (13)–(14) every tick; the schedule says whether its output
        is adopted and published. Returns publish."""
        self.counters.avoidance_ticks += 1
        t, (px, py, pz) = view.t, view.p
        de_children = []
        for cid, ch in children.items():
            if cid in self.children:
                # Δe of an outgoing link: (p_child − p_i) − e_child^d
                qx, qy, qz = ch.position_at_xyz(t)
                if self.observer is not None:    # the child drifts with the current too
                    cx, cy, cz = view.current
                    dtc = t - ch.t
                    qx, qy, qz = qx + cx * dtc, qy + cy * dtc, qz + cz * dtc
                cdx, cdy, cdz = desired_edge_xyz(ch.A, ch.B, self.children[cid])
                de_children.append(((qx - px) - cdx, (qy - py) - cdy, (qz - pz) - cdz))
        u_new = avoidance_control(view.v_ff, view.delta_e, de_children, mode.force, view.e,
                                  self.control)
        if self.schedule.avoidance(view, _floats(u_new), _floats(self.u), mode.switched):
            self.u = u_new
            return True
        return False

    def _cruise(self, view: TickView) -> bool:
        """Cruise mode: at an event of the schedule, law (12) with ``Δê_l := Δe_l``;
        between events the held (or planned) command. Returns event (= publish)."""
        reason = self.schedule.cruise_due(view)
        if reason is None:
            held = self.schedule.between_events(view.t)
            if held is not None:
                self.u = held
            return False
        self.counters.events += 1
        self.u = cruise_control(view.v_ff, view.delta_e, self.control)   # (12)
        self.schedule.cruise_event(view, _floats(self.u), reason)
        return True

    def _safety(self, pos: Vec3, clearance: float,
                neighbours: Sequence[tuple[str, np.ndarray, float]]
                ) -> tuple[np.ndarray, SafetyResult | None, np.ndarray | None]:
        """The safety filter on the law's command (docs/SAFETY.md): ``(u to actuate, what
        the filter did or None, the law's command when the filter changed it or None)``."""
        c = self.counters
        u_act, safe, u_nom = self.u, None, None
        if self._filter:
            margin = self.safety.margin
            if clearance - margin < c.min_barrier:
                c.min_barrier = clearance - margin  # the smallest h: same bodies as (7)
            current = self.current_estimate
            vmax = self.control.max_speed
            # No barrier can bind farther than h = max(2 v_max, v_max + ‖ĉ‖)/γ (its
            # b ≤ −v_max): from the clearance (7) just computed, most ticks stop here.
            reach = margin + max(self._reach, (vmax + math.hypot(*current)) / self._gamma)
            if clearance < reach:
                rows, min_h, n_ob = barrier_rows(
                    pos[0], pos[1], pos[2], self.radius, vmax, self.obstacles, neighbours,
                    self.apf.d_sen, self._gamma, margin, current)
                safe = solve_rows(_floats(self.u), rows, min_h, n_ob, vmax, current)
        if safe is not None and safe.intervened:
            c.interventions += 1
            c.infeasible += safe.infeasible
            u_act, u_nom = np.array(safe.u), self.u
        if self.observer is not None:
            self._u_act = safe.u if safe is not None else _floats(u_act)
        return u_act, safe, u_nom

    def _decide(self, view: TickView, mode: _Mode, publish: bool, event: bool,
                u_act: np.ndarray, safe: SafetyResult | None, u_nom: np.ndarray | None
                ) -> Decision:
        """The tick's :class:`Decision`, with what a state published now carries."""
        rep = Repulsion(np.array(mode.force) if mode.sources else _NO_FORCE,
                        mode.violations, mode.clearance, mode.sources)
        errors = np.array((view.delta_e, view.p_des))   # one allocation for both
        u_state, plan, p_state = self.schedule.broadcast()
        cmd_plan = self.schedule.command_plan(view.t) if u_nom is None else ()
        return self._finish(Decision(
            u=u_act, publish=publish, command_changed=self._changed(u_act, view.t, cmd_plan),
            avoidance=mode.avoid, event=event, waiting=False, delta_e=errors[0],
            p_des=errors[1], A=view.A, B=view.B, repulsion=rep, u_state=u_state,
            safety=safe, u_nominal=u_nom, plan=plan, p_state=p_state, cmd_plan=cmd_plan))

    def _changed(self, u: np.ndarray | None = None, t: float = 0.0,
                 cmd_plan: Plan = ()) -> bool:
        """``u`` (and its planned changes) differ from what the actuators were last sent.

        What was sent is a command and its plan (docs/PREDICTIVE.md §11; no plan: the
        command alone): the actuators are at ``velocity_at(u_sent, plan_sent, t)``.
        """
        if self.u_sent is None:
            return True
        u = self.u if u is None else u
        sent = self.plan_sent
        (ux, uy, uz) = u.tolist()
        sx, sy, sz = (velocity_at(_floats(self.u_sent), sent, t) if sent
                      else self.u_sent.tolist())
        if (math.fabs(ux - sx) > 1e-12 or math.fabs(uy - sy) > 1e-12
                or math.fabs(uz - sz) > 1e-12):
            return True
        return bool(sent or cmd_plan) and tuple(b for b in sent if b[0] > t) != cmd_plan

    def _finish(self, d: Decision) -> Decision:
        if d.command_changed:
            self.u_sent = d.u.copy()
            self.plan_sent = d.cmd_plan
            self.counters.commands += 1
        if d.publish:
            self.counters.publishes += 1
        self.last = d
        return d

