"""Unit tests written against the surviving mutants docs/MUTATION.md listed as real holes.

Each test's docstring names the mutants it kills (mutmut 3 names; the round-2 names are
those of ``bench/results/mutation.json``, the round-3 ones of
``bench/results/mutation-round3.json``). Each kill was checked by applying the mutation
by hand to a copy of the tree and running this file (docs/MUTATION.md, round 3, run G).
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import pytest

from swarm.control.controller import NeighbourState, RobotController
from swarm.control.graph import FormationGraph, Link
from swarm.control.laws import ControlParams
from swarm.control.leader import ReferenceTrajectory
from swarm.control.linkage import LinkSpec, desired_positions
from swarm.control.pendulum import PendulumParams
from swarm.control.potential import APFParams, Box, Plane
from swarm.control.safety import solve_quadprog, solve_rows
from swarm.control.trigger import TriggerParams
from swarm.errors import ConfigError
from swarm.net import messages as m

APF = APFParams(eta=0.002, d0=0.05, d_r=0.5, d_sen=2.0, f_max=1.0, delta=0.1)
STRAIGHT = LinkSpec(0.0, 0.0, 1.0)


def _controller(link: LinkSpec = STRAIGHT, obstacles: tuple = (),
                **kwargs: object) -> RobotController:
    return RobotController(
        2, 1, link, {}, 0.15, ControlParams(k=0.5, omega=0.3, max_speed=10.0),
        TriggerParams(sigma=0.1, gamma=0.2, c0=0.0), APF, PendulumParams(enabled=False),
        list(obstacles), 0.01, **kwargs)  # type: ignore[arg-type]


# -- controller ---------------------------------------------------------------------------
def test_controller_passes_its_planar_flag_to_the_pendulum_link() -> None:
    """``planar`` reaches the link's :class:`PendulumLink` (eq. (16) held at β = 0).

    Kills ``RobotController.__init__``'s ``planar=None`` and the call without
    ``planar`` (round 2: ``__init____mutmut_30`` and ``_35``) and the default
    ``planar: bool = True`` (``__init____mutmut_4``); also ``self.id = None``
    (``_5``) and ``self.last = ""`` (``_41``).
    """
    assert _controller(planar=True).adapt.planar is True
    c = _controller()
    assert c.adapt.planar is False
    assert c.id == 2 and c.last is None


def test_waiting_decision_fields_are_plain_bools_and_a_float_position() -> None:
    """No parent yet: ``avoidance`` is False (not None) and ``p_des`` the position as
    floats, even from integer input.

    Kills ``RobotController.step``'s waiting ``Decision(..., None, False, True, ...)``
    (round 2: ``step__mutmut_13``) and ``np.array(p, )`` without ``dtype=float``
    (``step__mutmut_37``).
    """
    d = _controller().step(0.0, np.array([1, 2, 3]), None, {})
    assert d.avoidance is False and d.waiting is True and d.publish is False
    assert d.p_des.dtype == np.float64
    np.testing.assert_array_equal(d.p_des, [1.0, 2.0, 3.0])


def test_cruise_hold_decision_fields() -> None:
    """A held cruise tick: ``publish`` and ``waiting`` are False (not None),
    ``repulsion.violations`` is 0 (not None), ``p_des`` is ``p_parent + e^d`` with a
    non-zero z part (β = π/6).

    Kills ``RobotController.step``'s ``publish = None`` on a hold (round 2:
    ``step__mutmut_195``), ``Repulsion(..., None, clearance, ...)`` (``_199``),
    ``ppz - edz`` (``_212``) and the final ``Decision(..., event, None, ...)``
    (``_221``).
    """
    beta = math.pi / 6
    c = _controller(LinkSpec(0.0, beta, 1.0))
    parent = NeighbourState(1, 0.0, np.array([0.0, 0.0, -2.0]), np.zeros(3))
    want = np.array([math.cos(beta), 0.0, -2.0 + math.sin(beta)])
    p = want + np.array([0.3, 0.0, 0.0])
    d0 = c.step(0.0, p, parent, {})                                # the first tick: event
    assert d0.event and d0.publish is True
    d1 = c.step(0.01, p, parent, {})                               # ε = 0: held
    assert d1.event is False and d1.publish is False and d1.waiting is False
    assert d1.repulsion is not None and d1.repulsion.violations == 0
    assert type(d1.repulsion.violations) is int
    np.testing.assert_allclose(d1.p_des, want, atol=1e-12)


def test_mode_trigger_reads_the_vertical_force() -> None:
    """Above a floor (a vertical push only, s = 0.2 m, ‖F‖ ≈ 0.39 > δ = 0.1): avoidance.

    Kills ``RobotController.step``'s ``mode.update(t, √(fx² + fy² − fz²))`` (round 2:
    ``step__mutmut_66``: a math domain error here).
    """
    c = _controller(obstacles=(Plane("floor", (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),))
    parent = NeighbourState(1, 0.0, np.array([-1.0, 0.0, 0.35]), np.zeros(3))
    d = c.step(0.0, np.array([0.0, 0.0, 0.35]), parent, {})
    assert d.avoidance is True
    assert d.repulsion is not None and d.repulsion.force[2] > APF.delta


def test_command_change_is_seen_on_each_axis() -> None:
    """``_changed``: a change of 0.5 m/s in y, or of z from 0.1 to −0.1, is a change.

    Kills ``RobotController._changed``'s ``> 1.000000000001`` for y (round 2:
    ``_changed__mutmut_13``) and ``uz + sz`` (``_15``).
    """
    c = _controller()
    c.u_sent = np.array([0.0, 0.0, 0.0])
    assert c._changed(np.array([0.0, 0.5, 0.0]))
    c.u_sent = np.array([0.0, 0.0, 0.1])
    assert c._changed(np.array([0.0, 0.0, -0.1]))
    assert not c._changed(np.array([0.0, 0.0, 0.1]))


# -- leader trajectory --------------------------------------------------------------------
@pytest.mark.parametrize("waypoints", [[1.0, 2.0, 3.0], [[1.0, 2.0]], np.zeros((0, 3))])
def test_trajectory_rejects_each_kind_of_bad_waypoints(waypoints: object) -> None:
    """A flat list (ndim 1), points of 2 coordinates, no point: each a ConfigError.

    Kills the ``and``/``or`` swaps of ``ReferenceTrajectory.__init__``'s waypoint check
    (``ndim != 2 and shape[1] != 3``: an IndexError on a flat list; ``shape[1] != 3 and
    len < 1``: two coordinates accepted).
    """
    with pytest.raises(ConfigError, match=r"leader\.waypoints"):
        ReferenceTrajectory(waypoints, 0.1)  # type: ignore[arg-type]


def test_trajectory_defaults_and_short_paths() -> None:
    """``start_s`` defaults to 0; a two-point path has its length and moves; one point
    has one velocity change; ``points`` are the waypoints.

    Kills ``ReferenceTrajectory.__init__``'s ``start_s = 1.0`` default, ``self.points =
    None`` (round 2: ``__init____mutmut_25``), ``len(pts) > 2`` (``_44``: a two-point
    path of length 0) and ``np.zeros(1)`` (``_46``: two knots for one point).
    """
    tr = ReferenceTrajectory([(0.0, 0.0, 0.0), (2.0, 0.0, 0.0)], 0.5)
    assert tr.start_s == 0.0 and tr.length == 2.0 and tr.end_time == 4.0
    assert tr.position_xyz(2.0) == (1.0, 0.0, 0.0)
    np.testing.assert_array_equal(tr.points, [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0)])
    one = ReferenceTrajectory([(1.0, 2.0, 3.0)], 0.5, start_s=2.0)
    assert one.velocity_changes() == [2.0]
    assert one.position_xyz(5.0) == (1.0, 2.0, 3.0)


def test_trajectory_end_with_a_repeated_last_waypoint() -> None:
    """At exactly the end time, a path whose last segment has length 0 gives the last
    point (no division by that length).

    Kills ``ReferenceTrajectory.position_xyz``'s ``t > self._knots[-1]`` (round 2:
    ``position_xyz__mutmut_5``: a ZeroDivisionError there).
    """
    tr = ReferenceTrajectory([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 0.0, 0.0)], 0.5)
    assert tr.position_xyz(tr.end_time) == (1.0, 0.0, 0.0)
    assert tr.velocity_xyz(tr.end_time) == (0.0, 0.0, 0.0)


def test_integer_input_is_held_as_floats() -> None:
    """Integer waypoints and an integer root position are kept as float arrays (the
    root's entry of ``desired_positions`` is the array made from ``root_position``).

    Kills ``ReferenceTrajectory.__init__``'s ``np.asarray(waypoints, dtype=None)`` and
    the call without ``dtype`` (round 2: ``__init____mutmut_4`` and ``_6``) and
    ``desired_positions``' ``np.asarray(root_position, dtype=None)`` / no ``dtype``
    (``x_desired_positions__mutmut_8`` and ``_10``).
    """
    tr = ReferenceTrajectory([(0, 0, 0), (2, 0, 0)], 0.5)
    assert tr.points.dtype == np.float64
    graph = FormationGraph([0, 1], [Link(0, 1)])
    pos = desired_positions(graph, [LinkSpec(0.0, 0.0, 1.0)], (1, 2, 3))
    assert pos[0].dtype == np.float64
    np.testing.assert_allclose(pos[1], (2.0, 2.0, 3.0), atol=1e-12)


def test_box_distance_off_an_edge() -> None:
    """0.5 m off two faces of a box (off its edge, ``r = √0.5``): surface distance
    ``√0.5 − radius`` along the diagonal. (Off one face only, the inside branch's
    "nearest face" happens to give the same answer.)

    Kills ``Box.distance_xyz``'s ``r > 1.000000000001`` (round 2:
    ``xǁBoxǁdistance_xyz__mutmut_31``: every point less than 1 m off taken as inside,
    here 0.5 − radius along x).
    """
    box = Box("pier", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    s, nx, ny, nz = box.distance_xyz(1.5, 1.5, 0.5, 0.15)
    assert s == pytest.approx(math.sqrt(0.5) - 0.15)
    assert (nx, ny, nz) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5), 0.0))


# -- safety filter ------------------------------------------------------------------------
def test_quadprog_default_is_twelve_cutting_plane_rounds() -> None:
    """On this problem the cutting planes converge in the 13th round: the default (12
    rounds) gives the scaled 12th iterate, ``cuts=13`` the optimum.

    Kills ``solve_quadprog``'s default ``cuts: int = 13`` (round 3:
    ``x_solve_quadprog__mutmut_1``).
    """
    u0 = (0.8963056118753858, -2.5488985553217764, -0.7576364022830897)
    rows = [(-0.9226157591318268, 0.38440866525931555, 0.03178268514701346,
             -0.7513190617354424),
            (-0.6891582878144926, -0.1448563401018263, -0.7099841512800839,
             -0.25284558177528327)]
    best = solve_quadprog(u0, rows, 1.0, cuts=200)
    assert solve_quadprog(u0, rows, 1.0, cuts=13) == best
    got = solve_quadprog(u0, rows, 1.0)
    assert got == solve_quadprog(u0, rows, 1.0, cuts=12)
    assert got is not None and best is not None
    assert 1e-6 < math.dist(got, best) < 1e-3


def test_filter_of_a_command_outside_the_ball_without_robot_rows() -> None:
    """No robot barrier (``n_obstacles = len(rows)``), so the right-hand rule changes
    nothing and the QP gets ``u⁰ = (2, 3, 0)`` itself: its nearest safe point under
    ``x ≤ 0.5``, ``‖u‖ ≤ 1`` is ``(0.5, √0.75, 0)``, not the projection of the
    rescaled ``u⁰`` (0.5, 0.832, 0).

    Kills ``solve_rows``' ``(ux, uy) != (u0[1], u0[1])`` and ``!= (u0[0], u0[2])``
    (round 3: ``x_solve_rows__mutmut_42`` and ``_43``: they rescale ``u⁰`` onto the
    ball before the QP whenever ``u⁰_y ≠ u⁰_x``, resp. ``u⁰_z``).
    """
    rows = [(-1.0, 0.0, 0.0, -0.5)]
    res = solve_rows((2.0, 3.0, 0.0), rows, 1.0, len(rows), 1.0)
    assert res.intervened and not res.infeasible
    np.testing.assert_allclose(res.u, (0.5, math.sqrt(0.75), 0.0), atol=1e-9)


# -- messages -----------------------------------------------------------------------------
class _Integral:
    """An integral number that is not an ``int`` and has no ``tolist``."""

    def __init__(self, v: int) -> None:
        self.v = v

    def __int__(self) -> int:
        return self.v

    def __index__(self) -> int:
        return self.v


numbers.Integral.register(_Integral)


def test_plain_converts_a_foreign_integral_to_int() -> None:
    """``_plain`` turns a :class:`numbers.Integral` that is not an int into one, and a
    message built with it holds a plain int.

    Kills ``_plain``'s ``return int(None)`` (round 3: ``x__plain__mutmut_30``).
    """
    got = m._plain(_Integral(7))
    assert got == 7 and type(got) is int
    assert m._plain([_Integral(1), 2.0]) == [1, 2.0]
