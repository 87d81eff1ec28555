"""Virtual-linkage kinematics, eqs. (3)–(6) as fixed by docs/MATH.md §2–3.

A desired link ``l`` is ``(α_l, β_l, d_l)``: azimuth increment, elevation increment and
length. Angles accumulate along the path from the root, ``A_l = Σ α_k``,
``B_l = Σ β_k`` over the links k on the path root → … → l (inclusive), and

    e_l^d = d_l · [cos B_l cos A_l, cos B_l sin A_l, sin B_l]ᵀ,      p_child^d = p_parent + e_l^d.

Deviation from the paper: eq. (6)'s rotation matrix, read either way, does not give a
sensible formation; the spherical form above plays the role of (4)–(6) (docs/MATH.md §2). The
paper's virtual-joint position ``ᵛp_l = [d cos β, 0]`` is implied and not stored.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from swarm.control.graph import FormationGraph

__all__ = [
    "LinkSpec",
    "cumulative_angles",
    "desired_edge",
    "desired_edge_xyz",
    "desired_positions",
    "edge_tangents",
    "edge_tangents_xyz",
    "link_state",
    "wrap",
]


@dataclass(frozen=True)
class LinkSpec:
    """A desired virtual link ``L_l^d = (α, β, d)`` (eq. (3)): rad, rad, m."""

    alpha: float
    beta: float
    d: float


def wrap(angle: float) -> float:
    """Wrap an angle (rad) to (−π, π] (docs/MATH.md §2)."""
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def desired_edge(A: float, B: float, d: float) -> np.ndarray:
    """Desired edge vector ``e_l^d`` from cumulative angles (docs/MATH.md §2, role of eq. (4)).

    Parameters
    ----------
    A, B : float
        Cumulative azimuth and elevation of the link, rad.
    d : float
        Link length, m.

    Returns
    -------
    ndarray, shape (3,)
        ``d · [cos B cos A, cos B sin A, sin B]``, m.
    """
    return np.array(desired_edge_xyz(A, B, d))


def desired_edge_xyz(A: float, B: float, d: float) -> tuple[float, float, float]:
    """:func:`desired_edge` as three plain floats (the controller's hot path).

    ``e_l^d = d · [cos B cos A, cos B sin A, sin B]`` (docs/MATH.md §2), m.
    """
    cb = math.cos(B)
    return d * cb * math.cos(A), d * cb * math.sin(A), d * math.sin(B)


def edge_tangents(A: float, B: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions in which ``e^d`` moves when A and B grow (docs/MATH.md §8).

    Returns ``(t̂, ẑ)``: ``t̂ = ∂ê/∂A / |∂ê/∂A| = [−sin A, cos A, 0]`` (in-plane,
    perpendicular to the link) and ``ẑ = ∂ê/∂B = [−sin B cos A, −sin B sin A, cos B]``
    (out of plane).
    """
    t_hat, z_hat = edge_tangents_xyz(A, B)
    return np.array(t_hat), np.array(z_hat)


def edge_tangents_xyz(A: float, B: float) -> tuple[tuple[float, float, float],
                                                    tuple[float, float, float]]:
    """:func:`edge_tangents` as tuples of plain floats (the adaptation's hot path)."""
    sa, ca = math.sin(A), math.cos(A)
    sb, cb = math.sin(B), math.cos(B)
    return (-sa, ca, 0.0), (-sb * ca, -sb * sa, cb)


def link_state(e: np.ndarray) -> tuple[float, float, float]:
    """Absolute azimuth, elevation and length ``(A, B, d)`` of an edge vector (eq. (3)).

    The paper's relative ``α_l`` of an actual link is ``wrap(A_l − A_parent)``; the
    state ``L_l = [α, β, d]`` is for display only (docs/MATH.md §3), never a velocity.
    """
    x, y, z = float(e[0]), float(e[1]), float(e[2])
    h = math.hypot(x, y)
    return math.atan2(y, x), math.atan2(z, h), math.sqrt(h * h + z * z)


def cumulative_angles(
    graph: FormationGraph, links: Sequence[LinkSpec]
) -> dict[int, tuple[float, float]]:
    """Cumulative angles ``(A_l, B_l)`` of every robot's incoming link (docs/MATH.md §2).

    Summed along the path from the root, not by link index (which is wrong for a tree).
    The root maps to ``(0, 0)``.
    """
    out: dict[int, tuple[float, float]] = {graph.root: (0.0, 0.0)}
    for robot in graph.topological_order()[1:]:
        l = graph.incoming_link(robot)
        assert l is not None  # every non-root robot has one (validated graph)
        pa, pb = out[graph.links[l].parent]
        out[robot] = (pa + links[l].alpha, pb + links[l].beta)
    return out


def desired_positions(
    graph: FormationGraph,
    links: Sequence[LinkSpec],
    root_position: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
) -> Mapping[int, np.ndarray]:
    """Desired position of every robot, ``p_child^d = p_parent^d + e_l^d`` (docs/MATH.md §2).

    Check (docs/MATH.md §2): for the simulation links of section IV with the root at the origin,
    p1 = (−0.707, −0.707, 0), p2 = (−1.414, 0, 1), p3 = (−2.121, 0.707, 0).
    """
    angles = cumulative_angles(graph, links)
    pos: dict[int, np.ndarray] = {graph.root: np.asarray(root_position, dtype=float)}
    for robot in graph.topological_order()[1:]:
        l = graph.incoming_link(robot)
        assert l is not None
        A, B = angles[robot]
        pos[robot] = pos[graph.links[l].parent] + desired_edge(A, B, links[l].d)
    return pos
