"""Artificial potential field, eq. (7) as fixed by docs/MATH.md §4.

The mode trigger's monitored state.

For each obstacle c (a sphere, a plane of the tank, a box) and each other robot within
the sensing radius, with ``s`` the surface-to-surface distance and ``n̂`` the unit
vector from the obstacle towards the robot:

    F_ic = η (1/(s − d0) − 1/(d_r − d0)) / (s − d0)² · n̂     for d0 < s ≤ d_r,
    F_ic = 0                                                  for s > d_r,

and ``F_i^o = Σ_c F_ic``. Deviation from the paper: the printed (7) jumps from
``η/(d_r − d0)²`` to 0 at ``d_r``; the Khatib form above vanishes continuously there, as
the paper's text says it should. Each term is capped at ``f_max``; ``s ≤ d0`` gives the
cap and counts as a safety violation.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from swarm.control.vectors import Vec3Like
from swarm.errors import ConfigError

__all__ = [
    "APFParams",
    "Box",
    "Obstacle",
    "Plane",
    "Repulsion",
    "Sphere",
    "repulsion",
    "repulsion_magnitude",
    "repulsion_xyz",
]


@dataclass(frozen=True)
class APFParams:
    """Parameters of eq. (7) and the mode trigger (8).

    Attributes
    ----------
    eta : float
        Collision-avoidance factor η, m³/s (F is a velocity, m/s).
    d0 : float
        Safety distance, m: at ``s ≤ d0`` the force is capped and a violation counted.
    d_r : float
        Protection distance, m: no force beyond it.
    d_sen : float
        Sensing radius, m: other robots farther than this (centre to centre) are unseen.
    f_max : float
        Cap of each term, m/s.
    delta : float
        Mode-trigger threshold ``δ`` of eq. (8), m/s.
    """

    eta: float
    d0: float
    d_r: float
    d_sen: float
    f_max: float
    delta: float

    def __post_init__(self) -> None:
        if not self.eta > 0:
            raise ConfigError(f"apf.eta: expected > 0, got {self.eta}")
        if not 0 <= self.d0 < self.d_r:
            raise ConfigError(f"apf: expected 0 <= d0 < d_r, got d0={self.d0}, d_r={self.d_r}")
        if not self.d_sen >= self.d_r:
            raise ConfigError(f"apf.d_sen: expected >= d_r ({self.d_r}), got {self.d_sen}")
        if not self.f_max > 0:
            raise ConfigError(f"apf.f_max: expected > 0, got {self.f_max}")
        if not self.delta >= 0:
            raise ConfigError(f"apf.delta: expected >= 0, got {self.delta}")


class Obstacle:
    """An obstacle: something with a surface distance and an outward normal.

    A subclass implements :meth:`distance`; the built-in ones also implement
    :meth:`distance_xyz` on plain floats, the form the engine's hot loops call.
    """

    name: str

    def distance(self, p: np.ndarray, radius: float) -> tuple[float, np.ndarray]:
        """Surface distance ``s`` (m) from a robot of ``radius`` at ``p``, and ``n̂``."""
        raise NotImplementedError

    def distance_xyz(self, x: float, y: float, z: float,
                     radius: float) -> tuple[float, float, float, float]:
        """:meth:`distance` on plain floats: ``(s, n̂_x, n̂_y, n̂_z)``."""
        s, n = self.distance(np.array([x, y, z]), radius)
        return float(s), float(n[0]), float(n[1]), float(n[2])


@dataclass(frozen=True)
class Sphere(Obstacle):
    """A sphere obstacle: ``s = ‖p − c‖ − r_i − r_c``."""

    name: str
    center: tuple[float, float, float]
    radius: float

    def distance(self, p: np.ndarray, radius: float) -> tuple[float, np.ndarray]:
        s, nx, ny, nz = self.distance_xyz(p[0], p[1], p[2], radius)
        return s, np.array([nx, ny, nz])

    def distance_xyz(self, x: float, y: float, z: float,
                     radius: float) -> tuple[float, float, float, float]:
        cx, cy, cz = self.center
        dx, dy, dz = x - cx, y - cy, z - cz
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r < 1e-12:
            return -radius - self.radius, 1.0, 0.0, 0.0
        return r - radius - self.radius, dx / r, dy / r, dz / r


@dataclass(frozen=True)
class Plane(Obstacle):
    """A plane (tank wall, floor, surface); free space is on the side ``normal`` points to."""

    name: str
    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float)
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise ConfigError(f"plane {self.name}: normal must be non-zero")
        object.__setattr__(self, "normal", tuple(float(v) for v in n / norm))

    def distance(self, p: np.ndarray, radius: float) -> tuple[float, np.ndarray]:
        s, _, _, _ = self.distance_xyz(p[0], p[1], p[2], radius)
        return s, np.array(self.normal)

    def distance_xyz(self, x: float, y: float, z: float,
                     radius: float) -> tuple[float, float, float, float]:
        nx, ny, nz = self.normal
        ox, oy, oz = self.point
        s = (x - ox) * nx + (y - oy) * ny + (z - oz) * nz
        return s - radius, nx, ny, nz


@dataclass(frozen=True)
class Box(Obstacle):
    """An axis-aligned solid box between ``lo`` and ``hi`` (a wall of a channel, a pier)."""

    name: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def distance(self, p: np.ndarray, radius: float) -> tuple[float, np.ndarray]:
        s, nx, ny, nz = self.distance_xyz(p[0], p[1], p[2], radius)
        return s, np.array([nx, ny, nz])

    def distance_xyz(self, x: float, y: float, z: float,
                     radius: float) -> tuple[float, float, float, float]:
        p = (x, y, z)
        q = [min(max(p[k], self.lo[k]), self.hi[k]) for k in range(3)]
        d = [p[k] - q[k] for k in range(3)]
        r = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if r > 1e-12:
            return r - radius, d[0] / r, d[1] / r, d[2] / r
        # Inside: the nearest face gives the way out.
        gaps = [(p[k] - self.lo[k], k, -1.0) for k in range(3)]
        gaps += [(self.hi[k] - p[k], k, 1.0) for k in range(3)]
        depth, k, sign = min(gaps)
        n = [0.0, 0.0, 0.0]
        n[k] = sign
        return -depth - radius, n[0], n[1], n[2]


def repulsion_magnitude(s: float, params: APFParams) -> float:
    """``|F_ic|`` of eq. (7), Khatib form (docs/MATH.md §4), capped at ``f_max``; m/s."""
    if s > params.d_r:
        return 0.0
    if s <= params.d0:
        return params.f_max
    x = s - params.d0
    xx = x * x
    if xx == 0.0:       # s a hair above d0: x * x underflows, the force is far past f_max
        return params.f_max
    f = params.eta * (1.0 / x - 1.0 / (params.d_r - params.d0)) / xx
    return min(f, params.f_max)


@dataclass(frozen=True)
class Repulsion:
    """The monitored state of robot i: ``F_i^o`` and what produced it.

    Attributes
    ----------
    force : ndarray, shape (3,)
        ``F_i^o = Σ_c F_ic``, m/s.
    violations : int
        Terms with ``s ≤ d0`` (safety distance breached).
    min_clearance : float
        Smallest surface distance seen, m (inf if nothing in range).
    sources : tuple of str
        Names of the obstacles and robots that pushed (non-zero terms).
    """

    force: np.ndarray
    violations: int
    min_clearance: float
    sources: tuple[str, ...]

    @property
    def magnitude(self) -> float:
        """``‖F_i^o‖``, the quantity the mode trigger (8) compares with δ."""
        f = self.force
        return math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])


def repulsion(
    p: np.ndarray,
    radius: float,
    obstacles: Iterable[Obstacle],
    neighbours: Sequence[tuple[str, Vec3Like, float]],
    params: APFParams,
) -> Repulsion:
    """Total repulsion ``F_i^o`` on a robot, eq. (7) (docs/MATH.md §4).

    Parameters
    ----------
    p : ndarray, shape (3,)
        Robot position, m.
    radius : float
        Robot radius, m.
    obstacles : iterable of Obstacle
        Static obstacles (spheres, planes, boxes).
    neighbours : sequence of (name, position (3,), radius)
        Other robots the robot perceives; those beyond ``d_sen`` are ignored.
    params : APFParams
    """
    fx, fy, fz, violations, min_s, sources = repulsion_xyz(
        float(p[0]), float(p[1]), float(p[2]), radius, obstacles, neighbours, params)
    return Repulsion(np.array([fx, fy, fz]), violations, min_s, sources)


def repulsion_xyz(
    x: float,
    y: float,
    z: float,
    radius: float,
    obstacles: Iterable[Obstacle],
    neighbours: Sequence[tuple[str, Vec3Like, float]],
    params: APFParams,
) -> tuple[float, float, float, int, float, tuple[str, ...]]:
    """:func:`repulsion` on plain floats (the controller's hot path).

    Returns ``(F_x, F_y, F_z, violations, min_clearance, sources)``, the fields of
    :class:`Repulsion` with ``F_i^o`` as three floats.
    """
    fx = fy = fz = 0.0
    violations = 0
    min_s = math.inf
    sources: list[str] = []
    d0, d_r, d_sen = params.d0, params.d_r, params.d_sen
    near: list[tuple[str, float, float, float, float]] = []   # (name, s, n̂) with s ≤ d_r
    for ob in obstacles:
        s, nx, ny, nz = ob.distance_xyz(x, y, z, radius)
        if s < min_s:
            min_s = s
        if s <= d_r:
            near.append((ob.name, s, nx, ny, nz))
    for name, q, r in neighbours:
        qx, qy, qz = q
        dx, dy, dz = x - qx, y - qy, z - qz
        c = math.sqrt(dx * dx + dy * dy + dz * dz)
        if c >= d_sen:
            continue                    # not perceived
        s = c - radius - r
        if s < min_s:
            min_s = s
        if s <= d_r:
            if c > 1e-12:
                near.append((name, s, dx / c, dy / c, dz / c))
            else:
                near.append((name, s, 1.0, 0.0, 0.0))
    # Beyond the protection distance F_ic = 0; the others add up, F_i^o = Σ_c F_ic   (7)
    for name, s, nx, ny, nz in near:
        if s <= d0:
            violations += 1
        f = repulsion_magnitude(s, params)
        if f > 0.0:
            fx += f * nx
            fy += f * ny
            fz += f * nz
            sources.append(name)
    return fx, fy, fz, violations, min_s, tuple(sources)
