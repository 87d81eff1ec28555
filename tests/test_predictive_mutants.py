"""Unit tests of :class:`PredictiveTrigger`'s rules, written against surviving mutants.

``tests/test_predictive.py`` checks the predictive trigger through the engine (savings,
errors, reasons); the mutation run of ``swarm/control/trigger.py`` (docs/MUTATION.md)
showed that the rules' boundaries and the broadcast model's components were left
open: a ``≥`` turned into ``>``, a ``+`` into a ``−`` on one axis, the drift estimate
divided where it multiplies. Every case here is a hand-made 3-D broadcast whose expected
values are computed in the test from docs/PREDICTIVE.md §2–§7 with all three components
distinct, and, for the boundaries, exactly representable numbers that put the rule on
its threshold.
"""

from __future__ import annotations

import math

import pytest

from swarm.control.trigger import (
    CommTrigger,
    ModeTrigger,
    PredictiveParams,
    PredictiveTrigger,
    TriggerParams,
    parse_policy,
)
from swarm.errors import ConfigError


def _trigger(child_d: float = 0.0, **kw) -> PredictiveTrigger:
    # the rules of docs/PREDICTIVE.md §2-§7, without plans (§11: tests/test_plan.py)
    params = dict(rho=0.5, floor=0.25, pred=0.25, heartbeat_s=10.0, lag_tau=0.0, plans=False)
    params.update(kw)
    return PredictiveTrigger(PredictiveParams(**params), 1.0, child_d)   # d = 1: c = θ_p = 0.25


def _fired(child_d: float = 0.0, **kw) -> PredictiveTrigger:
    """Broadcast at t = 0 from p = (1, 2, 3), still, angles (0, 0), Δê = 0, w = 0."""
    trig = _trigger(child_d, **kw)
    trig.fire(0.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, "first", (0.0, 0.0, 0.0))
    return trig


def test_first_broadcast_and_the_reason_names() -> None:
    """Before any broadcast both rule sets answer ``"first"``, whatever else holds;
    the reasons are the documented strings.

    Kills: ``t_k == +inf`` in ``avoidance_reason`` (the fresh trigger would answer
    "heartbeat"), and every ``"XX…XX"`` / upper-case mutant of "first", "prediction",
    "angles", "heartbeat" in ``avoidance_reason``.
    """
    trig = _trigger(child_d=0.5)
    hold = (0.1, 0.2, 0.3)
    assert trig.avoidance_reason(0.0, (1.0, 2.0, 3.0), 0.0, 0.0, hold, hold) == "first"
    assert trig.cruise_reason(0.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.05) == "first"
    trig = _fired(child_d=0.5)
    assert trig.avoidance_reason(1.0, (1.0, 2.0, 3.25), 0.0, 0.0, hold, hold) == "prediction"
    assert trig.avoidance_reason(1.0, (1.0, 2.0, 3.0), 0.0, 0.5, hold, hold) == "angles"
    assert trig.avoidance_reason(10.0, (1.0, 2.0, 3.0), 0.0, 0.0, hold, hold) == "heartbeat"


