"""The robot's position Kalman filter (paper, section V: "The Kalman filter is used to
predict the position of the robot").

Pure logic: no clock, no I/O. The robot process (``agents/robot.py``) predicts with its
own velocity command at its control rate and updates with each camera fix.

Model (the robot model (1), ``ṗ = u``, discretised over ``dt``)::

    x_k = F x_{k-1} + B u + w,   F = I₃,  B = dt I₃,  w ~ N(0, Q),  Q = q dt I₃
    z_k = H x_k + v,             H = I₃,               v ~ N(0, R)

State ``x`` is the position (3,) in m, in the world frame. ``q`` (m²/s) is the
diffusion of a random walk that stands for what ``ṗ = u`` leaves out: actuator lag,
drag, currents. ``R`` comes with each fix (:class:`simulator.camera.Fix` ``std``).

Two forms of the same maths, tested against each other: the stateful
:class:`PositionKalman` on ``filterpy.kalman.KalmanFilter``, and the pure functions
:func:`kf_predict` and :func:`kf_update`.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import types
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt


def _load_module(name: str, path: Path) -> types.ModuleType:
    """Execute one source file as a module named ``name`` (not put in ``sys.modules``)."""
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _kalman_filter_class() -> Any:
    """filterpy's ``KalmanFilter``, without what ``import filterpy.kalman`` drags in.

    ``filterpy.kalman``'s ``__init__`` imports every filter of the library, and its
    ``kalman_filter`` module imports ``filterpy.stats`` (all of scipy.stats, for the
    likelihood, which this project never reads) and ``filterpy.common`` (scipy.linalg,
    for discretisation helpers it does not use): about 0.8 of the 1.1 CPU s a robot
    process spent importing (``python -X importtime``, docs/SCALING.md). This executes
    filterpy's own ``kalman/kalman_filter.py`` — the very class — with
    ``filterpy.common.helpers`` (numpy only) for the two helpers it calls and a
    ``logpdf`` that imports ``filterpy.stats`` on first use. The stand-ins are in
    ``sys.modules`` only while that file runs. If ``filterpy.kalman`` is imported
    already, its class is used.
    """
    loaded = sys.modules.get("filterpy.kalman")
    if loaded is not None:
        return loaded.KalmanFilter
    spec = importlib.util.find_spec("filterpy")
    if spec is None or spec.origin is None:
        raise ImportError("filterpy is not installed (pip install filterpy)")
    root = Path(spec.origin).parent
    helpers = _load_module("_filterpy_common_helpers", root / "common" / "helpers.py")

    def logpdf(*args: Any, **kwargs: Any) -> Any:
        from filterpy.stats import logpdf as real

        return real(*args, **kwargs)

    stats = types.ModuleType("filterpy.stats")
    stats.logpdf = logpdf  # type: ignore[attr-defined]
    common = types.ModuleType("filterpy.common")
    common.pretty_str = helpers.pretty_str  # type: ignore[attr-defined]
    common.reshape_z = helpers.reshape_z  # type: ignore[attr-defined]
    stand_ins = {"filterpy.stats": stats, "filterpy.common": common}
    saved = {name: sys.modules.get(name) for name in stand_ins}
    try:
        sys.modules.update(stand_ins)
        module = _load_module("_filterpy_kalman_filter", root / "kalman" / "kalman_filter.py")
    finally:
        for name, before in saved.items():
            if before is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = before
    return module.KalmanFilter


KalmanFilter = _kalman_filter_class()

__all__ = ["PositionKalman", "kf_predict", "kf_update", "measurement_cov"]

_DIM = 3  # state and measurement dimension: position (x, y, z)
_I = np.eye(_DIM)


# ----------------------------------------------------------------- validation
def _vector(value: object, name: str, unit: str) -> np.ndarray:
    """A finite float vector of shape (3,) (a copy)."""
    arr = np.array(value, dtype=float)
    if arr.shape != (_DIM,):
        raise ValueError(f"{name}: expected shape (3,) in {unit}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values in {unit}, got {arr.tolist()}")
    return arr


def _covariance(value: np.ndarray, name: str, unit: str) -> np.ndarray:
    """A finite, symmetric, positive semi-definite (3, 3) matrix (a copy)."""
    arr = np.array(value, dtype=float)
    if arr.shape != (_DIM, _DIM):
        raise ValueError(f"{name}: expected shape (3, 3) in {unit}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values in {unit}, got {arr.tolist()}")
    scale = max(float(np.abs(arr).max()), 1e-300)
    if not np.allclose(arr, arr.T, rtol=0.0, atol=1e-9 * scale):
        raise ValueError(f"{name}: expected a symmetric matrix, got {arr.tolist()}")
    if float(np.linalg.eigvalsh(arr).min()) < -1e-9 * scale:
        raise ValueError(f"{name}: expected a positive semi-definite matrix, got {arr.tolist()}")
    return arr


def _scalar(value: object, name: str, unit: str, *, positive: bool) -> float:
    """A finite real number, > 0 if `positive`, else >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a number in {unit}, got {value!r}")
    number = float(value)
    ok = math.isfinite(number) and (number > 0.0 if positive else number >= 0.0)
    if not ok:
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{name}: expected a finite number {bound} in {unit}, got {value!r}")
    return number


