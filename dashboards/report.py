"""``swarm report FILE [FILE2] --out DIR``: the paper's figures from a recording.

Reads an MCAP recording of :mod:`swarm.ops.recording` (from ``swarm record`` / ``swarm
launch --record`` or ``swarm simulate --record``), decodes every wire sample with
:mod:`swarm.net.messages` and writes, with matplotlib's Agg renderer (no display needed):

======================== ==================================================================
file                     content (paper section IV)
======================== ==================================================================
fig10_trajectories.png   Fig. 10: each robot's trajectory from the ground truth, the
                         stretches in avoidance mode in yellow (mode from the robots'
                         state messages and telemetry), the virtual leader's path (its
                         broadcast states, extrapolated), formation snapshots, the
                         scenario's obstacles; a 3-D view beside the top view when the
                         formation is not planar
fig11_formation_error.png Fig. 11: each robot's formation error ``‖Δe_l‖`` vs time, from
                         its telemetry ``err`` (recomputed from the truth and the broadcast
                         angles when a robot sent no telemetry)
fig12_trigger_intervals.png Fig. 12: each robot's trigger intervals, the time between two
                         consecutive state messages; 0 for the ticks in avoidance mode, as
                         in the paper; with the driving-frequency reduction
                         ``1 − updates / ticks`` from the last telemetry (docs/MATH.md §9)
fig13_link_angles.png    Fig. 13: angles α, β of each robot's incoming virtual link vs
                         time (actual and adapted desired), and the adapted angles'
                         deflection from the nominal link
comparison.png           with two recordings: cumulative messages per key class vs time,
                         and the formation errors, side by side (e.g. event-triggered vs
                         continuous)
camera.mp4               with ``--video``: the overhead camera's view re-rendered from the
                         truth with :class:`simulator.camera.CameraModel`
======================== ==================================================================

Times are simulation times (the ``t`` field of the messages), so two recordings line up
whatever their wall-clock start. The four figures are drawn from the first recording.

The scenario (obstacles, tank, nominal links, camera) is found, in this order, from
``--scenario``, the header's name (:func:`swarm.config.scenario.load_scenario`), the header's
embedded YAML, or the one shipped scenario whose leader and robot ids match the
recording; without one the figures are drawn without obstacles.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm.config.scenario import Scenario, available_scenarios, load_scenario, parse_scenario
from swarm.control.linkage import desired_edge, wrap
from swarm.control.potential import Box, Sphere
from swarm.errors import MessageError, ScenarioError, SwarmError
from swarm.net import keys
from swarm.net.messages import CameraFix, Command, RobotState, Telemetry, Truth, decode
from swarm.ops.recording import RecordingReader

__all__ = [
    "FIGURES",
    "RecordingData",
    "figure_comparison",
    "figure_formation_error",
    "figure_link_angles",
    "figure_trajectories",
    "figure_trigger_intervals",
    "load",
    "run",
    "write_report",
    "write_video",
]

FIGURES = (
    "fig10_trajectories.png",
    "fig11_formation_error.png",
    "fig12_trigger_intervals.png",
    "fig13_link_angles.png",
)
"""File names of the four single-recording figures, in paper order."""

AVOID_COLOR = "#f2c200"   # the paper's yellow for avoidance mode
LEADER_COLOR = "black"
DPI = 100
_CLASS_COLOR = {"state": "tab:red", "cmd": "tab:purple", "telemetry": "tab:green",
                "camera": "tab:cyan", "truth": "tab:gray"}


def _robot_color(k: int) -> str:
    return f"C{k % 10}"


# ---------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------

@dataclass
class RecordingData:
    """What the figures need from one recording, as arrays (times in simulation s).

    Attributes
    ----------
    path : Path
    header : dict
    scenario : Scenario or None
    scenario_note : str
        How the scenario was found (or why not).
    truth_ids : list of int
        Robots of the ground truth, in its column order.
    truth_t : ndarray, shape (K,)
    truth_p : ndarray, shape (K, N, 3)
        Positions, m.
    states : dict
        Per robot id (leader included): ``t`` (n,), ``p``, ``u`` (n, 3), ``A``, ``B``,
        ``mode`` (n,).
    telemetry : dict
        Per robot id: ``t``, ``mode``, ``err``, ``ticks``, ``events``,
        ``avoidance_ticks``, ``updates`` (n,), ``link``, ``link_d`` (n, 3).
    arrivals : dict
        Per key class, sorted simulation times of its samples.
    invalid : int
        Samples whose payload failed validation (skipped).
    truncated_at : int or None
        For a file cut short (no footer), the offset after its last complete chunk.
    """

    path: Path
    header: dict[str, Any]
    scenario: Scenario | None = None
    scenario_note: str = ""
    truth_ids: list[int] = field(default_factory=list)
    truth_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    truth_p: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    states: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)
    telemetry: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)
    arrivals: dict[str, np.ndarray] = field(default_factory=dict)
    invalid: int = 0
    truncated_at: int | None = None

    @property
    def label(self) -> str:
        """Short name for legends: the file's stem."""
        return self.path.stem

    @property
    def leader_id(self) -> int | None:
        """The virtual leader: the scenario's, else the one state publisher without truth."""
        if self.scenario is not None:
            return self.scenario.leader.id
        others = sorted(set(self.states) - set(self.truth_ids))
        return others[0] if len(others) == 1 else None

    @property
    def robot_ids(self) -> list[int]:
        """The real robots: the truth's, else every robot with telemetry."""
        if self.truth_ids:
            return list(self.truth_ids)
        return sorted(self.telemetry)

    def parent(self, rid: int) -> int | None:
        """Parent of a robot in the formation tree (None without a scenario)."""
        return self.scenario.graph.parent(rid) if self.scenario is not None else None

    def mode_at(self, rid: int, times: np.ndarray) -> np.ndarray:
        """Mode (0 cruise, 1 avoidance) of ``rid`` at ``times``: that of its latest state
        message or telemetry at or before each time (0 before the first)."""
        ts, ms = [], []
        for src in (self.states.get(rid), self.telemetry.get(rid)):
            if src is not None and len(src["t"]):
                ts.append(src["t"])
                ms.append(src["mode"])
        if not ts:
            return np.zeros(len(times), dtype=int)
        t = np.concatenate(ts)
        m = np.concatenate(ms)
        order = np.argsort(t, kind="stable")
        t, m = t[order], m[order]
        idx = np.searchsorted(t, times, side="right") - 1
        out = np.where(idx >= 0, m[np.clip(idx, 0, None)], 0)
        return out.astype(int)

    def leader_path(self, times: np.ndarray) -> np.ndarray | None:
        """The leader's position at ``times`` from its broadcasts, ``p + u (t − t_s)``,
        shape (len(times), 3); None without leader states."""
        lid = self.leader_id
        st = self.states.get(lid) if lid is not None else None
        if st is None or not len(st["t"]):
            return None
        idx = np.clip(np.searchsorted(st["t"], times, side="right") - 1, 0, None)
        dt = (times - st["t"][idx])[:, None]
        return st["p"][idx] + st["u"][idx] * dt

    @property
    def t_end(self) -> float:
        """Last simulation time seen in the recording."""
        ends = [a[-1] for a in self.arrivals.values() if len(a)]
        return float(max(ends)) if ends else 0.0