def test_avoidance_rules_on_their_thresholds() -> None:
    """Avoidance mode, each rule exactly on its threshold (fires: the rules are ``≥``),
    and just below it (silent). θ_p = 0.25 m, child_d = 0.5 m, heartbeat 10 s; the held
    and new commands are equal with a non-zero z (no command change).

    Kills: ``du`` with ``u_new[2] + u_held[2]`` (a command change seen where there is
    none), ``prediction_error > θ_p``, ``angle_error > θ_p``, ``child_d > 0 or ...``,
    ``child_d > 1``, ``t − t_k > heartbeat_s``.
    """
    trig = _fired(child_d=0.5)
    hold = (0.1, 0.2, 0.3)
    here = (1.0, 2.0, 3.0)
    assert trig.avoidance_reason(1.0, here, 0.0, 0.0, hold, hold) is None
    # prediction error ‖(1, 2, 3.25) − (1, 2, 3)‖ = 0.25 = θ_p
    assert trig.avoidance_reason(1.0, (1.0, 2.0, 3.25), 0.0, 0.0, hold, hold) == "prediction"
    # angle error 0.5 · |0.5 − 0| = 0.25 = θ_p; 0.5 · 0.25 = 0.125 < θ_p
    assert trig.avoidance_reason(1.0, here, 0.0, 0.5, hold, hold) == "angles"
    assert trig.avoidance_reason(1.0, here, 0.0, 0.25, hold, hold) is None
    assert trig.avoidance_reason(10.0, here, 0.0, 0.0, hold, hold) == "heartbeat"
    assert trig.avoidance_reason(9.5, here, 0.0, 0.0, hold, hold) is None
    moved = (0.1, 0.2, 0.32)                       # ‖Δu‖ = 0.02 = the deadband
    assert trig.avoidance_reason(1.0, here, 0.0, 0.0, moved, hold) == "command"


def test_cruise_rules_on_their_thresholds() -> None:
    """Cruise mode: prediction error and angle error exactly θ_p fire; a leaf
    (child_d = 0) never fires on angles.

    Kills: ``prediction_error > θ_p``, ``angle_error > θ_p``, ``child_d > 1`` in
    ``cruise_reason``.
    """
    trig = _fired(child_d=0.5)
    zero = (0.0, 0.0, 0.0)
    assert trig.cruise_reason(1.0, (1.0, 2.0, 3.0), zero, 0.0, 0.0, 0.05) is None
    assert trig.cruise_reason(1.0, (1.0, 2.0, 3.25), zero, 0.0, 0.0, 0.05) == "prediction"
    assert trig.cruise_reason(1.0, (1.0, 2.0, 3.0), zero, 0.0, 0.5, 0.05) == "angles"
    leaf = _fired(child_d=0.0)
    assert leaf.cruise_reason(1.0, (1.0, 2.0, 3.0), zero, 3.0, 3.0, 0.05) is None


def test_angle_error_wraps_and_uses_the_held_angles() -> None:
    """``child_d (|wrap(A − A_k)| + |B − B_k|)`` with A_k = 0.1, B_k = 0.3: A − A_k = 4 rad
    wraps to 4 − 2π.

    Kills: ``abs(B + B_k)``, ``_wrap`` modulo ``3π`` (4 rad not wrapped).
    """
    trig = _trigger(child_d=2.0)
    trig.fire(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.1, 0.3, "first")
    assert trig.angle_error(0.1, 0.5) == pytest.approx(2.0 * 0.2, abs=1e-12)
    assert trig.angle_error(4.1, 0.3) == pytest.approx(2.0 * (2.0 * math.pi - 4.0), abs=1e-9)


def test_link_error_rules_on_their_thresholds() -> None:
    """Δê = (0, 0, 0.5) held (‖Δê‖ = 0.5), c = 0.25, ρ = 0.5: the deviation margin
    ``ρ‖Δê‖ + c − ‖Δe − Δe_m‖`` is exactly 0 for Δe = Δê + (0.5, 0, 0) (not an event: the
    rule is ``m < 0``, also in Girard's form with η = 0); growth fires at ‖Δe‖ = 0.75
    exactly; arrival needs ``‖Δê‖ > c`` strictly.

    Kills: ``m <= 0.0`` (static), ``η + θ m <= 0`` (dynamic), ``grown`` with ``>``,
    ``arrived`` with ``held_norm >= c``.
    """
    for theta in (math.inf, 2.0):                  # static rule, then Girard's (η = 0)
        trig = _trigger(theta=theta)
        trig.fire(0.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, "first", (0.0, 0.0, 0.5))
        assert trig.link_margin(1.0, (0.5, 0.0, 0.5)) == 0.0
        assert trig.link_due(1.0, (0.5, 0.0, 0.5), 0.05) is False
    trig = _fired()
    trig.fire(0.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, "link", (0.0, 0.0, 0.5))
    assert trig.grown((0.0, 0.0, 0.75)) is True
    assert trig.grown((0.0, 0.0, 0.7)) is False
    # ‖Δê‖ = 0.5 = c (floor 0.5): closing it (s* = 0.5 s) is no arrival
    trig = _trigger(floor=0.5)
    trig.fire(0.0, (1.0, 2.0, 3.0), (0.0, 0.0, -1.0), 0.0, 0.0, "first", (0.0, 0.0, 0.5))
    assert trig.s_star == 0.5
    assert trig.arrived(1.0) is False