def measurement_cov(R: object) -> np.ndarray:
    """The measurement covariance from a fix's standard deviations or a covariance.

    Parameters
    ----------
    R : array_like
        Either the standard deviations ``(σx, σy, σz)`` in m, shape (3,), each >= 0,
        giving ``R = diag(σ²)``; or the covariance itself in m², shape (3, 3),
        symmetric positive semi-definite.

    Returns
    -------
    numpy.ndarray
        ``R`` in m², shape (3, 3).

    Raises
    ------
    ValueError
        On a wrong shape, a non-finite or negative value, or a matrix that is not a
        covariance.
    """
    arr = np.array(R, dtype=float)
    if arr.shape == (_DIM,):
        std = _vector(arr, "R", "m (std)")
        if np.any(std < 0.0):
            raise ValueError(f"R: expected standard deviations >= 0 m, got {std.tolist()}")
        # R = diag(σ²)
        return np.diag(std**2)
    if arr.shape == (_DIM, _DIM):
        return _covariance(arr, "R", "m²")
    raise ValueError(
        f"R: expected shape (3,) (std, m) or (3, 3) (covariance, m²), got shape {arr.shape}"
    )


def _initial_cov(P0: float | npt.ArrayLike) -> np.ndarray:
    if np.ndim(P0) == 0:
        # P = P0 I  (P0 a variance in m²)
        return _scalar(P0, "P0", "m²", positive=True) * _I
    P = _covariance(np.asarray(P0, dtype=float), "P0", "m²")
    if float(np.linalg.eigvalsh(P).min()) <= 0.0:
        raise ValueError(f"P0: expected a positive definite matrix, got {P.tolist()}")
    return P


def _innovation_inverse(S: np.ndarray) -> np.ndarray:
    """``S⁻¹``, with a clear error if S is singular (P and R both zero in some axis)."""
    if np.linalg.cond(S) > 1e12:
        raise ValueError(
            f"S = H P H' + R is singular (P and R both ~0 along some axis): {S.tolist()}"
        )
    return np.linalg.inv(S)