def _resolve_scenario(header: dict[str, Any], data: RecordingData,
                      override: str | None) -> tuple[Scenario | None, str]:
    tried = []
    if override:
        return load_scenario(override), f"--scenario {override}"
    name = header.get("scenario") or ""
    if name:
        try:
            return load_scenario(name), f"scenario {name!r} (header)"
        except ScenarioError as exc:
            tried.append(str(exc))
    source = header.get("scenario_source")
    if source:
        try:
            import yaml

            return (parse_scenario(yaml.safe_load(source), source=f"{data.path.name} header"),
                    "scenario embedded in the header")
        except (ScenarioError, ValueError) as exc:
            tried.append(str(exc))
    # No usable name: the shipped scenario whose leader and robots match, if only one.
    robots = set(data.truth_ids) or set(data.telemetry)
    publishers = set(data.states)
    matches = []
    for candidate in available_scenarios():
        try:
            sc = load_scenario(candidate)
        except ScenarioError:
            continue
        if set(sc.robot_ids) == robots and sc.leader.id in publishers:
            matches.append(sc)
    if robots and len(matches) == 1:
        return matches[0], (f"scenario {matches[0].name!r} inferred from the robot ids "
                            "(the header names none; record with --scenario)")
    why = "; ".join(tried) or "the header names none"
    if len(matches) > 1:
        why += f"; ids match several shipped scenarios {[m.name for m in matches]}"
    return None, f"no scenario ({why}): drawn without obstacles"