def test_broadcast_model_of_a_cruise_event() -> None:
    """A cruise event with Δê = (0.1, 0.2, −0.3), u = (0.3, −0.2, 0.5), v_ff = (0.1, 0.1,
    0.2): w = u − v_ff = (0.2, −0.3, 0.3), ‖w‖² = 0.22, s* = −Δê·w/‖w‖² = 0.13/0.22 s;
    the modelled error 2 s later is Δê + 2w. Arrival exactly from s* on.

    Kills (``fire``): ``u[2] + v_ff[2]``, ``w2`` with ``− wz²``, ``s*`` with
    ``hy·wy − hz·wz``, ``s* <= 1`` reset to inf; (``model_error``) ``hy − wy s``,
    ``hz − wz s``.
    """
    trig = _trigger(floor=0.01)
    trig.fire(1.0, (0.0, 0.0, 0.0), (0.3, -0.2, 0.5), 0.0, 0.0, "first", (0.1, 0.2, -0.3),
              (0.1, 0.1, 0.2))
    assert trig.w == pytest.approx((0.2, -0.3, 0.3), abs=1e-12)
    assert trig.s_star == pytest.approx(0.13 / 0.22, rel=1e-12)
    assert trig.model_error(3.0) == pytest.approx((0.5, -0.4, 0.3), abs=1e-12)
    assert not trig.arrived(1.0 + 0.13 / 0.22 - 1e-6)
    assert trig.arrived(1.0 + 0.13 / 0.22 + 1e-9)


def test_error_orthogonal_to_the_held_command_never_arrives() -> None:
    """Δê = (1, 0, 0) and w = (0, 1, 0): the held command does not close the error
    (s* = −0/1 = −0.0), so s* is inf and the arrival rule never fires.

    Kills (``fire``): ``if s_star < 0.0`` (−0.0 kept: "arrived" at once),
    ``s_star = None`` (a crash in ``arrived``).
    """
    trig = _trigger(floor=0.01)
    trig.fire(0.0, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.0, 0.0, "first", (1.0, 0.0, 0.0))
    assert trig.s_star == math.inf
    assert trig.arrived(0.1) is False and trig.arrived(1e6) is False


def test_drift_estimate_and_broadcast_velocity() -> None:
    """Drift gain g = 0.5, shortest interval 0.5 s. Broadcast at t = 1 from (1, 2, 3)
    with u = (0.1, 0.2, 0.3); at t = 1.5 (exactly the shortest interval) the robot is at
    (1.1, 2.05, 3.2), off the model (1.05, 2.1, 3.15) by (0.05, −0.05, 0.05): the drift
    becomes d̂ = g (p − model) / s = (0.05, −0.05, 0.05) and the new broadcast velocity is
    u + d̂ (docs/PREDICTIVE.md §7).

    Kills (``fire``): ``s = t + t_k``, ``s > drift_min_s`` and ``max(…, 1.000000001)``
    (no update at the boundary), each component's ``dx − g…``, ``… * s``,
    ``p[1] + my``, ``p[2] + mz``, and ``u_k`` with ``u[0] − dx`` or ``u[2] − dz``.
    """
    trig = _trigger(drift_gain=0.5, drift_min_s=0.5)
    trig.fire(1.0, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), 0.0, 0.0, "first")
    assert trig.drift == (0.0, 0.0, 0.0)
    trig.fire(1.5, (1.1, 2.05, 3.2), (0.0, 0.0, 0.0), 0.0, 0.0, "prediction")
    assert trig.drift == pytest.approx((0.05, -0.05, 0.05), abs=1e-12)
    assert trig.u_k == pytest.approx((0.05, -0.05, 0.05), abs=1e-12)