# -------------------------------------------------------------- pure functions
def kf_predict(
    x: np.ndarray, P: np.ndarray, u: np.ndarray, dt: float, q: float
) -> tuple[np.ndarray, np.ndarray]:
    """Kalman prediction of the position over `dt` with the commanded velocity `u`.

    Parameters
    ----------
    x : numpy.ndarray
        Position estimate, m, shape (3,).
    P : numpy.ndarray
        Its covariance, m², shape (3, 3).
    u : numpy.ndarray
        Commanded velocity held over the step, m/s, shape (3,).
    dt : float
        Step, s (>= 0).
    q : float
        Process-noise diffusion, m²/s (>= 0).

    Returns
    -------
    x : numpy.ndarray
        Prior position ``x = F x + B u``, m, shape (3,).
    P : numpy.ndarray
        Prior covariance ``P = F P F' + Q``, m², shape (3, 3).
    """
    x = _vector(x, "x", "m")
    P = _covariance(P, "P", "m²")
    u = _vector(u, "u", "m/s")
    dt = _scalar(dt, "dt", "s", positive=False)
    q = _scalar(q, "q", "m²/s", positive=False)
    # F = I,  B = dt I,  Q = q dt I
    F = _I
    B = dt * _I
    Q = q * dt * _I
    # x = F x + B u
    x = F @ x + B @ u
    # P = F P F' + Q
    P = F @ P @ F.T + Q
    return x, P


