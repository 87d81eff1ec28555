"""Broadcast plans (docs/PREDICTIVE.md §11): the plan maths, the wire (state and command
version 2), the leader's plan, the predictive trigger's command and broadcast plans, the
controller acting on them without a message, and the engine end to end. Each test names
the mutation it kills.
"""

from __future__ import annotations

import math
from pathlib import Path

import msgpack
import msgspec
import numpy as np
import pytest
import yaml

from simulator.engine import Engine
from swarm.config.scenario import parse_scenario
from swarm.control.controller import NeighbourState
from swarm.control.leader import LeaderController, ReferenceTrajectory
from swarm.control.linkage import desired_edge_xyz
from swarm.control.plan import MAX_BREAKPOINTS, advance, check_plan, velocity_at
from swarm.control.trigger import PredictiveParams, PredictiveTrigger
from swarm.errors import MessageError
from swarm.net import messages as m

SCENARIOS = Path(__file__).resolve().parent.parent / "swarm" / "config" / "scenarios"
Z = (0.0, 0.0, 0.0)


def _same(plan, want) -> bool:
    """Two plans with the same breakpoints, to 1e-9."""
    a, b = np.array(plan, dtype=float), np.array(want, dtype=float)
    return a.shape == b.shape and bool(np.allclose(a, b, atol=1e-9))


# -- the maths -------------------------------------------------------------------------
def test_velocity_at_switches_at_each_breakpoint_inclusive() -> None:
    """Kills: ``ti >= t`` for ``ti > t`` (a switch one instant late), or the last
    breakpoint's velocity not kept after it."""
    plan = ((1.0, 1.0, 0.0, 0.0), (2.0, 0.0, 2.0, 0.0))
    assert velocity_at(Z, plan, 0.999) == Z
    assert velocity_at(Z, plan, 1.0) == (1.0, 0.0, 0.0)
    assert velocity_at(Z, plan, 2.0) == (0.0, 2.0, 0.0)
    assert velocity_at(Z, plan, 1e6) == (0.0, 2.0, 0.0)


def test_advance_integrates_each_segment() -> None:
    """From (1, 0, 0) at t = 0 with u = (1, 0, 0), then (0, 2, 0) from 1 s, then still
    from 2 s: (2, 0, 0) at 1 s, (2, 2, 0) at 2 s and after; before t0 the state's own
    velocity backwards.

    Kills: a segment integrated with the next one's velocity, the time cursor not
    advanced (a segment counted twice), the last segment extrapolated with ``u``.
    """
    p0, u = (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)
    plan = ((1.0, 0.0, 2.0, 0.0), (2.0, 0.0, 0.0, 0.0))
    assert advance(0.0, p0, u, plan, 0.5) == pytest.approx((1.5, 0.0, 0.0))
    assert advance(0.0, p0, u, plan, 1.0) == pytest.approx((2.0, 0.0, 0.0))
    assert advance(0.0, p0, u, plan, 1.5) == pytest.approx((2.0, 1.0, 0.0))
    assert advance(0.0, p0, u, plan, 7.0) == pytest.approx((2.0, 2.0, 0.0))
    assert advance(0.0, p0, u, plan, -1.0) == pytest.approx((0.0, 0.0, 0.0))
    assert advance(0.0, p0, u, (), 3.0) == pytest.approx((4.0, 0.0, 0.0))


@pytest.mark.parametrize("plan,match", [
    ([(1.0, 0, 0, 0)], "not after the state's time"),
    ([(2.0, 0, 0, 0), (2.0, 0, 0, 0)], "not after the previous breakpoint's"),
    ([(2.0, 0, 0)], "3 numbers, expected 4"),
    ([(2.0, math.nan, 0, 0)], "not finite"),
    ([(2.0 + i, 0, 0, 0) for i in range(MAX_BREAKPOINTS + 1)], "at most"),
])
def test_check_plan_refuses_what_a_receiver_cannot_integrate(plan, match) -> None:
    """Kills: ``>=`` for ``>`` in the time order, a missing length, finiteness or count
    check."""
    with pytest.raises(ValueError, match=match):
        check_plan(1.0, plan)
    assert check_plan(1.0, [(1.5, 0, 0, 0), (2.5, 1, 2, 3)]) == (
        (1.5, 0.0, 0.0, 0.0), (2.5, 1.0, 2.0, 3.0))