def test_thruster_lag_anchor_and_transient() -> None:
    """Lag τ = 0.2 s. Second broadcast at t = 1 from p = (2, 3, 4): the velocity goes from
    the old u_k = (0.1, 0.2, 0.3) to (0.4, −0.1, 0.7), so o = (u_old − u_new) τ =
    (−0.06, 0.06, −0.08); the broadcast anchor is p + o, the transient l_k = −o, and the
    model at t = 1.2 is ``p_k + u_k s + l_k e^{−s/τ}`` (docs/PREDICTIVE.md §2).

    Kills (``fire``): the z offset with ``u_old[2] + u_new[2]``, ``p[1] − oy``,
    ``lag_k = (−ox, +oy, −oz)``; (``model_position``) ``y … − ly f``, ``z − uz s``,
    ``lz / f``.
    """
    trig = _trigger(lag_tau=0.2)
    trig.fire(0.0, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), 0.0, 0.0, "first")
    trig.fire(1.0, (2.0, 3.0, 4.0), (0.4, -0.1, 0.7), 0.0, 0.0, "prediction")
    o = (-0.3 * 0.2, 0.3 * 0.2, -0.4 * 0.2)
    assert trig.p_k == pytest.approx((2.0 + o[0], 3.0 + o[1], 4.0 + o[2]), abs=1e-12)
    assert trig.lag_k == pytest.approx((-o[0], -o[1], -o[2]), abs=1e-12)
    f = math.exp(-0.2 / 0.2)
    expected = tuple(trig.p_k[i] + (0.4, -0.1, 0.7)[i] * 0.2 + (-o[i]) * f for i in range(3))
    assert trig.model_position(1.2) == pytest.approx(expected, abs=1e-12)
    # at the broadcast itself the model is where the robot is (anchor + transient)
    assert trig.model_position(1.0) == pytest.approx((2.0, 3.0, 4.0), abs=1e-12)


def test_reasons_are_counted_per_rule() -> None:
    """Two broadcasts for the same rule count 2; a reason outside ``REASONS`` counts
    from 0 (``fire`` keeps a count for any reason it is given).

    Kills (``fire``): ``reasons.get(None, 0) + 1`` (every count stuck at 1),
    ``get(reason, None)``, ``get(reason, )`` (an unknown reason crashes),
    ``get(reason, 1)`` (counted from 1).
    """
    trig = _fired()
    trig.fire(1.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, "prediction")
    trig.fire(2.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, "prediction")
    trig.fire(3.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, 0.0, "manual")
    assert trig.reasons["prediction"] == 2 and trig.reasons["first"] == 1
    assert trig.reasons["manual"] == 1
    assert trig.events == 4


def test_predictive_params_bounds_name_the_field() -> None:
    """Validation of ``trigger.predictive``: drift gain in [0, 1], lag τ and the drift
    interval finite and ≥ 0 (0 allowed), one of floor / pred may be 0 but not both; a bad
    value is a ``ConfigError`` naming its key.

    Kills (``PredictiveParams.__post_init__``): ``drift_gain <= 2.0``, ``lag_tau >= 0
    or isfinite`` (inf accepted), ``drift_min_s >= 0 or isfinite``, ``drift_min_s >
    0``, ``floor == 0 or pred == 0``, and the ``ConfigError(None)`` / ``"XX…XX"``
    messages.
    """
    PredictiveParams(drift_min_s=0.0, lag_tau=0.0)
    PredictiveParams(floor=0.0, pred=0.02)
    PredictiveParams(floor=0.01, pred=0.0)
    for kw, key in ((dict(drift_gain=1.5), "drift_gain"), (dict(lag_tau=math.inf), "lag_tau"),
                    (dict(drift_min_s=math.inf), "drift_min_s"),
                    (dict(drift_min_s=-1.0), "drift_min_s"),
                    (dict(floor=0.0, pred=0.0), "floor and pred both 0 would fire on every "
                                                "tick; give one of them a value > 0")):
        with pytest.raises(ConfigError, match=f"trigger.predictive.*{key}"):
            PredictiveParams(**kw)


