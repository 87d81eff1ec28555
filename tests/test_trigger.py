"""Dual event trigger: mode trigger (8)–(9), communication trigger (10)–(11).

docs/MATH.md §5–6."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from swarm.control.trigger import (
    CommTrigger,
    ModeTrigger,
    PredictiveParams,
    PredictiveTrigger,
    TriggerParams,
    comm_threshold,
    parse_policy,
)
from swarm.errors import ConfigError

DT = 0.01


# -- mode trigger ----------------------------------------------------------------------
def test_mode_trigger_is_strict() -> None:
    m = ModeTrigger(0.1)
    assert m.update(0.0, 0.1) == (False, False)       # ‖F‖ == δ: cruise
    assert not m.avoidance
    assert m.update(0.01, math.nextafter(0.1, 1.0)) == (True, False)
    assert m.avoidance and m.switches == 1


def test_mode_trigger_delta_zero() -> None:
    m = ModeTrigger(0.0)
    for k in range(5):
        assert m.update(k * DT, 0.0) == (False, False)   # F = 0 with δ = 0: cruise
    assert m.switches == 0
    assert m.update(0.05, 1e-12)[0] is True


def test_mode_trigger_records_switch_back_to_cruise() -> None:
    m = ModeTrigger(0.1)
    assert m.t_cruise == 0.0
    assert m.update(1.0, 0.5) == (True, False)
    assert m.update(1.5, 0.3) == (True, False)         # staying in avoidance: no new switch
    assert m.switches == 1
    assert m.t_cruise == 0.0
    assert m.update(2.5, 0.05) == (False, True)        # back to cruise: recorded
    assert m.t_cruise == 2.5
    assert m.update(2.6, 0.0) == (False, False)        # staying in cruise: not re-recorded
    assert m.t_cruise == 2.5
    m.update(3.0, 0.2)
    m.update(4.25, 0.0)
    assert (m.switches, m.t_cruise) == (2, 4.25)


def test_mode_trigger_rejects_negative_delta() -> None:
    with pytest.raises(ConfigError):
        ModeTrigger(-0.1)


# -- communication trigger ----------------------------------------------------------------
def test_threshold_formula() -> None:
    p = TriggerParams(sigma=1.0, gamma=0.2, c0=0.02)
    assert comm_threshold(5.0, 2.0, p) == pytest.approx(0.02 + math.exp(-0.6))
    assert comm_threshold(2.0, 2.0, p) == pytest.approx(1.02)


def _fired(sigma: float = 1.0, gamma: float = 0.2, c0: float = 0.0, **kw: float) -> CommTrigger:
    """A trigger that had its first event at t = 0 with Δê = 0."""
    trig = CommTrigger(TriggerParams(sigma=sigma, gamma=gamma, c0=c0, **kw))
    assert trig.due(0.0, np.zeros(3), 0.0, DT)
    trig.fire(0.0, np.zeros(3))
    return trig


def test_first_tick_always_fires() -> None:
    for policy, period in (("event", 0.0), ("continuous", 0.0), ("periodic", 0.5)):
        trig = CommTrigger(TriggerParams(sigma=1.0, gamma=0.2), policy, period)  # type: ignore[arg-type]
        assert trig.t_event == -math.inf and trig.events == 0
        assert trig.due(0.0, np.zeros(3), 0.0, DT)      # ε = 0, still an event


def test_event_fires_exactly_at_threshold() -> None:
    t, t_s = 3.0, 1.0
    thr = 0.05 + 1.0 * math.exp(-0.2 * (t - t_s))       # c0 + σ e^{−γ(t−t_s)} = 0.72032
    trig = _fired(c0=0.05)
    u = np.array([2.0, -1.0, 2.0]) / 3.0                 # a unit vector
    assert not trig.due(t, thr * (1 - 1e-9) * u, t_s, DT)
    assert trig.due(t, thr * (1 + 1e-9) * u, t_s, DT)


def test_event_fires_on_equality() -> None:
    # At t = t_s with c0 = 0 the threshold is σ exactly; ‖ε‖ = σ fires ("≥").
    trig = _fired(sigma=0.5)
    assert trig.due(2.0, np.array([0.0, 0.3, 0.4]), 2.0, DT)   # ‖ε‖ = 0.5


def test_epsilon_is_held_minus_current() -> None:
    trig = _fired(sigma=0.1, gamma=0.5)
    held = np.array([0.3, -0.2, 0.1])
    trig.fire(1.0, held)
    np.testing.assert_array_equal(trig.delta_e_hat, held)
    assert trig.t_event == 1.0 and trig.events == 2
    # the current error equal to the held one: ε = 0, no event however late
    assert not trig.due(50.0, held.copy(), 0.0, DT)
    # a change of 0.09 < σ = 0.1 at t = t_s: no event; 0.11: event
    assert not trig.due(1.0, held + np.array([0.09, 0.0, 0.0]), 1.0, DT)
    assert trig.due(1.0, held + np.array([0.0, 0.0, -0.11]), 1.0, DT)
    # fire stores a copy
    src = np.array([1.0, 1.0, 1.0])
    trig.fire(2.0, src)
    src[0] = 9.0
    assert trig.delta_e_hat[0] == 1.0


def test_continuous_fires_every_tick() -> None:
    trig = CommTrigger(TriggerParams(sigma=1.0, gamma=0.2), "continuous")
    for k in range(200):
        t = k * DT
        assert trig.due(t, np.zeros(3), 0.0, DT)
        trig.fire(t, np.zeros(3))
    assert trig.events == 200


@pytest.mark.parametrize("period", [0.05, 0.1, 0.37, 1.0])
def test_periodic_fires_every_period(period: float) -> None:
    trig = CommTrigger(TriggerParams(sigma=1.0, gamma=0.2), "periodic", period)
    times = []
    n = 1000                                           # 10 s at 100 Hz
    for k in range(n):
        t = k * DT
        if trig.due(t, np.full(3, 100.0), 0.0, DT):     # a huge ε changes nothing
            trig.fire(t, np.full(3, 100.0))
            times.append(t)
    gaps = np.diff(times)
    # sampled at the tick: each gap is the period rounded to a tick
    assert np.all(np.abs(gaps - period) <= DT / 2 + 1e-9), gaps
    assert abs(len(times) - n * DT / period) <= 1.0


def test_min_interval_respected() -> None:
    trig = _fired(sigma=0.01, min_interval=0.5)
    big = np.array([5.0, 0.0, 0.0])
    assert not trig.due(0.49, big, 0.0, DT)
    assert trig.due(0.5, big, 0.0, DT)
    trig.fire(0.5, big)
    assert not trig.due(0.6, np.zeros(3), 0.0, DT)
    assert trig.due(1.0, np.zeros(3), 0.0, DT)


def test_reset_on_cruise_uses_t_s() -> None:
    # t = 10, t_s = 9, γ = 0.2: threshold e^{−0.2} = 0.819 with t_s, e^{−2} = 0.135 with 0.
    eps = np.array([0.5, 0.0, 0.0])
    with_ts = _fired(reset_on_cruise=True)
    paper = _fired(reset_on_cruise=False)
    assert not with_ts.due(10.0, eps, 9.0, DT)
    assert paper.due(10.0, eps, 9.0, DT)
    # below the paper's threshold both stay silent
    small = np.array([0.0, 0.1, 0.0])
    assert not with_ts.due(10.0, small, 9.0, DT)
    assert not paper.due(10.0, small, 9.0, DT)


def test_floor_c0_keeps_noise_from_firing() -> None:
    trig = _fired(c0=0.02)
    # at t = 100 the exponential is ~2e-9: only c0 remains
    assert not trig.due(100.0, np.array([0.019, 0.0, 0.0]), 0.0, DT)
    assert trig.due(100.0, np.array([0.021, 0.0, 0.0]), 0.0, DT)


@pytest.mark.parametrize(
    "kwargs",
    [{"sigma": 0.0}, {"sigma": -1.0}, {"gamma": 0.0}, {"gamma": -0.1}, {"c0": -0.01},
     {"min_interval": -1.0}],
)
def test_trigger_params_validated(kwargs: dict[str, float]) -> None:
    base = {"sigma": 1.0, "gamma": 0.2}
    base.update(kwargs)
    with pytest.raises(ConfigError):
        TriggerParams(**base)


def test_periodic_needs_a_period() -> None:
    with pytest.raises(ConfigError):
        CommTrigger(TriggerParams(sigma=1.0, gamma=0.2), "periodic", 0.0)


# -- parse_policy -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("spec", "expected"),
    [("event", ("event", 0.0)), ("continuous", ("continuous", 0.0)),
     ("periodic:0.5", ("periodic", 0.5)), ("periodic:2", ("periodic", 2.0))],
)
def test_parse_policy(spec: str, expected: tuple[str, float]) -> None:
    assert parse_policy(spec) == expected


@pytest.mark.parametrize(
    "spec",
    ["bogus", "", "Event", "periodic", "periodic:", "periodic:0", "periodic:-1",
     "periodic:abc", "periodic:nan", "periodic:inf", "continuous:1"],
)
def test_parse_policy_errors(spec: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_policy(spec)
    assert "trigger" in str(info.value)
    assert repr(spec) in str(info.value)


# -- errors name the field; the communication trigger's boundaries -------------------------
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


# -- the predictive trigger's bias rule (docs/PREDICTIVE.md §14) --------------------------
_Z = (0.0, 0.0, 0.0)


def _biased(budget: float | None, thr: float = 0.25,
            bias_pred: bool = True) -> PredictiveTrigger:
    """A predictive trigger (d = 2 m; floor and pred ``thr``, far above the residuals
    below) whose first broadcast at t = 0 from the origin holds still with nothing to
    correct: the model stays at the origin and the plan is done at once (Δê = 0,
    s* = 0). The area rules (§15) off: the bias rule alone."""
    p = PredictiveParams(rho=0.5, floor=thr, pred=thr, heartbeat_s=1000.0, lag_tau=0.0,
                         settle_s=None, bias_budget=budget, bias_pred=bias_pred, area_s=0.0)
    trig = PredictiveTrigger(p, d=2.0)
    trig.fire(0.0, _Z, _Z, 0.0, 0.0, "first", _Z, _Z)
    assert trig.s_star == 0.0 and trig.plan_done(0.0)
    return trig


def test_bias_rule_fires_when_the_prediction_errors_integral_reaches_the_budget() -> None:
    """The robot sits r = (0.75, −1, 0) m (|r| = 1.25 m) off its model, below θ_p =
    c = 3 m; with bias_budget 0.625 (1.25 m·s at d = 2 m) the integral of 0.25-s ticks
    (exact in binary) reaches the budget on the 4th tick exactly: due then (``≥``), not
    before, and the reason is "bias"; the next broadcast starts the integral afresh.

    Kills: the integral scaled by the link's ``c`` or ``θ_p`` instead of ``d``, ``>``
    for ``≥``, the integrals not reset at a broadcast, and the rule left out of
    ``cruise_reason``.
    """
    trig = _biased(0.625, thr=1.5)
    r = (0.75, -1.0, 0.0)
    dt = 0.25
    reasons = [trig.cruise_reason(dt * k, r, _Z, 0.0, 0.0, dt) for k in range(1, 5)]
    assert reasons == [None, None, None, "bias"]
    assert trig.bias_pred == (0.75, -1.0, 0.0)
    trig.fire(1.0, r, _Z, 0.0, 0.0, "bias", _Z, _Z)
    assert trig.bias_pred == _Z and trig.bias_link == _Z
    assert trig.cruise_reason(1.25, r, _Z, 0.0, 0.0, dt) is None


def test_bias_rule_integrates_the_vector_so_zero_mean_noise_does_not_fire() -> None:
    """An error that alternates between (5, 0, 0) mm and (−5, 0, 0) mm every tick has a
    norm of 5 mm throughout but a mean of zero: its integral stays within one tick's
    worth (5e-5 m·s) of zero and the rule never fires in 40 s, where a standing 5 mm
    fires after 4 s (previous test).

    Kills the rule integrating ``‖p̂ − m‖`` (the norm) instead of the vector ``p̂ − m``.
    """
    trig = _biased(0.01)
    dt = 0.01
    for k in range(1, 4001):
        e = (0.005 if k % 2 else -0.005, 0.0, 0.0)
        assert trig.cruise_reason(dt * k, e, _Z, 0.0, 0.0, dt) is None
    assert math.hypot(*trig.bias_pred) <= 0.005 * dt + 1e-15


def test_bias_rule_on_the_link_error_starts_when_the_plan_is_done() -> None:
    """The robot is where its model says (no prediction error) but its link error
    stands at (0, 6, 8) mm (10 mm, below c = 0.5 m): the link integral reaches 0.02 m·s
    after 2 s (200 ticks) and fires. While a plan runs (a cruise event with Δê = (1, 0,
    0) m, w = (−0.5, 0, 0): s* = 2 s), nothing integrates.

    Kills the link integral ignoring the plan's model (``Δe`` instead of ``Δe − Δe_m``),
    integrating before the plan is done, or left out of the rule.
    """
    trig = _biased(0.01)
    de = (0.0, 0.006, 0.008)
    dt = 0.01
    reasons = [trig.cruise_reason(dt * k, _Z, de, 0.0, 0.0, dt) for k in range(1, 201)]
    assert reasons[:199] == [None] * 199 and reasons[199] == "bias"
    assert trig.bias_pred == _Z
    # a running plan: Δe follows the model, then the link integral starts at t_k + s*
    trig.fire(10.0, _Z, (-0.5, 0.0, 0.0), 0.0, 0.0, "bias", (1.0, 0.0, 0.0), _Z)
    assert trig.s_star == 2.0
    for k in range(1, 200):
        t = 10.0 + dt * k
        trig.bias_due(t, _Z, trig.model_error(t), dt)
        assert trig.bias_link == _Z, t
    trig.bias_due(12.0, _Z, (0.0, 0.006, 0.008), dt)
    assert trig.bias_link == pytest.approx((0.0, 0.006 * dt, 0.008 * dt), abs=1e-12)


def test_bias_rule_off_by_default_and_its_budget_validated() -> None:
    """Off (None) by default: a standing 5 mm error integrates nothing and never fires.
    The budget must be finite and > 0; the error names the field.

    Kills a default other than None (the shipped scenarios' predictive runs would
    change) and a missing validation (0 would fire every tick, inf never).
    """
    assert PredictiveParams().bias_budget is None
    trig = _biased(None)
    for k in range(1, 2001):
        assert trig.cruise_reason(0.01 * k, (0.005, 0.0, 0.0), _Z, 0.0, 0.0, 0.01) is None
    assert trig.bias_pred == _Z
    for bad in (0.0, -0.01, math.inf, math.nan):
        with pytest.raises(ConfigError, match=r"trigger\.predictive\.bias_budget"):
            PredictiveParams(bias_budget=bad)
    assert PredictiveParams(bias_budget=0.002).bias_budget == 0.002


def test_bias_budget_reaches_the_trigger_from_a_scenario_file() -> None:
    """``trigger.predictive.bias_budget`` in a scenario mapping becomes the robots'
    predictive parameter (schema → PredictiveParams → each controller's trigger); a bad
    value is refused naming the key.

    Kills the field missing from the scenario schema (the key rejected as unknown) or
    not passed to ``PredictiveParams``.
    """
    import copy

    import yaml

    from simulator.engine import Engine
    from swarm.config.scenario import parse_scenario, scenario_dir
    raw = yaml.safe_load((scenario_dir() / "paper_sim.yaml").read_text())
    good = copy.deepcopy(raw)
    good.setdefault("trigger", {}).setdefault("predictive", {})["bias_budget"] = 0.003
    sc = parse_scenario(good)
    assert sc.trigger.predictive.bias_budget == 0.003
    eng = Engine(sc, "predictive")
    assert {c.pred.params.bias_budget for c in eng.ctrl.values()} == {0.003}
    bad = copy.deepcopy(raw)
    bad.setdefault("trigger", {}).setdefault("predictive", {})["bias_budget"] = -1.0
    with pytest.raises(ConfigError, match="bias_budget"):
        parse_scenario(bad)


def test_bias_rule_without_the_prediction_integral_fires_on_the_link_residual_alone(
        ) -> None:
    """``bias_pred`` False: the robot 1.25 m off its model (the first test's error, due
    there after 1 s) integrates nothing and never fires; a standing link residual still
    does, after the same 1.25 m·s.

    Kills ``bias_pred`` ignored (the prediction integral kept) and the flag switching
    the link integral off with it.
    """
    trig = _biased(0.625, thr=1.5, bias_pred=False)
    r = (0.75, -1.0, 0.0)
    for k in range(1, 41):
        assert trig.cruise_reason(0.25 * k, r, _Z, 0.0, 0.0, 0.25) is None
    assert trig.bias_pred == _Z
    link = _biased(0.625, thr=1.5, bias_pred=False)
    reasons = [link.cruise_reason(0.25 * k, _Z, r, 0.0, 0.0, 0.25) for k in range(1, 5)]
    assert reasons == [None, None, None, "bias"]


# -- predictive trigger: cost-area rules and heartbeat back-off (docs/PREDICTIVE.md §15) --
_Z = (0.0, 0.0, 0.0)


def _pred(**kw: float | None) -> PredictiveTrigger:
    """A predictive trigger on a 1 m link (plans off, the static rule), broadcast at t = 0
    from the origin at rest with Δê = 0: its model stays at the origin, Δe_m = 0."""
    t = PredictiveTrigger(PredictiveParams(plans=False, **kw), d=1.0)  # type: ignore[arg-type]
    t.fire(0.0, _Z, _Z, 0.0, 0.0, "first", _Z, _Z)
    return t


def test_area_rule_integrates_the_prediction_error() -> None:
    """A constant offset below θ_p (the instantaneous rule silent) fires the area rule once
    ``∫ ‖p̂ − m‖ dt`` reaches ``area_s · θ_p``: 0.005 m against θ_p = 0.02 m, area_s = 0.5 s,
    after 0.01 / 0.005 = 2 s; twice the offset after half the time; the integral restarts
    at the broadcast.

    Kills: the rule comparing the instantaneous error (never fires below θ_p), a missing
    ``dt`` or ``θ_p`` factor (fires after 0.02 or 4 s), the integral not reset by
    ``fire`` (the second interval would fire at once).
    """
    dt = 0.05
    for off, due in ((0.005, 2.0), (0.01, 1.0)):
        t = _pred(pred=0.02, floor=1.0, rho=10.0, area_s=0.5, heartbeat_s=100.0)
        p = (0.0, off, 0.0)
        fired = next(k * dt for k in range(1, 200)
                     if t.cruise_reason(k * dt, p, _Z, 0.0, 0.0, dt) is not None)
        assert fired == pytest.approx(due, abs=dt / 2)
        assert t.area_pred == pytest.approx(0.5 * 0.02, abs=off * dt)
        t.fire(fired, p, _Z, 0.0, 0.0, "area", _Z, _Z)
        assert t.area_pred == 0.0 and t.reasons["area"] == 1
        # the model now starts where the robot is: nothing to integrate
        assert all(t.cruise_reason(fired + k * dt, p, _Z, 0.0, 0.0, dt) is None
                   for k in range(1, 100))


def test_area_rule_integrates_the_link_deviation() -> None:
    """A link error 0.004 m off the plan's model (below the floor c = 0.01 m, the
    deviation rule silent) fires the area rule after ``area_s · c / 0.004`` = 2.5 s
    (area_s = 1 s), with ``area`` as the reason; off (area_s 0) nothing fires.

    Kills: the link integral missing (only the prediction error integrated), the floor
    ``c`` not its scale, or the rule on while ``area_s`` is 0 (which must give the
    instantaneous rules alone, as before the area rules).
    """
    dt = 0.05
    de = (0.004, 0.0, 0.0)
    on = _pred(pred=1.0, floor=0.01, rho=0.0, area_s=1.0, heartbeat_s=100.0, settle_s=None)
    fired = next(k * dt for k in range(1, 200)
                 if on.cruise_reason(k * dt, _Z, de, 0.0, 0.0, dt) is not None)
    assert fired == pytest.approx(2.5, abs=dt / 2)
    assert on.cruise_reason(fired + dt, _Z, de, 0.0, 0.0, dt) == "area"
    off = _pred(pred=1.0, floor=0.01, rho=0.0, heartbeat_s=100.0, settle_s=None, area_s=0.0)
    assert all(off.cruise_reason(k * dt, _Z, de, 0.0, 0.0, dt) is None for k in range(1, 400))


def test_heartbeat_backs_off_while_nothing_happens() -> None:
    """With ``heartbeat_backoff = 2`` the silences between heartbeats are 2, 4, 8, then
    capped at ``heartbeat_max_s`` = 10 s; any other event resets the bound to
    ``heartbeat_s``; at the default 1 every silence is ``heartbeat_s``.

    Kills: no growth (2, 2, 2), no cap (16 s), no reset after a real event, or the
    back-off on by default.
    """
    def silences(t: PredictiveTrigger, n: int, start: float = 0.0) -> list[float]:
        out, last, k = [], start, 0
        while len(out) < n:
            k += 1
            now = start + k * 0.5
            if t.cruise_reason(now, _Z, _Z, 0.0, 0.0, 0.5) == "heartbeat":
                out.append(now - last)
                t.fire(now, _Z, _Z, 0.0, 0.0, "heartbeat", _Z, _Z)
                last = now
        return out

    t = _pred(heartbeat_s=2.0, heartbeat_backoff=2.0, heartbeat_max_s=10.0)
    assert silences(t, 5) == [2.0, 4.0, 8.0, 10.0, 10.0]
    t.fire(100.0, _Z, _Z, 0.0, 0.0, "link", _Z, _Z)
    assert silences(t, 2, start=100.0) == [2.0, 4.0]
    assert silences(_pred(heartbeat_s=2.0), 3) == [2.0, 2.0, 2.0]


@pytest.mark.parametrize(("kw", "what"), [
    ({"area_s": -0.1}, "area_s"), ({"area_s": math.inf}, "area_s"),
    ({"heartbeat_backoff": 0.5}, "heartbeat_backoff"),
    ({"heartbeat_backoff": 2.0, "heartbeat_s": 10.0, "heartbeat_max_s": 5.0},
     "heartbeat_max_s"),
])
def test_area_and_backoff_params_are_validated(kw: dict, what: str) -> None:
    """Kills: a dropped check (area_s < 0 fires every tick; a back-off below 1 shortens
    the heartbeat to every tick; a cap below the heartbeat would too)."""
    with pytest.raises(ConfigError, match=what):
        PredictiveParams(**kw)


def test_scenario_block_carries_area_and_backoff() -> None:
    """Kills: the new keys missing from the scenario schema (a scenario could not set
    them) or not passed on to the robots' triggers."""
    from swarm.config.scenario import load_scenario, parse_scenario
    raw = copy.deepcopy(load_scenario("paper_sim").raw)
    raw["trigger"]["predictive"] = {"area_s": 0.5, "heartbeat_backoff": 2.0,
                                    "heartbeat_max_s": 40.0}
    sc = parse_scenario(raw)
    used = sc.controller(1, "predictive").pred.params
    assert (used.area_s, used.heartbeat_backoff, used.heartbeat_max_s) == (0.5, 2.0, 40.0)


