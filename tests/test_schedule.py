"""The trigger step of a control tick (swarm/control/schedule.py): one interface, the
behaviour of every trigger pinned, and the ``periodic-plans`` baseline (docs/PREDICTIVE.md
§12). Each test names the mutation it kills.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from test_controller import _predictive_controller  # the same controller as its tests

from simulator.engine import Engine
from swarm.config.scenario import load_scenario, parse_scenario
from swarm.control.controller import NeighbourState

SCENARIOS = Path(__file__).resolve().parent.parent / "swarm" / "config" / "scenarios"


def _fingerprint(scenario: str, trigger: str, duration: float = 40.0,
                 predictive: dict | None = None) -> str:
    """A short hash of a run: every tick's events, modes, true and desired positions (to
    1e-9 m), and the summary's counts per robot, the safety interventions and the
    leader's events. ``predictive``: keys of ``trigger.predictive`` set first."""
    sc = load_scenario(scenario)
    if predictive:
        raw = copy.deepcopy(sc.raw)
        raw["trigger"].setdefault("predictive", {}).update(predictive)
        sc = parse_scenario(raw)
    res = Engine(sc, trigger, 0, noise=True, trace=True).run(duration)
    assert res.trace is not None
    a = res.trace.arrays()
    h = hashlib.sha256()
    for k in ("event", "mode"):
        h.update(np.ascontiguousarray(a[k], dtype=np.int64).tobytes())
    for k in ("p", "p_des"):
        h.update(np.round(a[k], 9).tobytes())
    s = res.summary
    rows = {rid: [r[x] for x in ("events", "avoidance_ticks", "updates", "publishes",
                                 "commands")]
            for rid, r in s["robots"].items()}
    h.update(json.dumps([rows, s["safety"]["interventions"], s["leader"]],
                        sort_keys=True).encode())
    return h.hexdigest()[:16]


# Computed from the controller before its step was split by concern (and, for
# periodic-plans, when it was added). lagoon has a current (the observer, drift), obstacles
# (avoidance mode, the safety filter's interventions), a tree with leaves and inner robots
# (plans, the parent rule), noisy fixes; paper_sim is the paper's reproduction.
PINNED = {
    ("lagoon", "event"): "6fbf91cfd0c96831",
    ("lagoon", "continuous"): "baa974d260273c93",
    ("lagoon", "periodic:1.0"): "703b6fdca809923c",
    ("lagoon", "predictive"): "e811199b57875d4f",
    ("lagoon", "periodic-plans:1.0"): "4fb206818b462516",
    ("paper_sim", "event"): "718d3a4264c5b963",
    ("paper_sim", "predictive"): "0d5b5884b2fa8baa",
}


@pytest.mark.parametrize("scenario,trigger", list(PINNED))
def test_every_trigger_behaves_as_pinned(scenario: str, trigger: str) -> None:
    """40 s of each trigger with noisy fixes: the run is the one pinned, bit for bit (to
    1e-9 m). Kills any change of behaviour of a refactoring of the controller or its
    schedules: e.g. the paper's law fed ``Δê`` of the previous event, the predictive
    avoidance rule run under the paper's trigger, the drift or the current left out of
    the feedforward, the parent rule evaluated after an event, the safety filter applied
    to the held command, ``periodic-plans`` counting its period from the last cruise
    event rather than the last broadcast.
    """
    assert _fingerprint(scenario, trigger, predictive=_AREA_OFF) == PINNED[scenario, trigger]


# The cost-area rules (docs/PREDICTIVE.md §15) are on by default; PINNED is computed with
# them off (``area_s: 0``, the rules as they were), which still gives every run above
# bit for bit. The area rules without their uncertainty dead band (``area_sigma_k: 0``),
# computed when the area rules became the default; and the default's own runs (the
# band at k = 1, §15: these runs have noisy fixes, so the band changes them), computed
# when it became the default:
_AREA_OFF = {"area_s": 0.0}
_NO_SIGMA_BAND = {"area_sigma_k": 0.0}
PINNED_AREA = {
    ("lagoon", "predictive"): "a9be7a3eb4c76810",
    ("paper_sim", "predictive"): "59720f8afbeb6494",
}
PINNED_DEFAULT = {
    ("lagoon", "predictive"): "c2f9c6f8ce8ca210",
    ("paper_sim", "predictive"): "e6794cdb702ade5e",
}