def test_trigger_constructors_name_the_bad_value() -> None:
    """A link of length 0 for the predictive trigger and a negative APF δ for the mode
    trigger are refused with the value named.

    Kills: ``ConfigError(None)`` in ``PredictiveTrigger.__init__`` and
    ``ModeTrigger.__init__``.
    """
    with pytest.raises(ConfigError, match=r"predictive trigger: link length must be > 0, got 0"):
        PredictiveTrigger(PredictiveParams(), 0.0)
    with pytest.raises(ConfigError, match=r"apf\.delta: expected >= 0, got -0\.1"):
        ModeTrigger(-0.1)


def test_trigger_params_and_policies_name_the_field() -> None:
    """``TriggerParams`` errors name their key; ``periodic:1:2`` is not a period; a
    periodic ``CommTrigger`` needs its period (default 0: refused).

    Kills: ``ConfigError(None)`` in ``TriggerParams`` and ``CommTrigger``;
    ``parse_policy`` with ``split(":")``, ``rsplit(":", 1)``, ``split(":", 2)`` (each
    reads a number out of ``periodic:1:2``); ``CommTrigger``'s default period 1.0.
    """
    for kw, key in ((dict(sigma=0.0, gamma=1.0), "trigger.sigma"),
                    (dict(sigma=1.0, gamma=0.0), "trigger.gamma"),
                    (dict(sigma=1.0, gamma=1.0, c0=-1.0), "trigger.c0"),
                    (dict(sigma=1.0, gamma=1.0, min_interval=-1.0), "trigger.min_interval")):
        with pytest.raises(ConfigError, match=key):
            TriggerParams(**kw)
    with pytest.raises(ConfigError, match="periodic:SECONDS"):
        parse_policy("periodic:1:2")
    assert parse_policy("periodic:0.25") == ("periodic", 0.25)
    with pytest.raises(ConfigError, match="periodic policy needs a period"):
        CommTrigger(TriggerParams(1.0, 1.0), "periodic")


def test_comm_trigger_boundaries() -> None:
    """Periodic: an event exactly ``period − tick/2`` after the last one. Event rule
    without the reset on cruise: the threshold ``c0 + σ e^{−γ t}`` is timed from 0,
    not from ``t_s`` (σ = 1, γ = 1: at t = 1 it is e^{−1} = 0.368; from t_s = 1 it would
    be 1).

    Kills (``CommTrigger.due``): ``t − t_event > period − tick/2``, ``ref = 1.0``
    without the reset.
    """
    per = CommTrigger(TriggerParams(1.0, 1.0), "periodic", 0.5)
    per.fire(1.0, (0.0, 0.0, 0.0))
    assert per.due(1.375, (0.0, 0.0, 0.0), 0.0, 0.25) is True   # 0.375 = 0.5 − 0.125
    assert per.due(1.25, (0.0, 0.0, 0.0), 0.0, 0.25) is False
    ev = CommTrigger(TriggerParams(1.0, 1.0, reset_on_cruise=False))
    ev.fire(0.5, (0.0, 0.0, 0.0))
    assert ev.due(1.0, (0.5, 0.0, 0.0), 1.0, 0.05) is True       # 0.5 ≥ e^{−1}
    assert ev.due(1.0, (0.3, 0.0, 0.0), 1.0, 0.05) is False