def test_area_rule_link_budget_is_relative_while_a_plan_corrects() -> None:
    """While a plan's correction of ``Δê`` = 0.2 m runs (ρ = 0.5, c = 0.01 m, area_s =
    0.5 s), the link integral's budget is the deviation rule's ``ρ ‖Δê‖ + c`` = 0.11 m: a
    steady 0.05 m deviation from the plan's model fires after 0.5 · 0.11 / 0.05 = 1.1 s,
    not after 0.5 · 0.01 / 0.05 = 0.1 s.

    Kills: the absolute budget ``c`` during a correction (a large start transient would
    re-plan on every few ticks), or the relative one kept after the plan is done.
    """
    dt = 0.05
    t = PredictiveTrigger(PredictiveParams(rho=0.5, floor=0.01, pred=1.0, area_s=0.5,
                                           heartbeat_s=100.0, lag_tau=0.0), d=1.0)
    t.fire(0.0, _Z, (-0.1, 0.0, 0.0), 0.0, 0.0, "mode", (0.2, 0.0, 0.0), _Z, _Z, ())
    assert t.s_star == pytest.approx(2.0)

    def deviated(s: float) -> tuple[float, float, float]:
        mx, my, mz = t.model_error(s)
        return (mx, my + 0.05, mz)

    fired, reason = next((k * dt, r) for k in range(1, 200)
                         if (r := t.cruise_reason(k * dt, t.model_position(k * dt),
                                                  deviated(k * dt), 0.0, 0.0, dt)))
    assert (fired, reason) == (pytest.approx(1.1, abs=dt / 2), "area")