def test_neighbour_state_extrapolates_its_plan() -> None:
    """Kills: ``position_at`` / ``position_at_xyz`` ignoring the plan (the paper's
    straight line), or ``velocity_at_xyz`` returning ``u`` after a breakpoint."""
    s = NeighbourState(1, 0.0, np.zeros(3), np.array([1.0, 0.0, 0.0]),
                       plan=((1.0, 0.0, 1.0, 0.0),))
    assert s.position_at_xyz(2.0) == pytest.approx((1.0, 1.0, 0.0))
    assert s.position_at(2.0) == pytest.approx([1.0, 1.0, 0.0])
    assert s.velocity_at_xyz(0.5) == (1.0, 0.0, 0.0)
    assert s.velocity_at_xyz(1.5) == (0.0, 1.0, 0.0)
    plain = NeighbourState(1, 0.0, np.zeros(3), np.array([1.0, 0.0, 0.0]))
    assert plain.position_at_xyz(2.0) == (2.0, 0.0, 0.0)


# -- the wire --------------------------------------------------------------------------
STATE = dict(id=1, seq=3, t=0.5, p=(1.0, 2.0, 0.0), u=(0.1, 0.0, 0.0), A=0.0, B=0.0, mode=0,
             events=1)
PLAN = ((1.5, 0.0, 0.1, 0.0), (2.5, 0.2, 0.0, 0.0))


@pytest.mark.parametrize("cls,fields", [
    (m.RobotState, STATE),
    (m.Command, dict(id=1, seq=3, t=0.5, u=(0.1, 0.0, 0.0))),
])
def test_a_plan_is_version_2_and_no_plan_is_version_1(cls, fields) -> None:
    """A message with a plan is the plain msgpack map ``{"v": 2, "k", <fields>, "plan"}``
    and decodes to itself; without one (None or empty) it is the version-1 map, the
    bytes of earlier builds.

    Kills: the version byte left at 1 with a plan, an empty plan written as version 2
    (every robot of a paper run would change its bytes), the plan not last, a plan lost
    in decoding.
    """
    kind = cls.__struct_config__.tag
    with_plan = cls(**fields, plan=PLAN)
    data = with_plan.encode()
    assert data == msgpack.packb({"v": 2, "k": kind, **fields,
                                  "plan": [list(b) for b in PLAN]})
    back = m.decode(data, kind)
    assert back == with_plan and back.plan == PLAN
    v1 = msgpack.packb({"v": 1, "k": kind, **fields})
    assert cls(**fields).encode() == v1 == cls(**fields, plan=()).encode()
    assert m.decode(v1, kind).plan is None