def kf_update(
    x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Kalman update of the position with one fix.

    Parameters
    ----------
    x : numpy.ndarray
        Prior position, m, shape (3,).
    P : numpy.ndarray
        Prior covariance, m², shape (3, 3).
    z : numpy.ndarray
        Measured position, m, shape (3,).
    R : numpy.ndarray
        Measurement noise: standard deviations, m, shape (3,), or covariance, m²,
        shape (3, 3) (:func:`measurement_cov`).

    Returns
    -------
    x : numpy.ndarray
        Posterior position, m, shape (3,).
    P : numpy.ndarray
        Posterior covariance (Joseph form, as filterpy), m², shape (3, 3).
    """
    x = _vector(x, "x", "m")
    P = _covariance(P, "P", "m²")
    z = _vector(z, "z", "m")
    R = measurement_cov(R)
    H = _I
    # y = z - H x
    y = z - H @ x
    PHT = P @ H.T
    # S = H P H' + R
    S = H @ PHT + R
    # K = P H' S⁻¹
    K = PHT @ _innovation_inverse(S)
    # x = x + K y
    x = x + K @ y
    # P = (I - K H) P (I - K H)' + K R K'
    I_KH = _I - K @ H
    P = I_KH @ P @ I_KH.T + K @ R @ K.T
    return x, P


# -------------------------------------------------------------- stateful form
class PositionKalman:
    """The robot's position Kalman filter (stateful, on ``filterpy``).

    Parameters
    ----------
    x0 : array_like
        Initial position, m, shape (3,).
    P0 : float or array_like
        Initial covariance: a variance in m² (``P = P0 I``) or a (3, 3) positive
        definite matrix.
    q : float
        Process-noise diffusion, m²/s (>= 0): ``Q = q dt I`` per prediction.

    Attributes
    ----------
    x : numpy.ndarray
        Current position estimate, m, shape (3,).
    P : numpy.ndarray
        Its covariance, m², shape (3, 3).
    x_prior, P_prior : numpy.ndarray
        Estimate and covariance after the last :meth:`predict`.
    x_post, P_post : numpy.ndarray
        Estimate and covariance after the last :meth:`update`.
    y : numpy.ndarray
        Last innovation ``z - H x``, m, shape (3,).
    S : numpy.ndarray
        Last innovation covariance ``H P H' + R``, m², shape (3, 3).
    K : numpy.ndarray
        Last Kalman gain, shape (3, 3).
    q : float
        Process-noise diffusion, m²/s.
    kf : filterpy.kalman.KalmanFilter
        The underlying filter (``F = H = I``; ``B`` and ``Q`` set per prediction).

    Examples
    --------
    >>> kf = PositionKalman([0, 0, 0], P0=0.01, q=1e-4)
    >>> kf.predict([0.1, 0.0, 0.0], dt=0.05)
    >>> kf.update([0.006, 0.0, 0.0], R=[0.01, 0.01, 0.01])
    """

    def __init__(self, x0: np.ndarray, P0: float | np.ndarray, q: float) -> None:
        self.q = _scalar(q, "q", "m²/s", positive=False)
        self.kf = KalmanFilter(dim_x=_DIM, dim_z=_DIM)
        self.kf.x = _vector(x0, "x0", "m")
        self.kf.P = _initial_cov(P0)
        self.kf.F = _I.copy()
        self.kf.H = _I.copy()
        self.kf.inv = _innovation_inverse
        self.kf.x_prior = self.kf.x.copy()
        self.kf.P_prior = self.kf.P.copy()
        self.kf.x_post = self.kf.x.copy()
        self.kf.P_post = self.kf.P.copy()
        self.kf.y = np.zeros(_DIM)

    # textbook-symbol views onto the filterpy state (copies: the filter owns its arrays)
    @property
    def x(self) -> np.ndarray:
        """Current position estimate, m, shape (3,)."""
        return np.asarray(self.kf.x, dtype=float).copy()

    @property
    def P(self) -> np.ndarray:
        """Current covariance, m², shape (3, 3)."""
        return np.asarray(self.kf.P, dtype=float).copy()

    @property
    def x_prior(self) -> np.ndarray:
        """Position after the last prediction, m, shape (3,)."""
        return np.asarray(self.kf.x_prior, dtype=float).copy()

    @property
    def P_prior(self) -> np.ndarray:
        """Covariance after the last prediction, m², shape (3, 3)."""
        return np.asarray(self.kf.P_prior, dtype=float).copy()

    @property
    def x_post(self) -> np.ndarray:
        """Position after the last update, m, shape (3,)."""
        return np.asarray(self.kf.x_post, dtype=float).copy()

    @property
    def P_post(self) -> np.ndarray:
        """Covariance after the last update, m², shape (3, 3)."""
        return np.asarray(self.kf.P_post, dtype=float).copy()

    @property
    def y(self) -> np.ndarray:
        """Last innovation ``z - H x``, m, shape (3,)."""
        return np.asarray(self.kf.y, dtype=float).reshape(_DIM).copy()

    @property
    def S(self) -> np.ndarray:
        """Last innovation covariance, m², shape (3, 3)."""
        return np.asarray(self.kf.S, dtype=float).copy()

    @property
    def K(self) -> np.ndarray:
        """Last Kalman gain, shape (3, 3)."""
        return np.asarray(self.kf.K, dtype=float).copy()

    @property
    def uncertainty(self) -> float:
        """``sqrt(trace P)``, m: the RMS radius of the position uncertainty."""
        return math.sqrt(max(float(np.trace(self.kf.P)), 0.0))

    def predict(self, u: np.ndarray, dt: float) -> None:
        """Propagate the estimate over `dt` with the commanded velocity `u`.

        ``x = F x + B u``, ``P = F P F' + Q`` with ``F = I``, ``B = dt I``,
        ``Q = q dt I`` (see :func:`kf_predict`).

        Parameters
        ----------
        u : array_like
            Commanded velocity, m/s, shape (3,).
        dt : float
            Time since the last prediction, s (>= 0).
        """
        u = _vector(u, "u", "m/s")
        dt = _scalar(dt, "dt", "s", positive=False)
        self.kf.predict(u=u, B=dt * _I, F=_I, Q=self.q * dt * _I)

    def update(self, z: np.ndarray, R: np.ndarray) -> None:
        """Correct the estimate with one position fix.

        Parameters
        ----------
        z : array_like
            Measured position, m, shape (3,); non-finite values are rejected.
        R : array_like
            Measurement noise: standard deviations, m, shape (3,), or covariance,
            m², shape (3, 3).

        Raises
        ------
        ValueError
            On a bad `z` or `R`, or a singular innovation covariance.
        """
        z = _vector(z, "z", "m")
        R = measurement_cov(R)
        self.kf.update(z, R=R)

    def __repr__(self) -> str:
        x = ", ".join(f"{v:.3f}" for v in self.kf.x)
        return f"PositionKalman(x=[{x}] m, uncertainty={self.uncertainty:.4f} m, q={self.q:g})"