@pytest.mark.parametrize("scenario,trigger", list(PINNED_AREA))
def test_predictive_area_rules_without_the_sigma_band_behave_as_pinned(
        scenario: str, trigger: str) -> None:
    """The area rules with ``area_sigma_k: 0``, bit for bit as before the band existed.
    Kills a band that is not off at k = 0 (e.g. a ``max`` against a band of a wrong
    default), or σ changing anything else on its way to the trigger."""
    assert _fingerprint(scenario, trigger, predictive=_NO_SIGMA_BAND) == PINNED_AREA[
        scenario, trigger]


@pytest.mark.parametrize("scenario,trigger", list(PINNED_DEFAULT))
def test_predictive_default_behaves_as_pinned(scenario: str, trigger: str) -> None:
    """The predictive trigger at its defaults (area rules on, their σ band at k = 1),
    bit for bit as pinned.
    Kills any unannounced change of the default trigger's behaviour (a default moved, a
    rule reordered) — the reason for a change must be written where the pin changes."""
    assert _fingerprint(scenario, trigger) == PINNED_DEFAULT[scenario, trigger]


# -- periodic-plans: the predictive family's content on a fixed period -------------------
def _instrumented(trigger: str, scenario: str, replay: dict | None = None,
                  noise: bool = True) -> tuple[Engine, dict, dict]:
    """An engine whose controllers log every cruise decision of their schedule (robot →
    {t: reason}) and every published decision (robot → [(t, Decision)]); with
    ``replay``, each schedule's cruise rule is replaced by the logged reasons."""
    eng = Engine(load_scenario(scenario), trigger, 0, noise=noise, trace=True)
    reasons: dict[int, dict[float, str | None]] = {}
    published: dict[int, list] = {}
    for rid, c in eng.ctrl.items():
        sched, step = c.schedule, c.step
        log = reasons.setdefault(rid, {})
        if replay is None:
            def due(view, _orig=sched.cruise_due, _log=log):
                r = _orig(view)
                _log[view.t] = r
                return r
        else:
            def due(view, _rec=replay[rid]):
                return _rec.get(view.t)
        sched.cruise_due = due                  # type: ignore[method-assign]

        out = published.setdefault(rid, [])

        def logged_step(t, *a, _step=step, _out=out, **k):
            d = _step(t, *a, **k)
            if d.publish:
                _out.append((t, d))
            return d
        c.step = logged_step                    # type: ignore[method-assign]
    return eng, reasons, published


def _wire(rid: int, published: list) -> list[dict]:
    """The state messages a robot process would put for these decisions (agents/robot.py's
    ``publish_state``), decoded back to their msgpack maps."""
    import msgpack

    from swarm.net.messages import RobotState
    out = []
    for seq, (t, d) in enumerate(published):
        p = d.p_broadcast(np.zeros(3))
        payload = RobotState(rid, seq, t, p, tuple(d.u_broadcast), d.A, d.B,
                             int(d.avoidance), 0, d.plan or None).encode()
        out.append(msgpack.unpackb(payload))
    return out


def test_periodic_plans_is_the_predictive_controller_with_another_firing_rule() -> None:
    """Run ``predictive`` on lagoon (current, obstacles, noisy fixes) logging when its
    cruise rule fired; then run ``periodic-plans`` with its cruise firing rule replaced
    by that log. Everything else is periodic-plans' own (plans, leader's corners, lag
    anchor, τ-preview, drift, the avoidance dead band, the law, the safety filter), and
    the two runs are identical, bit for bit: the same states, commands and trajectories.
    So periodic-plans differs from the predictive trigger only in when it fires.

    Kills: periodic-plans built as the paper's periodic (no plans, no lag anchor: the
    trajectories differ), the leader's corners given only under ``predictive``
    (``Scenario.leader_controller``), the lag τ left unset for periodic-plans
    (``Scenario.controller``), the paper's avoidance rule (a state every avoidance
    tick) under periodic-plans, the feedforward not previewed by τ.
    """
    pred, log, pub_p = _instrumented("predictive", "lagoon")
    a = pred.run(40.0)
    per, _, pub_q = _instrumented("periodic-plans:1.0", "lagoon", replay=log)
    b = per.run(40.0)
    assert per.leader.plans and pred.leader.plans
    assert a.trace is not None and b.trace is not None
    ta, tb = a.trace.arrays(), b.trace.arrays()
    for k in ("p", "p_des", "event", "mode"):
        assert np.array_equal(ta[k], tb[k]), k
    for rid in pred.ctrl:
        assert _wire(rid, pub_p[rid]) == _wire(rid, pub_q[rid]), rid
        ra, rb = a.summary["robots"][str(rid)], b.summary["robots"][str(rid)]
        assert (ra["publishes"], ra["commands"], ra["avoidance_ticks"]) == (
            rb["publishes"], rb["commands"], rb["avoidance_ticks"])
    assert sum(r["avoidance_ticks"] for r in a.summary["robots"].values()) > 0


