"""The dual event trigger: mode trigger (8)–(9) and communication trigger (10)–(11).

Mode trigger (docs/MATH.md §5): avoidance mode iff ``‖F_i^o‖ > δ``, evaluated every control
tick. Strict inequality: with the experiment's δ = 0, "≥" would mean permanent avoidance.

Communication trigger (docs/MATH.md §6), cruise mode only: with ``Δê_l`` the link error held
since the last event and ``ε_l = Δê_l − Δe_l``, an event occurs when

    ‖ε_l‖ ≥ c0 + σ e^{−γ (t − t_s)}.

Deviations from the paper, both configurable: the floor ``c0`` (paper: 0) keeps
localization noise from firing events forever once the exponential has decayed, and
``t_s`` is the time of the last switch into cruise mode (paper: 0) so a late avoidance
episode is not followed by near-continuous events. ``min_interval`` is an optional Zeno
guard. The baselines the runtime compares against are the same trigger with
``policy="continuous"`` (an event every tick) or ``"periodic"`` (every ``period`` s).

Beside the paper's trigger, ``policy="predictive"`` is this project's model-based family
(:class:`PredictiveTrigger`, docs/PREDICTIVE.md): each robot runs its receivers' predictor
of its own broadcast state and publishes when that prediction is off, when its own link
error has moved relative to its size (a dynamic trigger in Girard's sense), or when a
heartbeat bound on its silence expires; in avoidance mode it publishes at command
changes instead of every tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from swarm.control.laws import saturate_xyz
from swarm.control.plan import MAX_BREAKPOINTS, Breakpoint, Plan, advance, velocity_at
from swarm.control.vectors import FloatArray, Vec3Like
from swarm.errors import ConfigError

__all__ = [
    "POLICIES",
    "PREDICTIVE_FAMILY",
    "CommTrigger",
    "ModeTrigger",
    "PredictiveParams",
    "PredictiveTrigger",
    "TriggerParams",
    "comm_threshold",
    "parse_policy",
]

Policy = Literal["event", "continuous", "periodic", "predictive", "periodic-plans"]
POLICIES = ("event", "continuous", "periodic:SECONDS", "predictive", "periodic-plans:SECONDS")
PREDICTIVE_FAMILY = ("predictive", "periodic-plans")
"""The policies whose states carry the predictive family's content (docs/PREDICTIVE.md):
lag anchor, drift, plans, the leader's next corners, the avoidance dead band."""

_PERIODIC = {"periodic:": "periodic", "periodic-plans:": "periodic-plans"}


def parse_policy(spec: str) -> tuple[Policy, float]:
    """Parse ``event`` | ``continuous`` | ``periodic:SECONDS`` | ``predictive`` |
    ``periodic-plans:SECONDS``.

    Returns (policy, period); the period is 0 except for the two periodic schedules.
    """
    if spec == "event":
        return "event", 0.0
    if spec == "continuous":
        return "continuous", 0.0
    if spec == "predictive":
        return "predictive", 0.0
    for prefix, policy in _PERIODIC.items():
        if spec.startswith(prefix):
            try:
                period = float(spec.split(":", 1)[1])
            except ValueError:
                period = float("nan")
            if not (period > 0 and math.isfinite(period)):
                raise ConfigError(f"trigger: expected {prefix}SECONDS with SECONDS > 0, "
                                  f"got {spec!r}")
            return policy, period  # type: ignore[return-value]
    raise ConfigError(f"trigger: expected event, continuous, periodic:SECONDS, predictive "
                      f"or periodic-plans:SECONDS, got {spec!r}")


@dataclass(frozen=True)
class TriggerParams:
    """Parameters of the communication trigger (10).

    Attributes
    ----------
    sigma : float
        ``σ_l > 0``, m.
    gamma : float
        ``0 < γ ≤ min Re(λ)/2`` (validated against the graph by the scenario), 1/s.
    c0 : float
        Threshold floor ≥ 0, m (paper: 0).
    reset_on_cruise : bool
        ``t_s`` = last switch into cruise (True) or 0 as in the paper (False).
    min_interval : float
        Minimum time between two events, s (Zeno guard; 0 = none).
    predictive : PredictiveParams
        Parameters of ``policy="predictive"`` (the scenario's ``trigger.predictive``
        block); unused by the paper's trigger.
    """

    sigma: float
    gamma: float
    c0: float = 0.0
    reset_on_cruise: bool = True
    min_interval: float = 0.0
    predictive: PredictiveParams = field(default_factory=lambda: PredictiveParams())

    def __post_init__(self) -> None:
        if not self.sigma > 0:
            raise ConfigError(f"trigger.sigma: expected > 0, got {self.sigma}")
        if not self.gamma > 0:
            raise ConfigError(f"trigger.gamma: expected > 0, got {self.gamma}")
        if not self.c0 >= 0:
            raise ConfigError(f"trigger.c0: expected >= 0, got {self.c0}")
        if not self.min_interval >= 0:
            raise ConfigError(f"trigger.min_interval: expected >= 0, got {self.min_interval}")


