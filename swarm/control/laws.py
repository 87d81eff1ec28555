"""Formation control laws, eqs. (12)–(14) as fixed by docs/MATH.md §7.

Cruise mode (12), zero-order hold between events, only the incoming link counts:

    u_i = v_ff − k Σ_l d̄_il Δê_l.

Avoidance mode (13)–(14), evaluated every tick, with the full incidence ``d_il`` (so a
robot in avoidance mode also answers its children's errors):

    u_i = v_ff + ω (−k Σ_l d_il Δe_l) + (1 − ω) P_l F_i^o,     P_l = I − n_l n_lᵀ,

``n_l`` the unit vector of the incoming link; ``P_l`` removes the radial part of the
obstacle force (the paper's "projection on the xz plane" of the link frame).

Deviations from the paper: the feedforward ``v_ff`` (the parent's last broadcast
velocity; without it a moving leader leaves a steady lag ``v/k`` on every link;
configurable), and the link error is the metric ``Δe_l = e_l − e_l^d`` rather than the
paper's ``ΔL_l`` which mixes metres and radians (docs/MATH.md §3). Speeds are saturated to the
robot's limit before they are sent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarm.control.vectors import Vec3, Vec3Like
from swarm.errors import ConfigError

__all__ = [
    "ControlParams",
    "avoidance_control",
    "cruise_control",
    "project_tangential",
    "saturate",
    "saturate_xyz",
]


@dataclass(frozen=True)
class ControlParams:
    """Gains of the control laws.

    Attributes
    ----------
    k : float
        Formation gain, 1/s.
    omega : float
        Weight ω ∈ [0, 1] of the formation term in (13).
    feedforward : bool
        Add the parent's broadcast velocity ``v_ff`` (docs/MATH.md §7; not in the paper).
    max_speed : float
        Saturation of the commanded speed, m/s.
    """

    k: float
    omega: float
    feedforward: bool = True
    max_speed: float = 0.6

    def __post_init__(self) -> None:
        if not self.k > 0:
            raise ConfigError(f"control.k: expected > 0, got {self.k}")
        if not 0.0 <= self.omega <= 1.0:
            raise ConfigError(f"control.omega: expected in [0, 1], got {self.omega}")
        if not self.max_speed > 0:
            raise ConfigError(f"max_speed: expected > 0, got {self.max_speed}")


def saturate(u: np.ndarray, max_speed: float) -> np.ndarray:
    """Scale ``u`` (m/s) down to ``‖u‖ ≤ max_speed``, keeping its direction."""
    n = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if n > max_speed:
        return u * (max_speed / n)
    return u


def saturate_xyz(x: float, y: float, z: float, max_speed: float) -> Vec3:
    """:func:`saturate` on plain floats."""
    n = math.sqrt(x * x + y * y + z * z)
    if n > max_speed:
        s = max_speed / n
        return x * s, y * s, z * s
    return x, y, z


def project_tangential(force: Vec3Like, link: Vec3Like) -> np.ndarray:
    """``P_l F = (I − n_l n_lᵀ) F`` with ``n_l = link/‖link‖`` (eq. (13))."""
    return np.array(_project_tangential_xyz(force, link))


def _project_tangential_xyz(force: Vec3Like, link: Vec3Like) -> Vec3:
    """:func:`project_tangential` on plain floats."""
    fx, fy, fz = force
    lx, ly, lz = link
    n2 = lx * lx + ly * ly + lz * lz
    if n2 < 1e-18:
        return fx, fy, fz
    # P_l F = F − n_l (n_l · F) = F − link (F · link) / ‖link‖²
    c = (fx * lx + fy * ly + fz * lz) / n2
    return fx - lx * c, fy - ly * c, fz - lz * c


def cruise_control(v_ff: Vec3Like, delta_e_hat: Vec3Like, params: ControlParams) -> np.ndarray:
    """Cruise-mode control (12): ``u = v_ff − k Δê_l`` (incoming link), saturated.

    Parameters
    ----------
    v_ff : ndarray, shape (3,)
        Feedforward velocity, m/s (zero when disabled).
    delta_e_hat : ndarray, shape (3,)
        Held link error of the incoming link, m.
    """
    (vx, vy, vz), (ex, ey, ez), k = v_ff, delta_e_hat, params.k
    # u = v_ff − k Δê_l   (12)
    return np.array(saturate_xyz(vx - k * ex, vy - k * ey, vz - k * ez, params.max_speed))


def avoidance_control(
    v_ff: Vec3Like,
    delta_e_in: Vec3Like,
    delta_e_children: Sequence[Vec3Like],
    force: Vec3Like,
    link: Vec3Like,
    params: ControlParams,
) -> np.ndarray:
    """Avoidance-mode control (13)–(14), saturated.

    Parameters
    ----------
    v_ff : ndarray, shape (3,)
        Feedforward velocity, m/s.
    delta_e_in : ndarray, shape (3,)
        Current error of the incoming link (``d_il = +1``), m.
    delta_e_children : sequence of ndarray, shape (3,)
        Current errors of the outgoing links (``d_il = −1``), m.
    force : ndarray, shape (3,)
        ``F_i^o`` of eq. (7), m/s.
    link : ndarray, shape (3,)
        Incoming link vector ``e_l`` (for ``P_l``), m.

    Every vector may also be given as three plain floats.
    """
    k, omega = params.k, params.omega
    # F^g = −k Σ_l d_il Δe_l   (14): +1 for the incoming link, −1 for each outgoing one
    ex, ey, ez = delta_e_in
    gx, gy, gz = -k * ex, -k * ey, -k * ez
    for cx, cy, cz in delta_e_children:
        gx, gy, gz = gx + k * cx, gy + k * cy, gz + k * cz
    # u = v_ff + ω F^g + (1 − ω) P_l F^o   (13)
    vx, vy, vz = v_ff
    px, py, pz = _project_tangential_xyz(force, link)
    w = 1.0 - omega
    return np.array(saturate_xyz(vx + omega * gx + w * px, vy + omega * gy + w * py,
                                  vz + omega * gz + w * pz, params.max_speed))
