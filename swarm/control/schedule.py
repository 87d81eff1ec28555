"""When a robot broadcasts, and what its state carries: one interface, three families.

:class:`~swarm.control.controller.RobotController` runs every tick as estimate → mode →
trigger → law → safety. The *trigger* step is a :class:`Schedule`: given what the tick
computed (:class:`TickView`), it says whether the robot publishes, and it records what
the receivers will predict from. The laws (12)–(14) and the safety filter are the
controller's and the same under every schedule.

* :class:`PaperSchedule`: the paper's communication trigger (10)–(11) and its
  baselines, an event every tick (``continuous``) or every ``period`` s (``periodic``);
  a state every avoidance tick; the plain state ``(t, p, u, A, B)``.
* :class:`PredictiveSchedule`: this project's model-based family (docs/PREDICTIVE.md):
  the receivers' prediction, the link-error rules, a heartbeat, the avoidance dead band
  (§6), with the lag anchor (§2), the drift estimate (§7) and plans (§11) in the state.
* :class:`PeriodicPlansSchedule`: the predictive family's content and controller with
  the cruise-mode firing rule replaced by a fixed period (docs/PREDICTIVE.md §12): the
  baseline that separates what the messages carry from when they are sent.

Pure: no clock, no I/O.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from swarm.control.plan import Plan
from swarm.control.trigger import (
    CommTrigger,
    Policy,
    PredictiveTrigger,
    TriggerParams,
)
from swarm.control.vectors import Vec3
from swarm.errors import ConfigError

if TYPE_CHECKING:
    from swarm.control.controller import NeighbourState, _Counters

__all__ = ["PaperSchedule", "PeriodicPlansSchedule", "PredictiveSchedule", "Schedule",
           "TickView", "make_schedule"]

_ZERO_XYZ: Vec3 = (0.0, 0.0, 0.0)


class TickView(NamedTuple):
    """What the trigger sees of one tick (built by the controller's step).

    Attributes
    ----------
    t : float
        Simulation time, s.
    p : tuple of 3 float
        The robot's position estimate, m.
    A, B : float
        Cumulative desired angles of the incoming link after adaptation, rad.
    delta_e : tuple of 3 float
        Link error ``Δe_l`` (docs/MATH.md §3), m.
    v_ff : tuple of 3 float
        Feedforward velocity of the law, m/s (after ``off``).
    off : tuple of 3 float
        What the feedforward takes off the parent's velocity (a current the robot
        cancels, its own drift), m/s.
    parent : NeighbourState
        The parent's last broadcast.
    parent_in_water : bool
        The parent drifts with the current (it is not the virtual leader).
    current : tuple of 3 float
        ``ĉ``, the current the robot estimates (zero without an observer), m/s.
    to_cruise : bool
        The mode trigger switched back to cruise this tick.
    t_cruise : float
        Time of the last switch into cruise mode, s.
    dt : float
        Control period, s.
    e : tuple of 3 float
        Link vector ``e_l = p − p_parent`` (the parent extrapolated), m.
    p_des : tuple of 3 float
        Desired position ``p_parent + e_l^d``, m.
    sigma : float or None
        The position estimate's standard deviation, m (the Kalman filter's
        ``sqrt(trace P)``; None: unknown, e.g. noise-free fixes).
    """

    t: float
    p: Vec3
    A: float
    B: float
    delta_e: Vec3
    v_ff: Vec3
    off: Vec3
    parent: NeighbourState
    parent_in_water: bool
    current: Vec3
    to_cruise: bool
    t_cruise: float
    dt: float
    e: Vec3
    p_des: Vec3
    sigma: float | None = None


class Schedule(Protocol):
    """The trigger step of a control tick: when to broadcast and what the state says.

    Call order in a tick: :meth:`set_current` (with a current observer), then
    :meth:`feedforward` and :attr:`drift` while the link error is computed; then, in
    avoidance mode, :meth:`avoidance`; in cruise mode :meth:`cruise_due` and, at an
    event, :meth:`cruise_event` after the law (12), else :meth:`between_events`; last,
    :meth:`broadcast` and :meth:`command_plan` for the decision.
    """

    plans: bool
    """States and commands carry plans (docs/PREDICTIVE.md §11)."""

    @property
    def delta_e_hat(self) -> np.ndarray:
        """``Δê_l``: the link error held since the last cruise event, m."""

    @property
    def drift(self) -> Vec3 | None:
        """The robot's own drift the feedforward cancels (§7), None: no drift model."""

    def set_current(self, c: Vec3) -> None:
        """``ĉ`` the receivers add to the robot's state (docs/SAFETY.md §2)."""

    def feedforward(self, parent: NeighbourState, t: float) -> Vec3:
        """The parent's velocity the feedforward follows at ``t``, m/s."""

    def avoidance(self, view: TickView, u_new: Vec3, u_held: Vec3, switched: bool) -> bool:
        """Avoidance mode: True = adopt the law's ``u_new`` and publish (recorded)."""

    def cruise_due(self, view: TickView) -> str | None:
        """Cruise mode: the reason of an event this tick, None: stay silent."""

    def cruise_event(self, view: TickView, u: Vec3, reason: str) -> None:
        """Record a cruise event whose law (12) gave ``u``: ``Δê_l := Δe_l``."""

    def between_events(self, t: float) -> np.ndarray | None:
        """Cruise mode, no event: the command to actuate, None: hold the last one."""

    def broadcast(self) -> tuple[np.ndarray | None, Plan, Vec3 | None]:
        """What a state published now carries besides the estimate and the command:
        ``(u_state, plan, p_state)`` (None: the command, resp. the estimate)."""

    def command_plan(self, t: float) -> Plan:
        """The command's planned changes after ``t`` (§11), empty without plans."""

    def updates(self, counters: _Counters) -> int:
        """The robot's control updates by this family's count (docs/MATH.md §9)."""


