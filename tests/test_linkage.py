"""Virtual-linkage kinematics, docs/MATH.md §2 (the role of eqs. (3)–(6))."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.control.graph import FormationGraph, Link
from swarm.control.linkage import (
    LinkSpec,
    cumulative_angles,
    desired_edge,
    desired_positions,
    edge_tangents,
    link_state,
    wrap,
)

PI = math.pi
R2 = math.sqrt(2.0)

# Section IV: links 4→1 (5π/4, 0, 1), 1→2 (3π/2, π/4, √2), 1→3 (3π/2, 0, 2).
SIM_GRAPH = FormationGraph([1, 2, 3, 4], [Link(4, 1), Link(1, 2), Link(1, 3)])
SIM_LINKS = [LinkSpec(5 * PI / 4, 0.0, 1.0), LinkSpec(3 * PI / 2, PI / 4, R2),
             LinkSpec(3 * PI / 2, 0.0, 2.0)]


def test_paper_simulation_desired_positions() -> None:
    pos = desired_positions(SIM_GRAPH, SIM_LINKS)
    h = R2 / 2  # 0.7071…
    np.testing.assert_allclose(pos[4], [0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(pos[1], [-h, -h, 0.0], atol=1e-12)
    np.testing.assert_allclose(pos[2], [-2 * h, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(pos[3], [-3 * h, h, 0.0], atol=1e-12)
    # The rounded values of docs/MATH.md §2.
    np.testing.assert_allclose(pos[1], [-0.707, -0.707, 0.0], atol=1e-3)
    np.testing.assert_allclose(pos[2], [-1.414, 0.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(pos[3], [-2.121, 0.707, 0.0], atol=1e-3)


def test_paper_simulation_is_a_right_isosceles_triangle() -> None:
    pos = desired_positions(SIM_GRAPH, SIM_LINKS)
    p1, p2, p3 = pos[1], pos[2], pos[3]
    a, b, c = np.linalg.norm(p1 - p2), np.linalg.norm(p2 - p3), np.linalg.norm(p1 - p3)
    assert a == pytest.approx(R2, abs=1e-12)
    assert b == pytest.approx(R2, abs=1e-12)
    assert c == pytest.approx(2.0, abs=1e-12)
    assert float((p1 - p2) @ (p3 - p2)) == pytest.approx(0.0, abs=1e-12)  # right angle at p2
    for p in (p1, p2, p3):  # in the vertical plane x + y = −√2
        assert p[0] + p[1] == pytest.approx(-R2, abs=1e-12)


def test_desired_positions_follow_root_position() -> None:
    root = np.array([3.0, -2.0, 0.5])
    pos0 = desired_positions(SIM_GRAPH, SIM_LINKS)
    pos = desired_positions(SIM_GRAPH, SIM_LINKS, root)
    for r in (1, 2, 3, 4):
        np.testing.assert_allclose(pos[r], pos0[r] + root, atol=1e-12)


def test_desired_edge_spherical_form() -> None:
    A, B, d = 0.3, -0.4, 1.7
    expected = d * np.array([math.cos(B) * math.cos(A), math.cos(B) * math.sin(A), math.sin(B)])
    np.testing.assert_allclose(desired_edge(A, B, d), expected, atol=1e-15)
    assert np.linalg.norm(desired_edge(A, B, d)) == pytest.approx(d)
    np.testing.assert_allclose(desired_edge(0.0, 0.0, 2.0), [2.0, 0.0, 0.0])
    np.testing.assert_allclose(desired_edge(PI / 2, 0.0, 1.0), [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(desired_edge(1.234, PI / 2, 1.0), [0.0, 0.0, 1.0], atol=1e-15)


def test_cumulative_angles_follow_path_not_link_index() -> None:
    # Branching tree, links listed deliberately out of path order:
    #   col 0: 2→3, col 1: 0→2, col 2: 0→1, col 3: 1→4.
    # Summing by link index (the paper's Σ_{i=1}^{l}) would give robot 3 only a[0] = 0.1,
    # robot 1 a[0..2] = 0.7 and robot 4 a[0..3] = 1.5; the path sums are 0.3, 0.4 and 1.2.
    g = FormationGraph([0, 1, 2, 3, 4], [Link(2, 3), Link(0, 2), Link(0, 1), Link(1, 4)])
    a = [0.1, 0.2, 0.4, 0.8]
    b = [0.01, 0.02, 0.04, 0.08]
    links = [LinkSpec(a[k], b[k], 1.0) for k in range(4)]
    ang = cumulative_angles(g, links)
    assert ang[0] == (0.0, 0.0)
    assert ang[2] == pytest.approx((0.2, 0.02))          # 0→2
    assert ang[3] == pytest.approx((0.2 + 0.1, 0.02 + 0.01))  # 0→2→3
    assert ang[1] == pytest.approx((0.4, 0.04))          # 0→1
    assert ang[4] == pytest.approx((0.4 + 0.8, 0.04 + 0.08))  # 0→1→4
    pos = desired_positions(g, links)
    np.testing.assert_allclose(pos[3] - pos[2], desired_edge(0.3, 0.03, 1.0), atol=1e-12)
    np.testing.assert_allclose(pos[4] - pos[1], desired_edge(1.2, 0.12, 1.0), atol=1e-12)


def test_cumulative_angles_paper_simulation() -> None:
    ang = cumulative_angles(SIM_GRAPH, SIM_LINKS)
    assert ang[1] == pytest.approx((5 * PI / 4, 0.0))
    assert ang[2] == pytest.approx((5 * PI / 4 + 3 * PI / 2, PI / 4))
    # robot 3 is a sibling of robot 2: robot 2's β = π/4 must not leak into it
    assert ang[3] == pytest.approx((5 * PI / 4 + 3 * PI / 2, 0.0))


@pytest.mark.parametrize(
    ("x", "expected"),
    [(0.0, 0.0), (PI, PI), (-PI, PI), (3 * PI, PI), (-3 * PI, PI), (2 * PI, 0.0),
     (-2 * PI, 0.0), (PI / 2, PI / 2), (-PI / 2, -PI / 2), (3 * PI / 2, -PI / 2),
     (-3 * PI / 2, PI / 2), (7.0, 7.0 - 2 * PI), (-7.0, -7.0 + 2 * PI)],
)
def test_wrap_values(x: float, expected: float) -> None:
    assert wrap(x) == pytest.approx(expected, abs=1e-12)


def test_wrap_range_and_congruence() -> None:
    for x in np.linspace(-40.0, 40.0, 8001):
        w = wrap(float(x))
        assert -PI < w <= PI
        k = (x - w) / (2 * PI)
        assert k == pytest.approx(round(k), abs=1e-9)


def test_wrap_just_past_pi_goes_negative() -> None:
    assert wrap(PI + 1e-6) == pytest.approx(-PI + 1e-6, abs=1e-12)
    assert wrap(-PI + 1e-6) == pytest.approx(-PI + 1e-6, abs=1e-12)


@pytest.mark.parametrize("A", [-3.0, -1.2, 0.0, 0.7, 2.5, PI])
@pytest.mark.parametrize("B", [-1.3, -0.4, 0.0, 0.6, 1.4])
@pytest.mark.parametrize("d", [0.3, 2.0])
def test_link_state_inverts_desired_edge(A: float, B: float, d: float) -> None:
    a, b, length = link_state(desired_edge(A, B, d))
    assert wrap(a - A) == pytest.approx(0.0, abs=1e-12)
    assert b == pytest.approx(B, abs=1e-12)
    assert length == pytest.approx(d, abs=1e-12)


def test_link_state_of_known_vectors() -> None:
    a, b, d = link_state(np.array([0.0, -2.0, 0.0]))
    assert (a, b, d) == pytest.approx((-PI / 2, 0.0, 2.0))
    a, b, d = link_state(np.array([1.0, 1.0, R2]))
    assert (a, b, d) == pytest.approx((PI / 4, PI / 4, 2.0))


@pytest.mark.parametrize(("A", "B"), [(0.0, 0.0), (0.9, 0.3), (-2.4, -1.1), (3.0, 1.2),
                                      (5 * PI / 4, 0.0), (11 * PI / 4, PI / 4)])
def test_edge_tangents_are_normalized_derivatives(A: float, B: float) -> None:
    h = 1e-6
    dA = (desired_edge(A + h, B, 1.0) - desired_edge(A - h, B, 1.0)) / (2 * h)
    dB = (desired_edge(A, B + h, 1.0) - desired_edge(A, B - h, 1.0)) / (2 * h)
    t_hat, z_hat = edge_tangents(A, B)
    np.testing.assert_allclose(t_hat, dA / np.linalg.norm(dA), atol=1e-8)
    np.testing.assert_allclose(z_hat, dB / np.linalg.norm(dB), atol=1e-8)
    assert np.linalg.norm(t_hat) == pytest.approx(1.0)
    assert np.linalg.norm(z_hat) == pytest.approx(1.0)
    # both are perpendicular to the link and to each other
    e = desired_edge(A, B, 1.0)
    assert float(t_hat @ e) == pytest.approx(0.0, abs=1e-12)
    assert float(z_hat @ e) == pytest.approx(0.0, abs=1e-12)
    assert float(t_hat @ z_hat) == pytest.approx(0.0, abs=1e-12)
