"""Pendulum adaptation of the desired link angles, eqs. (15)–(16) as fixed by docs/MATH.md §8.

The desired angles of the link whose child feels the obstacle swing like an overdamped
pendulum: the obstacle force is the pulling force, a restoring "gravity" ``k_g`` brings
the link back to its nominal angle once the obstacle is behind:

    α̇_l^d = (1 − ω) (F_i^o · t̂_l) / (m d_l) − k_g · wrap(α_l^d − α_l^{d,0}),
    β̇_l^d = (1 − ω) (F_i^o · ẑ_l) / (m d_l) − k_g · wrap(β_l^d − β_l^{d,0}).

``t̂_l`` is the in-plane direction perpendicular to the link, ``ẑ_l`` the out-of-plane
one (:func:`swarm.control.linkage.edge_tangents`), ``I = m d_l²``. Deviation from the paper: (16)
integrates torque/inertia, which is a rate; this is its first-order (overdamped)
reading, with the restoring term the paper describes in words but does not print.
The deflection is bounded by ``max_deflection``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.control.linkage import edge_tangents_xyz, wrap
from swarm.control.vectors import Vec3Like
from swarm.errors import ConfigError

__all__ = ["PendulumLink", "PendulumParams", "pendulum_rates"]


@dataclass(frozen=True)
class PendulumParams:
    """Parameters of the adaptation law.

    Attributes
    ----------
    enabled : bool
    m : float
        Virtual mass of the link's child, kg (``I = m d²``).
    k_g : float
        Restoring rate ("gravity"), 1/s.
    max_deflection : float
        Bound of ``|α^d − α^{d,0}|`` and ``|β^d − β^{d,0}|``, rad.
    """

    enabled: bool = True
    m: float = 1.0
    k_g: float = 0.5
    max_deflection: float = 0.8

    def __post_init__(self) -> None:
        if not self.m > 0:
            raise ConfigError(f"pendulum.m: expected > 0, got {self.m}")
        if not self.k_g > 0:
            raise ConfigError(f"pendulum.k_g: expected > 0, got {self.k_g}")
        if not 0 < self.max_deflection <= np.pi:
            raise ConfigError(f"pendulum.max_deflection: expected in (0, π], got "
                              f"{self.max_deflection}")


def pendulum_rates(
    force: Vec3Like,
    A: float,
    B: float,
    d: float,
    dalpha: float,
    dbeta: float,
    omega: float,
    params: PendulumParams,
) -> tuple[float, float]:
    """Rates ``(α̇^d, β̇^d)`` of docs/MATH.md §8, rad/s.

    Parameters
    ----------
    force : array_like, shape (3,)
        ``F_i^o``, m/s.
    A, B : float
        Current cumulative desired angles of the link, rad.
    d : float
        Link length, m.
    dalpha, dbeta : float
        Current deflections ``α^d − α^{d,0}``, ``β^d − β^{d,0}``, rad.
    omega : float
        Weight ω of eq. (13).
    """
    fx, fy, fz = force
    t_hat, z_hat = edge_tangents_xyz(A, B)
    gain = (1.0 - omega) / (params.m * d)
    # α̇ = (1−ω)(F·t̂)/(m d) − k_g wrap(α − α0);  β̇ likewise with ẑ    (15)-(16), docs/MATH.md §8
    ra = gain * (fx * t_hat[0] + fy * t_hat[1] + fz * t_hat[2]) - params.k_g * wrap(dalpha)
    rb = gain * (fx * z_hat[0] + fy * z_hat[1] + fz * z_hat[2]) - params.k_g * wrap(dbeta)
    return ra, rb


class PendulumLink:
    """Adapted desired angles of one link (the robot's incoming link).

    Attributes
    ----------
    alpha0, beta0 : float
        Nominal increments ``α^{d,0}, β^{d,0}``, rad.
    alpha_d, beta_d : float
        Adapted increments, rad.
    """

    def __init__(self, alpha0: float, beta0: float, d: float, params: PendulumParams,
                 planar: bool = False) -> None:
        self.alpha0 = alpha0
        self.beta0 = beta0
        self.d = d
        self.params = params
        self.planar = planar
        self.alpha_d = alpha0
        self.beta_d = beta0
        self.max_deflection = 0.0   # largest |deflection| so far, rad

    @property
    def deflection(self) -> tuple[float, float]:
        """``(α^d − α^{d,0}, β^d − β^{d,0})``, rad."""
        return self.alpha_d - self.alpha0, self.beta_d - self.beta0

    def step(self, dt: float, force: Vec3Like, A_parent: float, B_parent: float,
             omega: float) -> None:
        """Integrate the adaptation law over one tick ``dt`` (explicit Euler).

        ``force`` is ``F_i^o`` (m/s), an array or three floats.
        """
        if not self.params.enabled:
            return
        fx, fy, fz = force
        pushed = bool(fx or fy or fz)
        da, db = self.alpha_d - self.alpha0, self.beta_d - self.beta0
        if da == 0.0 and db == 0.0 and not pushed:
            return
        ra, rb = pendulum_rates((fx, fy, fz), A_parent + self.alpha_d, B_parent + self.beta_d,
                                self.d, da, db, omega, self.params)
        lim = self.params.max_deflection
        da = min(max(da + ra * dt, -lim), lim)
        db = 0.0 if self.planar else min(max(db + rb * dt, -lim), lim)
        if not pushed:
            # Snap the last micro-radians of the exponential return to nominal.
            da = 0.0 if abs(da) < 1e-6 else da
            db = 0.0 if abs(db) < 1e-6 else db
        self.alpha_d = self.alpha0 + da
        self.beta_d = self.beta0 + db
        self.max_deflection = max(self.max_deflection, abs(da), abs(db))
