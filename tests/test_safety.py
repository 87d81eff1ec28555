"""The safety filter, the current observer and the violation accounting (docs/SAFETY.md).

Each test says which bug (mutation) it kills.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from simulator.engine import Engine
from simulator.physics import PoolPhysics
from swarm.config.scenario import load_scenario, parse_scenario
from swarm.control.disturbance import CurrentObserver
from swarm.control.potential import Plane, Sphere
from swarm.control.safety import (
    SafetyParams,
    barrier_rows,
    effective_gamma,
    filter_velocity,
    solve_closed_form,
    solve_quadprog,
)
from swarm.errors import ScenarioError

R = 0.15
VMAX = 0.6
TAU = 0.1
DT = 0.05
GAMMA = effective_gamma(2.0, TAU)
MARGIN = 0.03


def _toward(p: np.ndarray, q: np.ndarray, speed: float = VMAX) -> tuple[float, float, float]:
    d = q - p
    d = d / np.linalg.norm(d) * speed
    return float(d[0]), float(d[1]), float(d[2])


def test_robot_aimed_straight_at_a_sphere_stops_short_of_it() -> None:
    """Head-on at full speed into a sphere, through the real pool physics (thruster lag).

    Kills: a wrong sign of ``a`` or ``b``, γ not capped for the lag (overshoot into
    the sphere), the margin left out, the ball constraint ignored.
    """
    ball = Sphere("ball", (2.0, 0.0, 0.0), 0.2)
    ph = PoolPhysics([1], [R], [VMAX], [ball], actuator_tau=TAU)
    st = ph.initial_state(np.array([[0.0, 0.0, 0.0]]))
    interventions = 0
    for _ in range(400):                            # 20 s
        p = st.p[0]
        u0 = _toward(p, np.array(ball.center))
        res = filter_velocity(u0, *p.tolist(), R, VMAX, [ball], [], 2.0, GAMMA, MARGIN)
        interventions += res.intervened
        ph.step(st, np.array([res.u]), DT)
    assert ph.contacts == 0
    clearance = np.linalg.norm(st.p[0] - ball.center) - R - 0.2
    assert 0.0 < ph.min_clearance_robot[0]
    assert clearance == pytest.approx(MARGIN, abs=0.01)   # it stops at the margin
    assert np.linalg.norm(st.v[0]) < 1e-3                # ... and stays there
    assert interventions > 0


def test_robot_aimed_beside_a_sphere_slides_around_it() -> None:
    """Aimed 0.1 m off a sphere's centre towards a goal behind it: it passes, no contact.

    Kills: a filter that only stops (the tangential part of ``u⁰`` must survive).
    """
    ball = Sphere("ball", (2.0, 0.0, 0.0), 0.2)
    goal = np.array([4.0, 0.1, 0.0])
    ph = PoolPhysics([1], [R], [VMAX], [ball], actuator_tau=TAU)
    st = ph.initial_state(np.array([[0.0, 0.1, 0.0]]))
    for _ in range(400):
        p = st.p[0]
        dist = float(np.linalg.norm(goal - p))
        u0 = _toward(p, goal, min(VMAX, 0.5 * dist))
        res = filter_velocity(u0, *p.tolist(), R, VMAX, [ball], [], 2.0, GAMMA, MARGIN)
        ph.step(st, np.array([res.u]), DT)
    assert ph.contacts == 0
    assert st.p[0][0] > 3.5                      # it got past the sphere


def test_two_robots_aimed_at_each_other_never_touch() -> None:
    """Two robots swap places head-on at full speed, each filtering with the other's position.

    Exactly head-on, the QP alone would stop both (symmetric deadlock); the right-hand
    rule lets them pass. Kills: the pairwise split (γ/2) dropped or doubled, the normal's
    direction flipped, a neighbour ignored, the right-hand rule's sign (both turning the
    same way keeps them blocked).
    """
    ph = PoolPhysics([1, 2], [R, R], [VMAX, VMAX], [], actuator_tau=TAU)
    start = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    st = ph.initial_state(start)
    goals = start[::-1]
    interventions = 0
    for _ in range(400):
        p = st.p.copy()
        u = []
        for k, other in ((0, 1), (1, 0)):
            dist = float(np.linalg.norm(goals[k] - p[k]))
            u0 = _toward(p[k], goals[k], min(VMAX, 0.5 * dist)) if dist > 1e-9 else (0, 0, 0)
            res = filter_velocity(u0, *p[k].tolist(), R, VMAX, [],
                                  [(f"robot{other + 1}", p[other].tolist(), R)], 2.0, GAMMA,
                                  MARGIN)
            interventions += res.intervened
            u.append(res.u)
        ph.step(st, np.array(u), DT)
    assert ph.contacts == 0
    assert ph.min_clearance > 0.0
    assert interventions > 0
    np.testing.assert_allclose(st.p, goals, atol=0.05)     # they passed each other


def test_infeasible_case_is_counted_and_the_robot_stops() -> None:
    """A robot squeezed between two walls closer than its diameter: no safe command exists.

    Kills: an infeasible QP answered with the nominal command, not counted, or a fallback
    that is not the stop.
    """
    walls = [Plane("w-", (-0.14, 0.0, 0.0), (1.0, 0.0, 0.0)),
             Plane("w+", (0.14, 0.0, 0.0), (-1.0, 0.0, 0.0))]
    res = filter_velocity((0.3, 0.0, 0.0), 0.0, 0.0, 0.0, R, VMAX, walls, [], 2.0, GAMMA,
                          MARGIN)
    assert res.infeasible and res.intervened
    assert res.u == (0.0, 0.0, 0.0)
    # ... and in a current, the safest stop holds station against it
    res = filter_velocity((0.3, 0.0, 0.0), 0.0, 0.0, 0.0, R, VMAX, walls, [], 2.0, GAMMA,
                          MARGIN, current=(0.0, 0.05, 0.0))
    assert res.infeasible and res.u == pytest.approx((0.0, -0.05, 0.0))
    # through the controller: counted
    sc = load_scenario("paper_pool")
    ctrl = sc.controller(1)
    ctrl.obstacles = tuple(walls)
    from swarm.control.controller import NeighbourState
    parent = NeighbourState(3, 0.0, np.array([2.0, 0.0, 0.0]), np.zeros(3))
    d = ctrl.step(0.0, np.zeros(3), parent, {})
    assert ctrl.counters.infeasible == 1 and ctrl.counters.interventions == 1
    assert d.safety is not None and d.safety.infeasible
    np.testing.assert_array_equal(d.u, np.zeros(3))
    assert d.u_nominal is not None and np.linalg.norm(d.u_nominal) > 0


def _one_robot(current: float, safety: bool, trigger: str = "continuous") -> float:
    sc = parse_scenario({
        "name": "current", "tick_hz": 20, "settle_s": 20, "planar": True,
        "leader": {"id": 0, "speed": 0.2, "start_s": 1.0,
                   "waypoints": [[0, 0, 0], [4, 0, 0]]},
        "robots": [{"id": 1, "initial": [-1.0, 0.0, 0.0]}],
        "links": [{"parent": 0, "child": 1, "alpha": "pi", "d": 1.0}],
        "control": {"k": 0.5, "omega": 0.5},
        "apf": {"eta": 0.002, "d0": 0.05, "d_r": 0.5, "d_sen": 2.0, "f_max": 1.0,
                "delta": 0.1},
        "trigger": {"sigma": 1.0, "gamma": 0.2, "c0": 0.005},
        "physics": {"actuator_tau": TAU, "current": {"mean": [0.0, current, 0.0]}},
        "safety": {"enabled": safety},
    })
    return Engine(sc, trigger).run().summary["robots"]["1"]["rms_error_last10pct_m"]


def test_constant_current_is_rejected() -> None:
    """A steady 3 cm/s cross current: the paper's law keeps ``c/k`` = 6 cm, ours ~0.

    Kills: the observer off, its sign flipped, ĉ fed to the extrapolation but not to the
    command (or twice), the leader treated as swimming in the current.
    """
    assert _one_robot(0.03, safety=False) == pytest.approx(0.03 / 0.5, rel=0.05)
    assert _one_robot(0.03, safety=True) < 1e-3
    assert _one_robot(0.03, safety=True, trigger="event") < 0.01


def test_current_observer_converges_and_is_bounded() -> None:
    """The observer alone, fed the pool's own model: ĉ → c; a pinned robot saturates at c_max.

    Kills: the lag model differing from the pool's, the anti-windup bound missing.
    """
    c = np.array([0.02, -0.03, 0.0])
    ph = PoolPhysics([1], [R], [VMAX], [], actuator_tau=TAU, current_mean=tuple(c))
    st = ph.initial_state(np.zeros((1, 3)))
    obs = CurrentObserver(DT, TAU, VMAX, 0.5, 0.2)
    for k in range(600):
        obs.update(tuple(st.p[0].tolist()))
        u = (0.2 * math.cos(0.1 * k), 0.1, 0.0)
        obs.command(u)
        ph.step(st, np.array([u]), DT)
    assert np.array(obs.c) == pytest.approx(c, abs=1e-4)
    pinned = CurrentObserver(DT, TAU, VMAX, 0.5, 0.2)
    for _ in range(600):
        pinned.update((0.0, 0.0, 0.0))           # commanded 0.5 m/s, never moves
        pinned.command((0.5, 0.0, 0.0))
    assert math.hypot(*pinned.c) == pytest.approx(0.2)


def test_closed_form_equals_quadprog_on_random_problems() -> None:
    """The active-set enumeration gives quadprog's optimum (1-4 barriers, the speed ball).

    Kills: a wrong candidate (line, vertex, disc clamp) or a wrong feasibility test.
    """
    rng = np.random.default_rng(3)
    checked = infeasible = 0
    for _ in range(400):
        m = int(rng.integers(1, 5))
        rows = []
        for _ in range(m):
            a = rng.normal(size=3)
            a /= np.linalg.norm(a)
            rows.append((*a.tolist(), float(rng.uniform(-0.6, 0.4))))
        u0 = rng.normal(size=3)
        u0 = tuple((u0 / np.linalg.norm(u0) * rng.uniform(0, VMAX)).tolist())
        a = solve_closed_form(u0, rows, VMAX)
        b = solve_quadprog(u0, rows, VMAX, cuts=60)
        if a is None:
            infeasible += 1
            assert b is None or min(np.dot(r[:3], b) - r[3] for r in rows) < 1e-6 \
                or np.linalg.norm(b) > VMAX
            continue
        assert b is not None
        da, db = np.linalg.norm(np.subtract(a, u0)), np.linalg.norm(np.subtract(b, u0))
        assert da <= db + 1e-5          # never worse than quadprog's (outer-approx.) answer
        assert da == pytest.approx(db, abs=2e-3)
        checked += 1
    assert checked > 200 and infeasible > 0


def test_rows_leave_out_only_barriers_the_speed_limit_implies() -> None:
    """A far obstacle gives no row; a near one does; the current enters ``b``.

    Kills: a pruning threshold that drops a binding barrier.
    """
    ball = Sphere("ball", (1.0, 0.0, 0.0), 0.2)
    far, _, _ = barrier_rows(-5.0, 0.0, 0.0, R, VMAX, [ball], [], 2.0, GAMMA, MARGIN)
    assert far == []
    near, h, _ = barrier_rows(0.5, 0.0, 0.0, R, VMAX, [ball], [], 2.0, GAMMA, MARGIN,
                           current=(0.1, 0.0, 0.0))
    assert len(near) == 1 and h == pytest.approx(0.5 - 0.35 - MARGIN)
    ax, ay, az, b = near[0]
    assert (ax, ay, az) == pytest.approx((-1.0, 0.0, 0.0))
    assert b == pytest.approx(-GAMMA * h + 0.1)     # −γh − n̂·ĉ, n̂·ĉ = −0.1


def test_lagoon_with_safety_off_collides_exactly_once() -> None:
    """The paper's controller in the lagoon: robot 2 grazes the rock once, at t = 31.90 s.

    The engine is deterministic, so the count and the onset are exact. Kills: contacts
    not logged with their pair and onset, onsets counted per tick instead of once; and
    with safety on the same run has none.
    """
    sc = load_scenario("lagoon")
    off = Engine(sc.without_safety()).run().summary
    v = off["violations"]
    assert off["collisions"] == v["contacts_total"] == 1
    assert [(c["a"], c["b"]) for c in v["contacts"]] == [("robot2", "rock")]
    assert v["contacts"][0]["t"] == pytest.approx(31.90, abs=1e-9)
    assert v["min_clearance_m"]["2"] < 0.0
    assert off["safety"]["interventions"] == 0
    on = Engine(sc).run().summary
    assert on["collisions"] == 0 and on["violations"]["contacts"] == []
    assert min(on["violations"]["min_clearance_m"].values()) > 0.0
    assert on["safety"]["interventions"] > 0 and on["safety"]["infeasible"] == 0
    # what the issue asks of the lagoon: every robot's RMS error < 1 cm, and the paper
    # trigger's (swarm) reduction no lower than with safety off
    assert all(r["rms_error_last10pct_m"] < 0.01 for r in on["robots"].values())

    def reduction(s: dict) -> float:
        rs = s["robots"].values()
        return 1 - sum(r["updates"] for r in rs) / sum(r["ticks"] for r in rs)

    assert reduction(on) >= reduction(off)


def test_physics_counts_boundary_breaches_and_actuator_limit_steps() -> None:
    """A robot driven into a tank wall at its speed limit: one boundary breach, every step
    at the limit. Kills: walls not told apart from obstacles, the limit test off by one.
    """
    wall = Plane("wall_x+", (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    ball = Sphere("ball", (-3.0, 0.0, 0.0), 0.2)
    ph = PoolPhysics([7], [R], [VMAX], [wall, ball], actuator_tau=0.0)
    st = ph.initial_state(np.zeros((1, 3)))
    for _ in range(40):
        ph.step(st, np.array([[VMAX, 0.0, 0.0]]), DT)
    for _ in range(5):
        ph.step(st, np.array([[0.3, 0.0, 0.0]]), DT)
    v = ph.violations()
    assert v["contacts_total"] == 1 and v["boundary_breaches"] == 1
    assert v["contacts"][0]["b"] == "wall_x+" and "wall_x+" in v["boundaries"]
    assert v["contacts"][0]["t"] == pytest.approx(DT * math.ceil((1 - R) / (VMAX * DT) + 1e-9))
    assert v["actuator_limit_steps"] == {"7": 40}
    assert v["min_clearance_m"]["7"] < 0.0


def test_safety_section_validated_and_switch_restores_the_paper() -> None:
    """``safety: {enabled: false}`` turns both parts off; bad values are named.

    Kills: the switch ignored by the controller factory.
    """
    sc = load_scenario("paper_pool")
    assert sc.safety.filter_on and sc.safety.current_on
    ctrl = sc.without_safety().controller(1)
    assert ctrl.observer is None and not ctrl._filter
    data = dict(sc.raw)
    data["safety"] = {"gamma": -1.0}
    with pytest.raises(ScenarioError, match="safety"):
        parse_scenario(data)
    data["safety"] = {"gama": 1.0}
    with pytest.raises(ScenarioError, match="gama"):
        parse_scenario(data)
    assert SafetyParams(enabled=False).filter_on is False


def test_simulate_no_safety_flag(tmp_path) -> None:
    """``swarm simulate --no-safety`` reaches the engine. Kills: the flag not wired."""
    out = tmp_path / "s.json"
    subprocess.run([sys.executable, "-m", "swarm", "simulate", "paper_pool", "--quiet",
                    "--duration", "2", "--no-safety", "--json", str(out)], check=True,
                   timeout=120)
    s = json.loads(out.read_text())
    assert s["safety"]["enabled"] is False and s["safety"]["filter"] is False


def test_crossing_formations_touch_without_the_filter_and_not_with_it() -> None:
    """Two formations swimming through each other: with the potential field alone robots 1–2
    touch at t = 2.55 s and 3–4 at t = 41.35 s; with the filter never, and they settle.

    Kills: robots' barriers not built from the perceived neighbours, a deadlock (both
    stop: their formation error would stay ~1.7 m).
    """
    sc = load_scenario("crossing")
    off = Engine(sc.without_safety()).run().summary["violations"]["contacts"]
    assert [(c["a"], c["b"]) for c in off] == [("robot1", "robot2"), ("robot3", "robot4")]
    assert [c["t"] for c in off] == pytest.approx([2.55, 41.35], abs=1e-9)
    on = Engine(sc).run().summary
    assert on["collisions"] == 0
    assert min(on["violations"]["min_clearance_m"].values()) > 0.1
    assert max(r["rms_error_last10pct_m"] for r in on["robots"].values()) < 0.02


def test_dashboard_alerts_on_each_violation() -> None:
    """The dashboard model alerts on a contact (naming the pair), a boundary breach, the
    actuator limit and the clearance under the margin.

    Kills: any of these checks missing, an alert repeated every message instead of at
    the onset.
    """
    from dashboards.model import DashboardModel
    from swarm.net.messages import Truth

    sc = load_scenario("paper_pool")          # tank x ∈ [−2, 2], robots r = 0.15, 0.6 m/s
    m = DashboardModel(sc)
    still = ((0.0, 0.0, 0.0),) * 2

    def truth(k: int, p1, p2, v=still, contacts=0, clearance=1.0) -> None:
        m.on_truth(Truth(k, 0.1 * k, (1, 2), (p1, p2), v, contacts, clearance), now=k)

    truth(1, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    truth(2, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), clearance=0.01)
    truth(3, (0.0, 0.0, 0.0), (0.3, 0.0, 0.0), contacts=1, clearance=0.0)
    truth(4, (1.9, 0.0, 0.0), (0.3, 0.0, 0.0), contacts=1, clearance=0.0)
    truth(5, (1.9, 0.0, 0.0), (0.3, 0.0, 0.0), ((0.6, 0, 0), (0, 0, 0)), 1, 0.0)
    truth(6, (1.9, 0.0, 0.0), (0.3, 0.0, 0.0), ((0.6, 0, 0), (0, 0, 0)), 1, 0.0)
    texts = [a.text for a in m.alert_log]
    assert any("clearance 0.010 m, below the safety margin" in x for x in texts)
    assert any("1 new contact" in x and "robot1–robot2" in x for x in texts)
    assert sum("breached the tank's boundary" in x for x in texts) == 1
    assert sum("robot 1 at its actuator limit" in x for x in texts) == 1


def test_dashboard_alerts_on_the_filters_counts_from_telemetry_v2() -> None:
    """Telemetry version 2 carries the filter's counts; the dashboard alerts on every new
    infeasible solve (error) and at the onset of an episode of interventions (info, not
    again while the count keeps growing, again after a quiet telemetry); a version-1
    robot's counts stay unknown (None, no alert, "–" in the table), never 0.

    Kills: the v2 fields not read, infeasible not alerted, interventions alerted at
    every telemetry (a flood) or never, a v1 telemetry read as zeros.
    """
    from dashboards.model import DashboardModel
    from dashboards.render import robot_table
    from swarm.net.messages import Telemetry

    m = DashboardModel(load_scenario("paper_pool"))
    z = (0.0, 0.0, 0.0)

    def tel(rid: int, k: int, counts: tuple[int, int] | None) -> None:
        extra = {} if counts is None else dict(safety_interventions=counts[0],
                                               safety_infeasible=counts[1])
        m.on_telemetry(Telemetry(rid, k, float(k), 0, 20 * k, 1, 0, 1, 1, 1, 0.0,
                                 (0.0, 0.0, 0.8), (0.0, 0.0, 0.8), z, z, 0.0, **extra),
                       now=float(k))

    for k, counts in enumerate([(0, 0), (5, 0), (9, 0), (9, 0), (12, 0), (12, 1),
                                (12, 3)], start=1):
        tel(1, k, counts)
        tel(2, k, None)
    texts = [a.text for a in m.alert_log]
    onsets = [x for x in texts if "safety filter intervening" in x]
    assert onsets == ["robot 1: safety filter intervening (+5 ticks, 5 in all) at t=2.0 s",
                      "robot 1: safety filter intervening (+3 ticks, 12 in all) at t=5.0 s"]
    infeasible = [a for a in m.alert_log if "no safe command" in a.text]
    assert [a.level for a in infeasible] == ["error", "error"]
    assert "+1 infeasible safety solves, 1 in all" in infeasible[0].text
    assert "+2 infeasible safety solves, 3 in all" in infeasible[1].text
    assert not any("robot 2" in x for x in texts)
    assert m.robots[2].safety_interventions is None and m.robots[2].safety_infeasible is None
    rows = robot_table(m, 140)
    col = rows[0].plain.index("cbf/inf")
    cells = {r.plain.split()[0]: r.plain[col: col + 7].strip() for r in rows[1:]}
    assert cells["1"] == "12/3" and cells["2"] == "–"


def test_telemetry_goes_out_at_once_on_an_infeasible_solve() -> None:
    """A new infeasible solve makes the telemetry due (so the dashboard's alert is not a
    heartbeat late), bounded by the minimum gap like a mode change.

    Kills: infeasible ignored by the gate (alert up to 5 s late), sent every tick while
    the count grows (no rate bound), sent without a new one.
    """
    from swarm.net.telemetry import TelemetryGate

    g = TelemetryGate(heartbeat_s=5.0, min_gap_s=0.2)
    assert g.due(0.0, 0, 0) is True
    assert not any(g.due(k * 0.05, 0, 0) for k in range(1, 40))   # 2 s quiet
    assert g.due(2.0, 0, 1) is True                               # at once
    sent = [2.0] + [k * 0.05 for k in range(41, 60) if g.due(k * 0.05, 0, k)]  # grows
    gaps = np.diff(sent)                                                   # every tick
    assert len(gaps) == 4 and gaps.min() >= 0.2 - 1e-9 and gaps.max() <= 0.25 + 1e-9
    later = [k for k in range(60, 100) if g.due(k * 0.05, 0, 59)]
    assert len(later) == 1                  # the last solve's telemetry, then quiet