@pytest.mark.parametrize("cls,fields", [
    (m.RobotState, STATE),
    (m.Command, dict(id=1, seq=3, t=0.5, u=(0.1, 0.0, 0.0))),
])
def test_a_bad_plan_is_refused_on_receipt(cls, fields) -> None:
    """A plan that goes back in time, starts before the message's own time, is too long,
    is nil in version 2, or comes in a version-1 map: MessageError naming ``plan``.

    Kills: a plan decoded without the cross-field check (a receiver integrating
    backwards), the length bound dropped, nil accepted as "no plan" in version 2.
    """
    kind = cls.__struct_config__.tag
    good = msgpack.unpackb(cls(**fields, plan=PLAN).encode())
    bad = [
        ({**good, "plan": [[0.4, 0, 0, 0]]}, rf"{kind}\.plan: plan breakpoint 0 at t=0.4"),
        ({**good, "plan": [[2.0, 0, 0, 0], [1.0, 0, 0, 0]]}, "previous breakpoint"),
        ({**good, "plan": [[1.0 + i, 0, 0, 0] for i in range(MAX_BREAKPOINTS + 1)]},
         rf"{kind}\.plan"),
        ({**good, "plan": None}, rf"{kind}\.plan: expected a list"),
        ({**good, "plan": [[1.0, 0, 0, 99.0]]}, rf"{kind}\.plan"),      # |u| > VEL_MAX
        ({**good, "v": 1}, "unexpected fields"),
    ]
    for raw, match in bad:
        with pytest.raises(MessageError, match=match):
            m.decode(msgpack.packb(raw), kind)
    with pytest.raises(MessageError, match=rf"{kind}\.plan"):
        cls(**fields, plan=((0.1, 0.0, 0.0, 0.0),))


def test_replacing_a_plan_validates_it() -> None:
    """Kills: ``msgspec.structs.replace`` bypassing the plan check."""
    s = m.RobotState(**STATE)
    with pytest.raises(MessageError, match=r"state\.plan"):
        msgspec.structs.replace(s, plan=((0.5, 0.0, 0.0, 0.0),))


# -- the leader ------------------------------------------------------------------------
def test_leader_plan_lists_the_references_next_velocity_changes() -> None:
    """A path (0,0,0) → (1,0,0) → (1,1,0) at 0.5 m/s: from t = 0 the leader's state plans
    (0, 0.5, 0) from 2 s and rest from 4 s; at 3 s only the stop is left; without plans
    the state carries none.

    Kills: the plan not sent, past knots kept, the velocity before a knot put at it.
    """
    traj = ReferenceTrajectory([(0, 0, 0), (1, 0, 0), (1, 1, 0)], 0.5)
    lead = LeaderController(traj, plans=True)
    d = lead.step(0.0)
    assert d.publish and _same(d.plan, ((2.0, 0.0, 0.5, 0.0), (4.0, 0.0, 0.0, 0.0)))
    assert _same(lead.plan(3.0), ((4.0, 0.0, 0.0, 0.0),))
    assert LeaderController(traj).step(0.0).plan == ()


# -- the trigger's plans and the controller ----------------------------------------------
def _controller(**predictive):
    raw = yaml.safe_load((SCENARIOS / "paper_sim.yaml").read_text())
    raw["safety"] = {"enabled": False}
    raw["trigger"]["predictive"] = {"floor": 0.005, "pred": 0.02, "heartbeat_s": 100.0,
                                    **predictive}
    sc = parse_scenario(raw)
    return sc.controller(1, "predictive")       # robot 1: its parent is the leader


