"""Unit tests written against the survivors of the first full ``make mutate`` (round 4).

docs/MUTATION.md, round 4: the mutants of code added since round 3 (the controller's
current observer, safety filter and predictive policy, the APF's near list, Telemetry
version 2) that no selected test killed. Each test's docstring names the mutants it kills
(mutmut 3 names, ``bench/results/mutation-full.json``); each kill was checked with
``mutmut run NAME...`` (docs/MUTATION.md, round 4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.control.controller import NeighbourState, RobotController
from swarm.control.follow import ancestors_of
from swarm.control.graph import FormationGraph, Link
from swarm.control.laws import ControlParams
from swarm.control.leader import LeaderController, ReferenceTrajectory
from swarm.control.linkage import LinkSpec
from swarm.control.pendulum import PendulumParams
from swarm.control.potential import APFParams, Obstacle, Plane, repulsion_xyz
from swarm.control.safety import SafetyParams, barrier_rows, solve_rows
from swarm.control.trigger import PredictiveParams, TriggerParams
from swarm.errors import MessageError
from swarm.net import messages as m

STRAIGHT = LinkSpec(0.0, 0.0, 1.0)
APF = APFParams(eta=0.002, d0=0.05, d_r=0.5, d_sen=2.0, f_max=1.0, delta=0.1)
# d_r = 1 cm: no repulsion (cruise) at the clearances used with the safety filter below
NO_APF = APFParams(eta=0.002, d0=0.005, d_r=0.01, d_sen=2.0, f_max=1.0, delta=0.1)
FLOOR = Plane("floor", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
RADIUS = 0.15
C = (0.03, -0.05, 0.07)      # a water current with three different non-zero components


def _controller(*, link: LinkSpec = STRAIGHT, children: dict[int, float] | None = None,
                apf: APFParams = APF, obstacles: tuple = (), max_speed: float = 10.0,
                trigger: TriggerParams | None = None,
                **kwargs: object) -> RobotController:
    return RobotController(
        2, 1, link, children or {}, RADIUS, ControlParams(k=0.5, omega=0.3, max_speed=max_speed),
        trigger or TriggerParams(sigma=0.1, gamma=0.2, c0=0.0), apf,
        PendulumParams(enabled=False), list(obstacles), 0.01, **kwargs)  # type: ignore[arg-type]


class _StubObserver:
    """A current observer whose estimate is fixed: ``ĉ = c`` from the first tick."""

    def __init__(self, c: tuple[float, float, float]) -> None:
        self.c = c

    def step(self, u: object, p: object) -> tuple[float, float, float]:
        return self.c

    def command(self, u: object) -> None:
        pass


def _with_current(c: tuple[float, float, float], **kwargs: object) -> RobotController:
    """A controller with current rejection on, its observer replaced by a fixed ``ĉ``."""
    ctl = _controller(safety=SafetyParams(filter=False), **kwargs)  # type: ignore[arg-type]
    assert ctl.observer is not None
    ctl.observer = _StubObserver(c)  # type: ignore[assignment]
    return ctl


def _state(i: int, t: float, p: tuple[float, float, float],
           u: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> NeighbourState:
    return NeighbourState(i, t, np.array(p), np.array(u))


# -- controller: construction and bookkeeping ---------------------------------------------
def test_neighbour_extrapolation_in_z() -> None:
    """``position_at_xyz`` is ``p + u (t − t_k)`` on every axis, z included.

    Kills ``NeighbourState.position_at_xyz__mutmut_8`` (``z - uz * dt``).
    """
    s = _state(1, 1.0, (1.0, 2.0, 3.0), (0.5, -0.25, 0.125))
    assert s.position_at_xyz(3.0) == (2.0, 1.5, 3.25)
    np.testing.assert_allclose(s.position_at(3.0), s.position_at_xyz(3.0))


def test_controller_defaults() -> None:
    """Defaults: the event policy with no period, no current (u = 0 of shape 3), the
    filter off; a predictive trigger gets the longest child link, 0 without children.

    Kills ``RobotController.__init__``'s ``policy = "XXeventXX"`` / ``"EVENT"``
    (``__init____mutmut_1``, ``_2``), ``period = 1.0`` (``_3``), ``self.u = None`` /
    ``np.zeros(4)`` (``_54``, ``_56``), the predictive trigger built without
    ``child_d`` (``_34``) and ``max(..., default=1.0)`` (``_39``).
    """
    c = _controller()
    assert c.comm.policy == "event" and c.comm.period == 0.0
    assert c.u.shape == (3,) and not c.u.any()
    assert c.safety.enabled is False and c._filter is False and c.observer is None
    alone = _controller(policy="predictive")
    assert alone.pred is not None and alone.pred.child_d == 0.0
    two = _controller(policy="predictive", children={3: 1.5, 4: 0.75})
    assert two.pred is not None and two.pred.child_d == 1.5


def test_commands_counted_and_last_decision_kept() -> None:
    """Each tick whose command changed counts one command; ``last`` is the decision.

    Kills ``RobotController._finish``'s ``commands = 1`` / ``commands -= 1``
    (``_finish__mutmut_2``, ``_3``) and ``self.last = None`` (``_8``).
    """
    c = _controller()
    d1 = c.step(0.0, np.zeros(3), _state(1, 0.0, (-2.0, 0.0, 0.0)), {})
    assert c.last is d1 and d1.command_changed
    d2 = c.step(0.01, np.zeros(3), _state(1, 0.01, (-3.0, 0.0, 0.0)), {})  # a new event
    assert c.last is d2 and d2.command_changed
    assert c.counters.commands == 2


def test_waiting_tick_after_a_command_stops_the_robot() -> None:
    """A parent lost after a command: the waiting tick compares the stop (u = 0) with
    the command sent, so it is a command change; the first waiting tick is one too;
    ``event`` is False.

    Kills ``RobotController._changed``'s ``u = self.u if u is None and False else u``
    (``_changed__mutmut_4``: ``None.tolist()``) and the waiting decision's
    ``command_changed = None`` and ``event = None`` (``step__mutmut_15``, ``_17``).
    """
    c = _controller()
    d0 = c.step(0.0, np.zeros(3), None, {})
    assert d0.command_changed is True and d0.event is False and c.counters.commands == 1
    d1 = c.step(0.01, np.zeros(3), _state(1, 0.01, (-2.0, 0.0, 0.0)), {})
    assert d1.command_changed and d1.u.any()
    d2 = c.step(0.02, np.zeros(3), None, {})
    assert d2.command_changed is True and not d2.u.any()
    assert c.counters.commands == 3


def test_repulsion_reports_its_clearance() -> None:
    """The decision's ``repulsion.min_clearance`` is the clearance (7) measured.

    Kills ``RobotController.step``'s ``Repulsion(..., violations, None, ...)``
    (``step__mutmut_339``).
    """
    c = _controller(obstacles=(FLOOR,))
    d = c.step(0.0, np.array([0.0, 0.0, 1.15]), _state(1, 0.0, (-1.0, 0.0, 1.15)), {})
    assert d.repulsion is not None and d.repulsion.min_clearance == pytest.approx(1.0)



def test_link_display_is_relative_to_the_extrapolated_parent() -> None:
    """``link_display``: the actual link from the parent's position extrapolated to ``t``,
    as ``(wrap(A − A_parent), B − B_parent, d)``.

    Kills the 7 mutants of ``RobotController.link_display`` (run as "no tests" by the
    full run: no test of the selection called it).
    """
    parent = NeighbourState(1, 1.0, np.array([0.0, 0.0, 0.0]), np.array([0.5, 0.0, 0.0]),
                            A=-3.0, B=0.25)
    alpha, beta, d = _controller().link_display(np.array([1.0, 1.0, 1.0]), parent, 2.0)
    # e = p − (0.5, 0, 0) = (0.5, 1, 1): A = atan2(1, 0.5), B = atan2(1, √1.25), d = 1.5
    assert alpha == pytest.approx(math.atan2(1.0, 0.5) + 3.0 - 2 * math.pi)   # wrapped
    assert -math.pi <= alpha < math.pi
    assert beta == pytest.approx(math.atan2(1.0, math.sqrt(1.25)) - 0.25)
    assert d == pytest.approx(1.5)

# -- controller: the current observer -----------------------------------------------------
def test_parent_extrapolated_with_the_current() -> None:
    """A parent in the water drifts with ``ĉ`` since its broadcast: ``p_des`` is the same
    as for a parent whose broadcast already held ``p + ĉ (t − t_k)``.

    Kills ``RobotController.step``'s ``ppx - cx * dtp`` and ``ppz - cz * dtp``
    (``step__mutmut_135``, ``_139``).
    """
    dt = 0.5
    d = _with_current(C).step(dt, np.zeros(3), _state(1, 0.0, (-1.0, 0.2, 0.1)), {})
    moved = tuple(p + c * dt for p, c in zip((-1.0, 0.2, 0.1), C))
    ref = _controller().step(dt, np.zeros(3), _state(1, dt, moved), {})  # type: ignore[arg-type]
    np.testing.assert_allclose(d.p_des, ref.p_des, atol=1e-12)
    np.testing.assert_allclose(d.u, ref.u, atol=1e-12)


def test_virtual_leader_feedforward_cancels_the_current() -> None:
    """Following the virtual leader (not in the water), the feed-forward is ``u − ĉ``: the
    same command as following a parent that broadcast ``u − ĉ``.

    Kills ``RobotController.step``'s ``v_ff[1] - cy`` → ``+``, ``v_ff[2] - cz`` → ``+``
    and ``v_ff[0] + cx`` (``step__mutmut_142``, ``_146``).
    """
    u = (0.2, 0.1, -0.1)
    d = _with_current(C, virtual_ids={1}).step(
        0.0, np.zeros(3), _state(1, 0.0, (-1.0, 0.0, 0.0), u), {})
    ref = _controller().step(0.0, np.zeros(3), _state(
        1, 0.0, (-1.0, 0.0, 0.0), tuple(a - b for a, b in zip(u, C))), {})  # type: ignore[arg-type]
    np.testing.assert_allclose(d.u, ref.u, atol=1e-12)


def test_child_extrapolated_with_the_current_in_avoidance() -> None:
    """In avoidance mode (a floor 0.2 m below) a child's position is extrapolated with
    ``ĉ`` too: the same command as for a child that broadcast ``q + ĉ (t − t_k)``.

    Kills ``RobotController.step``'s six mutants of ``qx, qy, qz = qx + cx * dtc, ...``
    (``step__mutmut_181`` to ``_186``: a sign or ``/ dtc`` on one axis).
    """
    dt = 0.5
    z = RADIUS + 0.2
    q = (1.1, 0.2, z - 0.1)
    kw = {"children": {3: 1.0}, "obstacles": (FLOOR,)}
    d = _with_current(C, **kw).step(dt, np.array([0.0, 0.0, z]), _state(1, dt, (-1.0, 0.0, z)),
                                    {3: _state(3, 0.0, q)})
    assert d.avoidance
    moved = tuple(a + c * dt for a, c in zip(q, C))
    ref = _controller(**kw).step(dt, np.array([0.0, 0.0, z]),  # type: ignore[arg-type]
                                 _state(1, dt, (-1.0, 0.0, z)), {3: _state(3, dt, moved)})  # type: ignore[arg-type]
    assert ref.avoidance
    np.testing.assert_allclose(d.u, ref.u, atol=1e-12)
    assert np.abs(d.u - _controller(**kw).step(  # type: ignore[arg-type]
        dt, np.array([0.0, 0.0, z]), _state(1, dt, (-1.0, 0.0, z)),
        {3: _state(3, dt, q)}).u).min() > 1e-3      # the current moved every axis


def test_waiting_tick_forgets_the_actuated_command() -> None:
    """While waiting, the observer is given the stop and nothing is left to give it next
    tick (``_u_act`` None, not another value).

    Kills ``RobotController.step``'s ``self._u_act = ""`` (``step__mutmut_11``).
    """
    c = _controller(safety=SafetyParams(filter=False))
    c.step(0.0, np.zeros(3), _state(1, 0.0, (-1.0, 0.0, 0.0)), {})
    assert c._u_act is not None
    c.step(0.01, np.zeros(3), None, {})
    assert c._u_act is None
    c.step(0.02, np.zeros(3), _state(1, 0.02, (-1.0, 0.0, 0.0)), {})    # and runs on
    assert c._u_act is not None


# -- controller: the predictive policy ----------------------------------------------------
def test_predictive_drift_is_taken_off_the_feedforward() -> None:
    """With ``drift_gain`` in (0, 1], the estimated drift ``d̂`` is taken off the
    feed-forward: the same command as a parent broadcasting ``u − d̂``.

    Kills ``RobotController.step``'s ``drift_gain > 1.0`` (``step__mutmut_162``),
    ``(...) = None`` / ``v_ff = None`` (``_163``, ``_164``) and the three sign mutants of
    ``v_ff = (fx_ - dx_, fy_ - dy_, fz_ - dz_)`` (``_165``, ``_166``, ``_167``).
    """
    trig = TriggerParams(sigma=0.1, gamma=0.2, c0=0.0,
                         predictive=PredictiveParams(drift_gain=0.5))
    c = _controller(policy="predictive", trigger=trig)
    assert c.pred is not None
    drift = (0.05, -0.02, 0.03)
    c.pred.drift = drift
    u = (0.2, 0.1, -0.1)
    d = c.step(0.0, np.zeros(3), _state(1, 0.0, (-1.0, 0.0, 0.0), u), {})
    ref = _controller(policy="predictive").step(0.0, np.zeros(3), _state(
        1, 0.0, (-1.0, 0.0, 0.0), tuple(a - b for a, b in zip(u, drift))), {})  # type: ignore[arg-type]
    np.testing.assert_allclose(d.u, ref.u, atol=1e-12)


def test_predictive_mode_switches_are_reasons_and_events() -> None:
    """Predictive policy: the switch into avoidance and the switch back to cruise are
    each a broadcast for the reason "mode"; cruise broadcasts count as events; the
    decision carries the velocity broadcast (``u_state``).

    Kills ``RobotController.step``'s avoidance ``reason = None`` (``step__mutmut_219``),
    ``"mode" if ... and False`` (``_220``), ``"XXmodeXX"`` / ``"MODE"`` (``_222``,
    ``_223``), ``pred.fire(..., None)`` (``_248``), the cruise ``"mode" if to_cruise and
    False`` (``_259``), ``"XXmodeXX"`` / ``"MODE"`` (``_261``, ``_262``), ``c.events = 1``
    / ``-= 1`` / ``+= 2`` (``_278``, ``_279``, ``_280``), ``u_state = None`` (``_354``),
    ``... if self.pred is not None and False`` (``_355``) and the final decision's
    ``u_state=None`` or no ``u_state`` (``_439``, ``_453``).
    """
    c = _controller(policy="predictive", obstacles=(FLOOR,))
    assert c.pred is not None
    far, near = RADIUS + 1.0, RADIUS + 0.2

    def tick(t: float, z: float):  # type: ignore[no-untyped-def]
        return c.step(t, np.array([0.0, 0.0, z]), _state(1, t, (-1.0, 0.0, z)), {})

    d0 = tick(0.0, far)                                    # "first", cruise
    assert d0.publish and d0.event and not d0.avoidance
    assert d0.u_state is not None
    np.testing.assert_array_equal(d0.u_state, c.pred.u_k)
    np.testing.assert_array_equal(d0.u_broadcast, c.pred.u_k)
    d1 = tick(0.01, near)                                  # into avoidance: "mode"
    assert d1.avoidance and d1.publish
    d2 = tick(0.02, far)                                   # back to cruise: "mode"
    assert not d2.avoidance and d2.publish and d2.event
    assert c.pred.reasons["first"] == 1 and c.pred.reasons["mode"] == 2
    assert sum(c.pred.reasons.values()) == c.pred.events == 3
    assert None not in c.pred.reasons
    assert c.counters.events == 2 and c.counters.publishes == 3


def test_predictive_dynamic_rule_is_given_the_tick() -> None:
    """The dynamic link rule (θ finite) integrates η over the control period.

    Kills ``RobotController.step``'s ``cruise_reason(..., None)`` (``step__mutmut_268``:
    a TypeError in ``η + dt (…)``).
    """
    trig = TriggerParams(sigma=0.1, gamma=0.2, c0=0.0,
                         predictive=PredictiveParams(theta=1.0))
    c = _controller(policy="predictive", trigger=trig)
    for k in range(3):
        c.step(0.01 * k, np.zeros(3), _state(1, 0.0, (-1.0, 0.0, 0.0)), {})
    assert c.pred is not None and c.pred.eta > 0.0


# -- controller: the safety filter ---------------------------------------------------------
def _filtered(**kwargs: object) -> RobotController:
    """v_max = 0.1, γ = 2, margin 0.03, no APF force: robot barriers reach h = 2 v_max/γ =
    0.1, i.e. a clearance of 0.13."""
    kw: dict[str, object] = {"apf": NO_APF, "obstacles": (FLOOR,), "max_speed": 0.1}
    kw.update(kwargs)
    kw.setdefault("safety", SafetyParams(gamma=2.0, margin=0.03, current=False))
    return _controller(**kw)  # type: ignore[arg-type]


_DOWN = _state(1, 0.0, (-1.0, 0.0, -0.5))      # a desired position below the floor


def test_filter_skipped_beyond_the_reach_of_any_barrier() -> None:
    """Clearance 0.16 > margin + 2 v_max/γ = 0.13: the filter is not called (no
    ``safety`` result); at 0.10 it is.

    Kills ``RobotController.__init__``'s ``_reach = 2 v_max γ``, ``2 / v_max / γ`` and
    ``3 v_max / γ`` (``__init____mutmut_77``, ``_78``, ``_79``).
    """
    d = _filtered().step(0.0, np.array([0.0, 0.0, RADIUS + 0.16]), _DOWN, {})
    assert d.repulsion is not None and d.repulsion.min_clearance == pytest.approx(0.16)
    assert d.safety is None
    d = _filtered().step(0.0, np.array([0.0, 0.0, RADIUS + 0.10]), _DOWN, {})
    assert d.safety is not None


def test_filter_reach_grows_with_the_current() -> None:
    """With ``‖ĉ‖ = 0.3 > v_max`` the reach is margin + (v_max + ‖ĉ‖)/γ = 0.23: the filter
    runs at clearance 0.2, not at 0.3.

    Kills ``RobotController.step``'s ``(v_max + ‖ĉ‖) · γ`` and ``(v_max − ‖ĉ‖) / γ``
    (``step__mutmut_373``, ``_374``).
    """
    for clearance, runs in ((0.2, True), (0.3, False)):
        c = _filtered(safety=SafetyParams(gamma=2.0, margin=0.03))
        c.observer = _StubObserver((0.0, 0.3, 0.0))  # type: ignore[assignment]
        d = c.step(0.0, np.array([0.0, 0.0, RADIUS + clearance]), _DOWN, {})
        assert (d.safety is not None) is runs, clearance


def _expected_safety(c: RobotController, z: float, u: np.ndarray,
                     current: tuple[float, float, float]) -> object:
    rows, min_h, n_ob = barrier_rows(0.0, 0.0, z, RADIUS, 0.1, c.obstacles, (), c.apf.d_sen,
                                     2.0, 0.03, current)
    return solve_rows(tuple(u.tolist()), rows, min_h, n_ob, 0.1, current)  # type: ignore[arg-type]


def test_filter_result_is_solve_rows_on_the_barrier_rows() -> None:
    """The decision's ``safety`` is exactly ``solve_rows(u_nom, barrier_rows(...))`` with
    the robot's ``ĉ`` (here one with a vertical part, which moves the floor's barrier),
    ``min_h`` and the obstacle count; a wall is an obstacle row (no right-hand turn).

    Kills ``RobotController.step``'s ``barrier_rows(...)`` without ``current``
    (``step__mutmut_398``) and ``solve_rows(u, rows, None, ...)`` /
    ``solve_rows(u, rows, min_h, None, ...)`` (``_402``, ``_403``).
    """
    wall = Plane("wall", (0.04 + RADIUS, 0.0, 0.0), (-1.0, 0.0, 0.0))     # h = 0.01
    cur = (0.0, 0.0, -0.04)
    for obstacles, parent in (((FLOOR,), _DOWN), ((FLOOR, wall), _state(1, 0.0, (0.5, 0.0, 0.0)))):
        c = _filtered(safety=SafetyParams(gamma=2.0, margin=0.03), obstacles=obstacles)
        c.observer = _StubObserver(cur)  # type: ignore[assignment]
        z = RADIUS + 0.05
        d = c.step(0.0, np.array([0.0, 0.0, z]), parent, {})
        assert d.safety is not None and d.safety.intervened
        want = _expected_safety(c, z, d.u_nominal, cur)  # type: ignore[arg-type]
        assert d.safety == want
        np.testing.assert_array_equal(d.u, want.u)  # type: ignore[attr-defined]
        assert d.u[1] == 0.0                         # stopped at the wall, not turned aside


def test_infeasible_ticks_stop_against_the_current_and_are_counted() -> None:
    """A robot 0.1 m into the floor: no safe command; the safest stop is ``−ĉ`` (capped at
    v_max); two such ticks count two interventions and two infeasible ticks.

    Kills ``RobotController.step``'s ``solve_rows(...)`` without ``current``
    (``step__mutmut_411``), ``c.interventions = 1`` (``_414``) and
    ``c.infeasible = safe.infeasible`` (``_417``).
    """
    c = _filtered(safety=SafetyParams(gamma=2.0, margin=0.03))
    c.observer = _StubObserver((0.0, 0.0, 0.05))  # type: ignore[assignment]
    for k in range(2):
        d = c.step(0.01 * k, np.array([0.0, 0.0, RADIUS - 0.1]), _DOWN, {})
        assert d.safety is not None and d.safety.infeasible
        np.testing.assert_allclose(d.u, (0.0, 0.0, -0.05), atol=1e-12)
    assert c.counters.interventions == 2 and c.counters.infeasible == 2


def test_smallest_barrier_value_is_kept() -> None:
    """``min_barrier`` is the smallest ``h = clearance − margin`` seen: 0.17, then 0.16.

    Kills ``RobotController.step``'s ``clearance + margin < min_barrier``
    (``step__mutmut_361``) and ``min_barrier = clearance + margin`` (``_364``).
    """
    c = _filtered()
    c.step(0.0, np.array([0.0, 0.0, RADIUS + 0.2]), _DOWN, {})
    assert c.counters.min_barrier == pytest.approx(0.17)
    c.step(0.01, np.array([0.0, 0.0, RADIUS + 0.19]), _DOWN, {})
    assert c.counters.min_barrier == pytest.approx(0.16)
    c.step(0.02, np.array([0.0, 0.0, RADIUS + 0.3]), _DOWN, {})
    assert c.counters.min_barrier == pytest.approx(0.16)


def test_command_change_is_judged_on_the_filtered_command() -> None:
    """The filter cut the command on the first tick; on the next (the same state, a held
    cruise tick) the actuated command is unchanged: no command change, and the command
    sent is the filtered one.

    Kills ``RobotController.step``'s ``self._changed(None)`` (``step__mutmut_456``: the
    nominal command compared with the filtered one sent).
    """
    c = _filtered()
    z = RADIUS + 0.05
    d1 = c.step(0.0, np.array([0.0, 0.0, z]), _DOWN, {})
    assert d1.safety is not None and d1.safety.intervened and d1.command_changed
    d2 = c.step(0.01, np.array([0.0, 0.0, z]), _DOWN, {})
    assert d2.safety is not None and d2.safety.intervened and not d2.event
    assert d2.command_changed is False
    assert c.u_sent is not None
    np.testing.assert_array_equal(c.u_sent, d2.u)
    assert c.counters.commands == 1


# -- laws, leader -------------------------------------------------------------------------
@pytest.mark.parametrize("omega", [0.0, 1.0])
def test_omega_bounds_are_allowed(omega: float) -> None:
    """ω ∈ [0, 1]: both ends are valid.

    Kills ``ControlParams.__post_init__``'s ``0 < ω ≤ 1`` and ``0 ≤ ω < 1``
    (``__post_init____mutmut_7``, ``_8``).
    """
    assert ControlParams(k=0.5, omega=omega, max_speed=1.0).omega == omega


def test_leader_holds_the_command_it_sent_bit_for_bit() -> None:
    """A velocity within 1e-12 of the one sent is not a new command: the leader keeps
    the command sent (the same array), not the new value.

    Kills ``LeaderController.step``'s ``u = sent if (...) and False else ...`` and
    ``sent is None and not publish`` (``step__mutmut_28``, ``_31``).
    """
    tr = ReferenceTrajectory([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2.0, 1e-13, 0.0)], 0.5)
    lead = LeaderController(tr)
    d0 = lead.step(1.0)
    d1 = lead.step(3.0)
    assert tr.velocity_xyz(3.0)[1] != 0.0           # the second segment's uy ≈ 5e-14
    assert d0.publish and not d1.publish
    assert d1.u is d0.u and d1.u[1] == 0.0


# -- potential: the near list of repulsion_xyz ---------------------------------------------
def test_a_neighbour_at_the_same_point_pushes_along_x() -> None:
    """A neighbour at the robot's own position (c = 0): pushed along +x with ``f_max``.

    Kills ``repulsion_xyz``'s ``near.append(None)`` and the direction mutants
    ``(name, s, 2.0, 0.0, 0.0)``, ``(1, 1, 0)``, ``(1, 0, 1)``
    (``x_repulsion_xyz__mutmut_48`` to ``_51``).
    """
    fx, fy, fz, violations, s, sources = repulsion_xyz(
        1.0, 2.0, 3.0, RADIUS, (), [("r3", (1.0, 2.0, 3.0), RADIUS)], APF)
    assert (fx, fy, fz) == (APF.f_max, 0.0, 0.0)
    assert violations == 1 and sources == ("r3",) and s == -2 * RADIUS


def test_forces_and_violations_add_up() -> None:
    """Two breaches (a floor and a neighbour below, both pushing up): two violations and
    the two vertical forces summed.

    Kills ``repulsion_xyz``'s ``violations = 1`` (``x_repulsion_xyz__mutmut_53``) and
    ``fz = f * nz`` (``_69``).
    """
    below = ("r3", (0.0, 0.0, RADIUS + 0.01 - 0.33), RADIUS)        # s = 0.03 < d0
    fx, fy, fz, violations, _, sources = repulsion_xyz(
        0.0, 0.0, RADIUS + 0.01, RADIUS, (FLOOR,), [below], APF)
    assert violations == 2 and sources == ("floor", "r3")
    assert fz == pytest.approx(2 * APF.f_max) and fx == fy == 0.0


def test_no_source_at_exactly_the_protection_distance() -> None:
    """At ``s = d_r`` exactly the force is 0: the obstacle is not a source.

    Kills ``repulsion_xyz``'s ``f >= 0.0`` (``x_repulsion_xyz__mutmut_61``).
    """
    apf = APFParams(eta=0.002, d0=0.25, d_r=0.5, d_sen=2.0, f_max=1.0, delta=0.1)
    fx, fy, fz, violations, s, sources = repulsion_xyz(
        0.0, 0.0, 0.75, 0.25, (FLOOR,), (), apf)
    assert s == apf.d_r and (fx, fy, fz) == (0.0, 0.0, 0.0)
    assert sources == () and violations == 0



class _Ball(Obstacle):
    """A user obstacle that implements only :meth:`distance` (a unit ball at 0)."""

    name = "ball"

    def distance(self, p: np.ndarray, radius: float) -> tuple[float, np.ndarray]:
        r = float(np.linalg.norm(p))
        return r - radius - 1.0, np.asarray(p) / r


def test_obstacle_distance_xyz_falls_back_on_distance() -> None:
    """An obstacle with only ``distance``: ``distance_xyz`` gives its four numbers as
    plain floats (the controller's hot path calls ``distance_xyz``).

    Kills the 13 mutants of ``Obstacle.distance_xyz`` (run as "no tests" by the full
    run: every built-in obstacle overrides it).
    """
    out = _Ball().distance_xyz(3.0, 4.0, 0.0, 0.5)
    assert out == (3.5, 0.6, 0.8, 0.0)
    assert all(type(v) is float for v in out)
    *_, fz, _, s, sources = repulsion_xyz(0.0, 0.0, 1.6, 0.5, (_Ball(),), (), APF)
    assert s == pytest.approx(0.1) and sources == ("ball",) and fz > 0.0


# -- follow: the ancestors a robot can re-attach to ----------------------------------------
def test_ancestors_of_walks_up_to_the_root() -> None:
    """``ancestors_of`` on a chain 0 → 1 → 2 → 3 → 4 and a tree, called inside the test
    (tests/test_follow.py computes its chain's ancestors at import, where mutmut's
    mutants are not switched on).

    Kills ``ancestors_of``'s ``node = None`` and ``graph.parent(None)`` in the loop
    (``x_ancestors_of__mutmut_8``, ``_9``: only the parent returned).
    """
    chain = FormationGraph([0, 1, 2, 3, 4], [Link(0, 1), Link(1, 2), Link(2, 3), Link(3, 4)])
    assert ancestors_of(chain, 4) == (3, 2, 1)
    assert ancestors_of(chain, 2) == (1,)
    assert ancestors_of(chain, 1) == ()
    tree = FormationGraph([0, 1, 2, 3], [Link(0, 1), Link(1, 2), Link(1, 3)])
    assert ancestors_of(tree, 3) == (1,)

# -- messages: Telemetry version 2 ---------------------------------------------------------
def _telemetry(**kw: object) -> m.Telemetry:
    base: dict[str, object] = dict(
        id=2, seq=5, t=3.0, mode=0, ticks=300, events=12, avoidance_ticks=0, updates=10,
        state_msgs=12, cmd_msgs=3, err=0.05, link=(0.1, -0.2, 1.5), link_d=(0.1, -0.2, 1.4),
        p_hat=(1.0, 2.0, 0.0), p_des=(1.1, 2.0, 0.0), kf_std=0.02)
    base.update(kw)
    return m.Telemetry(**base)  # type: ignore[arg-type]


def test_telemetry_v2_round_trip() -> None:
    """A version-2 telemetry (both safety counts) encodes as version 2 and decodes equal;
    a version-1 one (neither) as version 1.

    Kills ``_Message.encode``'s ``self.ADDED or body.endswith(...)``
    (``xǁ_Messageǁencode__mutmut_3``: every telemetry cut as version 1) and ``decode``'s
    ``obj[name] is not None`` (``x_decode__mutmut_102``: a valid version 2 refused).
    """
    t2 = _telemetry(safety_interventions=4, safety_infeasible=1)
    raw = t2.encode()
    assert m.decode(raw) == t2
    v1 = _telemetry()
    assert m.decode(v1.encode()) == v1
    assert len(raw) > len(v1.encode())


def test_telemetry_v2_with_a_safety_count_missing_is_refused() -> None:
    """A version-2 map that holds ``None`` for a count version 2 added is refused.

    Kills ``decode``'s ``version > 2`` (``x_decode__mutmut_101``: the check skipped for
    version 2).
    """
    import msgpack

    raw = _telemetry(safety_interventions=4, safety_infeasible=1).encode()
    obj = msgpack.unpackb(raw, raw=False)
    assert obj["v"] == 2
    obj["safety_infeasible"] = None
    with pytest.raises(MessageError, match=r"safety_infeasible: expected an int"):
        m.decode(msgpack.packb(obj, use_bin_type=True))