def test_periodic_plans_fires_on_its_period_and_sends_what_predictive_sends() -> None:
    """paper_sim, ``periodic-plans:2.0``: robot 2 (never in avoidance) broadcasts at
    t = 0, 2, 4, … exactly, the cruise reasons of every robot are only the first
    state, the switch back to cruise and the period; the predictive trigger on the same
    run fires at other instants and for other reasons. Both send the same message kinds
    and fields: every state carries the lag anchor and the broadcast velocity, states
    with plans (breakpoints) at the same schema version; the leader's states carry its
    corners in both. Plain ``periodic:2.0`` fires robot 2 at the same instants without
    plans.

    Kills: the period counted from the last cruise event of the paper's trigger object
    (never fired under periodic-plans: a state every tick), ``>= period + 0.5 tick``
    (one tick late each period), the predictive cruise rules (link, prediction,
    heartbeat, parent) left on under periodic-plans, a periodic-plans state without
    plans.
    """
    S = 2.0
    eng, reasons, pub = _instrumented(f"periodic-plans:{S}", "paper_sim", noise=False)
    res = eng.run()
    dt, ticks = eng.dt, res.summary["robots"]["2"]["ticks"]
    assert res.summary["robots"]["2"]["avoidance_ticks"] == 0
    times = [t for t, _ in pub[2]]
    assert [round(t / dt) for t in times] == list(range(0, ticks, round(S / dt)))
    fired = {r for log in reasons.values() for r in log.values() if r is not None}
    assert fired <= {"first", "mode", "period"} and "period" in fired
    assert "mode" in fired                      # robots 1 and 3 avoid the spheres
    peng, preasons, ppub = _instrumented("predictive", "paper_sim", noise=False)
    peng.run()
    pfired = {r for log in preasons.values() for r in log.values() if r is not None}
    assert pfired - {"first", "mode"}, pfired
    assert [t for t, _ in ppub[2]] != times
    for run in (pub, ppub):
        msgs = [m for rid, p in run.items() for m in _wire(rid, p)]
        assert all(m["v"] in (1, 2) for m in msgs)
        assert {m["v"] for m in msgs} == {1, 2}
        assert any(len(m["plan"]) > 0 for m in msgs if m["v"] == 2)
        for _, d in (x for p in run.values() for x in p):
            assert d.p_state is not None and d.u_state is not None
    assert set(map(frozenset, (m.keys() for p in pub.values() for m in _wire(2, p)))) == set(
        map(frozenset, (m.keys() for p in ppub.values() for m in _wire(2, p))))
    plain, _, ppl = _instrumented(f"periodic:{S}", "paper_sim", noise=False)
    plain.run()
    assert not plain.leader.plans and eng.leader.plans and peng.leader.plans
    assert [t for t, _ in ppl[2]] == times
    assert all(not d.plan and d.p_state is None for p in ppl.values() for _, d in p)


def test_periodic_plans_spec_is_parsed_everywhere() -> None:
    """``periodic-plans:S`` parses in the control core, the CLI's argparse type and a
    scenario's ``trigger.policy``; a period ≤ 0 or not a number is refused naming the
    form. Kills: the prefix matched as ``periodic:`` (``periodic-plans:2`` refused or
    read as plain periodic), the period check skipped for periodic-plans."""
    import argparse

    from swarm.control.schedule import PeriodicPlansSchedule
    from swarm.control.trigger import parse_policy
    from swarm.errors import ConfigError
    from swarm.ops.commands import trigger_spec

    assert parse_policy("periodic-plans:2.5") == ("periodic-plans", 2.5)
    assert parse_policy("periodic:2.5") == ("periodic", 2.5)
    assert trigger_spec("periodic-plans:0.5") == "periodic-plans:0.5"
    for bad in ("periodic-plans:0", "periodic-plans:x", "periodic-plans:", "periodic-plans"):
        with pytest.raises(ConfigError, match=r"periodic-plans:SECONDS|expected event"):
            parse_policy(bad)
        with pytest.raises(argparse.ArgumentTypeError):
            trigger_spec(bad)
    sc = load_scenario("paper_sim")
    c = sc.controller(1, "periodic-plans:3")
    assert isinstance(c.schedule, PeriodicPlansSchedule) and c.schedule.period == 3.0
    assert c.pred is not None and c.pred.tau == sc.physics.actuator_tau > 0
    assert c.comm is None and sc.leader_controller("periodic-plans:3").plans