def _stack(rows: list[Any], width: int | None = None) -> np.ndarray:
    if not rows:
        return np.zeros((0,) if width is None else (0, width))
    return np.asarray(rows, dtype=float)


def load(path: str | Path, scenario: str | None = None) -> RecordingData:
    """Read and decode a recording for the figures.

    Parameters
    ----------
    path : str or Path
    scenario : str, optional
        Scenario name or path overriding the header's.

    Raises
    ------
    SwarmError
        Unreadable or corrupt recording (an incomplete last record is only skipped).
    """
    path = Path(path)
    with RecordingReader(path, allow_truncated=True) as rec:
        data = RecordingData(path, dict(rec.header))
        rows = _Rows()
        for _t_rel, _key, payload in rec:
            try:
                msg = decode(payload)
            except MessageError:
                data.invalid += 1
                continue
            rows.add(msg, data)
        data.truncated_at = rec.truncated_at
    rows.into(data)
    data.scenario, data.scenario_note = _resolve_scenario(data.header, data, scenario)
    return data


class _Rows:
    """What :func:`load` collects from the decoded messages, before it becomes arrays."""

    def __init__(self) -> None:
        self.states: dict[int, list[tuple[Any, ...]]] = {}
        self.tel: dict[int, list[tuple[Any, ...]]] = {}
        self.truth_t: list[float] = []
        self.truth_p: list[Any] = []
        self.arrivals: dict[str, list[float]] = {}

    def add(self, msg: Any, data: RecordingData) -> None:
        """One decoded message: kept by kind; its time counted under its key class."""
        if isinstance(msg, RobotState):
            self.states.setdefault(msg.id, []).append(
                (msg.t, *msg.p, *msg.u, msg.A, msg.B, msg.mode))
            klass = "state"
        elif isinstance(msg, Telemetry):
            self.tel.setdefault(msg.id, []).append(
                (msg.t, msg.mode, msg.err, msg.ticks, msg.events, msg.avoidance_ticks,
                 msg.updates, *msg.link, *msg.link_d))
            klass = "telemetry"
        elif isinstance(msg, Truth):
            if not data.truth_ids:
                data.truth_ids = list(msg.ids)
            if list(msg.ids) == data.truth_ids:
                self.truth_t.append(msg.t)
                self.truth_p.append(msg.p)
            klass = "truth"
        elif isinstance(msg, Command):
            klass = "cmd"
        elif isinstance(msg, CameraFix):
            klass = "camera"
        else:
            return
        self.arrivals.setdefault(klass, []).append(msg.t)

    def into(self, data: RecordingData) -> None:
        """The rows as ``data``'s arrays, each sorted by time."""
        if self.truth_t:
            order = np.argsort(self.truth_t, kind="stable")
            data.truth_t = np.asarray(self.truth_t)[order]
            data.truth_p = np.asarray(self.truth_p, dtype=float)[order]
        for rid, rows in self.states.items():
            a = _stack(sorted(rows, key=lambda r: r[0]))
            data.states[rid] = {"t": a[:, 0], "p": a[:, 1:4], "u": a[:, 4:7], "A": a[:, 7],
                                "B": a[:, 8], "mode": a[:, 9].astype(int)}
        for rid, rows in self.tel.items():
            a = _stack(sorted(rows, key=lambda r: r[0]))
            data.telemetry[rid] = {"t": a[:, 0], "mode": a[:, 1].astype(int),
                                   "err": a[:, 2], "ticks": a[:, 3], "events": a[:, 4],
                                   "avoidance_ticks": a[:, 5], "updates": a[:, 6],
                                   "link": a[:, 7:10], "link_d": a[:, 10:13]}
        data.arrivals = {k: np.sort(np.asarray(v)) for k, v in self.arrivals.items()}


# ---------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------

def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def _title(data: RecordingData) -> str:
    name = data.scenario.name if data.scenario is not None else (data.header.get("scenario")
                                                                  or "unknown scenario")
    return f"{name} — {data.header['source']} recording {data.path.name}"