class PaperSchedule:
    """The paper's communication trigger (10)–(11), or its ``continuous`` / ``periodic``
    baselines (:class:`~swarm.control.trigger.CommTrigger`); a state every avoidance
    tick, as the paper."""

    plans = False

    def __init__(self, params: TriggerParams, policy: Policy = "event",
                 period: float = 0.0) -> None:
        self.comm = CommTrigger(params, policy, period)

    @property
    def delta_e_hat(self) -> np.ndarray:
        return self.comm.delta_e_hat

    @property
    def drift(self) -> Vec3 | None:
        return None

    def set_current(self, c: Vec3) -> None:
        """The paper's state carries no current: nothing to record."""

    def feedforward(self, parent: NeighbourState, t: float) -> Vec3:
        return parent.u_xyz

    def avoidance(self, view: TickView, u_new: Vec3, u_held: Vec3, switched: bool) -> bool:
        return True                         # (13)-(14) every tick, published every tick

    def cruise_due(self, view: TickView) -> str | None:
        if view.to_cruise:
            return "mode"
        return "trigger" if self.comm.due(view.t, view.delta_e, view.t_cruise,
                                          view.dt) else None

    def cruise_event(self, view: TickView, u: Vec3, reason: str) -> None:
        self.comm.fire(view.t, view.delta_e)     # Δê_l := Δe_l at the event

    def between_events(self, t: float) -> np.ndarray | None:
        return None                         # hold: nothing sent, control unchanged

    def broadcast(self) -> tuple[np.ndarray | None, Plan, Vec3 | None]:
        return None, (), None

    def command_plan(self, t: float) -> Plan:
        return ()

    def updates(self, counters: _Counters) -> int:
        return counters.events + counters.avoidance_ticks