def test_cruise_event_plans_the_correction_end_and_the_parents_changes() -> None:
    """Robot 1 at rest, 0.1 m off its place, its parent (the leader) at rest planning
    0.3 m/s along x from t = 5 s. The first event's command is ``−k Δê``; its command
    plan switches to rest at ``s* = 1/k`` and to the parent's 0.3 m/s at ``5 − τ``
    (through the thruster lag the robot then moves when the parent does); the broadcast
    plan is the command plan ``τ`` later. Between events the controller actuates the plan
    with no command message (``command_changed`` False) and no state.

    Kills: no end of correction (the held command overshoots), the parent's change not
    previewed (``t_i`` for ``t_i − τ``), the broadcast plan not shifted by τ, a command
    message at each breakpoint, the arrival rule still firing with plans.
    """
    c = _controller()
    tau, k = c.pred.tau, c.control.k
    assert tau > 0 and c.pred.params.plans
    parent = NeighbourState(0, 0.0, np.zeros(3), np.zeros(3), plan=((5.0, 0.3, 0.0, 0.0),))
    ed = np.array(desired_edge_xyz(c.link.alpha, c.link.beta, c.link.d))
    off = np.array([0.1, 0.0, 0.0])
    d0 = c.step(0.0, ed + off, parent, {})
    assert d0.publish and d0.command_changed
    u0 = -k * off
    assert d0.u == pytest.approx(u0)
    s_star = 1.0 / k
    assert _same(d0.cmd_plan, ((s_star, 0.0, 0.0, 0.0), (5.0 - tau, 0.3, 0.0, 0.0)))
    assert _same(d0.plan, ((s_star + tau, 0.0, 0.0, 0.0), (5.0, 0.3, 0.0, 0.0)))
    dt = c.tick
    for i in range(1, int(7.0 / dt)):
        t = i * dt
        # the robot where the plan says: on the model, the parent on its own plan
        d = c.step(t, np.array(c.pred.model_position(t)), parent, {})
        assert not d.publish and not d.command_changed, t
        want = u0 if t < s_star else (0.0, 0.0, 0.0) if t < 5.0 - tau else (0.3, 0.0, 0.0)
        assert d.u == pytest.approx(want, abs=1e-12), t
    assert c.pred.reasons["arrival"] == 0 and c.counters.commands == 1


def test_trigger_plan_saturates_and_caps_its_breakpoints() -> None:
    """A parent plan of 10 changes: the command plan keeps the first
    ``MAX_BREAKPOINTS``, each saturated to the robot's speed limit.

    Kills: no cap (a state the wire refuses), no saturation (a planned command the
    actuators cannot follow, so the broadcast plan lies).
    """
    t = PredictiveTrigger(PredictiveParams(lag_tau=0.0), d=1.0, max_speed=0.5)
    ff_plan = tuple((1.0 + i, 2.0, 0.0, 0.0) for i in range(10))
    t.fire(0.0, Z, (0.1, 0.0, 0.0), 0.0, 0.0, "first", (-0.2, 0.0, 0.0), Z, Z, ff_plan)
    assert len(t.cmd_plan) == MAX_BREAKPOINTS == len(t.plan)
    assert all(math.hypot(*b[1:]) <= 0.5 + 1e-12 for b in t.cmd_plan)
    m.RobotState(**STATE | {"t": 0.0}, plan=t.plan)     # the wire takes it


def test_avoidance_events_carry_no_plan() -> None:
    """Kills: an avoidance broadcast keeping the last cruise plan (receivers would
    follow a correction the robot abandoned)."""
    t = PredictiveTrigger(PredictiveParams(lag_tau=0.1), d=1.0, max_speed=0.5)
    t.fire(0.0, Z, (0.1, 0.0, 0.0), 0.0, 0.0, "first", (-0.2, 0.0, 0.0), Z, Z, ())
    assert t.plan and t.cmd_plan
    t.fire(0.5, Z, (0.0, 0.2, 0.0), 0.0, 0.0, "mode")
    assert t.plan == () and t.cmd_plan == () and t.planned_command(9.0) == (0.0, 0.2, 0.0)


def test_physics_follows_a_commands_plan() -> None:
    """The pool-physics process holds a command and switches at its plan's breakpoints;
    the leader's truth follows the leader's plan.

    Kills: physics holding ``cmd.u`` alone (the robot's correction would never end), or
    switching a breakpoint early.
    """
    import time

    from simulator.physics_node import PhysicsProcess
    from swarm.config.scenario import load_scenario
    from swarm.net.clock import SimClock

    sc = load_scenario("paper_pool")
    proc = PhysicsProcess(sc, SimClock(time.time(), 1.0))
    rid = sc.robot_ids[0]
    row = proc.row[rid]
    proc.inbox.latest[("cmd", rid)] = m.Command(rid, 1, 1.0, (0.1, 0.0, 0.0),
                                                plan=((2.0, 0.0, 0.2, 0.0),))
    proc.actuate(1.999)
    assert proc.u[row].tolist() == [0.1, 0.0, 0.0]
    proc.actuate(2.0)
    assert proc.u[row].tolist() == [0.0, 0.2, 0.0]