def _segments(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges where ``mask`` is true."""
    if not len(mask):
        return []
    m = np.concatenate([[False], mask.astype(bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _draw_obstacles_xy(ax: Any, scenario: Scenario | None) -> None:
    from matplotlib.patches import Circle, Rectangle

    if scenario is None:
        return
    if scenario.tank is not None:
        lo, hi = scenario.tank
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False,
                               edgecolor="tab:blue", linewidth=1.5, label="tank"))
    first = True
    for ob in scenario.obstacles:
        if isinstance(ob, Sphere):
            ax.add_patch(Circle(ob.center[:2], ob.radius, color="0.35", zorder=3,
                                label="obstacle" if first else None))
            ax.add_patch(Circle(ob.center[:2], ob.radius + scenario.apf.d_r, fill=False,
                                linestyle=":", edgecolor="0.5", zorder=3,
                                label="protection distance $d_r$" if first else None))
            first = False
        elif isinstance(ob, Box):
            ax.add_patch(Rectangle(ob.lo[:2], ob.hi[0] - ob.lo[0], ob.hi[1] - ob.lo[1],
                                   color="0.35", zorder=3, label="obstacle" if first else None))
            first = False


def _snapshots(data: RecordingData, k_count: int = 6) -> list[int]:
    n = len(data.truth_t)
    if n == 0:
        return []
    return sorted({int(round(x)) for x in np.linspace(0, n - 1, k_count)})


def figure_trajectories(data: RecordingData) -> Any:
    """Fig. 10: trajectories, avoidance stretches, leader path, snapshots, obstacles."""
    if not len(data.truth_t):
        raise SwarmError(f"{data.path}: no ground truth (sim/truth) in the recording: "
                         "cannot draw the trajectories")
    t, p = data.truth_t, data.truth_p
    lead = data.leader_path(t)
    z_all = p[..., 2] if lead is None else np.concatenate([p[..., 2], lead[:, 2:3]], axis=1)
    three_d = float(np.ptp(z_all)) > 0.05
    fig = _figure(13.0 if three_d else 8.0, 6.0)
    if three_d:
        import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)

        ax3 = fig.add_subplot(1, 2, 1, projection="3d")
        ax = fig.add_subplot(1, 2, 2)
    else:
        ax3 = None
        ax = fig.add_subplot(1, 1, 1)
    _draw_obstacles_xy(ax, data.scenario)
    _draw_snapshots(ax, ax3, data, p, lead)
    if lead is not None:
        ax.plot(lead[:, 0], lead[:, 1], "--", color=LEADER_COLOR, linewidth=1.2,
                label=f"virtual leader {data.leader_id}")
        if ax3 is not None:
            ax3.plot(lead[:, 0], lead[:, 1], lead[:, 2], "--", color=LEADER_COLOR,
                     linewidth=1.2)
    _draw_paths(ax, ax3, data, t, p)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("top view (o start, □ end, grey: formation snapshots)", fontsize=10)
    if ax3 is not None:
        _finish_3d(ax3, data.scenario)
    fig.suptitle(f"Fig. 10 — trajectories; {_title(data)}", fontsize=11)
    return fig


def _draw_snapshots(ax: Any, ax3: Any, data: RecordingData, p: np.ndarray,
                    lead: np.ndarray | None) -> None:
    """Formation snapshots: every link parent -> child at a few instants (grey)."""
    ids = data.truth_ids
    pos = {rid: p[:, j] for j, rid in enumerate(ids)}
    if lead is not None and data.leader_id is not None:
        pos[data.leader_id] = lead
    for k in _snapshots(data):
        for rid in ids:
            par = data.parent(rid)
            if par is None or par not in pos:
                continue
            a, b = pos[par][k], pos[rid][k]
            ax.plot([a[0], b[0]], [a[1], b[1]], color="0.6", linewidth=0.8, zorder=1)
            if ax3 is not None:
                ax3.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="0.6", linewidth=0.8)


def _draw_paths(ax: Any, ax3: Any, data: RecordingData, t: np.ndarray,
                p: np.ndarray) -> None:
    """Each robot's path (o start, □ end), its stretches in avoidance mode in yellow."""
    avoid_labelled = False
    for j, rid in enumerate(data.truth_ids):
        xy = p[:, j]
        color = _robot_color(j)
        ax.plot(xy[:, 0], xy[:, 1], color=color, linewidth=1.4, label=f"robot {rid}")
        ax.plot(*xy[0, :2], "o", color=color, markersize=5)
        ax.plot(*xy[-1, :2], "s", color=color, markersize=5)
        if ax3 is not None:
            ax3.plot(xy[:, 0], xy[:, 1], xy[:, 2], color=color, linewidth=1.4)
        for a, b in _segments(data.mode_at(rid, t) == 1):
            seg = xy[max(a - 1, 0):b]
            ax.plot(seg[:, 0], seg[:, 1], color=AVOID_COLOR, linewidth=4.0, zorder=2,
                    solid_capstyle="round",
                    label=None if avoid_labelled else "avoidance mode")
            if ax3 is not None:
                ax3.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=AVOID_COLOR, linewidth=4.0)
            avoid_labelled = True