def comm_threshold(t: float, t_s: float, params: TriggerParams) -> float:
    """Threshold of eq. (10): ``c0 + σ e^{−γ (t − t_s)}``, m."""
    return params.c0 + params.sigma * math.exp(-params.gamma * (t - t_s))


class ModeTrigger:
    """Mode trigger, eqs. (8)–(9): selects cruise or avoidance mode every tick.

    Attributes
    ----------
    avoidance : bool
        Current mode.
    t_cruise : float
        Time of the last switch into cruise mode (``t_s`` of the communication trigger).
    switches : int
        Number of switches into avoidance mode.
    """

    def __init__(self, delta: float) -> None:
        if not delta >= 0:
            raise ConfigError(f"apf.delta: expected >= 0, got {delta}")
        self.delta = delta
        self.avoidance = False
        self.t_cruise = 0.0
        self.switches = 0

    def update(self, t: float, force_norm: float) -> tuple[bool, bool]:
        """Evaluate ``ᴹf_i = ‖F_i^o‖ − δ`` (8) at time t.

        Returns
        -------
        (avoidance, switched_to_cruise) : (bool, bool)
        """
        # eq. (8)-(9): avoidance iff ‖F_i^o‖ − δ > 0 (strict, docs/MATH.md §5)
        now = force_norm > self.delta
        to_cruise = self.avoidance and not now
        if now and not self.avoidance:
            self.switches += 1
        if to_cruise:
            self.t_cruise = t
        self.avoidance = now
        return now, to_cruise


class CommTrigger:
    """Communication trigger, eqs. (10)–(11), of one link (the robot's incoming link).

    Attributes
    ----------
    delta_e_hat : ndarray, shape (3,)
        ``Δê_l``: the link error at the last event, m.
    t_event : float
        Time of the last event, s (−inf before the first).
    events : int
        Number of events so far.
    """

    def __init__(self, params: TriggerParams, policy: Policy = "event",
                 period: float = 0.0) -> None:
        if policy == "periodic" and not period > 0:
            raise ConfigError(f"trigger: periodic policy needs a period > 0, got {period}")
        self.params = params
        self.policy: Policy = policy
        self.period = period
        self.delta_e_hat: FloatArray = np.zeros(3)
        self.t_event = -math.inf
        self.events = 0

    def due(self, t: float, delta_e: Vec3Like, t_s: float, tick: float) -> bool:
        """True when an event must occur at time t (cruise mode).

        Parameters
        ----------
        t : float
            Current time, s.
        delta_e : ndarray, shape (3,)
            Current link error ``Δe_l``, m.
        t_s : float
            Reference time of the threshold: last switch into cruise (or 0, per params).
        tick : float
            Control period, s (periodic sampling rounds to it).
        """
        if self.t_event == -math.inf or self.policy == "continuous":
            return True
        if self.policy == "periodic":
            return t - self.t_event >= self.period - 0.5 * tick
        if t - self.t_event < self.params.min_interval:
            return False
        # ε_l = Δê_l − Δe_l;  event when ‖ε_l‖ ≥ c0 + σ e^{−γ (t − t_s)}   (10)-(11)
        hx, hy, hz = self.delta_e_hat.tolist()
        ex, ey, ez = hx - delta_e[0], hy - delta_e[1], hz - delta_e[2]
        eps = math.sqrt(ex * ex + ey * ey + ez * ez)
        ref = t_s if self.params.reset_on_cruise else 0.0
        return eps >= comm_threshold(t, ref, self.params)

    def fire(self, t: float, delta_e: Vec3Like) -> None:
        """Record an event: ``Δê_l := Δe_l``."""
        self.delta_e_hat = np.array(delta_e, dtype=float)
        self.t_event = t
        self.events += 1


