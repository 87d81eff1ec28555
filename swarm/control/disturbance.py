"""Estimate of the water current from the robot's own positions and commands (docs/SAFETY.md §2).

A proportional formation law against a constant disturbance ``c`` leaves a steady link
error ``c / k``. The robot can observe ``c`` without any message: it knows what it
commanded, and its thrusters follow the command through a first-order lag ``τ``
(``physics.actuator_tau``, identified once for the robot), so what its position does
beyond the thrusters' velocity is the water's. The observer runs the same model as the
pool, ``v ← v + (sat(u) − v)(1 − e^{−dt/τ})``, ``p ← p + (v + c) dt``, with ``c`` as a
state (a Luenberger observer, critically damped at bandwidth ω)::

    p⁻ = p̂ + (v + ĉ) dt,     e = p_meas − p⁻
    p̂ = p⁻ + 2ω dt · e,      ĉ = ĉ + ω² dt · e

and the estimate is bounded by ``|ĉ| ≤ c_max`` (anti-windup: a robot pinned against
something must not learn an unbounded "current").

Pure: plain floats, no clock, no I/O.
"""

from __future__ import annotations

import math

from swarm.control.vectors import Vec3

__all__ = ["CurrentObserver"]


class CurrentObserver:
    """The water current seen by one robot.

    Parameters
    ----------
    dt : float
        Control period, s.
    actuator_tau : float
        Thruster lag τ, s (0 = ideal thrusters).
    max_speed : float
        The robot's speed limit, m/s (the pool saturates commands to it).
    bandwidth : float
        Observer bandwidth ω, rad/s.
    c_max : float
        Bound of ``‖ĉ‖``, m/s.

    Attributes
    ----------
    c : tuple of 3 floats
        Current estimate ``ĉ``, m/s.
    v : tuple of 3 floats
        Modelled thruster velocity, m/s.
    """

    def __init__(self, dt: float, actuator_tau: float, max_speed: float,
                 bandwidth: float, c_max: float) -> None:
        self.dt = dt
        self.lag = 1.0 - math.exp(-dt / actuator_tau) if actuator_tau > 0 else 1.0
        self.max_speed = max_speed
        self.l1 = min(1.0, 2.0 * bandwidth * dt)
        self.l2 = bandwidth * bandwidth * dt
        self.c_max = c_max
        self.c: Vec3 = (0.0, 0.0, 0.0)
        self.v: Vec3 = (0.0, 0.0, 0.0)
        self._p: Vec3 | None = None

    def step(self, u: Vec3 | None, p: Vec3) -> Vec3:
        """:meth:`command` with the command ``u`` actuated over the last tick (None: already
        given), then :meth:`update` with the position ``p`` measured now; return ``ĉ``."""
        if u is not None:
            self.command(u)
        return self.update(p)

    def update(self, p: Vec3) -> Vec3:
        """Correct with the position ``p`` (m) measured at this tick; return ``ĉ``."""
        if self._p is None:
            self._p = p
            return self.c
        (x, y, z), (vx, vy, vz), (cx, cy, cz), dt = self._p, self.v, self.c, self.dt
        # p⁻ = p̂ + (v + ĉ) dt
        x, y, z = x + (vx + cx) * dt, y + (vy + cy) * dt, z + (vz + cz) * dt
        ex, ey, ez = p[0] - x, p[1] - y, p[2] - z
        l1, l2 = self.l1, self.l2
        self._p = (x + l1 * ex, y + l1 * ey, z + l1 * ez)
        cx, cy, cz = cx + l2 * ex, cy + l2 * ey, cz + l2 * ez
        n = math.sqrt(cx * cx + cy * cy + cz * cz)
        if n > self.c_max:                      # anti-windup
            k = self.c_max / n
            cx, cy, cz = cx * k, cy * k, cz * k
        self.c = (cx, cy, cz)
        return self.c

    def command(self, u: Vec3) -> None:
        """The command actuated over the coming tick: advance the thruster model."""
        ux, uy, uz = u
        speed = math.sqrt(ux * ux + uy * uy + uz * uz)
        if speed > self.max_speed:
            s = self.max_speed / speed
            ux, uy, uz = ux * s, uy * s, uz * s
        vx, vy, vz = self.v
        lag = self.lag
        self.v = (vx + (ux - vx) * lag, vy + (uy - vy) * lag, vz + (uz - vz) * lag)