def _finish_3d(ax3: Any, scenario: Scenario | None) -> None:
    """The 3-D view's sphere obstacles (markers: the axes are not to scale), labels."""
    spheres = [ob for ob in (scenario.obstacles if scenario else ())
               if isinstance(ob, Sphere)]
    if spheres:  # markers: the axes are not to scale (z is stretched)
        c = np.array([ob.center for ob in spheres])
        ax3.scatter(c[:, 0], c[:, 1], c[:, 2], s=80, color="0.35", depthshade=False)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.set_title("3-D view (axes not to scale)", fontsize=10)


def _recomputed_error(data: RecordingData, rid: int) -> tuple[np.ndarray, np.ndarray] | None:
    """‖(p_i − p_parent) − e^d(A_i, B_i, d_i)‖ from the truth, with the robot's last
    broadcast cumulative angles (for a robot without telemetry)."""
    sc = data.scenario
    st = data.states.get(rid)
    if sc is None or st is None or not len(st["t"]) or not len(data.truth_t):
        return None
    t = data.truth_t
    par = sc.graph.parent(rid)
    ids = data.truth_ids
    p_i = data.truth_p[:, ids.index(rid)]
    if par in ids:
        p_par = data.truth_p[:, ids.index(par)]
    else:
        lead = data.leader_path(t)
        if lead is None:
            return None
        p_par = lead
    idx = np.clip(np.searchsorted(st["t"], t, side="right") - 1, 0, None)
    d = sc.link_of(rid).d
    ed = np.array([desired_edge(a, b, d) for a, b in zip(st["A"][idx], st["B"][idx])])
    keep = t >= st["t"][0]
    return t[keep], np.linalg.norm((p_i - p_par) - ed, axis=1)[keep]


def figure_formation_error(data: RecordingData) -> Any:
    """Fig. 11: formation error of each robot vs time."""
    fig = _figure(8.0, 4.5)
    ax = fig.add_subplot(1, 1, 1)
    notes = []
    for j, rid in enumerate(data.robot_ids):
        tel = data.telemetry.get(rid)
        if tel is not None and len(tel["t"]):
            t, e = tel["t"], tel["err"]
            src = "telemetry"
        else:
            rec = _recomputed_error(data, rid)
            if rec is None:
                notes.append(f"robot {rid}: no data")
                continue
            t, e = rec
            src = "recomputed"
        ax.plot(t, e, color=_robot_color(j), linewidth=1.3,
                label=f"robot {rid} (final {e[-1]:.3f} m, {src})")
        for a, b in _segments(data.mode_at(rid, t) == 1):
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color=AVOID_COLOR, alpha=0.25,
                       linewidth=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"formation error $\|\Delta e_l\|$ (m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    extra = ("; " + ", ".join(notes)) if notes else ""
    ax.set_title(f"yellow: a robot in avoidance mode{extra}", fontsize=9)
    fig.suptitle(f"Fig. 11 — formation error; {_title(data)}", fontsize=10)
    return fig


def _reduction(data: RecordingData, rid: int) -> str:
    tel = data.telemetry.get(rid)
    if tel is None or not len(tel["t"]) or tel["ticks"][-1] <= 0:
        return ""
    ticks, updates = tel["ticks"][-1], tel["updates"][-1]
    return (f"; driving frequency reduced by {100 * (1 - updates / ticks):.1f} % "
            f"({updates:.0f} updates / {ticks:.0f} ticks)")