def test_area_deadband_integrates_only_the_excess() -> None:
    """With ``area_deadband`` q = 0.5 and θ_p = 0.02 m, an offset of 0.009 m (below
    q θ_p = 0.01 m: the estimate's noise, say) never fires the area rule; one of 0.015 m
    integrates only its excess 0.005 m and fires after 0.5 · 0.02 / 0.005 = 2 s (without
    the dead band: 0.67 s).

    Kills: the dead band ignored (noise adds up to an event), applied to the threshold
    instead of the integrand, or subtracted from the wrong threshold.
    """
    dt = 0.05
    kw = dict(pred=0.02, floor=1.0, rho=10.0, area_s=0.5, area_deadband=0.5, heartbeat_s=100.0)
    quiet = _pred(**kw)
    assert all(quiet.cruise_reason(k * dt, (0.0, 0.009, 0.0), _Z, 0.0, 0.0, dt) is None
               for k in range(1, 400))
    t = _pred(**kw)
    fired = next(k * dt for k in range(1, 200)
                 if t.cruise_reason(k * dt, (0.0, 0.015, 0.0), _Z, 0.0, 0.0, dt) is not None)
    assert fired == pytest.approx(2.0, abs=dt / 2)
    with pytest.raises(ConfigError, match="area_deadband"):
        PredictiveParams(area_deadband=1.0)