# -- end to end ------------------------------------------------------------------------
def test_engine_plans_beat_periodic_sampling_on_a_generated_tree() -> None:
    """On a generated 20-robot tree (straight path, two spheres) the predictive trigger
    with plans (floor 0.005) needs under half the state messages of periodic sampling at
    T = 2 s
    (deadbeat there: T = 1/k) at no worse last-10 % error, and sends one command per
    state (each carries its plan): the wire's count is the state count's twice.

    Kills: plans not reaching the children (the engine's bus), commands sent at
    breakpoints, a broadcast plan that does not match the motion (errors or messages
    up).
    """
    from dataclasses import replace

    from swarm.config.generate import generate_tree

    sc = generate_tree(20, seed=0, top_view_spacing=0)
    # the frontier's floor for errors this low (the default, 0.02, sits above noise)
    tr = sc.trigger
    sc = replace(sc, trigger=replace(tr, predictive=replace(tr.predictive, floor=0.005)))
    runs = {}
    for trig in ("predictive", "periodic:2"):
        eng = Engine(sc, trig)
        res = eng.run()
        robots = res.summary["robots"].values()
        runs[trig] = (np.mean([r["publishes"] for r in robots]),
                      np.mean([r["commands"] for r in robots]),
                      np.mean([r["rms_error_last10pct_m"] for r in robots]),
                      res.summary["collisions"])
    pm, pc, pe, pcoll = runs["predictive"]
    qm, _, qe, _ = runs["periodic:2"]
    assert pm < 0.5 * qm and pe <= qe and pcoll == 0
    assert pc <= pm * 1.05


def test_settle_rule_bounds_a_residuals_integral_after_the_plan() -> None:
    """After a plan (here: none, Δê = 0, so it is done at once) a residual below the
    floor ``c`` still fires once its integral reaches ``settle_s · c``: a residual of
    ``c/2`` after ``2 settle_s``; none while the plan runs; the integral restarts at the
    event.

    Kills: the integral not accumulated (a residual below the floor held until the
    heartbeat: the plateau a launched robot 3 of paper_sim sat on, 4 cm on its 2 m link),
    ``>`` for ``>=``, no reset at an event, the rule active while a correction runs.
    """
    p = PredictiveParams(floor=0.02, pred=1.0, heartbeat_s=100.0, settle_s=1.0, lag_tau=0.0,
                         area_s=0.0)             # the settle rule alone (area rules: §15)
    t = PredictiveTrigger(p, d=1.0)
    t.fire(0.0, Z, Z, 0.0, 0.0, "first", Z, Z, Z, ())
    half = (0.01, 0.0, 0.0)                      # c / 2
    dt = 0.01
    fired = None
    for i in range(1, 400):
        r = t.cruise_reason(i * dt, Z, half, 0.0, 0.0, dt)
        if r is not None:
            fired = i * dt
            break
    assert r == "settle" and fired == pytest.approx(2.0, abs=1.5 * dt)
    t.fire(fired, Z, Z, 0.0, 0.0, r, half, Z, Z, ())
    assert t.residual_area == 0.0 and not t.settle_due
    # a plan running (Δê = 0.1, w = −0.05: s* = 2 s): no settle while it runs
    t2 = PredictiveTrigger(p, d=1.0)
    t2.fire(0.0, Z, (-0.05, 0.0, 0.0), 0.0, 0.0, "first", (0.1, 0.0, 0.0), Z, Z, ())
    for i in range(1, 190):
        s = i * dt
        model = t2.model_error(s)
        assert t2.cruise_reason(s, Z, (model[0] + 0.01, 0.0, 0.0), 0.0, 0.0, dt) is None, s
    off = PredictiveTrigger(PredictiveParams(floor=0.02, pred=1.0, heartbeat_s=100.0,
                                             settle_s=None, lag_tau=0.0, area_s=0.0),
                            d=1.0)
    off.fire(0.0, Z, Z, 0.0, 0.0, "first", Z, Z, Z, ())
    assert all(off.cruise_reason(i * dt, Z, half, 0.0, 0.0, dt) is None
               for i in range(1, 1000))