def figure_trigger_intervals(data: RecordingData) -> Any:
    """Fig. 12: per robot, time between consecutive state messages (0 in avoidance)."""
    ids = [rid for rid in data.robot_ids if rid in data.states] or data.robot_ids
    fig = _figure(8.0, 1.9 * max(1, len(ids)) + 0.8)
    axes = fig.subplots(max(1, len(ids)), 1, sharex=True, squeeze=False)[:, 0]
    t_end = data.t_end
    for ax, rid in zip(axes, ids):
        st = data.states.get(rid)
        color = _robot_color(data.robot_ids.index(rid))
        if st is None or len(st["t"]) < 2:
            ax.text(0.5, 0.5, "fewer than two state messages", transform=ax.transAxes,
                    ha="center")
        else:
            t = st["t"][1:]
            interval = np.diff(st["t"])
            interval[st["mode"][1:] == 1] = 0.0     # avoidance ticks at 0 (paper)
            cruise = st["mode"][1:] == 0
            ax.vlines(t[cruise], 0.0, interval[cruise], color=color, linewidth=1.0)
            ax.plot(t[cruise], interval[cruise], "o", color=color, markersize=3.5)
            ax.plot(t[~cruise], interval[~cruise], "|", color=AVOID_COLOR, markersize=8,
                    label="avoidance (0)")
            n_av = int((~cruise).sum())
            ax.set_title(f"robot {rid}: {len(st['t'])} state messages, {n_av} in avoidance"
                         f"{_reduction(data, rid)}", fontsize=9, loc="left")
        ax.set_ylabel("interval (s)")
        ax.set_ylim(bottom=-0.05 * max(ax.get_ylim()[1], 0.1))
        ax.set_xlim(0.0, max(t_end, 1e-3))
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Fig. 12 — trigger intervals; {_title(data)}", fontsize=10)
    return fig


def _unwrap_near(values: np.ndarray, reference: float) -> np.ndarray:
    """Angles written as ``reference + wrap(value − reference)`` (no ±π jumps)."""
    return reference + np.array([wrap(v - reference) for v in values])


def figure_link_angles(data: RecordingData) -> Any:
    """Fig. 13: α, β of each incoming virtual link vs time, and the deflection."""
    fig = _figure(8.0, 7.5)
    axes = fig.subplots(3, 1, sharex=True)
    for j, rid in enumerate(data.robot_ids):
        tel = data.telemetry.get(rid)
        if tel is None or not len(tel["t"]):
            continue
        color = _robot_color(j)
        t = tel["t"]
        if data.scenario is not None:
            nominal = data.scenario.link_of(rid)
            a0, b0 = nominal.alpha, nominal.beta
        else:
            a0, b0 = float(tel["link_d"][0, 0]), float(tel["link_d"][0, 1])
        alpha = _unwrap_near(tel["link"][:, 0], a0)
        alpha_d = _unwrap_near(tel["link_d"][:, 0], a0)
        beta, beta_d = tel["link"][:, 1], tel["link_d"][:, 1]
        axes[0].plot(t, alpha, color=color, linewidth=0.9, alpha=0.6)
        axes[0].plot(t, alpha_d, color=color, linewidth=1.8, label=f"robot {rid}")
        axes[0].axhline(a0, color=color, linestyle=":", linewidth=1.0)
        axes[1].plot(t, beta, color=color, linewidth=0.9, alpha=0.6)
        axes[1].plot(t, beta_d, color=color, linewidth=1.8, label=f"robot {rid}")
        axes[1].axhline(b0, color=color, linestyle=":", linewidth=1.0)
        d_alpha = alpha_d - a0
        d_beta = beta_d - b0
        axes[2].plot(t, d_alpha, color=color, linewidth=1.5,
                     label=rf"robot {rid} $\alpha_d-\alpha_0$ (max {np.abs(d_alpha).max():.2f})")
        axes[2].plot(t, d_beta, color=color, linewidth=1.5, linestyle="--",
                     label=rf"robot {rid} $\beta_d-\beta_0$ (max {np.abs(d_beta).max():.2f})")
        for a, b in _segments(tel["mode"] == 1):
            for ax in axes:
                ax.axvspan(t[a], t[min(b, len(t) - 1)], color=AVOID_COLOR, alpha=0.2,
                           linewidth=0)
    axes[0].set_ylabel(r"$\alpha_l$ (rad)")
    axes[1].set_ylabel(r"$\beta_l$ (rad)")
    axes[2].set_ylabel("deflection (rad)")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title("thick: adapted desired angle, thin: actual link, dotted: nominal; "
                      "yellow: avoidance mode", fontsize=9)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[2].legend(loc="best", fontsize=7, ncol=2)
    fig.suptitle(f"Fig. 13 — virtual-link angles; {_title(data)}", fontsize=10)
    return fig