def test_area_sigma_band_integrates_only_what_exceeds_k_sigma() -> None:
    """``area_sigma_k`` k = 2 with the estimate's σ = 0.005 m: a band of k σ = 0.01 m on
    both area integrals. A prediction offset of 0.009 m never fires (with σ unknown it
    fires after 0.5 · 0.02 / 0.009 ≈ 1.1 s); one of 0.015 m fires after
    0.5 · 0.02 / 0.005 = 2 s; a link deviation of 0.015 m (budget c = 0.02 m) likewise.
    With ``area_deadband`` q = 0.25 too (q θ_p = 0.005 m) the larger band applies:
    σ = 0.001 m (k σ = 0.002 m) leaves 0.01 m of the 0.015 m offset, 1 s.

    Kills: σ ignored or not passed through ``cruise_reason`` (0.009 m fires), the band
    on the prediction integral only (the link deviation fires after 0.5 s), the two
    bands added instead of the larger taken (0.015 m would never fire at σ = 0.005 m),
    or the q band dropped when σ is known (1 s would be 0.77 s).
    """
    dt = 0.05
    kw = dict(pred=0.02, floor=1.0, rho=10.0, area_s=0.5, heartbeat_s=100.0, area_sigma_k=2.0)

    def fired_at(t: PredictiveTrigger, p: tuple, de: tuple, sigma: float | None) -> float | None:
        return next((k * dt for k in range(1, 400)
                     if t.cruise_reason(k * dt, p, de, 0.0, 0.0, dt, sigma) is not None), None)

    assert fired_at(_pred(**kw), (0.0, 0.009, 0.0), _Z, 0.005) is None
    assert fired_at(_pred(**kw), (0.0, 0.009, 0.0), _Z, None) == pytest.approx(0.01 / 0.009,
                                                                           abs=dt)
    assert fired_at(_pred(**kw), (0.0, 0.015, 0.0), _Z, 0.005) == pytest.approx(2.0, abs=dt / 2)
    link_kw = dict(kw, pred=1.0, floor=0.02, rho=0.0, settle_s=None)
    assert fired_at(_pred(**link_kw), _Z, (0.015, 0.0, 0.0), 0.005) == pytest.approx(
        2.0, abs=dt / 2)
    both = dict(kw, area_deadband=0.25)
    assert fired_at(_pred(**both), (0.0, 0.015, 0.0), _Z, 0.005) == pytest.approx(
        2.0, abs=dt / 2)
    assert fired_at(_pred(**both), (0.0, 0.015, 0.0), _Z, 0.001) == pytest.approx(
        1.0, abs=1.5 * dt)    # the first tick past 1 s (rounding of the sum)


