"""Obstacle distances and the controller's waiting tick, by construction (swarm/control).

Written against mutation survivors (docs/MUTATION.md): off-axis points (so that x, y
and z terms cannot be swapped or their signs flipped unseen), a point inside a box and
at a sphere's centre, and the decision of a robot without its parent's state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.config.scenario import load_scenario
from swarm.control.controller import NeighbourState
from swarm.control.potential import Box, Plane, Sphere


def test_box_distance_outside_off_axis_and_inside() -> None:
    """Kills: a term of the corner distance squared wrongly, the clamp on the wrong bound,
    ``p − lo`` → ``p + lo`` for the inside faces."""
    box = Box("pier", (1.0, 2.0, -1.0), (2.0, 4.0, 1.0))
    s, nx, ny, nz = box.distance_xyz(4.0, 7.0, 1.0, 0.1)      # off a corner edge: (2, 3, 0)
    assert s == pytest.approx(math.sqrt(13.0) - 0.1)
    assert (nx, ny, nz) == pytest.approx((2 / math.sqrt(13), 3 / math.sqrt(13), 0.0))
    s, nx, ny, nz = box.distance_xyz(1.2, 3.0, 0.0, 0.1)      # inside, 0.2 from x = lo
    assert s == pytest.approx(-0.2 - 0.1)
    assert (nx, ny, nz) == pytest.approx((-1.0, 0.0, 0.0))
    s, nx, ny, nz = box.distance_xyz(1.5, 3.9, 0.0, 0.0)      # inside, 0.1 from y = hi
    assert s == pytest.approx(-0.1) and (nx, ny, nz) == pytest.approx((0.0, 1.0, 0.0))
    d, n = box.distance(np.array([4.0, 7.0, 1.0]), 0.1)
    assert d == pytest.approx(math.sqrt(13.0) - 0.1) and n[1] == pytest.approx(3 / math.sqrt(13))


def test_sphere_and_plane_distances_off_axis() -> None:
    """Kills: the centre case returning the wrong depth or normal, a plane's y term with
    the wrong sign, ``distance`` passing y for z."""
    ball = Sphere("b", (1.0, -2.0, 0.5), 0.3)
    s, nx, ny, nz = ball.distance_xyz(1.0, -2.0, 0.5, 0.15)   # at the centre
    assert s == pytest.approx(-0.45) and (nx, ny, nz) == (1.0, 0.0, 0.0)
    s, n = ball.distance(np.array([1.0 + 0.6, -2.0 + 0.8, 0.5]), 0.15)
    assert s == pytest.approx(1.0 - 0.45) and n == pytest.approx([0.6, 0.8, 0.0])
    wall = Plane("w", (0.0, 1.0, 2.0), (0.0, 0.6, 0.8))
    s, n = wall.distance(np.array([5.0, 2.0, 3.0]), 0.1)
    assert s == pytest.approx(0.6 * 1.0 + 0.8 * 1.0 - 0.1)
    assert n == pytest.approx([0.0, 0.6, 0.8])
    with pytest.raises(Exception, match="normal"):
        Plane("bad", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_a_robot_without_its_parent_waits_in_place() -> None:
    """The decision while no parent state has arrived: hold still, publish nothing,
    report waiting, no error, the desired position where it is. Kills: any field of that
    decision mutated (avoidance/event flags, the error, p_des, the angles)."""
    sc = load_scenario("paper_sim")
    ctrl = sc.controller(2)
    p = np.array([0.3, -0.2, 0.1])
    d = ctrl.step(0.0, p, None, {})
    assert d.waiting and not d.publish and not d.avoidance and not d.event
    assert np.array_equal(d.u, np.zeros(3)) and np.array_equal(d.delta_e, np.zeros(3))
    assert np.array_equal(d.p_des, p) and d.p_des.dtype == float
    assert d.A == 0.0 and d.B == 0.0
    assert ctrl.counters.ticks == 1 and ctrl.counters.events == 0


def test_violations_accumulate_over_ticks() -> None:
    """A robot inside the safety distance d0 of a neighbour, two ticks in a row: two
    violations. Kills: ``+=`` → ``=`` (or ``-=``) on the violation counter."""
    sc = load_scenario("paper_sim")
    ctrl = sc.controller(2)
    offsets = sc.desired_offsets()
    parent = NeighbourState(1, 0.0, offsets[1], np.zeros(3))
    p = offsets[2]
    too_close = [("robot3", p + np.array([2 * 0.15 + 0.01, 0.0, 0.0]), 0.15)]
    ctrl.step(0.0, p, parent, {}, too_close)
    ctrl.step(0.01, p, parent, {}, too_close)
    assert ctrl.counters.violations == 2
