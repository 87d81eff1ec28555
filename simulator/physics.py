"""Pool physics as a pure step function: what actually moves the robots.

The controller's model is the single integrator (1), ``ṗ_i = u_i``. The physics adds what
a real amphibious robot in a tank does on top (SPEC §1): the speed limit, a first-order
actuator lag, an optional seeded water current, the tank's walls, and contacts.

    v ← v + (sat(u) − v)(1 − e^{−dt/τ})          (thrusters, first-order lag τ)
    c ← c + (μ − c) dt/τ_c + σ √(2 dt/τ_c) ξ     (Ornstein–Uhlenbeck current)
    p ← p + (v + c) dt

Contacts (robot–robot, robot–obstacle, robot–wall) are resolved by projecting the robot
back onto the surface and are counted once per onset (a pair that stays in contact is
one contact).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from swarm.potential import Obstacle

__all__ = ["PhysicsState", "PoolPhysics", "StepReport"]


@dataclass
class PhysicsState:
    """Ground truth of the pool.

    Attributes
    ----------
    p : ndarray, shape (N, 3)
        Positions, m.
    v : ndarray, shape (N, 3)
        Thruster velocities (after the lag), m/s.
    current : ndarray, shape (3,)
        Water current, m/s.
    t : float
        Time, s.
    """

    p: np.ndarray
    v: np.ndarray
    current: np.ndarray
    t: float = 0.0


@dataclass(frozen=True)
class StepReport:
    """What one step found: new contact onsets and the smallest clearance (m)."""

    new_contacts: tuple[tuple[str, str], ...]
    min_clearance: float


@dataclass
class PoolPhysics:
    """The pool: robots (ids, radii, speed limits), obstacles, tank and current.

    Parameters
    ----------
    ids : sequence of int
        Robot ids, the row order of the state arrays.
    radii, max_speeds : sequence of float
        Per robot, m and m/s.
    obstacles : sequence of Obstacle
        Static obstacles; tank walls are :class:`~swarm.potential.Plane` obstacles.
    actuator_tau : float
        Thruster lag, s (0 = ideal).
    current_mean, current_std, current_tau :
        Water current (m/s, m/s, s).
    seed : int
        Seed of the current's fluctuation.
    """

    ids: Sequence[int]
    radii: Sequence[float]
    max_speeds: Sequence[float]
    obstacles: Sequence[Obstacle] = ()
    actuator_tau: float = 0.1
    current_mean: Sequence[float] = (0.0, 0.0, 0.0)
    current_std: float = 0.0
    current_tau: float = 5.0
    seed: int = 0
    contacts: int = 0
    min_clearance: float = math.inf
    _touching: set[tuple[str, str]] = field(default_factory=set, repr=False)

    def __post_init__(self) -> None:
        self.ids = tuple(int(i) for i in self.ids)
        self._r = np.asarray(self.radii, dtype=float)
        self._vmax = np.asarray(self.max_speeds, dtype=float)
        self._rng = np.random.default_rng(self.seed)
        self._mu = np.asarray(self.current_mean, dtype=float)
        self._index = {rid: k for k, rid in enumerate(self.ids)}

    def index(self, robot_id: int) -> int:
        """Row of a robot in the state arrays."""
        return self._index[robot_id]

    def initial_state(self, positions: np.ndarray) -> PhysicsState:
        """A state at rest at ``positions`` (N×3, m)."""
        p = np.array(positions, dtype=float).reshape(len(self.ids), 3)
        return PhysicsState(p, np.zeros_like(p), self._mu.copy(), 0.0)

    def step(self, state: PhysicsState, u: np.ndarray, dt: float) -> StepReport:
        """Advance ``state`` in place by ``dt`` (s) under commands ``u`` (N×3, m/s)."""
        u = np.asarray(u, dtype=float)
        speed = np.linalg.norm(u, axis=1)
        scale = np.minimum(1.0, self._vmax / np.maximum(speed, 1e-12))
        target = u * scale[:, None]
        if self.actuator_tau > 0:
            state.v += (target - state.v) * (1.0 - math.exp(-dt / self.actuator_tau))
        else:
            state.v[:] = target
        if self.current_std > 0:
            a = dt / self.current_tau
            state.current += (self._mu - state.current) * a + self.current_std * math.sqrt(
                2.0 * a) * self._rng.standard_normal(3)
        state.p += (state.v + state.current) * dt
        state.t += dt
        return self._resolve_contacts(state)

    def _resolve_contacts(self, state: PhysicsState) -> StepReport:
        p, r = state.p, self._r
        touching: set[tuple[str, str]] = set()
        clearance = math.inf
        n = len(self.ids)
        if n > 1:
            diff = p[:, None, :] - p[None, :, :]
            dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
            gap = dist - (r[:, None] + r[None, :])
            iu = np.triu_indices(n, 1)
            gaps = gap[iu]
            clearance = min(clearance, float(gaps.min()))
            for k in np.flatnonzero(gaps < 0.0):
                i, j = int(iu[0][k]), int(iu[1][k])
                touching.add((f"robot{self.ids[i]}", f"robot{self.ids[j]}"))
                d = max(dist[i, j], 1e-9)
                push = 0.5 * (-gap[i, j]) * diff[i, j] / d
                p[i] += push
                p[j] -= push
        for k in range(n):
            for ob in self.obstacles:
                s, normal = ob.distance(p[k], float(r[k]))
                clearance = min(clearance, s)
                if s < 0.0:
                    touching.add((f"robot{self.ids[k]}", ob.name))
                    p[k] += (-s) * normal
                    vn = float(state.v[k] @ normal)
                    if vn < 0:
                        state.v[k] -= vn * normal
        new = tuple(sorted(touching - self._touching))
        self._touching = touching
        self.contacts += len(new)
        self.min_clearance = min(self.min_clearance, clearance)
        return StepReport(new, clearance)