def test_area_sigma_band_off_at_zero_and_validated() -> None:
    """At k = 0 a known σ changes nothing (the integrals equal those with σ unknown,
    tick for tick), and σ unknown (None, noise-free fixes) changes nothing at the
    default k = 1; k < 0 or non-finite is a ConfigError naming the field; a negative or
    NaN σ is a ValueError.

    Kills: the band applied at k = 0 or without a σ (noise-free runs would change), a
    dropped check on ``area_sigma_k``, or a broken filter's σ silently used.
    """
    dt = 0.05
    assert PredictiveParams().area_sigma_k == 1.0
    for kw, sigma in (({"area_sigma_k": 0.0}, 0.05), ({}, None)):
        a, b = _pred(area_s=0.5, **kw), _pred(area_s=0.5, area_sigma_k=0.0)
        for k in range(1, 60):
            p, de = (0.0, 0.001 * (k % 7), 0.0), (0.002 * (k % 5), 0.0, 0.0)
            assert a.cruise_reason(k * dt, p, de, 0.0, 0.0, dt, sigma) == b.cruise_reason(
                k * dt, p, de, 0.0, 0.0, dt, None)
            assert (a.area_pred, a.area_link) == (b.area_pred, b.area_link)
    for bad in (-0.5, math.inf, math.nan):
        with pytest.raises(ConfigError, match="area_sigma_k"):
            PredictiveParams(area_sigma_k=bad)
    t = _pred(area_s=0.5, area_sigma_k=1.0)
    for sigma in (-0.001, math.nan):
        with pytest.raises(ValueError, match="sigma"):
            t.area_due(0.05, _Z, _Z, dt, sigma)


def test_scenario_block_carries_area_sigma_k() -> None:
    """Kills: ``area_sigma_k`` missing from the scenario schema (a scenario could not set
    it, e.g. 0 for the area rules without the band) or not passed on to the triggers."""
    from swarm.config.scenario import load_scenario, parse_scenario
    raw = copy.deepcopy(load_scenario("lake_gusts").raw)
    raw["trigger"].setdefault("predictive", {})["area_sigma_k"] = 0.0
    used = parse_scenario(raw).controller(1, "predictive").pred.params
    assert used.area_sigma_k == 0.0
    assert load_scenario("lake_gusts").controller(1, "predictive").pred.params.area_sigma_k == 1.0