def test_parent_rule_replans_when_the_parents_new_plan_moves_it() -> None:
    """Robot 1 planned on its parent at rest. A new parent state planning 0.1 m/s from
    t = 2 s moves the parent 0.1 (s − 2) away from where the robot's plan expects it:
    over the heartbeat (100 s here) that passes the floor, so the robot re-plans at once
    (reason "parent"), once; a keep-alive (same state again) and a new state with the
    same motion do not.

    Kills: the rule missing (the robot drifts by the parent's correction until its own
    floor: the tree20cross transient), judged every tick (a keep-alive would re-plan),
    the breakpoints left out of the evaluated times (a change that ends before the
    horizon would be missed).
    """
    c = _controller()
    ed = np.array(desired_edge_xyz(c.link.alpha, c.link.beta, c.link.d))
    rest = NeighbourState(0, 0.0, np.zeros(3), np.zeros(3))
    d = c.step(0.0, ed, rest, {})
    assert d.publish and c.pred.reasons["first"] == 1
    same = NeighbourState(0, 0.5, np.zeros(3), np.zeros(3))          # still at rest
    assert not c.step(0.5, ed, same, {}).publish
    assert not c.step(0.55, ed, same, {}).publish                      # a keep-alive
    # out 5 cm and back: only the breakpoint at 2.5 s sees it (no displacement at the end)
    moving = NeighbourState(0, 1.0, np.zeros(3), np.zeros(3),
                            plan=((2.0, 0.1, 0.0, 0.0), (2.5, -0.1, 0.0, 0.0),
                                  (3.0, 0.0, 0.0, 0.0)))
    d = c.step(1.0, ed, moving, {})
    assert d.publish and c.pred.reasons["parent"] == 1
    assert not c.step(1.05, ed, moving, {}).publish
    small = NeighbourState(0, 1.5, np.zeros(3), np.zeros(3),
                           plan=((2.0, 0.1, 0.0, 0.0), (2.5 + 0.001, -0.1, 0.0, 0.0),
                                 (3.0, 0.0, 0.0, 0.0)))
    assert not c.step(1.5, np.array(c.pred.model_position(1.5)), small, {}).publish


# -- plan.advance over segments not 1 s long -----------------------------------------------
def test_advance_integrates_every_axis_over_segments_not_one_second_long() -> None:
    """From p = (1, 2, 3) at t0 = 0 with u = (0.1, 0.2, 0.3), then (0.5, −0.25, 0.125)
    from 0.5 s: at 2.5 s the point is p + u · 0.5 + v · 2 on each axis.

    Kills ``plan.advance`` 13, 15 (``vy / dt``, ``vz / dt`` in a segment: the segments of
    test_advance_integrates_each_segment are 1 s long, where dividing is multiplying), 14
    (``z − vz dt`` in a segment) and 24 (``z − vz dt`` in the last one).
    """
    p, u = (1.0, 2.0, 3.0), (0.1, 0.2, 0.3)
    v = (0.5, -0.25, 0.125)
    got = advance(0.0, p, u, ((0.5, *v),), 2.5)
    want = tuple(p[i] + u[i] * 0.5 + v[i] * 2.0 for i in range(3))
    assert got == pytest.approx(want, abs=1e-12)
    # a point inside the first segment: u alone, z included
    assert advance(0.0, p, u, ((0.5, *v),), 0.25) == pytest.approx(
        tuple(p[i] + u[i] * 0.25 for i in range(3)), abs=1e-12)
