"""The dual event trigger: mode trigger (8)–(9) and communication trigger (10)–(11).

Mode trigger (SPEC §5): avoidance mode iff ``‖F_i^o‖ > δ``, evaluated every control
tick. Strict inequality: with the experiment's δ = 0, "≥" would mean permanent avoidance.

Communication trigger (SPEC §6), cruise mode only: with ``Δê_l`` the link error held
since the last event and ``ε_l = Δê_l − Δe_l``, an event occurs when

    ‖ε_l‖ ≥ c0 + σ e^{−γ (t − t_s)}.

Deviations from the paper, both configurable: the floor ``c0`` (paper: 0) keeps
localization noise from firing events forever once the exponential has decayed, and
``t_s`` is the time of the last switch into cruise mode (paper: 0) so a late avoidance
episode is not followed by near-continuous events. ``min_interval`` is an optional Zeno
guard. The baselines the runtime compares against are the same trigger with
``policy="continuous"`` (an event every tick) or ``"periodic"`` (every ``period`` s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm.control.vectors import Vec3Like
from swarm.errors import ConfigError

__all__ = [
    "CommTrigger",
    "ModeTrigger",
    "TriggerParams",
    "comm_threshold",
    "parse_policy",
]

Policy = Literal["event", "continuous", "periodic"]


def parse_policy(spec: str) -> tuple[Policy, float]:
    """Parse ``event`` | ``continuous`` | ``periodic:SECONDS`` into (policy, period)."""
    if spec == "event":
        return "event", 0.0
    if spec == "continuous":
        return "continuous", 0.0
    if spec.startswith("periodic:"):
        try:
            period = float(spec.split(":", 1)[1])
        except ValueError:
            period = float("nan")
        if not (period > 0 and math.isfinite(period)):
            raise ConfigError(f"trigger: expected periodic:SECONDS with SECONDS > 0, got {spec!r}")
        return "periodic", period
    raise ConfigError(f"trigger: expected event, continuous or periodic:SECONDS, got {spec!r}")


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
    """

    sigma: float
    gamma: float
    c0: float = 0.0
    reset_on_cruise: bool = True
    min_interval: float = 0.0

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
        # eq. (8)-(9): avoidance iff ‖F_i^o‖ − δ > 0 (strict, SPEC §5)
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
        self.delta_e_hat = np.zeros(3)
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
