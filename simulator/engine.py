"""The in-process engine: a whole swarm stepped in lockstep, deterministic for a seed.

Leader, every robot's :class:`~swarm.control.controller.RobotController` (the very code the
robot processes run), the pool physics and an optional localization-noise model are
stepped at the scenario's control tick. Broadcasts go through an in-memory "bus" of
last states: robots are stepped parents first, so a robot sees the states its
ancestors broadcast this tick and its descendants' from before, as on a fast network.

It is a product feature (fast runs, parameter sweeps, benchmarks), used by
``swarm simulate``.

Speed: the per-tick work is plain-float arithmetic on 3-vectors (numpy's per-call cost
dominates at this size); what robots perceive of each other within ``d_sen`` comes from
all other robots for a small swarm and from a cell grid (:func:`simulator.physics.close_pairs`)
for a large one, so a tick costs O(N), not O(N²).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simulator.physics import VECTORIZE_FROM, build_physics, close_pairs
from swarm.config.scenario import Scenario, load_scenario
from swarm.control.controller import NeighbourState, RobotController
from swarm.control.estimator import PositionKalman
from swarm.control.linkage import desired_edge_xyz, link_state, wrap
from swarm.control.trigger import parse_policy
from swarm.ops.summary import RunSummary, load_summary, to_data
from swarm.ops.verdict import blocked_goals, fmt_reduction, judged, reduction

__all__ = ["Engine", "RunResult", "run"]


@dataclass
class Trace:
    """Per-tick arrays of a run (for figures); rows are ticks, columns robots.

    ``ids`` lists the leader first, then the robots in scenario order.
    """

    ids: list[int]
    t: list[float] = field(default_factory=list)
    p: list[np.ndarray] = field(default_factory=list)          # (N, 3)
    p_des: list[np.ndarray] = field(default_factory=list)      # (N, 3)
    err: list[np.ndarray] = field(default_factory=list)        # (N,)
    mode: list[np.ndarray] = field(default_factory=list)       # (N,) 0/1
    event: list[np.ndarray] = field(default_factory=list)      # (N,) bool
    link: list[np.ndarray] = field(default_factory=list)       # (N, 3) α, β, d actual
    link_d: list[np.ndarray] = field(default_factory=list)     # (N, 3) α, β, d desired

    def arrays(self) -> dict[str, np.ndarray]:
        """The trace as numpy arrays (for ``np.savez``)."""
        out = {"ids": np.array(self.ids), "t": np.array(self.t)}
        for name in ("p", "p_des", "err", "mode", "event", "link", "link_d"):
            out[name] = np.array(getattr(self, name))
        return out


@dataclass
class RunResult:
    """The summary of a run, in the JSON layout of ``swarm simulate --json``."""

    summary: dict[str, Any]
    trace: Trace | None


class Engine:
    """Lockstep simulation of one scenario.

    Parameters
    ----------
    scenario : Scenario
    trigger : str
        ``event`` | ``continuous`` | ``periodic:SECONDS`` | ``predictive`` |
        ``periodic-plans:SECONDS``.
    seed : int
        Seeds the current and the localization noise.
    noise : bool
        Robots localize with noisy fixes filtered by their Kalman filter (also when the
        scenario's ``localization.enabled`` says so); a fix is missed with the
        scenario's ``localization.miss_prob``.
    trace : bool
        Keep per-tick arrays.
    """

    def __init__(self, scenario: Scenario, trigger: str = "event", seed: int = 0,
                 noise: bool = False, trace: bool = False) -> None:
        self.sc = scenario
        self.trigger = trigger
        parse_policy(trigger)   # a bad trigger fails before anything is built
        self.dt = scenario.tick
        self.leader_id = scenario.leader.id
        self.ids = list(scenario.robot_ids)
        self.order = [r for r in scenario.graph.topological_order() if r != self.leader_id]
        self.leader = scenario.leader_controller(trigger)
        self.ctrl: dict[int, RobotController] = {}
        for spec in scenario.robots:
            # the very controller `swarm agent` runs (same factory, same parameters)
            self.ctrl[spec.id] = scenario.controller(spec.id, trigger)
        self.physics = build_physics(scenario, seed)
        self.state = self.physics.initial_state(np.array([r.initial for r in scenario.robots]))
        self._row = {rid: k for k, rid in enumerate(self.ids)}
        self._names = [f"robot{i}" for i in self.ids]
        self._radii = [r.radius for r in scenario.robots]
        # Parents first: (id, row, controller, row of the parent or -1 for the leader).
        self._plan = [(rid, self._row[rid], self.ctrl[rid],
                       self._row.get(self.ctrl[rid].parent_id, -1)) for rid in self.order]
        # ... and what _record reads of each: (row, parent row, adaptation, link length).
        self._links = [(row, parent, c.adapt, c.link.d) for _, row, c, parent in self._plan]
        self.bus: dict[int, NeighbourState] = {}
        self.noise = noise = bool(noise or scenario.localization.enabled)
        self._rng = np.random.default_rng(seed + 7919)
        loc = scenario.localization
        self._miss_prob = loc.miss_prob
        self.missed_fixes = 0
        self._fix_every = max(1, round(scenario.tick_hz / loc.rate_hz))
        self._fix_std = np.array([loc.std_m, loc.std_m, loc.depth_std_m])
        self.filters: dict[int, PositionKalman] = {}
        self._fixes: dict[int, np.ndarray] = {}
        if noise:
            for r in scenario.robots:
                z = np.asarray(r.initial) + self._rng.normal(0.0, self._fix_std)
                self.filters[r.id] = PositionKalman(z, float(loc.std_m ** 2 + 1e-6), loc.q)
                self._fixes[r.id] = z
        self.k = 0
        self.triggering: set[str] = set()
        self._robot_names = set(self._names)
        self.err_hist: list[np.ndarray] = []
        self.waiting = dict.fromkeys(self.ids, 0)   # ticks without the parent's state
        self.trace = Trace([self.leader_id, *self.ids]) if trace else None

    # -- one tick -----------------------------------------------------------------
    def _perceived(self, seen: list[list[float]],
                   seen_array: np.ndarray) -> list[list[tuple[str, list[float], float]]]:
        """Per row, the other robots ``(name, position, radius)`` a robot may perceive.

        The controller keeps those within ``d_sen`` (docs/MATH.md §4). A small swarm hands every
        robot all the others; a large one only those the cell grid finds within ``d_sen``.
        Either way a robot's list is in row order, so its forces add up in the same order.
        """
        n = len(seen)
        names, radii = self._names, self._radii
        others = [(names[j], seen[j], radii[j]) for j in range(n)]
        if n < VECTORIZE_FROM:
            return [others[:row] + others[row + 1:] for row in range(n)]
        i, j, _ = close_pairs(seen_array, self.sc.apf.d_sen)
        near: list[list[int]] = [[] for _ in range(n)]
        for a, b in zip(i.tolist(), j.tolist()):
            near[a].append(b)
            near[b].append(a)
        return [[others[b] for b in sorted(rows)] for rows in near]

    def step(self) -> None:
        """Advance the swarm by one control tick."""
        t = self.k * self.dt
        lead = self.leader.step(t)
        bus = self.bus
        if lead.publish:
            bus[self.leader_id] = NeighbourState(self.leader_id, t, lead.p, lead.u,
                                                 plan=lead.plan)
        if self.noise and self.k % self._fix_every == 0:
            fixes = self.state.p + self._rng.normal(0.0, self._fix_std, size=self.state.p.shape)
            # drawn only when fixes can be missed: a scenario without misses draws as before
            missed = (self._rng.random(len(self.ids)) < self._miss_prob
                      if self._miss_prob > 0 else np.zeros(len(self.ids), dtype=bool))
            self.missed_fixes += int(missed.sum())
            for rid, z, miss in zip(self.ids, fixes, missed.tolist()):
                if miss:
                    continue
                self._fixes[rid] = z
                self.filters[rid].update(z, self._fix_std)
        truth = self.state.p.tolist()
        sigmas: list[float | None]
        if self.noise:
            est = [self.filters[r].x.tolist() for r in self.ids]
            sigmas = [self.filters[r].uncertainty for r in self.ids]   # the filter's σ
            seen_array = np.array([self._fixes[r] for r in self.ids])
            seen = seen_array.tolist()
        else:
            est, seen, seen_array = truth, truth, self.state.p
            sigmas = [None] * len(self.ids)     # exact positions: no uncertainty known
        perceived = self._perceived(seen, seen_array)
        n = len(self.ids)
        u = np.zeros((n, 3))
        tr = self.trace
        if tr is not None:
            modes, events = np.zeros(n + 1), np.zeros(n + 1, dtype=bool)
        for rid, row, c, _ in self._plan:
            children = {ch: bus[ch] for ch in c.children if ch in bus}
            p = est[row]
            d = c.step(t, p, bus.get(c.parent_id), children, perceived[row], sigmas[row])
            if d.waiting:
                self.waiting[rid] += 1
            if d.publish:
                bus[rid] = NeighbourState(rid, t, np.array(d.p_broadcast(p)),
                                          d.u_broadcast.copy(), d.A, d.B,
                                          int(d.avoidance), d.plan)
            if d.avoidance and d.repulsion is not None:
                self.triggering.update(s for s in d.repulsion.sources
                                       if s not in self._robot_names)
            u[row] = d.u
            if tr is not None:
                modes[row + 1] = d.avoidance
                events[row + 1] = d.event
        if tr is not None:
            events[0] = lead.publish
            self._record(t, lead.p, truth, modes, events)
        else:
            self._record(t, lead.p, truth)
        if self.noise:
            for rid, c in self.ctrl.items():
                if c.observer is not None:      # the filter's model: ṗ = u + ĉ (SAFETY.md §2)
                    self.filters[rid].predict(u[self._row[rid]] + c.observer.c, self.dt)
                else:
                    self.filters[rid].predict(u[self._row[rid]], self.dt)
        self.physics.step(self.state, u, self.dt)
        self.k += 1

    def _record(self, t: float, p_leader: np.ndarray, truth: list[list[float]],
                modes: np.ndarray | None = None, events: np.ndarray | None = None) -> None:
        """True formation error of every robot, ‖Δe_l‖ of its incoming link (docs/MATH.md §3).

        ``truth`` holds the robots' true positions (rows); the trace needs modes and events.
        """
        n = len(self.ids)
        lead = p_leader.tolist()
        angles = [(0.0, 0.0)] * (n + 1)         # cumulative (A, B) per row; the leader is −1
        err = [0.0] * n
        tr = self.trace
        if tr is not None:
            p_all = np.zeros((n + 1, 3))
            p_des = np.zeros_like(p_all)
            link = np.zeros_like(p_all)
            link_d = np.zeros_like(p_all)
            p_all[0] = p_leader
            p_des[0] = p_leader
        for row, parent, adapt, d in self._links:
            pa, pb = angles[parent]
            A, B = pa + adapt.alpha_d, pb + adapt.beta_d
            angles[row] = (A, B)
            (x, y, z), (qx, qy, qz) = truth[row], (truth[parent] if parent >= 0 else lead)
            ex, ey, ez = x - qx, y - qy, z - qz              # e_l
            edx, edy, edz = desired_edge_xyz(A, B, d)        # e_l^d
            dx, dy, dz = ex - edx, ey - edy, ez - edz        # Δe_l
            err[row] = math.sqrt(dx * dx + dy * dy + dz * dz)
            if tr is not None:
                p_all[row + 1] = truth[row]
                p_des[row + 1] = (qx + edx, qy + edy, qz + edz)
                la, lb, ld = link_state((ex, ey, ez))
                link[row + 1] = (wrap(la - pa), lb - pb, ld)
                link_d[row + 1] = (adapt.alpha_d, adapt.beta_d, d)
        self.err_hist.append(np.array(err))
        if tr is not None:
            tr.t.append(t)
            tr.p.append(p_all)
            tr.p_des.append(p_des)
            tr.err.append(np.concatenate([[0.0], err]))
            tr.mode.append(modes)
            tr.event.append(events)
            tr.link.append(link)
            tr.link_d.append(link_d)

    # -- a whole run ------------------------------------------------------------------
    def run(self, duration: float | None = None,
            progress: Callable[[int, int], None] | None = None) -> RunResult:
        """Run for ``duration`` simulated seconds (default: the scenario's mission)."""
        duration = self.sc.duration_s if duration is None else duration
        n_ticks = int(round(duration * self.sc.tick_hz))
        wall0 = time.perf_counter()
        every = max(1, n_ticks // 200)
        for k in range(n_ticks):
            self.step()
            if progress is not None and k % every == 0:
                progress(k, n_ticks)
        wall = time.perf_counter() - wall0
        return RunResult(self.summary(duration, wall), self.trace)

    def summary(self, duration: float, wall: float) -> dict[str, Any]:
        """The run summary (the ``swarm simulate --json`` layout).

        Per robot as in :mod:`swarm.ops.verdict`: ``ticks`` of the mission,
        ``executed_ticks`` (control ran), ``waiting_ticks`` (no parent state yet),
        ``localized_t`` (0: the engine localizes every robot from the start), the
        reduction over the executed ticks only; ``failures`` lists every robot that did
        not fly (never ran control on 90 % of its ticks, or ended above the scenario's
        ``tolerance_m``), judged on the typed summary (:func:`swarm.ops.verdict.judged`:
        a misspelt or mistyped key here is an error naming the field).
        """
        errs = np.array(self.err_hist) if self.err_hist else np.zeros((0, len(self.ids)))
        safety: dict[str, Any] = {}
        tail = max(1, int(math.ceil(0.1 * len(errs))))
        n_ticks = int(round(duration * self.sc.tick_hz))
        robots: dict[str, Any] = {}
        ph = self.physics
        for rid in self.ids:
            c = self.ctrl[rid].counters
            row = self._row[rid]
            safety[str(rid)] = {"interventions": c.interventions, "infeasible": c.infeasible,
                                "min_barrier_m": _finite(c.min_barrier),
                                "current_estimate": list(self.ctrl[rid].current_estimate)}
            updates = self.ctrl[rid].updates     # events + avoidance ticks (docs/MATH.md §9)
            executed = c.ticks - self.waiting[rid]
            robots[str(rid)] = {
                "ticks": max(n_ticks, c.ticks),
                "executed_ticks": executed,
                "waiting_ticks": self.waiting[rid],
                "missed_ticks": max(0, n_ticks - c.ticks),
                "localized_t": 0.0,
                "events": c.events,
                "avoidance_ticks": c.avoidance_ticks,
                "updates": updates,
                "publishes": c.publishes,           # state messages
                "commands": c.commands,             # command messages
                "reduction": reduction(updates, executed),
                "final_error_m": float(errs[-1, row]) if len(errs) else math.nan,
                "rms_error_last10pct_m": float(np.sqrt(np.mean(errs[-tail:, row] ** 2)))
                if len(errs) else math.nan,
                "max_deflection_rad": self.ctrl[rid].adapt.max_deflection,
            }
        out = {
            "scenario": self.sc.name,
            "trigger": self.trigger.split(":")[0],
            "trigger_spec": self.trigger,
            "duration_s": duration,
            "tick_hz": self.sc.tick_hz,
            "wall_s": wall,
            "collisions": self.physics.contacts,
            "min_clearance_m": float(self.physics.min_clearance),
            "obstacles_triggering_avoidance": sorted(self.triggering),
            "leader": {"events": self.leader.events, "ticks": self.leader.ticks},
            "noise": self.noise,
            **({"missed_fixes": self.missed_fixes} if self._miss_prob > 0 else {}),
            "tolerance_m": self.sc.tolerance_m,
            "robots": robots,
            "safety": {"enabled": self.sc.safety.enabled, "filter": self.sc.safety.filter_on,
                       "current_rejection": self.sc.safety.current_on,
                       "interventions": sum(v["interventions"] for v in safety.values()),
                       "infeasible": sum(v["infeasible"] for v in safety.values()),
                       "robots": safety},
            "violations": ph.violations(),
            "blocked_goals": blocked_goals(self.sc),
        }
        # typed first, then judged (swarm/ops/verdict.py); the one layout of both summaries
        return to_data(judged(out, tolerance_m=self.sc.tolerance_m, name="engine summary"))


def _finite(x: float) -> float | None:
    """A float for JSON: None for inf (nothing was ever in range)."""
    return float(x) if math.isfinite(x) else None


def print_summary(summary: RunSummary) -> None:
    """A rich table of a run summary (read as the type, swarm/ops/summary.py)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{summary.scenario} — trigger {summary.trigger_spec}, "
                        f"{summary.duration_s:.1f} s at {summary.tick_hz:g} Hz")
    for col in ("robot", "ticks run", "events", "avoid ticks", "updates", "reduction",
                "final err (m)", "rms err last 10% (m)"):
        table.add_column(col, justify="right")
    failing = {f.robot for f in summary.failures}
    for rid, r in summary.robots.items():
        table.add_row(rid, f"{r.executed_ticks}/{r.ticks}", str(r.events),
                      str(r.avoidance_ticks), str(r.updates), fmt_reduction(r.reduction),
                      f"{r.final_error_m:.4f}", f"{r.rms_error_last10pct_m:.4f}",
                      style="red" if int(rid) in failing else None)
    console = Console()
    console.print(table)
    viol, safe = summary.violations, summary.safety
    console.print(f"safety filter {'on' if safe.filter else 'off'}, current rejection "
                  f"{'on' if safe.current_rejection else 'off'}: "
                  f"{safe.interventions} interventions, {safe.infeasible} infeasible; "
                  f"boundary breaches {viol.boundary_breaches}; contacts " + (
                      "not counted" if viol.contacts is None else ", ".join(
                          f"{c.a}–{c.b} at t={c.t:.2f} s" for c in viol.contacts[:5])
                      or "none"))
    console.print(f"collisions {summary.collisions}   min clearance "
                  f"{summary.min_clearance_m:.3f} m   obstacles triggering avoidance "
                  f"{summary.obstacles_triggering_avoidance}   wall {summary.wall_s:.2f} s "
                  f"({summary.duration_s / max(summary.wall_s, 1e-9):.0f}× real time)")
    console.file.flush()
    for f in summary.failures:       # one unwrapped line per failure
        print(f"FAIL {f.reason}", flush=True)


def run(args: argparse.Namespace) -> int:
    """``swarm simulate``: run a scenario in the engine, print and write its summary."""
    scenario = load_scenario(args.scenario)
    for rid, why in blocked_goals(scenario).items():
        print(f"swarm simulate: warning: robot {rid}'s goal is blocked: {why}",
              file=sys.stderr, flush=True)
    if getattr(args, "no_safety", False):
        scenario = scenario.without_safety()      # the paper's controller (README)
    keep_trace = bool(args.trace or args.record)
    trigger = args.trigger or scenario.default_trigger    # the scenario's trigger.policy
    engine = Engine(scenario, trigger, args.seed, noise=args.noise, trace=keep_trace)
    duration = args.duration if args.duration is not None else scenario.duration_s
    if args.quiet:
        result = engine.run(duration)
    else:
        from rich.progress import Progress

        with Progress(transient=True) as bar:
            total = int(duration * scenario.tick_hz)
            task = bar.add_task(f"simulating {scenario.name}", total=total)
            result = engine.run(duration, lambda k, n: bar.update(task, completed=k))
    summary = load_summary(result.summary, name="the engine's summary")
    if not args.quiet:
        print_summary(summary)
    if args.json:
        Path(args.json).write_text(json.dumps(result.summary, indent=2) + "\n")
    if args.trace and result.trace is not None:
        np.savez_compressed(args.trace, **result.trace.arrays())
    if args.record and result.trace is not None:
        from simulator.recording import write_engine_recording

        write_engine_recording(args.record, scenario, result.trace, trigger=trigger,
                               seed=args.seed)
    for f in summary.failures:
        if args.quiet:      # the table printed them otherwise
            print(f"FAIL {f.reason}", file=sys.stderr)
    return 1 if summary.failures else 0