def figure_comparison(a: RecordingData, b: RecordingData) -> Any:
    """Two recordings: cumulative messages per class vs time, and formation errors."""
    fig = _figure(13.0, 5.0)
    ax_m, ax_e = fig.subplots(1, 2)
    for data, style in ((a, "-"), (b, "--")):
        for klass in keys.DATA_CLASSES:
            times = data.arrivals.get(klass)
            if times is None or not len(times):
                continue
            ax_m.step(times, np.arange(1, len(times) + 1), where="post", linestyle=style,
                      color=_CLASS_COLOR[klass], linewidth=1.4,
                      label=f"{data.label}: {klass} ({len(times)})")
        for j, rid in enumerate(data.robot_ids):
            tel = data.telemetry.get(rid)
            if tel is None or not len(tel["t"]):
                continue
            ax_e.plot(tel["t"], tel["err"], linestyle=style, color=_robot_color(j),
                      linewidth=1.2, label=f"{data.label}: robot {rid}")
    ax_m.set_yscale("log")
    ax_m.set_xlabel("time (s)")
    ax_m.set_ylabel("cumulative messages on the wire")
    ax_m.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=7, loc="lower right")
    ax_m.set_title(f"messages per class (solid: {a.label}, dashed: {b.label})", fontsize=10)
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel(r"formation error $\|\Delta e_l\|$ (m)")
    ax_e.set_ylim(bottom=0.0)
    ax_e.grid(True, alpha=0.3)
    ax_e.legend(fontsize=7, loc="upper right")
    ax_e.set_title("formation error", fontsize=10)
    comm = {d.label: sum(len(d.arrivals.get(k, ())) for k in ("state", "cmd"))
            for d in (a, b)}
    fig.suptitle(f"{a.label} vs {b.label} (e.g. event-triggered vs continuous) — "
                 "robot-to-robot messages (state + cmd): "
                 + ", ".join(f"{k} {v}" for k, v in comm.items()), fontsize=11)
    return fig


# ---------------------------------------------------------------------------
# video
# ---------------------------------------------------------------------------

def write_video(data: RecordingData, path: str | Path, *, seed: int = 0,
                max_frames: int | None = None) -> Path:
    """The overhead camera's view, re-rendered from the truth, as a video.

    One frame per camera period of simulation time (the scenario's ``camera.rate_hz``),
    played at that rate (real time): the truth at or before the frame time is rendered
    and degraded by :class:`simulator.camera.CameraModel` (a following view re-centres
    on the swarm as the camera process does), with the obstacles, the robot ids and the
    time drawn over it.

    Parameters
    ----------
    data : RecordingData
        Needs ground truth and a scenario.
    path : str or Path
        ``.mp4`` (codec mp4v) or ``.avi`` (MJPG); an ``.mp4`` that OpenCV cannot write
        falls back to ``.avi``.
    seed : int
        Seeds the image noise.
    max_frames : int, optional
        Stop after this many frames.

    Returns
    -------
    Path
        The file written.
    """
    from simulator.camera import CameraModel

    sc = data.scenario
    if sc is None:
        raise SwarmError(f"{data.path}: --video needs the scenario (its camera); "
                         "pass --scenario NAME")
    if not len(data.truth_t):
        raise SwarmError(f"{data.path}: --video needs ground truth (sim/truth)")
    spec = sc.camera
    ids = data.truth_ids
    model = CameraModel(spec, max(ids), seed)
    fps = spec.rate_hz
    frame_times = np.arange(data.truth_t[0], data.truth_t[-1], 1.0 / fps)
    if max_frames is not None:
        frame_times = frame_times[:max_frames]
    path, writer = _video_writer(Path(path), fps, (model.width, model.height))
    circles = [(ob.center[:2], ob.radius) for ob in sc.obstacles if isinstance(ob, Sphere)]
    center, centred = np.array(spec.center, dtype=float), not spec.follow
    try:
        for tf in frame_times:
            k = max(0, int(np.searchsorted(data.truth_t, tf, side="right")) - 1)
            p = data.truth_p[k]
            if spec.follow:
                centroid = p[:, :2].mean(axis=0)
                if not centred or np.linalg.norm(centroid - center) > spec.recenter_m:
                    center, centred = centroid, True
            grey = model.degrade(model.render({rid: p[j, :2] for j, rid in enumerate(ids)},
                                              center), model.rng)
            writer.write(_overlay(grey, model.H_true, center, circles, ids, p,
                                  float(data.truth_t[k])))
    finally:
        writer.release()
    return path


