"""An in-process engine run written as a recording (``swarm simulate --record FILE``).

The engine has no wire, so :func:`write_engine_recording` synthesizes what the Zenoh
runtime would have published, from the engine's per-tick :class:`~simulator.engine.Trace`,
as schema-valid :mod:`swarm.net.messages` under namespace ``"sim"``, in the MCAP format of
:mod:`swarm.ops.recording` (header ``source: "engine"``), with the same derived Foxglove
channels as a recording of the wire. ``t_rel`` is the simulation time (the run as if
played at speed 1), so ``swarm replay`` plays it in real time.

=========================== ================================= =======================
key                         message                           when
=========================== ================================= =======================
``swarm/sim/robot/<id>/state`` RobotState (leader and robots)  at each event and every
                                                              avoidance tick (what
                                                              the controller
                                                              broadcasts)
``swarm/sim/sim/truth``     Truth (the real robots)           every tick
``swarm/sim/robot/<id>/telemetry`` Telemetry (real robots)    5 Hz
=========================== ================================= =======================

What the trace does not hold is derived, and documented here:

- velocities (``RobotState.u``, ``Truth.v``): forward differences of the true positions,
  ``(p[k+1] − p[k]) / dt`` (the last tick repeats the previous one). For a robot this
  is its actual velocity, which lags the command by the actuator's time constant;
  for the leader it is its reference velocity;
- cumulative desired angles ``A, B``: the adapted ``α_d, β_d`` summed along the path
  from the leader (docs/MATH.md §2, §8);
- ``Truth.min_clearance`` and ``contacts``: recomputed from the positions, the radii and
  the scenario's obstacles as the physics does (running minimum, new touching pairs);
- telemetry: the engine's true formation error (not an estimate), ``p_hat = p``,
  ``kf_std = 0``, ``updates = events + avoidance ticks`` as the robots report it; no
  command messages are synthesized, so ``cmd_msgs = 0``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm.config.scenario import Scenario
from swarm.net import keys
from swarm.net.messages import POS_MAX, RobotState, Telemetry, Truth
from swarm.ops.recording import RecordingWriter

__all__ = ["ENGINE_NS", "TELEMETRY_HZ", "write_engine_recording"]

ENGINE_NS = "sim"
"""Namespace of every key of an engine recording."""

TELEMETRY_HZ = 5.0  # Hz: denser than the processes' telemetry (docs/RECORDING.md), for plots


def _scenario_text(scenario: Scenario) -> str | None:
    """The scenario as YAML text (its parsed mapping), for the header."""
    if not scenario.raw:
        return None
    try:
        return yaml.safe_dump(dict(scenario.raw), sort_keys=False)
    except yaml.YAMLError:
        return None


def _velocities(p: np.ndarray, dt: float) -> np.ndarray:
    """Forward differences ``(p[k+1] − p[k]) / dt`` of (K, N, 3) positions, m/s."""
    v = np.zeros_like(p)
    if len(p) > 1:
        v[:-1] = np.diff(p, axis=0) / dt
        v[-1] = v[-2]
    return v


class _Clearance:
    """Running minimum clearance and new-contact count, as ``simulator.physics`` keeps them."""

    def __init__(self, scenario: Scenario, ids: list[int]) -> None:
        radius = {r.id: r.radius for r in scenario.robots}
        self.r = [radius[i] for i in ids]
        self.names = [f"robot{i}" for i in ids]
        self.obstacles = scenario.obstacles
        self.minimum = math.inf
        self.contacts = 0
        self._touching: set[tuple[str, str]] = set()

    def step(self, p: list[list[float]]) -> None:
        touching: set[tuple[str, str]] = set()
        n = len(p)
        for a in range(n):
            ax, ay, az = p[a]
            for b in range(a + 1, n):
                bx, by, bz = p[b]
                gap = math.dist((ax, ay, az), (bx, by, bz)) - self.r[a] - self.r[b]
                self.minimum = min(self.minimum, gap)
                if gap < 0.0:
                    touching.add((self.names[a], self.names[b]))
            for ob in self.obstacles:
                s = ob.distance_xyz(ax, ay, az, self.r[a])[0]
                self.minimum = min(self.minimum, s)
                if s < 0.0:
                    touching.add((self.names[a], ob.name))
        self.contacts += len(touching - self._touching)
        self._touching = touching

    @property
    def value(self) -> float:
        """The running minimum, bounded to what a Truth message carries (m)."""
        return max(-POS_MAX, min(self.minimum, POS_MAX))


def write_engine_recording(path: str | Path, scenario: Scenario, trace: Any, *,
                           start_time: float | None = None, trigger: str = "event",
                           seed: int | None = None) -> dict[str, int]:
    """Write an engine run's trace as a recording.

    Parameters
    ----------
    path : str or Path
        Recording to write.
    scenario : Scenario
        The scenario that was run.
    trace : simulator.engine.Trace
        The run's per-tick trace (``Engine(..., trace=True)``): ``t`` (K,), ``p``,
        ``p_des``, ``link``, ``link_d`` (K, N+1, 3), ``err``, ``mode``, ``event``
        (K, N+1), columns ``trace.ids`` with the leader first. A
        :class:`~simulator.engine.RunResult` is accepted too (its ``trace``).
    start_time : float, optional
        Wall time written as the header's ``start_time`` (default: now).
    trigger : str
        The run's trigger spec (header, and the threshold series of the scene).
    seed : int, optional
        The run's seed (header).

    Returns
    -------
    dict
        Messages written per class: ``{"state", "truth", "telemetry"}``.

    Raises
    ------
    ValueError
        If the trace is empty or does not fit the scenario.
    """
    trace = getattr(trace, "trace", trace)
    if trace is None or not trace.t:
        raise ValueError("write_engine_recording: the trace is empty (run the engine with "
                         "trace=True)")
    ids = [int(i) for i in trace.ids]
    leader = scenario.leader.id
    if ids[0] != leader or sorted(ids[1:]) != sorted(scenario.robot_ids):
        raise ValueError(f"write_engine_recording: trace ids {ids} do not fit scenario "
                         f"{scenario.name!r} (leader {leader}, robots "
                         f"{list(scenario.robot_ids)})")
    t = np.asarray(trace.t, dtype=float)
    p = np.asarray(trace.p, dtype=float)
    p_des = np.asarray(trace.p_des, dtype=float)
    err = np.asarray(trace.err, dtype=float)
    mode = np.asarray(trace.mode).astype(int)
    event = np.asarray(trace.event).astype(bool)
    link = np.asarray(trace.link, dtype=float)
    link_d = np.asarray(trace.link_d, dtype=float)
    dt = float(t[1] - t[0]) if len(t) > 1 else scenario.tick
    vel = _velocities(p, dt)
    col = {rid: c for c, rid in enumerate(ids)}
    parent: dict[int, int] = {rid: scenario.graph.parent(rid) for rid in ids[1:]}  # type: ignore[misc]
    order = [r for r in scenario.graph.topological_order() if r != leader]
    publish = event | (mode == 1)
    publish[:, 0] = event[:, 0]
    tel_every = max(1, round(scenario.tick_hz / TELEMETRY_HZ))

    robot_ids = ids[1:]
    state_keys = {rid: keys.state_key(ENGINE_NS, rid) for rid in ids}
    tel_keys = {rid: keys.telemetry_key(ENGINE_NS, rid) for rid in robot_ids}
    truth_key = keys.truth_key(ENGINE_NS)
    events = dict.fromkeys(ids, 0)
    avoid = dict.fromkeys(ids, 0)
    states = dict.fromkeys(ids, 0)
    last_event_t = dict.fromkeys(ids, 0.0)
    seq = 0
    written = {"state": 0, "truth": 0, "telemetry": 0}
    clearance = _Clearance(scenario, robot_ids)

    with RecordingWriter(path, ns=ENGINE_NS, scenario=scenario.name,
                         scenario_source=_scenario_text(scenario), source="engine",
                         start_time=time.time() if start_time is None else start_time,
                         trigger=trigger, seed=seed, scene=scenario) as rec:
        for k in range(len(t)):
            tk = float(t[k])
            # cumulative desired angles (A, B) along the path from the leader (docs/MATH.md §2)
            AB = {leader: (0.0, 0.0)}
            for rid in order:
                pa, pb = AB[parent[rid]]
                c = col[rid]
                AB[rid] = (pa + link_d[k, c, 0], pb + link_d[k, c, 1])
            for rid in ids:
                c = col[rid]
                if event[k, c]:
                    events[rid] += 1
                    last_event_t[rid] = tk
                if rid != leader and mode[k, c]:
                    avoid[rid] += 1
                if publish[k, c]:
                    seq += 1
                    states[rid] += 1
                    A, B = AB[rid]
                    msg = RobotState(rid, seq, tk, p[k, c], vel[k, c], A, B, int(mode[k, c]),
                                     events[rid])
                    rec.write(tk, state_keys[rid], msg.encode())
                    written["state"] += 1
            seq += 1
            robots_p = p[k, 1:].tolist()
            clearance.step(robots_p)
            truth = Truth(seq, tk, robot_ids, robots_p, vel[k, 1:].tolist(), clearance.contacts,
                          clearance.value)
            rec.write(tk, truth_key, truth.encode())
            written["truth"] += 1
            if k % tel_every:
                continue
            for rid in robot_ids:
                c = col[rid]
                if not states[parent[rid]]:
                    continue  # a robot reports once its parent's state arrived
                seq += 1
                tel = Telemetry(
                    rid, seq, tk, int(mode[k, c]), k + 1, events[rid], avoid[rid],
                    events[rid] + avoid[rid], states[rid], 0, float(err[k, c]),
                    link[k, c], link_d[k, c], p[k, c], p_des[k, c], 0.0, {}, 0,
                    last_event_t[rid])
                rec.write(tk, tel_keys[rid], tel.encode())
                written["telemetry"] += 1
    return written