def test_broadcast_plan_times_strictly_increase_through_the_lag() -> None:
    """A correction ending at t = 4.0 s and the parent's corner at 4.1 s previewed by
    τ = 0.1 s (4.1 − 0.1 = 3.9999999999999996): two command changes one rounding
    apart, which ``+ τ`` maps to one instant, 4.1. The broadcast plan keeps one
    breakpoint there, with the later velocity (what velocity_at and advance read of the
    pair), so the state passes the wire's check (lagoon, predictive, t = 2 s: before, a
    robot process's ``RobotState`` refused its own state).

    Kills: the broadcast plan built breakpoint by breakpoint from the command plan
    without merging equal instants, or merging by keeping the earlier velocity.
    """
    from swarm.control.plan import advance, check_plan, velocity_at
    from swarm.control.trigger import PredictiveParams, PredictiveTrigger
    from swarm.net.messages import RobotState

    trig = PredictiveTrigger(PredictiveParams(lag_tau=0.1), d=1.0, max_speed=1.0)
    trig.w, trig.s_star = (0.05, 0.0, 0.0), 4.0
    ff_plan = ((4.1, 0.2, 0.0, 0.0),)
    trig._plan(0.0, (0.1, 0.0, 0.0), ff_plan)
    assert [b[0] for b in trig.cmd_plan] == [4.1 - 0.1, 4.0]
    assert trig.plan == ((4.1, 0.2, 0.0, 0.0),)
    check_plan(0.0, trig.plan)
    RobotState(1, 0, 0.0, (0.0, 0.0, 0.0), (0.15, 0.0, 0.0), 0.0, 0.0, 0, 1,
               trig.plan).encode()
    naive = tuple((tc + 0.1, *v) for tc, *v in trig.cmd_plan)
    for s in (3.0, 4.1, 5.0):
        assert velocity_at((0.15, 0.0, 0.0), trig.plan, s) == velocity_at(
            (0.15, 0.0, 0.0), naive, s)
        assert advance(0.0, (0.0, 0.0, 0.0), (0.15, 0.0, 0.0), trig.plan, s) == advance(
            0.0, (0.0, 0.0, 0.0), (0.15, 0.0, 0.0), naive, s)


# -- PredictiveSchedule's feedforward plan -------------------------------------------------
def test_feedforward_plan_takes_the_offset_off_every_axis() -> None:
    """The parent moves at (0.1, 0.2, 0.3) and plans (0.4, 0.5, 0.6) from 2 s; with an
    offset (a current ĉ or the drift d̂) of (0.01, 0.02, 0.04), the feedforward is the
    parent's velocity less the offset, now and in each planned change.

    Kills ``PredictiveSchedule._feedforward_plan`` (formerly the controller's) 5, 6, 7
    (``u + o`` on one axis now) and 9, 10, 11 (on one axis of the plan).
    """
    ctl = _predictive_controller()
    parent = NeighbourState(1, 0.0, np.zeros(3), np.array([0.1, 0.2, 0.3]),
                            plan=((2.0, 0.4, 0.5, 0.6),))
    off = (0.01, 0.02, 0.04)
    now, plan = ctl.schedule._feedforward_plan(parent, 1.0, off)
    assert now == pytest.approx((0.09, 0.18, 0.26), abs=1e-12)
    assert len(plan) == 1 and plan[0] == pytest.approx((2.0, 0.39, 0.48, 0.56), abs=1e-12)


# -- the rest rule (docs/PREDICTIVE.md §14) ---------------------------------------------
def _rest_schedule(rest_s: float | None = 1.0):
    """A PredictiveSchedule (d = 1 m, plans on, no lag) whose robot broadcast at t = 0
    holding still with nothing to correct: at rest from then on."""
    from swarm.control.schedule import PredictiveSchedule
    from swarm.control.trigger import PredictiveParams, PredictiveTrigger
    p = PredictiveParams(lag_tau=0.0, heartbeat_s=1000.0, settle_s=None, rest_s=rest_s)
    trig = PredictiveTrigger(p, d=1.0)
    z = (0.0, 0.0, 0.0)
    trig.fire(0.0, z, z, 0.0, 0.0, "first", z, z, z, ())
    return PredictiveSchedule(trig, feedforward=True)


