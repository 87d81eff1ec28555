"""Which overhead cameras watch the pool: the default set-up, tiling, and the coverage check.

A scenario's ``camera:`` section gives the sensor (rate, scale, noise, ...). Its
*geometry* — ``view_m``, ``center``, ``follow`` — is optional:

* **geometry given**: one camera, exactly as written. It is checked at load: a fixed
  view must contain every robot's desired position along the whole leader path
  (``leader path × formation``), a following view the whole formation around its
  centroid plus ``recenter_m``; otherwise :class:`~swarm.errors.ScenarioError` names the
  region (or the robots) it misses.
* **geometry absent** (no ``camera:`` section, or one without those keys): the set-up is
  derived. The region to watch is the tank's floor plan if the scenario has a tank, else
  the bounding box of every robot's desired position along the leader's path and of the
  initial positions, plus :data:`REGION_MARGIN_M`. If one view of at most
  :data:`MAX_TILE_PX` pixels a side covers it, that is the camera; otherwise the region
  is cut into a grid of **tiles**, one camera process each (a pool watched by several
  overhead cameras).

Tiles (docs/SCALING.md, "Cameras")
----------------------------------
Each tile has a *core*, a cell of a grid that partitions the plane (the outer cells
extend to infinity), and a *view*: its core grown by :func:`tile_margin` on every
side, so neighbouring views overlap by twice that. A camera reports a robot only if the
robot's true position at the frame instant lies in its core (half-open intervals): two
camera processes see the same ground-truth message, so exactly one of them reports
each robot — a robot in an overlap gets one fix per frame, never two, and a robot
crossing from one tile to the next keeps getting fixes. The margin is the marker's half
side with its quiet border plus the reach of the robots' repulsion (``d_r`` plus two
radii), so the owning camera also sees, in its own image, every neighbour that can
exert a force on the robot (the onboard perception the fixes carry).

Pure: no I/O. The image model is ``simulator.camera.CameraModel``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm.config.camera import CameraSpec
from swarm.errors import ScenarioError

__all__ = [
    "DERIVED_PX_PER_M",
    "GEOMETRY_KEYS",
    "MAX_TILE_PX",
    "REGION_MARGIN_M",
    "CameraTile",
    "camera_setup",
    "check_coverage",
    "fix_seq",
    "marker_half_m",
    "required_points",
    "sample_path",
    "split_frame",
    "tile_grid",
    "tile_margin",
]

GEOMETRY_KEYS = ("view_m", "center", "follow")
"""Keys of a ``camera:`` section that fix its geometry (absent: a derived set-up)."""

MAX_TILE_PX = 1024
"""Largest side of a derived tile's image, px (~1 Mpx a frame, ~45 ms of OpenCV)."""

DERIVED_PX_PER_M = 90.0
"""Image scale of a derived set-up when the ``camera:`` section does not give
``px_per_m``: the 0.3 m marker at 27 px, which the detector finds in ~95 % of the frames
under the default noise and blur (at 60 px/m, 18 px: 50-70 %)."""

REGION_MARGIN_M = 1.0
"""Margin around the desired positions of a derived set-up without a tank, m: robots
lag behind their places, and swerve round obstacles."""

_PATH_STEP_M = 0.25   # m between two samples of the leader's path
_UNBOUNDED = 1e9      # m: an outer core's open side