class PredictiveSchedule:
    """The predictive family (docs/PREDICTIVE.md), on a
    :class:`~swarm.control.trigger.PredictiveTrigger`.

    Parameters
    ----------
    pred : PredictiveTrigger
    feedforward : bool
        The law has a feedforward (its planned changes go into the robot's plan).
    """

    def __init__(self, pred: PredictiveTrigger, feedforward: bool) -> None:
        self.pred = pred
        self.plans = pred.params.plans
        self.feedforward_on = feedforward
        self._planned_on: NeighbourState | None = None   # the parent state of the last plan
        self._rest_since = math.inf          # since when the robot is at rest (§14)

    @property
    def delta_e_hat(self) -> np.ndarray:
        return self.pred.delta_e_hat

    @property
    def drift(self) -> Vec3 | None:
        return self.pred.drift if self.pred.params.drift_gain > 0.0 else None

    def set_current(self, c: Vec3) -> None:
        self.pred.current = c               # receivers add ĉ (t − t_k) to our state

    def feedforward(self, parent: NeighbourState, t: float) -> Vec3:
        if self.plans:      # docs/PREDICTIVE.md §11: preview the parent's plan by the lag
            return parent.velocity_at_xyz(t + self.pred.tau)
        return parent.u_xyz

    def avoidance(self, view: TickView, u_new: Vec3, u_held: Vec3, switched: bool) -> bool:
        # docs/PREDICTIVE.md §6: a state at a mode switch or when the command moved
        reason = ("mode" if switched else
                  self.pred.avoidance_reason(view.t, view.p, view.A, view.B, u_new, u_held))
        if reason is None:
            return False
        self.pred.fire(view.t, view.p, u_new, view.A, view.B, reason)
        return True

    def cruise_due(self, view: TickView) -> str | None:
        # docs/PREDICTIVE.md §2-§5
        reason = "mode" if view.to_cruise else self.pred.cruise_reason(
            view.t, view.p, view.delta_e, view.A, view.B, view.dt, view.sigma)
        if reason is None and self.plans and self._parent_replanned(view):
            reason = "parent"               # §11: a known change of the parent's plan
        if reason is None and self.pred.params.rest_s is not None and self._rest_due(view):
            reason = "rest"                 # §14: the formation has come to rest
        return reason

    def cruise_event(self, view: TickView, u: Vec3, reason: str) -> None:
        t, p, A, B = view.t, view.p, view.A, view.B
        if self.plans:
            ff_now, ff_plan = self._feedforward_plan(view.parent, t, view.off)
            self.pred.fire(t, p, u, A, B, reason, view.delta_e, view.v_ff, ff_now, ff_plan)
            self._planned_on = view.parent
        else:
            self.pred.fire(t, p, u, A, B, reason, view.delta_e, view.v_ff)

    def between_events(self, t: float) -> np.ndarray | None:
        if self.plans:                      # §11: the plan's command, no message
            return np.array(self.pred.planned_command(t))
        return None

    def broadcast(self) -> tuple[np.ndarray | None, Plan, Vec3 | None]:
        pred = self.pred
        return np.array(pred.u_k), pred.plan if self.plans else (), pred.p_k

    def command_plan(self, t: float) -> Plan:
        if not self.plans:
            return ()
        return tuple(b for b in self.pred.cmd_plan if b[0] > t)

    def updates(self, counters: _Counters) -> int:
        return counters.publishes           # not every avoidance tick (§7)

    def _feedforward_plan(self, parent: NeighbourState, t: float, off: Vec3
                          ) -> tuple[Vec3, Plan]:
        """The feedforward's velocity now and its planned changes: the parent's, less
        ``off`` (a current the robot cancels, its own drift; docs/PREDICTIVE.md §11)."""
        if not self.feedforward_on:
            return _ZERO_XYZ, ()
        ox, oy, oz = off
        ux, uy, uz = parent.velocity_at_xyz(t)
        return (ux - ox, uy - oy, uz - oz), tuple(
            (ti, vx - ox, vy - oy, vz - oz) for ti, vx, vy, vz in parent.plan if ti > t)

    def _rest_due(self, view: TickView) -> bool:
        """The rest rule (docs/PREDICTIVE.md §14): the robot at rest (its broadcast plan
        ended at zero velocity) and its parent at rest too, or its parent's state, sent
        since the robot came to rest, planned to end at rest (the parent's own rest
        correction: the robot previews it); ``rest_s`` s after the later of the robot's
        last broadcast and the parent's last state, unless the robot's last broadcast
        was already a rest event on this parent state."""
        pred, parent, t = self.pred, view.parent, view.t
        rest_s = pred.params.rest_s
        if rest_s is None or not pred.at_rest(t):
            self._rest_since = math.inf
            return False
        self._rest_since = min(self._rest_since, t)
        vx, vy, vz = parent.velocity_at_xyz(math.inf)     # where its plan ends
        if vx * vx + vy * vy + vz * vz > 1e-24:
            return False
        if any(b[0] > t for b in parent.plan) and parent.t < self._rest_since:
            return False                    # the parent is still on its way to rest
        if view.parent_in_water and any(view.current):
            return False                    # the parent drifts in its receivers' model
        if t - max(pred.t_k, parent.t) < rest_s - 0.5 * view.dt:
            return False
        return not (pred.last_reason == "rest" and pred.t_k >= parent.t)

    def _parent_replanned(self, view: TickView) -> bool:
        """The parent's new state moves where the robot's plan expects it, by ``c`` or more
        within a heartbeat (docs/PREDICTIVE.md §11, parent rule).

        The robot's plan follows the parent state it was built on. When a new one arrives,
        the difference of the two extrapolations, ``D(s) = p_new(s) − p_old(s)`` (both
        with the current the robot adds to a parent in the water), is what the robot's
        link error will drift by if it keeps its plan; ``D`` is piecewise linear, so its
        largest value over ``[t, t + heartbeat]`` is at a breakpoint of either plan or at
        an end. Evaluated once per new parent state (a keep-alive is the same state).
        """
        old, parent, t, c = self._planned_on, view.parent, view.t, view.current
        if old is None or (old.t == parent.t and old.id == parent.id):
            return False
        self._planned_on = parent               # judged once; the next new one is judged again
        if old.id != parent.id:
            return True
        h = self.pred.params.heartbeat_s
        end = t + (h if math.isfinite(h) else 10.0)
        # a parent in the water: its extrapolations differ by ĉ (t_old − t_new) as well
        k = old.t - parent.t if view.parent_in_water else 0.0
        times = [t, end, *(b[0] for b in (*old.plan, *parent.plan) if t < b[0] < end)]
        thr = self.pred.c
        for s in times:
            (nx, ny, nz), (ox, oy, oz) = parent.position_at_xyz(s), old.position_at_xyz(s)
            dx, dy, dz = nx - ox + c[0] * k, ny - oy + c[1] * k, nz - oz + c[2] * k
            if dx * dx + dy * dy + dz * dz >= thr * thr:
                return True
        return False