def _view(t: float, parent: NeighbourState, current=(0.0, 0.0, 0.0), in_water=True,
          dt: float = 0.1):
    from swarm.control.schedule import TickView
    z = (0.0, 0.0, 0.0)
    return TickView(t, z, 0.0, 0.0, z, z, z, parent, in_water, current, False, 0.0, dt,
                    z, z)


def test_rest_rule_fires_once_rest_s_after_the_parents_last_state_and_again_on_a_new_one(
        ) -> None:
    """The robot at rest since its broadcast at 0; the parent's last state at 2 s, at
    rest too. With rest_s = 1 s: nothing at 2.8 s, "rest" at 3.0 s (rest_s after the
    parent's state, not after the robot's own broadcast), nothing more after that rest
    broadcast; a new parent state at 5 s (its own rest message) gives one more at 6 s.

    Kills: the delay counted from the robot's own broadcast alone (it would fire at
    1 s), the rule firing again on the same parent state (a rest message every rest_s),
    and a new parent state not re-arming it.
    """
    sched = _rest_schedule()
    z = np.zeros(3)
    parent = NeighbourState(0, 2.0, z, z)
    sched._planned_on = parent                  # the parent rule has seen this state
    assert sched.cruise_due(_view(1.0, parent)) is None
    assert sched.cruise_due(_view(2.8, parent)) is None
    assert sched.cruise_due(_view(3.0, parent)) == "rest"
    sched.pred.fire(3.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, "rest",
                    (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ())
    for t in (4.0, 5.0, 9.0):
        assert sched.cruise_due(_view(t, parent)) is None, t
    newer = NeighbourState(0, 5.0, z, z)
    sched._planned_on = newer
    assert sched.cruise_due(_view(5.5, newer)) is None
    assert sched.cruise_due(_view(6.0, newer)) == "rest"


def test_rest_rule_needs_both_at_rest_and_is_off_by_default() -> None:
    """No rest event while the parent moves (velocity 1 mm/s), has a planned change
    ahead, drifts with a current in the robot's model, or while the robot's own plan
    has a breakpoint ahead; none with ``rest_s`` None (the default).

    Kills ``_rest_due`` ignoring the parent's velocity, its plan, the current, or the
    robot's own plan (``PredictiveTrigger.at_rest``), and a default other than None.
    """
    from swarm.control.trigger import PredictiveParams
    assert PredictiveParams().rest_s is None
    z = np.zeros(3)
    moving = NeighbourState(0, 2.0, z, np.array([0.001, 0.0, 0.0]))
    planned = NeighbourState(0, 2.0, z, z, plan=((20.0, 0.1, 0.0, 0.0),))
    still = NeighbourState(0, 2.0, z, z)
    for parent, current in ((moving, (0.0, 0.0, 0.0)), (planned, (0.0, 0.0, 0.0)),
                            (still, (0.001, 0.0, 0.0))):
        sched = _rest_schedule()
        sched._planned_on = parent
        if any(current):
            sched.set_current(current)
        assert sched.cruise_due(_view(4.0, parent, current)) is None
    sched = _rest_schedule()
    sched._planned_on = still
    sched.pred.plan = ((20.0, 0.1, 0.0, 0.0),)    # its own broadcast moves again at 20 s
    assert sched.cruise_due(_view(4.0, still)) is None
    sched = _rest_schedule(None)
    sched._planned_on = still
    assert sched.cruise_due(_view(4.0, still)) is None


def test_rest_rule_removes_the_standing_residual_on_paper_sim() -> None:
    """paper_sim (no noise) under the predictive trigger: the leader stops at 56.7 s
    and the robots come to rest 1.7–1.8 mm off formation (each planned stop falls
    between two control ticks: ~v·dt/2 at 0.4 m/s and 100 Hz), a residual below every
    threshold that only the heartbeat would revisit (the area rules, which remove part of
    it, off). With rest_s = 1 s every robot sends
    rest events after the stop and none before it, and the RMS error over the last 10 %
    falls at least tenfold for at most one more update per robot.

    Kills the rest rule never firing in a run (e.g. the broadcast velocity at rest not
    recognised as zero), firing while the formation moves, or re-planning without
    removing the residual.
    """
    import copy

    import yaml

    from swarm.config.scenario import parse_scenario, scenario_dir
    raw = yaml.safe_load((scenario_dir() / "paper_sim.yaml").read_text())
    out = {}
    for rest in (None, 1.0):
        r = copy.deepcopy(raw)
        pred = r.setdefault("trigger", {}).setdefault("predictive", {})
        pred["rest_s"], pred["area_s"] = rest, 0.0    # the rest rule alone (area: §15)
        sc = parse_scenario(r)
        eng = Engine(sc, "predictive")
        times: list[float] = []
        for c in eng.ctrl.values():
            orig = c.schedule.cruise_due

            def due(view, _orig=orig, _times=times):
                reason = _orig(view)
                if reason == "rest":
                    _times.append(view.t)
                return reason
            c.schedule.cruise_due = due            # type: ignore[method-assign]
        res = eng.run()
        rows = res.summary["robots"].values()
        out[rest] = (np.mean([x["rms_error_last10pct_m"] for x in rows]),
                     np.mean([x["updates"] for x in rows]), times)
        stop = sc.leader.trajectory().end_time
    (e0, u0, t0), (e1, u1, t1) = out[None], out[1.0]
    assert t0 == [] and len(t1) >= 3 and min(t1) > stop
    assert e1 < e0 / 10 and u1 <= u0 + 1.0


def test_rest_rule_previews_a_parents_rest_correction_sent_since_the_robot_rested() -> None:
    """A parent state whose plan still moves (0.01 m/s until 7 s) but ends at rest counts
    as at rest when it was sent after the robot came to rest (its own rest correction,
    which the robot's plan previews): the robot fires rest_s after it, at 6 s, before
    the parent's correction ends. The same state sent before the robot came to rest (a
    parent still on its way to the stop) does not count until its plan has ended.

    Kills the rest rule waiting for the parent's correction to end (one plan length more
    per level of the tree), and one that takes any plan ending at rest for rest (robots
    would re-plan while the formation still moves towards its stop).
    """
    z = np.zeros(3)
    v = np.array([0.01, 0.0, 0.0])
    sched = _rest_schedule()
    still = NeighbourState(0, 0.0, z, z)
    sched._planned_on = still
    assert sched.cruise_due(_view(0.5, still)) is None       # the robot at rest from 0.5 s
    fixing = NeighbourState(0, 5.0, z, v, plan=((7.0, 0.0, 0.0, 0.0),))
    sched._planned_on = fixing
    assert sched.cruise_due(_view(5.5, fixing)) is None
    assert sched.cruise_due(_view(6.0, fixing)) == "rest"
    early = _rest_schedule()
    early._planned_on = fixing
    assert early.cruise_due(_view(6.0, fixing)) is None      # came to rest at 6 s only
    assert early.cruise_due(_view(6.5, fixing)) is None
    assert early.cruise_due(_view(7.0, fixing)) == "rest"    # the parent's plan has ended


def test_engine_passes_each_filters_sigma_to_the_trigger() -> None:
    """With localization noise (lake_gusts: 5 mm fixes with misses, so the robots'
    filters differ) every robot's trigger sees, in its tick view, the σ its own Kalman
    filter reports that tick (``PositionKalman.uncertainty``, > 0); without noise
    (paper_sim) it sees None (the positions are exact: no dead band, today's behaviour).

    Kills: σ not passed from the engine to ``RobotController.step``, dropped between the
    controller and the schedule (``TickView.sigma`` None), another robot's filter's σ, or
    one taken after the filter's predict (a tick late).
    """
    for name, noise in (("lake_gusts", True), ("paper_sim", False)):
        eng = Engine(load_scenario(name), "predictive", 0, noise=noise)
        seen: dict[int, list[tuple[float | None, float | None]]] = {}
        for rid, c in eng.ctrl.items():
            sched, log = c.schedule, seen.setdefault(rid, [])
            own = eng.filters.get(rid)

            def due(view, _due=sched.cruise_due, _f=own, _log=log):
                f = _f
                _log.append((view.sigma, f.uncertainty if f is not None else None))
                return _due(view)
            sched.cruise_due = due              # type: ignore[method-assign]
        eng.run(3.0)
        for rid, log in seen.items():
            assert log, f"robot {rid} never reached the cruise rule"
            if noise:
                assert all(s == own and s is not None and s > 0 for s, own in log), rid
                sigmas = {s for s, _ in log}
                assert len(sigmas) > 1          # it follows the filter as fixes come
            else:
                assert all(s is None for s, _ in log), rid
        if noise:       # the filters differ: a robot given another's σ would be caught
            per_robot = [[s for s, _ in log] for log in seen.values()]
            assert len({tuple(v) for v in per_robot}) > 1