@dataclass(frozen=True)
class CameraTile:
    """One camera process of the set-up.

    Attributes
    ----------
    index : int
        Its number (``swarm camera --tile K``), from 0.
    spec : CameraSpec
        Its camera: the scenario's sensor settings with this tile's view.
    core : tuple of 4 floats or None
        ``(x0, y0, x1, y1)``, m: the robots whose true position is in
        ``[x0, x1) × [y0, y1)`` are this camera's to report. None: every robot it sees
        (a single camera).
    """

    index: int
    spec: CameraSpec
    core: tuple[float, float, float, float] | None = None

    def owns(self, x: float, y: float) -> bool:
        """Whether this camera reports a robot whose true xy is ``(x, y)``."""
        if self.core is None:
            return True
        x0, y0, x1, y1 = self.core
        return x0 <= x < x1 and y0 <= y < y1

    def sees(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether ``(x, y)`` lies in this camera's (fixed) view grown by ``margin``, m.

        Always True for a following view (it moves with the swarm).
        """
        if self.spec.follow:
            return True
        (cx, cy), (w, h) = self.spec.center, self.spec.view_m
        return abs(x - cx) <= w / 2 + margin and abs(y - cy) <= h / 2 + margin

    @property
    def name(self) -> str:
        """Process name: ``camera`` for a single camera, else ``camera<K>``."""
        return "camera" if self.core is None else f"camera{self.index}"


def split_frame(tile: CameraTile, positions: Mapping[int, Sequence[float]]
                ) -> tuple[dict[int, Sequence[float]], set[int]]:
    """What one camera does with a frame's ground truth: ``(in_view, owned)``.

    ``in_view``: the robots whose marker can appear in its image (the others need not be
    rendered: an empty frame is not rendered at all); ``owned``: those of them it reports
    (:meth:`CameraTile.owns`), from the same true positions in every camera process, so
    each robot is reported by exactly one camera.
    """
    m = marker_half_m(tile.spec)
    in_view = {i: p for i, p in positions.items() if tile.sees(float(p[0]), float(p[1]), m)}
    owned = {i for i, p in in_view.items() if tile.owns(float(p[0]), float(p[1]))}
    return in_view, owned


def fix_seq(frame_wall_s: float) -> int:
    """Sequence number of a camera fix: the frame instant's wall time in µs.

    The same for every camera process, so that a robot handed over from one tile's
    camera to the next keeps having its fixes accepted (receivers drop a sample whose
    sequence number is not above the last one of its key, swarm/net/receive.py): per
    process counters would start at unrelated values, and the new camera's fixes would
    all look stale. Increasing across a camera's restart too (wall time), and a second
    fix of the same frame instant is dropped as a duplicate.
    """
    return int(round(frame_wall_s * 1e6))


def marker_half_m(spec: CameraSpec) -> float:
    """Half the side of a robot's marker with its quiet border (one cell each side), m."""
    return spec.marker_m * 8.0 / 6.0 / 2.0


def tile_margin(spec: CameraSpec, d_r: float, max_radius: float) -> float:
    """How far a tile's view reaches beyond its core, m (see the module docstring).

    ``marker_half_m + d_r + 2 · max_radius + 0.1`` m: the owned robot's marker is whole in
    the view, and so is every robot whose surface is within ``d_r`` of it (the APF's
    reach, eq. (7)); 0.1 m covers the fix error and a frame's motion.
    """
    return marker_half_m(spec) + d_r + 2.0 * max_radius + 0.1


def required_points(path: Sequence[Sequence[float]] | np.ndarray,
                    offsets: np.ndarray) -> np.ndarray:
    """Every robot's desired xy at every sample of the leader's path, shape (K·N, 2).

    Parameters
    ----------
    path : sequence of (x, y, ...)
        Samples of the leader's position, m.
    offsets : ndarray, shape (N, 2 or 3)
        Desired positions of the robots relative to the leader, m.
    """
    p = np.asarray(path, dtype=float)[:, None, :2]
    o = np.asarray(offsets, dtype=float)[None, :, :2]
    return (p + o).reshape(-1, 2)


def sample_path(trajectory: Any) -> list[tuple[float, float, float]]:
    """The leader's positions about every :data:`_PATH_STEP_M` m along its path.

    From a :class:`~swarm.control.leader.ReferenceTrajectory`, start to end.
    """
    n = max(2, math.ceil(trajectory.length / _PATH_STEP_M) + 1)
    t0, t1 = trajectory.start_s, trajectory.end_time
    return [trajectory.position_xyz(t0 + (t1 - t0) * k / (n - 1)) for k in range(n)]


def tile_grid(lo: Sequence[float], hi: Sequence[float], base: CameraSpec, margin: float,
              max_px: int = MAX_TILE_PX) -> tuple[CameraTile, ...]:
    """Tiles covering the rectangle ``lo``–``hi`` (xy, m), each view at most ``max_px``.

    One camera (no core) when the rectangle plus ``margin`` on each side fits in one
    view; else the fewest ``nx × ny`` equal cores whose views (core + 2 · margin) fit.

    Raises
    ------
    ScenarioError
        If even a view of ``max_px`` cannot hold twice the margin (scale too fine).
    """
    max_m = max_px / base.px_per_m
    span = [float(hi[k]) - float(lo[k]) for k in (0, 1)]
    if max(span) + 2 * margin <= max_m:
        view = [s + 2 * margin for s in span]
        center = [(float(lo[k]) + float(hi[k])) / 2 for k in (0, 1)]
        spec = dataclasses.replace(base, follow=False, center=(center[0], center[1]),
                                   view_m=(round(view[0], 3), round(view[1], 3)))
        return (CameraTile(0, spec, None),)
    core_max = max_m - 2 * margin
    if core_max <= 0.5:
        raise ScenarioError("camera.px_per_m", f"a tile of {max_px} px at {base.px_per_m:g} "
                            f"px/m ({max_m:.2f} m) cannot hold its {margin:.2f} m overlap; "
                            f"lower px_per_m")
    counts = [max(1, math.ceil(s / core_max)) for s in span]
    cuts = [np.linspace(float(lo[k]), float(hi[k]), counts[k] + 1) for k in (0, 1)]
    tiles: list[CameraTile] = []
    for j in range(counts[1]):
        for i in range(counts[0]):
            x0, x1 = float(cuts[0][i]), float(cuts[0][i + 1])
            y0, y1 = float(cuts[1][j]), float(cuts[1][j + 1])
            core = (-_UNBOUNDED if i == 0 else float(x0), -_UNBOUNDED if j == 0 else float(y0),
                    _UNBOUNDED if i == counts[0] - 1 else float(x1),
                    _UNBOUNDED if j == counts[1] - 1 else float(y1))
            spec = dataclasses.replace(
                base, follow=False, center=(round((x0 + x1) / 2, 4), round((y0 + y1) / 2, 4)),
                view_m=(round(x1 - x0 + 2 * margin, 3), round(y1 - y0 + 2 * margin, 3)))
            tiles.append(CameraTile(len(tiles), spec, core))
    return tuple(tiles)


def camera_setup(section: Mapping[str, Any] | None, base: CameraSpec, *,
                 tank: tuple[Sequence[float], Sequence[float]] | None,
                 path: Sequence[Sequence[float]], offsets: Mapping[int, np.ndarray],
                 initial: Mapping[int, Sequence[float]], d_r: float, max_radius: float,
                 where: str = "camera") -> tuple[CameraTile, ...]:
    """The camera set-up of a scenario (see the module docstring), checked.

    Parameters
    ----------
    section : Mapping or None
        The scenario's ``camera:`` section as written (decides: given or derived).
    base : CameraSpec
        The section parsed (defaults filled in).
    tank : (lo, hi) or None
    path : sequence of (x, y, z)
        Samples of the leader's path (:func:`sample_path`).
    offsets : Mapping[int, ndarray]
        Desired position of each robot relative to the leader, m.
    initial : Mapping[int, (x, y, z)]
        Each robot's initial position, m.
    d_r : float
        APF protection distance, m.
    max_radius : float
        Largest robot radius, m.
    where : str
        Location for error messages.
    """
    if section and any(k in section for k in GEOMETRY_KEYS):
        tile = CameraTile(0, base, None)
        check_coverage(tile, path, offsets, where=where)
        return (tile,)
    if not (section and "px_per_m" in section):
        base = dataclasses.replace(base, px_per_m=DERIVED_PX_PER_M)
    if tank is not None:
        lo, hi = tank[0][:2], tank[1][:2]
    else:
        pts = required_points(path, np.array(list(offsets.values())))
        pts = np.vstack([pts, np.array([p[:2] for p in initial.values()])])
        lo = pts.min(axis=0) - REGION_MARGIN_M
        hi = pts.max(axis=0) + REGION_MARGIN_M
    return tile_grid(lo, hi, base, tile_margin(base, d_r, max_radius))


def check_coverage(tile: CameraTile, path: Sequence[Sequence[float]],
                   offsets: Mapping[int, np.ndarray], where: str = "camera") -> None:
    """Reject a single camera that cannot see every robot's place all mission long.

    A fixed view must contain each desired position along the leader's path with the
    marker whole (:func:`marker_half_m` inside the edge); a following view, centred on
    the swarm (within ``recenter_m``), must hold the formation around its centroid.

    Raises
    ------
    ScenarioError
        Naming the uncovered region (x and y ranges, the robots, the leader's path
        stretch) or, for a following view, the robots that fall outside it.
    """
    spec = tile.spec
    ids = list(offsets)
    off = np.array([offsets[i] for i in ids], dtype=float).reshape(-1, 3)[:, :2]
    half = np.array(spec.view_m) / 2 - marker_half_m(spec)
    if spec.follow:
        rel = off - off.mean(axis=0)
        reach = np.abs(rel) + spec.recenter_m
        bad = [ids[k] for k in np.nonzero((reach > half).any(axis=1))[0]]
        if bad:
            need = 2 * (reach.max(axis=0) + marker_half_m(spec))
            raise ScenarioError(f"{where}.view_m", f"the following view "
                                f"{spec.view_m[0]:g} x {spec.view_m[1]:g} m cannot hold "
                                f"robots {bad} around the formation's centroid (it moves "
                                f"up to recenter_m = {spec.recenter_m:g} m); expected at "
                                f"least {need[0]:.2f} x {need[1]:.2f} m, or leave view_m, "
                                f"center and follow out for a derived set-up")
        return
    path_xy = np.asarray(path, dtype=float)[:, :2]
    pts = required_points(path_xy, off).reshape(len(path_xy), len(ids), 2)
    c = np.array(spec.center)
    outside = (np.abs(pts - c) > half).any(axis=2)       # (K, N)
    if not outside.any():
        return
    miss = pts[outside]
    robots = sorted({ids[k] for k in np.nonzero(outside.any(axis=0))[0]})
    ks = np.nonzero(outside.any(axis=1))[0]
    lo, hi = miss.min(axis=0), miss.max(axis=0)
    raise ScenarioError(f"{where}.view_m", f"the camera view ({spec.view_m[0]:g} x "
                        f"{spec.view_m[1]:g} m at {list(spec.center)}) does not cover "
                        f"x ∈ [{lo[0]:.2f}, {hi[0]:.2f}] m, y ∈ [{lo[1]:.2f}, {hi[1]:.2f}] m: "
                        f"the places of robots {robots} with the leader at "
                        f"{_xy(path_xy[ks[0]])}..{_xy(path_xy[ks[-1]])}; widen view_m, move "
                        f"center, or leave view_m, center and follow out for a derived "
                        f"set-up")


def _xy(p: np.ndarray) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f})"
