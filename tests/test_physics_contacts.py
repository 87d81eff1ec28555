"""Contacts in the pool physics (simulator/physics.py): bodies driven into each other.

Every other test of the suite asserts zero contacts; these produce them, with the count
and the onset step known in closed form (ideal thrusters, no current: each robot moves
at exactly its command), so a counter that never counts, counts every step of a
contact, or counts one step early or late fails here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator.physics import VECTORIZE_FROM, PoolPhysics
from swarm.control.potential import Plane, Sphere

DT = 0.01
R = 0.15


def _run(phys: PoolPhysics, state, u: np.ndarray, steps: int) -> list[tuple[int, tuple]]:
    """Step ``steps`` times; the (step, new contacts) of every step that had any."""
    onsets = []
    for k in range(1, steps + 1):
        rep = phys.step(state, u, DT)
        if rep.new_contacts:
            onsets.append((k, rep.new_contacts))
    return onsets


@pytest.mark.parametrize("n_idle", [0, VECTORIZE_FROM], ids=["floats", "vectorized"])
def test_two_robots_driven_together_touch_once_per_onset(n_idle: int) -> None:
    """Robots 1 and 2 at x = ∓1.0025 m closing at 2 × 0.5 m/s: the gap
    2.005 − 0.3 − 0.01 k (m) is first negative at step k = 171, and they stay in contact
    while pushed together (one contact). Driven apart for 1 s and together again: the
    second onset, at its own step. Idle robots far away (the vectorized path) change nothing.

    Kills: no counting (0), counting every step in contact (hundreds), an onset a step
    early or late (gap ``<= 0`` or the overlap tested after the push), pairs named
    wrongly, the two paths counting differently."""
    ids = [1, 2, *range(10, 10 + n_idle)]
    phys = PoolPhysics(ids, [R] * len(ids), [0.6] * len(ids), actuator_tau=0.0)
    p = np.zeros((len(ids), 3))
    p[0, 0], p[1, 0] = -1.0025, 1.0025
    for k in range(n_idle):                            # a far row of idle robots
        p[2 + k] = (-5.0 + 0.7 * k, 20.0, 0.0)
    state = phys.initial_state(p)
    u = np.zeros((len(ids), 3))
    u[0, 0], u[1, 0] = 0.5, -0.5
    onsets = _run(phys, state, u, 400)                 # 4 s: pushing for 2.3 s after onset
    assert onsets == [(171, (("robot1", "robot2"),))]
    assert phys.contacts == 1
    assert phys.min_clearance < 0.0
    gap = state.p[1, 0] - state.p[0, 0] - 2 * R
    assert abs(gap) < 1e-9                              # resolved: touching, not overlapping
    # apart for 1 s at 2 × 0.2525 m/s (gap 0.505 m), then together again: onset when
    # 0.505 − 0.01 k < 0
    _run(phys, state, -0.505 * u, 100)
    assert phys.contacts == 1
    onsets = _run(phys, state, u, 150)
    assert [k for k, _ in onsets] == [51] and phys.contacts == 2


def test_a_robot_driven_into_a_wall_and_a_sphere() -> None:
    """A wall at x = 1 and a sphere ahead of a second robot: each robot's onset step in
    closed form, one contact each, the robot projected back onto the surface and its
    velocity into it removed.

    Kills: robot-obstacle contacts not counted, counted per step, the projection
    missing (the robot would pass through the wall)."""
    wall = Plane("wall_x+", (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    ball = Sphere("ball", (0.0, 3.0, 0.0), 0.2)
    phys = PoolPhysics([1, 2], [R, R], [0.6, 0.6], obstacles=[wall, ball],
                       actuator_tau=0.0)
    # robot 1: clearance to the wall 1 − 0.0025 − 0.15 − 0.004 k  → first < 0 at k = 212
    # robot 2: clearance to the ball 3 − 0.6375 − 0.35 − 0.004 k → first < 0 at k = 504
    state = phys.initial_state(np.array([[0.0025, 0.0, 0.0], [0.0, 0.6375, 0.0]]))
    u = np.array([[0.4, 0.0, 0.0], [0.0, 0.4, 0.0]])
    onsets = _run(phys, state, u, 700)
    assert onsets == [(212, (("robot1", "wall_x+"),)), (504, (("robot2", "ball"),))]
    assert phys.contacts == 2
    assert state.p[0, 0] == pytest.approx(1.0 - R, abs=1e-9)
    assert math.dist(state.p[1], (0.0, 3.0, 0.0)) == pytest.approx(0.2 + R, abs=1e-9)
    assert state.v[0, 0] == 0.0 and abs(state.v[1, 1]) < 1e-12
