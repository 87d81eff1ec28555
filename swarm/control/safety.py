"""Safety filter after the control law: control-barrier-function constraints (docs/SAFETY.md).

The formation laws (12)–(14) and the potential field (7) give no guarantee that a robot
never touches an obstacle, a wall or another robot (docs/SAFETY.md §1). This module
changes the velocity command ``u⁰`` the law chose as little as possible so that every
safe set the robot knows of stays forward-invariant — the barrier certificates of Wang,
Ames & Egerstedt ("Safety barrier certificates for collision-free multirobot systems",
IEEE T-RO 2017), in the decentralised single-integrator form Robotarium uses:

    u* = argmin ‖u − u⁰‖²   s.t.   a_k · u ≥ b_k  (every barrier k),   ‖u‖ ≤ v_max

with, for a robot of radius ``r`` at ``p`` and a margin ``m``:

* an obstacle (sphere, box, tank wall, floor, surface) at surface distance ``s`` with
  outward normal ``n̂`` (the gradient of ``s``): ``h = s − m``, ``ḣ = n̂ · (u + ĉ)``,
  so ``a = n̂``, ``b = −γ h − n̂ · ĉ`` (``ĉ`` the robot's estimate of the water current,
  which moves it too);
* another robot it perceives at centre distance ``c`` (radius ``r_j``):
  ``h = c − r − r_j − m``, ``a = n̂`` (from the other towards this robot) and
  ``b = −(γ/2) h``: each robot of a pair takes half of the pairwise constraint (the
  decentralised split of Wang et al.); the current moves both and cancels.

Thruster lag: the plant is ``τ v̇ = u − v``, not ``ṗ = u``. With ``γ ≤ 1/(4τ)`` the
closed loop ``τ ḧ + ḣ = −γ h`` of an active barrier is critically damped or slower and
``h`` does not overshoot below 0 from where the constraint becomes active
(docs/SAFETY.md §1.2); :func:`effective_gamma` caps ``γ`` accordingly.

Solver: the QP has 3 unknowns and usually 0, 1 or 2 active constraints. It is solved
exactly by enumerating active sets of 1, 2 and 3 barriers, each with the speed ball
(:func:`solve_closed_form`); more than :data:`ENUMERATE_UP_TO` candidate barriers go to
quadprog (:func:`solve_quadprog`, the ball by cutting planes). ``bench/stress.py``
measures both. An infeasible problem is counted and answered with the safest stop:
hold station against the estimated current, ``u = −ĉ`` (saturated).

Pure: plain-float arithmetic, no I/O, no clock.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from swarm.control.potential import Obstacle
from swarm.control.vectors import Vec3
from swarm.errors import ConfigError

__all__ = [
    "ENUMERATE_UP_TO",
    "SafetyParams",
    "SafetyResult",
    "barrier_rows",
    "effective_gamma",
    "filter_velocity",
    "rows_from_seen",
    "solve_closed_form",
    "solve_quadprog",
    "solve_rows",
]

Row = tuple[float, float, float, float]          # (a_x, a_y, a_z, b): a · u ≥ b

#: Up to this many candidate barriers the QP is solved by active-set enumeration.
ENUMERATE_UP_TO = 6
_TOL = 1e-9


@dataclass(frozen=True)
class SafetyParams:
    """Parameters of the safety filter and of the current estimate (docs/SAFETY.md).

    Attributes
    ----------
    enabled : bool
        Master switch. False restores the paper's controller exactly: no filter, no
        current estimate.
    filter : bool
        The CBF filter (when ``enabled``).
    gamma : float
        Class-K gain γ of ``ḣ ≥ −γ h``, 1/s (capped at ``1/(4τ)``, :func:`effective_gamma`).
    margin : float
        Added to every surface distance, m: localization error and the perception's
        latency.
    current : bool
        Estimate the water current and reject it (when ``enabled``).
    current_bandwidth : float
        Bandwidth ω of the current observer, rad/s.
    current_max : float
        Bound of the estimate's magnitude (anti-windup), m/s.
    """

    enabled: bool = True
    filter: bool = True
    gamma: float = 2.0
    margin: float = 0.03
    current: bool = True
    current_bandwidth: float = 0.5
    current_max: float = 0.2

    def __post_init__(self) -> None:
        if not self.gamma > 0:
            raise ConfigError(f"safety.gamma: expected > 0, got {self.gamma}")
        if not self.margin >= 0:
            raise ConfigError(f"safety.margin: expected >= 0, got {self.margin}")
        if not self.current_bandwidth > 0:
            raise ConfigError(f"safety.current_bandwidth: expected > 0, got "
                              f"{self.current_bandwidth}")
        if not self.current_max >= 0:
            raise ConfigError(f"safety.current_max: expected >= 0, got {self.current_max}")

    @property
    def filter_on(self) -> bool:
        """The CBF filter runs."""
        return self.enabled and self.filter

    @property
    def current_on(self) -> bool:
        """The current is estimated and rejected."""
        return self.enabled and self.current


def effective_gamma(gamma: float, actuator_tau: float) -> float:
    """``min(γ, 1/(4τ))``: no overshoot of an active barrier under thruster lag τ (s)."""
    if actuator_tau > 0:
        return min(gamma, 1.0 / (4.0 * actuator_tau))
    return gamma


class SafetyResult(NamedTuple):
    """The outcome of one filter call.

    Attributes
    ----------
    u : tuple of 3 floats
        Safe command, m/s.
    intervened : bool
        ``u`` differs from the nominal command.
    infeasible : bool
        No command satisfies every barrier within the speed limit: ``u`` is the safest
        stop.
    active : int
        Barriers that could bind (``b > −v_max``).
    min_h : float
        Smallest barrier value ``h`` (m; inf if nothing in range).
    """

    u: Vec3
    intervened: bool
    infeasible: bool
    active: int
    min_h: float


def barrier_rows(
    x: float, y: float, z: float, radius: float, vmax: float,
    obstacles: Iterable[Obstacle],
    neighbours: Sequence[tuple[str, Any, float]],
    d_sen: float, gamma: float, margin: float, current: Vec3 = (0.0, 0.0, 0.0),
) -> tuple[list[Row], float, int]:
    """The barrier rows ``a · u ≥ b`` that can bind within the speed limit, min h, and how
    many of the rows (the first ones) are obstacles'.

    A row with ``b ≤ −v_max`` is implied by ``‖u‖ ≤ v_max`` and left out (exact, not an
    approximation).

    Parameters
    ----------
    x, y, z : float
        Robot position (estimate), m.
    radius, vmax : float
        Robot radius (m) and speed limit (m/s).
    obstacles : iterable of Obstacle
        Every obstacle the robot knows, tank walls, floor and surface included.
    neighbours : sequence of (name, position, radius)
        Robots it perceives; those at ``d_sen`` or farther (centre to centre) are unseen.
    d_sen : float
        Sensing radius, m.
    gamma, margin : float
        γ (1/s, already capped) and the margin (m).
    current : 3 floats
        Estimated water current ``ĉ``, m/s.
    """
    seen_ob = [ob.distance_xyz(x, y, z, radius) for ob in obstacles]
    # (surface distance s, unit normal n̂) per perceived robot: four floats, written out
    # (a starred ``(s, *n)`` is a tuple of unknown length to a type checker).
    seen_rb: list[tuple[float, float, float, float]] = []
    for _, q, r in neighbours:
        qx, qy, qz = q
        dx, dy, dz = x - qx, y - qy, z - qz
        c = math.sqrt(dx * dx + dy * dy + dz * dz)
        if c >= d_sen:
            continue
        if c > 1e-12:
            seen_rb.append((c - radius - r, dx / c, dy / c, dz / c))
        else:
            seen_rb.append((c - radius - r, 1.0, 0.0, 0.0))
    return rows_from_seen(seen_ob, seen_rb, vmax, gamma, margin, current)


def rows_from_seen(
    seen_obstacles: Sequence[tuple[float, float, float, float]],
    seen_robots: Sequence[tuple[float, float, float, float]],
    vmax: float, gamma: float, margin: float, current: Vec3 = (0.0, 0.0, 0.0),
) -> tuple[list[Row], float, int]:
    """:func:`barrier_rows` from surface distances and normals ``(s, n̂)`` already computed
    (``repulsion_xyz``'s ``seen_*`` lists): obstacles first, then perceived robots."""
    cx, cy, cz = current
    rows: list[Row] = []
    min_h = math.inf
    floor = -vmax
    for s, nx, ny, nz in seen_obstacles:
        h = s - margin
        if h < min_h:
            min_h = h
        b = -gamma * h - (nx * cx + ny * cy + nz * cz)     # n̂·(u + ĉ) ≥ −γ h
        if b > floor:
            rows.append((nx, ny, nz, b))
    n_obstacles = len(rows)
    half = 0.5 * gamma
    for s, nx, ny, nz in seen_robots:
        h = s - margin
        if h < min_h:
            min_h = h
        b = -half * h                                       # n̂·u_i ≥ −(γ/2) h
        if b > floor:
            rows.append((nx, ny, nz, b))
    return rows, min_h, n_obstacles


def _feasible(u: Vec3, rows: Sequence[Row], vmax: float) -> bool:
    ux, uy, uz = u
    lim = vmax * (1.0 + 1e-9)
    if ux * ux + uy * uy + uz * uz > lim * lim:
        return False
    for ax, ay, az, b in rows:
        if ax * ux + ay * uy + az * uz < b - _TOL:
            return False
    return True


def _on_plane(u0: Vec3, row: Row, vmax: float) -> Vec3 | None:
    """Closest point to ``u0`` on ``{a·u = b, ‖u‖ ≤ v_max}`` (a unit), or None if empty."""
    ax, ay, az, b = row
    r2 = vmax * vmax - b * b
    if r2 < 0.0:
        return None
    ux, uy, uz = u0
    g = ax * ux + ay * uy + az * uz - b
    px, py, pz = ux - g * ax, uy - g * ay, uz - g * az      # projection onto the plane
    wx, wy, wz = px - b * ax, py - b * ay, pz - b * az      # from the disc's centre b a
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    rad = math.sqrt(r2)
    if w > rad:
        k = rad / w
        return b * ax + k * wx, b * ay + k * wy, b * az + k * wz
    return px, py, pz


def _on_line(u0: Vec3, r1: Row, r2: Row, vmax: float) -> Vec3 | None:
    """Closest point to ``u0`` on ``{a1·u = b1, a2·u = b2, ‖u‖ ≤ v_max}``, or None."""
    a1x, a1y, a1z, b1 = r1
    a2x, a2y, a2z, b2 = r2
    g = a1x * a2x + a1y * a2y + a1z * a2z          # a1·a2 (both unit)
    det = 1.0 - g * g
    if det < 1e-12:
        return None                                 # parallel planes
    # the line's point closest to the origin: u_c = A'(AA')⁻¹ b
    l1 = (b1 - g * b2) / det
    l2 = (b2 - g * b1) / det
    cx, cy, cz = l1 * a1x + l2 * a2x, l1 * a1y + l2 * a2y, l1 * a1z + l2 * a2z
    dx, dy, dz = a1y * a2z - a1z * a2y, a1z * a2x - a1x * a2z, a1x * a2y - a1y * a2x
    dn = math.sqrt(dx * dx + dy * dy + dz * dz)
    dx, dy, dz = dx / dn, dy / dn, dz / dn          # direction of the line, ⊥ u_c
    half2 = vmax * vmax - (cx * cx + cy * cy + cz * cz)
    if half2 < 0.0:
        return None
    half = math.sqrt(half2)
    ux, uy, uz = u0
    t = dx * ux + dy * uy + dz * uz
    t = max(-half, min(half, t))
    return cx + t * dx, cy + t * dy, cz + t * dz


def _vertex(r1: Row, r2: Row, r3: Row) -> Vec3 | None:
    """The point on three planes (Cramer's rule), or None if they do not meet in one."""
    a = (r1[:3], r2[:3], r3[:3])
    b = (r1[3], r2[3], r3[3])
    (a11, a12, a13), (a21, a22, a23), (a31, a32, a33) = a
    det = (a11 * (a22 * a33 - a23 * a32) - a12 * (a21 * a33 - a23 * a31)
           + a13 * (a21 * a32 - a22 * a31))
    if abs(det) < 1e-12:
        return None
    b1, b2, b3 = b
    x = (b1 * (a22 * a33 - a23 * a32) - a12 * (b2 * a33 - a23 * b3)
         + a13 * (b2 * a32 - a22 * b3)) / det
    y = (a11 * (b2 * a33 - a23 * b3) - b1 * (a21 * a33 - a23 * a31)
         + a13 * (a21 * b3 - b2 * a31)) / det
    z = (a11 * (a22 * b3 - b2 * a32) - a12 * (a21 * b3 - b2 * a31)
         + b1 * (a21 * a32 - a22 * a31)) / det
    return x, y, z


def solve_closed_form(u0: Vec3, rows: Sequence[Row], vmax: float) -> Vec3 | None:
    """The QP's exact solution by active-set enumeration, or None if infeasible.

    The optimum of ``min ‖u − u⁰‖²`` over the (convex) feasible set has some set of at
    most three active barriers, with or without the speed ball. The ball alone (no
    barrier active: ``u⁰`` scaled onto it) is the first candidate; for every set of 1, 2
    and 3 barriers the closest point to ``u⁰`` on their intersection within the ball is
    a candidate; the optimum is among the candidates, so the nearest *feasible*
    candidate is the optimum. ``u⁰`` itself is returned when it is feasible.
    """
    if _feasible(u0, rows, vmax):
        return u0
    ux, uy, uz = u0
    # No barrier active, only the ball: ``u⁰`` outside it, cut back along its direction.
    # If that is safe it is the optimum (the optimum over the ball alone).
    n2 = ux * ux + uy * uy + uz * uz
    if n2 > vmax * vmax:
        k = vmax / math.sqrt(n2)
        c0 = (ux * k, uy * k, uz * k)
        if _feasible(c0, rows, vmax):
            return c0
    # One barrier u⁰ violates: the closest point on it within the ball is the optimum of
    # that barrier and the ball alone; if it satisfies every other barrier, it is the
    # optimum (the common case, returned at once).
    singles: list[Vec3 | None] = []
    for r in rows:
        c = _on_plane(u0, r, vmax)
        if c is not None and r[0] * ux + r[1] * uy + r[2] * uz < r[3] and _feasible(
                c, rows, vmax):
            return c
        singles.append(c)
    best: Vec3 | None = None
    best_d = math.inf
    n = len(rows)
    cands: list[Vec3 | None] = singles
    if n >= 2:
        cands += [_on_line(u0, rows[i], rows[j], vmax)
                  for i, j in itertools.combinations(range(n), 2)]
    if n >= 3:
        cands += [_vertex(rows[i], rows[j], rows[k])
                  for i, j, k in itertools.combinations(range(n), 3)]
    for c in cands:
        if c is None:
            continue
        d = (c[0] - ux) ** 2 + (c[1] - uy) ** 2 + (c[2] - uz) ** 2
        if d < best_d and _feasible(c, rows, vmax):
            best, best_d = c, d
    return best


def solve_quadprog(u0: Vec3, rows: Sequence[Row], vmax: float,
                   cuts: int = 12) -> Vec3 | None:
    """The same QP with quadprog (Goldfarb–Idnani), the speed ball by cutting planes.

    The ball ``‖u‖ ≤ v_max`` is replaced by tangent half-spaces ``û·u ≤ v_max`` added at
    each iterate outside it (outer approximation, at most ``cuts`` rounds). None if the
    problem is infeasible.
    """
    import numpy as np
    import quadprog

    cons = [list(r) for r in rows]
    u = u0
    for _ in range(cuts + 1):
        if not cons:
            u = u0
        else:
            C = np.array([c[:3] for c in cons], dtype=float).T
            b = np.array([c[3] for c in cons], dtype=float)
            try:
                sol = quadprog.solve_qp(np.eye(3), np.array(u0, dtype=float), C, b)[0]
            except ValueError:          # "constraints are inconsistent, no solution"
                return None
            u = (float(sol[0]), float(sol[1]), float(sol[2]))
        norm = math.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
        if norm <= vmax * (1.0 + 1e-9):
            return u if _feasible(u, rows, vmax) else None
        cons.append([-u[0] / norm, -u[1] / norm, -u[2] / norm, -vmax])   # û·u ≤ v_max
    # not converged within `cuts`: the last iterate, scaled onto the ball, if it is safe
    k = vmax / norm
    u = (u[0] * k, u[1] * k, u[2] * k)
    ok = all(r[0] * u[0] + r[1] * u[1] + r[2] * u[2] >= r[3] - 1e-6 for r in rows)
    return u if ok else None


def filter_velocity(
    u0: Vec3, x: float, y: float, z: float, radius: float, vmax: float,
    obstacles: Iterable[Obstacle],
    neighbours: Sequence[tuple[str, Any, float]],
    d_sen: float, gamma: float, margin: float, current: Vec3 = (0.0, 0.0, 0.0),
) -> SafetyResult:
    """The safe command nearest ``u0`` (m/s): the barrier-certificate QP of this module.

    Parameters are those of :func:`barrier_rows`; ``u0`` is the nominal command.
    Infeasible: the safest stop ``u = −ĉ``, saturated to ``v_max``.
    """
    rows, min_h, n_ob = barrier_rows(x, y, z, radius, vmax, obstacles, neighbours, d_sen,
                                     gamma, margin, current)
    return solve_rows(u0, rows, min_h, n_ob, vmax, current)


def solve_rows(u0: Vec3, rows: list[Row], min_h: float, n_obstacles: int, vmax: float,
               current: Vec3 = (0.0, 0.0, 0.0)) -> SafetyResult:
    """The filter on rows already built (:func:`rows_from_seen`): right-hand rule, QP,
    safest stop."""
    if not rows:
        return SafetyResult(u0, False, False, 0, min_h)
    u_nom = u0
    # Right-hand rule (docs/SAFETY.md §1.3): two robots head-on would both stop (the
    # QP's symmetric deadlock). Where a robot–robot barrier binds, the robot adds to its
    # nominal command a sideways part n̂ × ẑ as large as the speed the barrier removes,
    # so both turn to their own right and pass. Only the objective changes; the
    # constraints, hence the guarantee, stay.
    ux, uy, uz = u0
    for ax, ay, az, b in rows[n_obstacles:]:
        blocked = b - (ax * ux + ay * uy + az * uz)
        side = math.hypot(ax, ay)                       # ‖n̂ × ẑ‖
        if blocked > 0.0 and side > 1e-6:
            ux, uy = ux + blocked * ay / side, uy - blocked * ax / side
    if (ux, uy) != (u0[0], u0[1]):
        u0 = (ux, uy, uz)
        speed = math.sqrt(ux * ux + uy * uy + uz * uz)
        if speed > vmax:
            u0 = (ux * vmax / speed, uy * vmax / speed, uz * vmax / speed)
    if len(rows) <= ENUMERATE_UP_TO:
        u = solve_closed_form(u0, rows, vmax)
    else:
        u = solve_quadprog(u0, rows, vmax)
    if u is None:
        sx, sy, sz = -current[0], -current[1], -current[2]
        n = math.sqrt(sx * sx + sy * sy + sz * sz)
        if n > vmax:
            sx, sy, sz = sx * vmax / n, sy * vmax / n, sz * vmax / n
        return SafetyResult((sx, sy, sz), True, True, len(rows), min_h)
    changed = (abs(u[0] - u_nom[0]) > 1e-12 or abs(u[1] - u_nom[1]) > 1e-12
               or abs(u[2] - u_nom[2]) > 1e-12)
    return SafetyResult(u if changed else u_nom, changed, False, len(rows), min_h)