# --------------------------------------------------------------------------------------
# The predictive (model-based) family: docs/PREDICTIVE.md
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PredictiveParams:
    """Parameters of the predictive trigger (docs/PREDICTIVE.md §2–§6).

    Lengths are fractions of the robot's incoming link length ``d`` (so one parameter set
    fits any tree); times are seconds.

    Attributes
    ----------
    rho : float
        ``ρ ≥ 0``: deviation rule, an event when the link error is off the held command's
        prediction by more than ``ρ ‖Δê‖ + c`` (§3).
    floor : float
        ``c / d``: absolute part of the link-error rules, a fraction of ``d``.
    pred : float
        ``θ_p / d``: prediction-error threshold, a fraction of ``d`` (§2).
    heartbeat_s : float
        Longest silence in cruise mode, s (§5; ``inf`` = none).
    lam : float
        ``λ > 0``: decay rate of the dynamic variable η, 1/s (§4).
    theta : float
        ``θ > 0``: weight of the dynamic variable, s (``inf`` = the static rule, §4).
    cmd_deadband : float
        Avoidance mode: a new command (and state) when the control law's output moves
        this far from the held command, m/s (§6; 0 = every tick, as the paper).
    drift_gain : float
        ``g ∈ [0, 1]``: gain of the drift (current) estimate updated at each broadcast
        from the prediction's own error (§7; 0 = no drift model, the broadcast velocity
        is the command).
    drift_min_s : float
        Shortest interval between two broadcasts that updates the drift estimate, s.
    lag_tau : float or None
        Thruster time constant of the sender's model, s (§2; 0 = no lag model; None =
        the scenario's ``physics.actuator_tau``, filled in by ``Scenario.controller``).
    plans : bool
        Broadcast plans (§11): a cruise event's state carries when its correction ends
        and the parent's own planned changes; the correction then ends without a
        message and receivers follow the plan. False: the states of §2–§6 alone.
    settle_s : float or None
        With plans, once a plan is done: re-plan when the residual's integral reaches
        ``settle_s · c`` (a residual of ``c`` is tolerated ``settle_s`` s, one of ``c/k``
        ``k · settle_s``; §11). None: a residual below ``c`` is tolerated until the
        heartbeat.
    pred_filter_s : float
        Time constant of a first-order low-pass filter on the prediction error before
        the prediction rule compares it with ``θ_p``, s (§13; 0 = unfiltered). Noise of
        the position estimate averages out; a real departure from the model persists.
    bias_budget : float or None
        Bias rule (§14): an event when the integral of the prediction error's *vector*
        since the last broadcast, or of the link error's deviation from the plan's model
        since the plan was done, reaches ``bias_budget · d`` in norm (m·s). A standing
        residual ``r`` below every threshold is then removed after ``bias_budget · d / r``
        s; zero-mean noise of the estimate integrates only like a random walk. None: off.
    bias_pred : bool
        The bias rule integrates the prediction error too (§14); False: the link
        residual alone (a drift of the prediction, e.g. a current estimate converging,
        is then left to the prediction rule).
    rest_s : float or None
        Rest rule (§14): once the robot and its parent are at rest (both broadcast plans
        ended at zero velocity, no current in the model), one cruise event ``rest_s`` s
        after the later of its own last broadcast and its parent's last state, and one
        more after each new parent state: it re-plans on the residual and re-anchors
        its state on its position. None: off.
    area_s : float
        Cost-area rules (§15): an event when the integral since the last broadcast of
        the prediction error reaches ``area_s · θ_p``, or that of the link error's
        deviation from the plan's model reaches ``area_s · c`` (a deviation of the
        threshold's size tolerated ``area_s`` s, a smaller one longer, a larger one
        less). 0: off (the instantaneous thresholds alone).
    area_deadband : float
        ``q ∈ [0, 1)``: the area rules integrate only the part of each deviation above
        ``q`` times its threshold (§15), so the position estimate's noise does not add
        up to an event. 0: the whole deviation.
    area_sigma_k : float
        ``k ≥ 0``: a dead band sized from the position estimate's own uncertainty: the
        area rules integrate only the part of each deviation above ``k σ``, ``σ`` the
        standard deviation the robot's Kalman filter reports (``sqrt(trace P)``, passed
        each tick; §15). With ``area_deadband`` too, the larger band applies. 0, or
        ``σ`` unknown (None: noise-free fixes): no such band. Default 1.
    heartbeat_backoff : float
        ``≥ 1``: each cruise heartbeat that follows a heartbeat multiplies the next
        silence allowed by this factor, up to ``heartbeat_max_s``; any other event resets
        it to ``heartbeat_s`` (§5). 1: a fixed heartbeat.
    heartbeat_max_s : float
        Longest silence the back-off reaches, s.
    """

    rho: float = 0.5
    floor: float = 0.02
    pred: float = 0.02
    heartbeat_s: float = 10.0
    lam: float = 1.0
    theta: float = math.inf
    cmd_deadband: float = 0.02
    drift_gain: float = 0.0
    drift_min_s: float = 0.5
    lag_tau: float | None = None
    plans: bool = True
    settle_s: float | None = 1.0
    pred_filter_s: float = 0.0
    bias_budget: float | None = None
    bias_pred: bool = True
    rest_s: float | None = None
    area_s: float = 0.25
    area_deadband: float = 0.0
    area_sigma_k: float = 1.0
    heartbeat_backoff: float = 1.0
    heartbeat_max_s: float = 60.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.drift_gain <= 1.0:
            raise ConfigError(f"trigger.predictive.drift_gain: expected in [0, 1], "
                              f"got {self.drift_gain}")
        if self.lag_tau is not None and not (self.lag_tau >= 0 and math.isfinite(self.lag_tau)):
            raise ConfigError(f"trigger.predictive.lag_tau: expected a finite value >= 0, "
                              f"got {self.lag_tau}")
        if not (self.drift_min_s >= 0 and math.isfinite(self.drift_min_s)):
            raise ConfigError(f"trigger.predictive.drift_min_s: expected a finite value "
                              f">= 0, got {self.drift_min_s}")
        for name in ("rho", "floor", "pred", "cmd_deadband", "pred_filter_s", "area_s",
                     "area_sigma_k"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ConfigError(f"trigger.predictive.{name}: expected a finite value >= 0, "
                                  f"got {v}")
        if self.settle_s is not None and not self.settle_s > 0:
            raise ConfigError(f"trigger.predictive.settle_s: expected > 0 or null, "
                              f"got {self.settle_s}")
        if self.bias_budget is not None and not (self.bias_budget > 0
                                                 and math.isfinite(self.bias_budget)):
            raise ConfigError(f"trigger.predictive.bias_budget: expected a finite value > 0 "
                              f"or null, got {self.bias_budget}")
        if self.rest_s is not None and not (self.rest_s > 0 and math.isfinite(self.rest_s)):
            raise ConfigError(f"trigger.predictive.rest_s: expected a finite value > 0 or "
                              f"null, got {self.rest_s}")
        if not 0.0 <= self.area_deadband < 1.0:
            raise ConfigError(f"trigger.predictive.area_deadband: expected in [0, 1), "
                              f"got {self.area_deadband}")
        if not (self.heartbeat_backoff >= 1.0 and math.isfinite(self.heartbeat_backoff)):
            raise ConfigError(f"trigger.predictive.heartbeat_backoff: expected a finite "
                              f"value >= 1, got {self.heartbeat_backoff}")
        if self.heartbeat_backoff > 1.0 and not self.heartbeat_max_s >= self.heartbeat_s:
            raise ConfigError(f"trigger.predictive.heartbeat_max_s: expected >= heartbeat_s "
                              f"({self.heartbeat_s}), got {self.heartbeat_max_s}")
        for name in ("heartbeat_s", "lam", "theta"):
            v = getattr(self, name)
            if not v > 0:
                raise ConfigError(f"trigger.predictive.{name}: expected > 0, got {v}")
        if self.floor == 0 and self.pred == 0:
            raise ConfigError("trigger.predictive: floor and pred both 0 would fire on every "
                              "tick; give one of them a value > 0")


def _norm3(x: float, y: float, z: float) -> float:
    return math.sqrt(x * x + y * y + z * z)


class PredictiveTrigger:
    """Model-based communication trigger of one robot (docs/PREDICTIVE.md).

    The robot's receivers (its children, and its parent in avoidance mode) predict it
    from its last broadcast ``(t_k, p_k, u_k, A_k, B_k)`` as ``p_k + u_k (t − t_k)``
    (:meth:`NeighbourState.position_at <swarm.control.controller.NeighbourState>`). This
    object keeps that broadcast and evaluates, every tick, the rules that decide a new
    one. It is pure: no clock, no I/O.

    Parameters
    ----------
    params : PredictiveParams
    d : float
        The robot's incoming link length, m (scales the thresholds).
    child_d : float
        Longest outgoing link, m (0 for a leaf): a change of the broadcast angles moves a
        child's desired position by up to ``child_d`` times the angle change.
    max_speed : float
        The robot's speed limit, m/s (saturates a planned command, §11).

    Attributes
    ----------
    t_k : float
        Time of the last broadcast, s (−inf before the first).
    p_k, u_k : tuple of float
        Position and velocity of the last broadcast.
    A_k, B_k : float
        Angles of the last broadcast, rad.
    delta_e_hat : ndarray, shape (3,)
        ``Δê``: link error at the last event (held by the cruise law (12)).
    eta : float
        Girard's dynamic variable ``η ≥ 0``, m.
    reasons : dict of str to int
        How many broadcasts each rule caused.
    """

    REASONS = ("first", "mode", "prediction", "angles", "link", "area", "settle", "bias", "rest",
               "parent", "arrival", "growth", "heartbeat", "command", "period")

    def __init__(self, params: PredictiveParams, d: float, child_d: float = 0.0,
                 max_speed: float = math.inf) -> None:
        if not d > 0:
            raise ConfigError(f"predictive trigger: link length must be > 0, got {d}")
        self.params = params
        self.d = d
        self.child_d = child_d
        self.c = params.floor * d            # c of the link-error rule, m
        self.theta_p = params.pred * d       # θ_p, m
        self.t_k = -math.inf
        self.p_k: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.u_k: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.A_k = 0.0
        self.B_k = 0.0
        self.delta_e_hat: FloatArray = np.zeros(3)
        self.held_norm = 0.0                 # ‖Δê‖
        self.w: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.s_star = math.inf               # time from t_k to the model's closest approach
        self.eta = 0.0
        self.drift: tuple[float, float, float] = (0.0, 0.0, 0.0)   # d̂, m/s (§7)
        self.tau = params.lag_tau or 0.0
        self.lag_k: tuple[float, float, float] = (0.0, 0.0, 0.0)   # l_k, m (§2)
        self.plan: Plan = ()                 # breakpoints after t_k of the broadcast (§11)
        self.residual_area = 0.0             # ∫ residual dt since the plan was done, m·s
        self.settle_due = False
        self.u_cmd: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the command at t_k
        self.cmd_plan: Plan = ()             # its planned changes (§11)
        self.max_speed = max_speed
        self.current: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ĉ, set by the robot
        self.events = 0
        self.reasons = dict.fromkeys(self.REASONS, 0)
        self._err_f: tuple[float, float, float] = (0.0, 0.0, 0.0)   # filtered error (§13)
        self._err_t = -math.inf                  # its time
        self.bias_pred: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ∫ (p̂ − m) dt (§14)
        self.bias_link: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ∫ (Δe − Δe_m) dt
        self.last_reason: str | None = None     # the rule of the last broadcast
        self.area_pred = 0.0                 # ∫ prediction error dt since t_k, m·s (§15)
        self.area_link = 0.0                 # ∫ ‖Δe − Δe_m‖ dt since t_k, m·s (§15)
        self.silence_s = params.heartbeat_s  # the heartbeat's current bound (§5)

    # -- the rules ------------------------------------------------------------------
    def model_position(self, t: float) -> tuple[float, float, float]:
        """Where the sender's model puts it at ``t``: the receivers' extrapolation
        ``p_k + u_k (t − t_k)`` (with plans, the plan's integral, §11) plus the thruster
        lag's known transient ``l_k e^{−(t − t_k)/τ}`` (§2; zero without a lag model),
        plus ``ĉ (t − t_k)`` when the robot estimates a current ``ĉ`` (:attr:`current`,
        §2): its receivers, in the same water, add theirs to its extrapolation."""
        s = t - self.t_k
        (x, y, z), (ux, uy, uz), (lx, ly, lz) = self.p_k, self.u_k, self.lag_k
        if self.plan:
            x, y, z = advance(self.t_k, (x, y, z), (ux, uy, uz), self.plan, t)
            ux = uy = uz = 0.0
        cx, cy, cz = self.current
        if cx or cy or cz:              # receivers in the same water add their ĉ (t − t_k)
            x, y, z = x + cx * s, y + cy * s, z + cz * s
        if self.tau > 0.0 and (lx or ly or lz):
            f = math.exp(-s / self.tau)
            return x + ux * s + lx * f, y + uy * s + ly * f, z + uz * s + lz * f
        return x + ux * s, y + uy * s, z + uz * s

    def prediction_error(self, t: float, p: tuple[float, float, float]) -> float:
        """``‖p(t) − model(t)‖``: how far the sender is off its model, m (§2).

        The receivers' own extrapolation differs from the model only by the lag transient,
        which decays with ``τ``.
        """
        mx, my, mz = self.model_position(t)
        return _norm3(p[0] - mx, p[1] - my, p[2] - mz)

    def _rule_prediction_error(self, t: float, p: tuple[float, float, float]) -> float:
        """The prediction error the prediction rule compares with ``θ_p``: as is, or
        low-passed with time constant ``pred_filter_s`` (§13), the filter restarting at
        zero at each broadcast (the model then starts where the robot is)."""
        tf = self.params.pred_filter_s
        if tf <= 0.0:
            return self.prediction_error(t, p)
        mx, my, mz = self.model_position(t)
        ex, ey, ez = p[0] - mx, p[1] - my, p[2] - mz
        fx, fy, fz = self._err_f
        if t > self._err_t:
            a = 1.0 - math.exp(-(t - self._err_t) / tf)
            fx, fy, fz = fx + a * (ex - fx), fy + a * (ey - fy), fz + a * (ez - fz)
            self._err_f, self._err_t = (fx, fy, fz), t
        return _norm3(fx, fy, fz)

    def angle_error(self, A: float, B: float) -> float:
        """Largest displacement of a child's desired position since the broadcast, m."""
        return self.child_d * (abs(_wrap(A - self.A_k)) + abs(B - self.B_k))

    def model_error(self, t: float) -> tuple[float, float, float]:
        """The link error the held control predicts: ``Δê + w (t − t_k)``, m (§3).

        ``w = u_k − v_ff`` is the rate at which the held command closes the error while
        the parent moves as its last broadcast says.
        """
        s = t - self.t_k
        (hx, hy, hz), (wx, wy, wz) = self.delta_e_hat.tolist(), self.w
        if self.params.plans:
            # §11: the correction w runs for s* through the thruster lag, then stops
            g = _lagged(s, self.tau) - _lagged(s - self.s_star, self.tau)
            return hx + wx * g, hy + wy * g, hz + wz * g
        return hx + wx * s, hy + wy * s, hz + wz * s

    def link_budget(self, t: float) -> float:
        """Deviation rule's budget ``ρ ‖Δê‖ + c``, or only the floor ``c`` once the plan
        is done (§3, §11), m."""
        if self.plan_done(t):
            return self.c
        return self.params.rho * self.held_norm + self.c

    def link_deviation(self, t: float, delta_e: tuple[float, float, float]) -> float:
        """``‖Δe − Δe_m(t)‖``: the link error's deviation from the held command's model, m."""
        mx, my, mz = self.model_error(t)
        return _norm3(delta_e[0] - mx, delta_e[1] - my, delta_e[2] - mz)

    def link_margin(self, t: float, delta_e: tuple[float, float, float]) -> float:
        """Deviation rule's margin ``ρ ‖Δê‖ + c − ‖Δe − Δe_m(t)‖`` (< 0: violated), m (§3)."""
        return self.link_budget(t) - self.link_deviation(t, delta_e)

    def plan_done(self, t: float) -> bool:
        """With plans, the correction of the last cruise event is over, its lag transient
        decayed (``t − t_k ≥ s* + 3τ``, §11); always False without plans."""
        return self.params.plans and t - self.t_k >= self.s_star + 3.0 * self.tau

    def link_due(self, t: float, delta_e: tuple[float, float, float], dt: float) -> bool:
        """The deviation rule, static or dynamic (Girard), advancing η by ``dt`` (§3–§4).

        Static (``θ = inf``): an event when the margin ``m`` is < 0. Dynamic:
        ``η̇ = −λ η + m`` (explicit Euler, η clipped at 0), an event when ``η + θ m < 0``:
        the margin may go negative for a while, paid for by what it saved before.
        """
        m = self.link_margin(t, delta_e)
        settle = self.params.settle_s
        if settle is not None and self.plan_done(t):
            # §11: the plan is done; a residual below the floor is tolerated for a time
            # inversely proportional to its size: its integral may reach settle · c
            self.residual_area += (self.c - m) * dt
            self.settle_due = self.residual_area >= settle * self.c
        if math.isinf(self.params.theta):
            return m < 0.0
        due = self.eta + self.params.theta * m < 0.0
        self.eta = max(0.0, self.eta + dt * (-self.params.lam * self.eta + m))
        return due

    def bias_due(self, t: float, p: tuple[float, float, float],
                 delta_e: tuple[float, float, float], dt: float) -> bool:
        """The bias rule (§14), advancing its two integrals by ``dt``: True when
        ``‖∫_{t_k}^t (p̂ − m) ds‖`` (the prediction error since the broadcast; not with
        ``bias_pred`` False) or, once the plan is done, ``‖∫ (Δe − Δe_m) ds‖`` (the
        link error's deviation from the plan's model) reaches ``bias_budget · d``. Off
        (always False) with ``bias_budget`` None."""
        budget = self.params.bias_budget
        if budget is None or self.t_k == -math.inf:
            return False
        lim = budget * self.d
        due = False
        if self.params.bias_pred:
            mx, my, mz = self.model_position(t)
            bx, by, bz = self.bias_pred
            bx, by, bz = bx + (p[0] - mx) * dt, by + (p[1] - my) * dt, bz + (p[2] - mz) * dt
            self.bias_pred = (bx, by, bz)
            due = _norm3(bx, by, bz) >= lim
        if self.plan_done(t):
            ex, ey, ez = self.model_error(t)
            lx, ly, lz = self.bias_link
            lx, ly, lz = (lx + (delta_e[0] - ex) * dt, ly + (delta_e[1] - ey) * dt,
                          lz + (delta_e[2] - ez) * dt)
            self.bias_link = (lx, ly, lz)
            due = due or _norm3(lx, ly, lz) >= lim
        return due

    def at_rest(self, t: float) -> bool:
        """The robot's receivers see it at rest from ``t`` on (§14): plans on, the plan
        done, no breakpoint of its broadcast plan after ``t``, its broadcast velocity
        then zero and no current in its model."""
        if not (self.params.plans and self.plan_done(t)):
            return False
        if any(b[0] > t for b in self.plan) or any(self.current):
            return False
        return _norm3(*velocity_at(self.u_k, self.plan, t)) <= 1e-12

    def arrived(self, t: float) -> bool:
        """Arrival rule: the held command has closed the held error (``t − t_k ≥ s*``)
        and that error was larger than ``c`` (§3). Never with plans (§11): the plan ends
        the correction itself."""
        if self.params.plans:
            return False
        return self.held_norm > self.c and t - self.t_k >= self.s_star

    def grown(self, delta_e: tuple[float, float, float]) -> bool:
        """Growth rule: ``‖Δe‖ ≥ ‖Δê‖ + c`` (§3)."""
        return _norm3(*delta_e) >= self.held_norm + self.c

    def cruise_reason(self, t: float, p: tuple[float, float, float],
                      delta_e: tuple[float, float, float], A: float, B: float,
                      dt: float, sigma: float | None = None) -> str | None:
        """Which rule fires this cruise tick (None: stay silent).

        ``sigma``: the position estimate's standard deviation, m (None: unknown), for
        the area rules' dead band (:meth:`area_due`).

        Order: first broadcast, prediction error ≥ θ_p (§2), angles (§2), link error
        (§3–§4), settle (§11), area (§15), bias (§14), arrival, growth (§3), heartbeat
        (§5). The link and bias rules are evaluated every tick (η and the bias integrals
        integrate).
        """
        link = self.link_due(t, delta_e, dt)
        bias = self.bias_due(t, p, delta_e, dt)
        if self.t_k == -math.inf:
            return "first"
        if self._rule_prediction_error(t, p) >= self.theta_p:
            return "prediction"
        if self.child_d > 0 and self.angle_error(A, B) >= self.theta_p:
            return "angles"
        if link:
            return "link"
        if self.settle_due:
            return "settle"
        if self.area_due(t, p, delta_e, dt, sigma):
            return "area"
        if bias:
            return "bias"
        if self.arrived(t):
            return "arrival"
        if self.grown(delta_e):
            return "growth"
        if t - self.t_k >= self.silence_s:
            return "heartbeat"
        return None

    def area_due(self, t: float, p: tuple[float, float, float],
                 delta_e: tuple[float, float, float], dt: float,
                 sigma: float | None = None) -> bool:
        """The cost-area rules (§15), advancing their integrals by ``dt``.

        ``∫ ‖p̂ − m‖ dt ≥ area_s · θ_p`` (what the receivers' extrapolation of the robot
        has been off since the broadcast; low-passed as the prediction rule's with
        ``pred_filter_s``) or ``∫ ‖Δe − Δe_m‖ dt ≥ area_s · b`` (what the
        link error has been off the plan's model), ``b`` the deviation rule's budget:
        ``ρ ‖Δê‖ + c``, or ``c`` once a plan's correction is done (:meth:`link_budget`).
        For a deviation growing at rate
        ``v`` the rule fires after ``√(2 area_s θ / v)``, at a deviation ``√(2 area_s θ v)``:
        the interval whose mean deviation plus the price of a message per second is
        least. Always False with ``area_s`` 0.

        Each deviation is integrated above a dead band: ``area_deadband`` times its
        threshold, or ``area_sigma_k · sigma`` if larger (:meth:`_noise_band`), so the
        estimate's noise does not add up to an event.
        """
        a = self.params.area_s
        if a <= 0.0 or self.t_k == -math.inf:
            return False
        # the link budget is the deviation rule's, so a large transient does not fire on
        # every mm
        budget = self.link_budget(t)
        q = self.params.area_deadband       # what is integrated: the part above q·threshold
        band = self._noise_band(sigma)      # ... or above k·σ, the estimate's noise
        e_p = self._rule_prediction_error(t, p)                    # filtered as the rule's
        self.area_pred += max(0.0, e_p - max(q * self.theta_p, band)) * dt
        dev = self.link_deviation(t, delta_e)
        self.area_link += max(0.0, dev - max(q * budget, band)) * dt
        return self.area_pred >= a * self.theta_p or self.area_link >= a * budget

    def _noise_band(self, sigma: float | None) -> float:
        """The area rules' uncertainty dead band ``area_sigma_k · σ``, m (§15): 0 when
        ``σ`` is unknown (None) or the rule is off; a negative or non-finite ``σ`` is a
        ValueError (a broken filter, not a reason to integrate nothing or everything)."""
        k = self.params.area_sigma_k
        if sigma is None or k == 0.0:
            return 0.0
        if not (sigma >= 0.0 and math.isfinite(sigma)):
            raise ValueError(f"area rules: the estimate's sigma must be finite and >= 0, "
                             f"got {sigma}")
        return k * sigma

    def avoidance_reason(self, t: float, p: tuple[float, float, float], A: float, B: float,
                         u_new: tuple[float, float, float],
                         u_held: tuple[float, float, float]) -> str | None:
        """Which rule fires this avoidance tick (None: hold command, send nothing).

        The control law (13) is evaluated every tick, but the command and the state go
        out only when its output moved ``cmd_deadband`` from the held command, or when
        the receivers' prediction (or the angles they derive from) is off (§6).
        """
        if self.t_k == -math.inf:
            return "first"
        du = _norm3(u_new[0] - u_held[0], u_new[1] - u_held[1], u_new[2] - u_held[2])
        if du >= self.params.cmd_deadband:
            return "command"
        if self._rule_prediction_error(t, p) >= self.theta_p:
            return "prediction"
        if self.child_d > 0 and self.angle_error(A, B) >= self.theta_p:
            return "angles"
        if t - self.t_k >= self.params.heartbeat_s:
            return "heartbeat"
        return None

    def fire(self, t: float, p: tuple[float, float, float], u: tuple[float, float, float],
             A: float, B: float, reason: str,
             delta_e: tuple[float, float, float] | None = None,
             v_ff: tuple[float, float, float] = (0.0, 0.0, 0.0),
             ff_now: tuple[float, float, float] | None = None,
             ff_plan: Plan = ()) -> None:
        """Record a broadcast: what the receivers now predict from.

        ``u`` is the command; the broadcast velocity is ``u_k = u + d̂`` (§7), with the
        drift estimate ``d̂`` first corrected by the prediction's error over the interval
        that ends here: ``d̂ += g (p − p_k − u_k (t − t_k)) / (t − t_k)`` when that interval
        is at least ``drift_min_s``. With ``delta_e`` (a cruise event): ``Δê := Δe`` and
        the model of §3 restarts from it, with ``w = u − v_ff``. With plans (§11),
        ``ff_now`` and ``ff_plan`` are the feedforward's velocity now and its planned
        changes (the parent's plan), and the broadcast plan is built from them.
        """
        g, s = self.params.drift_gain, t - self.t_k
        first = not math.isfinite(s)
        if g > 0.0 and not first and s >= max(self.params.drift_min_s, 1e-9):
            (mx, my, mz), (dx, dy, dz) = self.model_position(t), self.drift
            self.drift = (dx + g * (p[0] - mx) / s, dy + g * (p[1] - my) / s,
                          dz + g * (p[2] - mz) / s)
        dx, dy, dz = self.drift
        u_k = (float(u[0]) + dx, float(u[1]) + dy, float(u[2]) + dz)
        # before its first broadcast the robot held still (it waited for its parent)
        v_old = (0.0, 0.0, 0.0) if first else velocity_at(self.u_k, self.plan, t)
        self.u_cmd, self.cmd_plan, self.plan = (float(u[0]), float(u[1]), float(u[2])), (), ()
        # Thruster lag (§2): the velocity goes from the old broadcast one v to u_k with
        # time constant τ, so the position runs (v − u_k) τ (1 − e^{−s/τ}) off the line
        # p + u_k s. Broadcast the asymptote's anchor p + (v − u_k) τ; the model keeps
        # the transient l_k = −(v − u_k) τ.
        ox, oy, oz = ((v_old[0] - u_k[0]) * self.tau, (v_old[1] - u_k[1]) * self.tau,
                      (v_old[2] - u_k[2]) * self.tau)
        self.t_k = t
        self._err_f, self._err_t = (0.0, 0.0, 0.0), t
        self.residual_area, self.settle_due = 0.0, False
        self.bias_pred = self.bias_link = (0.0, 0.0, 0.0)
        self.area_pred = self.area_link = 0.0
        hb, f = self.params.heartbeat_s, self.params.heartbeat_backoff
        self.silence_s = (min(self.silence_s * f, self.params.heartbeat_max_s)
                          if reason == "heartbeat" and f > 1.0 else hb)
        self.p_k = (float(p[0]) + ox, float(p[1]) + oy, float(p[2]) + oz)
        self.lag_k = (-ox, -oy, -oz)
        self.u_k = u_k
        self.A_k, self.B_k = A, B
        if delta_e is not None:
            hx, hy, hz = (float(delta_e[0]), float(delta_e[1]), float(delta_e[2]))
            self.delta_e_hat = np.array((hx, hy, hz))
            self.held_norm = _norm3(hx, hy, hz)
            wx, wy, wz = u[0] - v_ff[0], u[1] - v_ff[1], u[2] - v_ff[2]
            self.w = (float(wx), float(wy), float(wz))
            w2 = wx * wx + wy * wy + wz * wz
            # closest approach of Δê + w s to 0: s* = −(Δê · w) / ‖w‖²
            self.s_star = (-(hx * wx + hy * wy + hz * wz) / w2) if w2 > 1e-18 else math.inf
            if self.s_star <= 0.0:
                self.s_star = math.inf
            if self.params.plans and w2 <= 1e-18:
                self.s_star = 0.0               # §11: nothing to correct: the plan is done
            if self.params.plans and ff_now is not None:
                self._plan(t, ff_now, ff_plan)
        self.events += 1
        self.last_reason = reason
        self.reasons[reason] = self.reasons.get(reason, 0) + 1


    # -- plans (§11) ------------------------------------------------------------------
    def planned_command(self, t: float) -> tuple[float, float, float]:
        """The command the last cruise event planned for ``t`` (§11), m/s."""
        return velocity_at(self.u_cmd, self.cmd_plan, t)

    def _plan(self, t: float, ff_now: tuple[float, float, float], ff_plan: Plan) -> None:
        """The command plan of a cruise event and the plan its state broadcasts (§11).

        The command is the feedforward previewed by τ (the parent's planned changes
        ``t_i`` become command changes at ``t_i − τ``) plus the correction ``w`` until
        ``t + s*``, saturated like the law. The broadcast plan is the command plan ``τ``
        later (what the velocity does through the lag) plus the drift estimate ``d̂``.
        """
        (wx, wy, wz), tau = self.w, self.tau
        t_end = t + self.s_star
        times = sorted({bp[0] - tau for bp in ff_plan if bp[0] - tau > t}
                       | ({t_end} if t < t_end < math.inf else set()))[:MAX_BREAKPOINTS]
        vmax = self.max_speed
        cmd: list[Breakpoint] = []
        for tc in times:
            fx, fy, fz = velocity_at(ff_now, ff_plan, tc + tau)
            on = tc < t_end
            cmd.append((tc, *saturate_xyz(fx + wx * on, fy + wy * on, fz + wz * on, vmax)))
        dx, dy, dz = self.drift
        self.cmd_plan = tuple(cmd)
        plan: list[Breakpoint] = []
        for tc, vx, vy, vz in cmd:
            tb = tc + tau
            if plan and not tb > plan[-1][0]:
                # two command changes closer than the rounding of ``+ τ``: one instant on
                # the wire (whose times strictly increase); the later velocity holds from
                # it, as velocity_at and advance read the pair
                plan.pop()
            plan.append((tb, vx + dx, vy + dy, vz + dz))
        self.plan = tuple(plan)


def _lagged(s: float, tau: float) -> float:
    """Displacement of a unit velocity step at ``s = 0`` through a first-order lag of
    time constant ``τ``: ``s − τ (1 − e^{−s/τ})`` for ``s > 0``, else 0."""
    if s <= 0.0:
        return 0.0
    if tau <= 0.0:
        return s
    return s - tau * (1.0 - math.exp(-s / tau))


def _wrap(a: float) -> float:
    """An angle difference into (−π, π]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