def _video_writer(path: Path, fps: float, size: tuple[int, int]) -> tuple[Path, Any]:
    """An open OpenCV writer: ``.avi`` as MJPG, else mp4v, falling back to ``.avi``."""
    import cv2

    fourcc = "MJPG" if path.suffix.lower() == ".avi" else "mp4v"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, size)
    if not writer.isOpened() and fourcc == "mp4v":
        path = path.with_suffix(".avi")
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        raise SwarmError(f"{path}: OpenCV cannot write this video format")
    return path, writer


def _overlay(grey: np.ndarray, H: np.ndarray, center: np.ndarray,
             circles: list[tuple[Any, float]], ids: list[int], p: np.ndarray,
             t: float) -> np.ndarray:
    """The camera's grey frame in colour with the obstacles, the robot ids and the time
    drawn over it (pool coordinates to pixels through ``H`` about ``center``)."""
    import cv2

    def to_px(xy: np.ndarray) -> np.ndarray:
        q = np.c_[xy - center, np.ones(len(xy))] @ H.T
        return q[:, :2] / q[:, 2:3]

    ring = np.linspace(0.0, 2.0 * np.pi, 40)
    frame = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    for c, r in circles:
        pts = to_px(np.c_[c[0] + r * np.cos(ring), c[1] + r * np.sin(ring)])
        cv2.polylines(frame, [np.round(pts).astype(np.int32)], True, (40, 40, 200), 2)
    px = to_px(p[:, :2])
    for j, rid in enumerate(ids):
        u, v = (int(round(x)) for x in px[j])
        cv2.putText(frame, str(rid), (u + 22, v - 22), cv2.FONT_HERSHEY_SIMPLEX, 0.7,
                    (0, 160, 255), 2, cv2.LINE_AA)
    cv2.putText(frame, f"t = {t:6.2f} s", (10, 26),
                cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2, cv2.LINE_AA)
    return frame


# ---------------------------------------------------------------------------
# the command
# ---------------------------------------------------------------------------

def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def write_report(files: Sequence[str | Path], out: str | Path, *,
                 scenario: str | None = None, video: bool = False,
                 log: Any = None) -> list[Path]:
    """Write the figures of ``files[0]`` (and the comparison with ``files[1]``) to ``out``.

    Returns
    -------
    list of Path
        Every file written.

    Raises
    ------
    SwarmError
        Unreadable recording, no ground truth, more than two files.
    """
    if not 1 <= len(files) <= 2:
        raise SwarmError(f"report: expected one or two recordings, got {len(files)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = log or (lambda msg: print(msg, file=sys.stderr))
    datas = [load(f, scenario) for f in files]
    for d in datas:
        say(f"report: {d.path.name}: {d.scenario_note}")
        if d.invalid:
            say(f"report: {d.path.name}: {d.invalid} invalid payloads skipped")
        if d.truncated_at is not None:
            say(f"report: {d.path.name}: no MCAP footer (a recorder that was killed?): "
                f"read up to offset {d.truncated_at}, the last complete chunk")
    first = datas[0]
    written = [
        _save(figure_trajectories(first), out / FIGURES[0]),
        _save(figure_formation_error(first), out / FIGURES[1]),
        _save(figure_trigger_intervals(first), out / FIGURES[2]),
        _save(figure_link_angles(first), out / FIGURES[3]),
    ]
    if len(datas) == 2:
        written.append(_save(figure_comparison(datas[0], datas[1]), out / "comparison.png"))
    if video:
        written.append(write_video(first, out / "camera.mp4"))
    return written


def run(args: argparse.Namespace) -> int:
    """Handler of ``swarm report FILE [FILE2] --out DIR [--scenario NAME] [--video]``."""
    written = write_report(args.file, args.out, scenario=getattr(args, "scenario", None),
                           video=getattr(args, "video", False))
    for path in written:
        print(path)
    return 0