class PeriodicPlansSchedule(PredictiveSchedule):
    """The predictive family's content and controller on a fixed period
    (docs/PREDICTIVE.md §12).

    Everything of :class:`PredictiveSchedule` (plans with the parent's previewed corners,
    lag anchor, drift, τ-preview, the avoidance dead band of §6) except the cruise-mode
    firing rule: an event at the first tick, at the switch back to cruise, and whenever
    ``period`` s have passed since the last broadcast (rounded to the tick, as
    ``periodic``). No prediction, link, settle, parent or heartbeat rule in cruise.
    """

    def __init__(self, pred: PredictiveTrigger, feedforward: bool, period: float) -> None:
        if not (period > 0 and math.isfinite(period)):
            raise ConfigError(f"trigger: periodic-plans needs a period > 0, got {period}")
        super().__init__(pred, feedforward)
        self.period = period

    def cruise_due(self, view: TickView) -> str | None:
        if view.to_cruise:
            return "mode"
        t_k = self.pred.t_k
        if t_k == -math.inf:
            return "first"
        return "period" if view.t - t_k >= self.period - 0.5 * view.dt else None


def make_schedule(params: TriggerParams, policy: Policy, period: float, *, d: float,
                  child_d: float, max_speed: float, feedforward: bool) -> Schedule:
    """The schedule of ``policy`` for a robot whose incoming link is ``d`` long and whose
    longest outgoing one ``child_d`` (0 for a leaf)."""
    if policy in ("predictive", "periodic-plans"):
        pred = PredictiveTrigger(params.predictive, d, child_d, max_speed)
        if policy == "periodic-plans":
            return PeriodicPlansSchedule(pred, feedforward, period)
        return PredictiveSchedule(pred, feedforward)
    return PaperSchedule(params, policy, period)
