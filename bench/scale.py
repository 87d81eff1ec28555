"""Robot processes on one machine: how large a swarm holds real time here.

For each size N (default 4, 8, 12, 16, 24, 32, 48, 64; it stops after two sizes in a row
fail), a generated tree of N robots is launched at real time (``swarm launch TREE.yaml
--headless --duration D``, camera noise on, event trigger): router, wire monitor,
physics, camera, leader and N robot processes. Recorded per run:

- how late the robots started (a robot counts the ticks before its start as missed;
  those are split out here) and the ticks they skipped once running;
- ticks run without a fix or a parent state yet (``waiting ticks``);
- physics steps and camera frames skipped (each camera tile's frames from its own
  summary; the probe gives the fixes each robot received per second, since the frame
  instants of several tiles coincide);
- CPU (% of one core) and RSS per process. CPU is measured by this script's own /proc
  samples (every 0.5 s) from 2 s after the swarm's t = 0 to 1 s before its end, so
  start-up (imports, sessions) is counted apart, as "start-up CPU s";
- latency (parent state → child, camera frame → command), wire bytes per second per
  key class.

A size *holds real time* when its robots, once running, skip fewer than 1 % of their
control ticks (and nobody dies).

The in-process engine's speed for 10 to 1,000 robots is ``bench/bench_engine.py``'s
(not re-measured here).

    .venv/bin/python bench/scale.py                          # ~9 min
    .venv/bin/python bench/scale.py --sizes 4 8 16 --duration 20 --repeat 2

Writes ``bench/results/scale.json`` (and ``scale.png``), prints markdown tables.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (
    RESULTS,
    Launched,
    all_summaries,
    build,
    launch,
    loadavg,
    machine_info,
    md_table,
    steady_usage,
    tree_scenario,
    with_camera,
    world_rates,
    write_results,
    write_temp_yaml,
)

from swarm.ops.summary import RunSummary

HOLD = 0.01     # largest fraction of skipped control ticks that still counts as real time


def one(n: int, steady_s: float | None, allowance_per_robot: float, seed: int,
        hand_camera: bool = False, extra: Sequence[str] = ()) -> dict[str, Any]:
    """Launch a tree of ``n`` robots cold and measure.

    Default settings: the generated scenario as ``swarm generate tree`` writes it (no
    camera section: the derived camera tiles), for its whole mission. ``steady_s``
    instead runs that many seconds plus a start-up allowance; ``hand_camera`` puts back
    the hand-made following camera of the earlier measurements (``with_camera``).
    ``extra``: further ``swarm launch`` options (``--launch-arg``), e.g. ``--rt-priority``.
    """
    raw, gen = tree_scenario(n, seed)
    if hand_camera:
        raw = with_camera(raw)
    sc = build(raw)
    duration = (sc.duration_s if steady_s is None
                else min(steady_s + allowance_per_robot * n, sc.duration_s + 59.0))
    path = write_temp_yaml(raw, f"tree{n}")
    try:
        run = launch(path, trigger="event", duration=duration, seed=seed, timeout=900,
                     probe=True, extra=extra)
    finally:
        path.unlink(missing_ok=True)
    s = run.summary
    sums = all_summaries(run.logdir)
    dur = s.duration_s
    scheduled = int(round(dur * sc.tick_hz))
    robots = s.robots
    missed = sum(r.missed_ticks for r in robots.values())
    executed = sum(r.executed_ticks for r in robots.values())
    procs = s.processes or {}
    epoch = sums.get("physics", {}).get("epoch")
    # A robot that starts late counts the ticks before its start as missed (agents/robot.py);
    # split those (start-up) from the ticks skipped once running (real time).
    started = [run.robot_logs.get(rid, {}).get("started_t") or 0.0 for rid in robots]
    late = sum(math.ceil(t * sc.tick_hz - 1e-9) for t in started)
    skipped = missed - late
    # Steady state: from 2 s after the last robot started to 1 s before the end (start-up,
    # i.e. imports and session set-up, excluded), from bench's own /proc samples.
    t_from = 2.0 + max(started, default=0.0)
    steady = steady_usage(run.samples, epoch + t_from, epoch + dur - 1.0) if epoch else {}
    # What the world processes produced, from the probe: physics steps (truth messages)
    # and camera frames (distinct frame instants among the fixes).
    world: dict[str, Any] = {"probe_error": (run.probe or {}).get("error")}
    if epoch and run.probe is not None:
        for name, rows, rate in (("physics", run.probe["truth"], sc.physics.rate_hz),
                                 ("camera", run.probe["camera"], sc.camera.rate_hz)):
            for phase, (a, b) in (("startup", (0.0, t_from)), ("steady", (t_from, dur - 1.0))):
                w = world_rates(rows, epoch, _speed(s), a, b)
                w["expected_per_s"] = rate
                world[f"{name}_{phase}"] = w

    def cpu_pct(name: str) -> float:
        return steady.get(name, {}).get("cpu_pct", math.nan)

    def lifetime_pct(name: str) -> float:
        p = procs.get(name, {})
        return 100 * p["cpu_s"] / p["wall_s"] if p.get("wall_s") else math.nan

    reductions = [r.reduction for r in robots.values() if r.reduction is not None]
    robot_names = [f"robot{rid}" for rid in robots]
    robot_cpu = [cpu_pct(x) for x in robot_names]
    robot_rss = [procs.get(x, {}).get("peak_rss_mb") or math.nan for x in robot_names]
    robot_startup = [steady.get(x, {}).get("startup_cpu_s", math.nan) for x in robot_names]
    total_cpu_s = sum(p.get("cpu_s", 0.0) for p in procs.values())
    wall_span = max((p.get("wall_s", 0.0) for p in procs.values()), default=math.nan)
    lat_state, lat_frame = [], []
    for rid in robots:
        L = run.robot_logs.get(rid, {}).get("latency", {})
        if L.get("parent_state", {}).get("n"):
            lat_state.append(L["parent_state"])
        if L.get("camera_frame_to_command", {}).get("n"):
            lat_frame.append(L["camera_frame_to_command"])

    def lat_agg(items: list[dict[str, Any]]) -> dict[str, float]:
        if not items:
            return {}
        return {"n": sum(i["n"] for i in items),
                "p50_ms_median": statistics.median(i["p50_ms"] for i in items),
                "p99_ms_max": max(i["p99_ms"] for i in items),
                "max_ms": max(i["max_ms"] for i in items)}

    return {
        "n_robots": n, "generator": gen, "tick_hz": sc.tick_hz, "duration_s": dur,
        "seed": seed, "wall_s": s.wall_s, "exit_code": run.bench["exit_code"],
        "loadavg_before": run.bench["loadavg_before"],
        "loadavg_after": run.bench["loadavg_after"],
        "deaths": s.deaths, "collisions": s.collisions,
        "scheduled_ticks_per_robot": scheduled,
        "camera_view_m": [list(c.spec.view_m) for c in sc.cameras],
        "targets": targets(run, sc, sums, dur),
        "steady_window_s": max(0.0, dur - 1.0 - t_from),
        "missed_ticks": missed, "missed_frac": skipped / (scheduled * n),
        "missed_incl_late_frac": missed / (scheduled * n),
        "late_start_s_max": max(started, default=0.0),
        "late_start_s_mean": float(np.mean(started)) if started else 0.0,
        "lost_frac": 1 - executed / (scheduled * n),
        "robot_missed_max": max((r.missed_ticks for r in robots.values()), default=0),
        # ticks a robot ran without a fix or its parent's state yet (start-up, out of view)
        "waiting_frac": sum(r.waiting_ticks for r in robots.values())
        / (scheduled * n),
        "other_missed": {k: v.get("missed_ticks") for k, v in sums.items()
                         if not k.startswith("robot") and "missed_ticks" in v},
        "camera": {k: sums.get("camera", {}).get(k) for k in ("frames", "fixes",
                                                             "dropped_on_purpose")},
        "cpu_pct": {"robot_mean": float(np.nanmean(robot_cpu)), "robot_max": float(np.nanmax(
            robot_cpu)), "robots_sum": float(np.nansum(robot_cpu)),
            **{k: cpu_pct(k) for k in ("router", "wire", "physics", "camera", "leader")},
            "cameras_sum": float(np.nansum([cpu_pct(c.name) for c in sc.cameras]))},
        "cpu_pct_lifetime": {"robot_mean": float(np.nanmean([lifetime_pct(x)
                                                              for x in robot_names])),
                             **{k: lifetime_pct(k) for k in ("router", "wire", "physics",
                                                             "camera", "leader")}},
        "robot_startup_cpu_s_mean": float(np.nanmean(robot_startup)),
        "cores_used_steady": sum(v["cpu_pct"] for v in steady.values()) / 100
        if steady else math.nan,
        "cores_used": total_cpu_s / wall_span if wall_span else math.nan,
        "rss_mb": {"robot_mean_peak": float(np.nanmean(robot_rss)),
                   "robots_sum_peak": float(np.nansum(robot_rss)),
                   **{k: procs.get(k, {}).get("peak_rss_mb") for k in
                      ("router", "wire", "physics", "camera", "leader")}},
        # from this script's samples: the launcher's last sample of a process that was
        # exiting has no RSS (0)
        "rss_total_mb": sum(v["rss_mb"] for v in steady.values()) if steady
        else sum(p.get("peak_rss_mb", 0.0) for p in procs.values()),
        "pss_mb": {"robot_mean": float(np.nanmean([steady.get(x, {}).get("pss_mb", math.nan)
                                                   for x in robot_names])) if steady else None,
                   "total": float(np.nansum([v.get("pss_mb", math.nan)
                                             for v in steady.values()])) if steady else None},
        "steady": steady, "world": world,
        "wire_bytes_per_s": {k: v["bytes"] / dur for k, v in (s.wire or {}).items()},
        "wire_msgs_per_s": {k: v["msgs"] / dur for k, v in (s.wire or {}).items()},
        "latency": {"parent_state": lat_agg(lat_state),
                    "camera_frame_to_command": lat_agg(lat_frame)},
        # NaN without the wire monitor's counts (the launched run failed on them)
        "reduction_mean": float(np.mean(reductions)) if len(reductions) == len(robots)
        else math.nan,
        "processes": procs, "logdir": run.logdir,
    }


def _speed(s: RunSummary) -> float:
    """The launched run's speed (a launched summary always has it)."""
    if s.speed is None:
        raise RuntimeError("a launched summary without its speed")
    return s.speed


def targets(run: Launched, sc: Any, sums: dict[str, Any], dur: float) -> dict[str, Any]:
    """The issue's targets at a size: late starts, missed ticks, frames and steps kept,
    fix lateness, localized / converged robots, RMS error, wire reduction."""
    s = run.summary
    robots = s.robots
    started = {rid: (run.robot_logs.get(rid, {}).get("started_t") or 0.0) for rid in robots}
    physics = sums.get("physics", {})
    expected_steps = dur * sc.physics.rate_hz
    cams = {}
    for c in sc.cameras:
        cs = (s.cameras or {}).get(c.name) or sums.get(c.name, {})
        expected = dur * c.spec.rate_hz
        handled = (cs.get("frames") or 0) + (cs.get("empty_frames") or 0)
        cams[c.name] = {"frames": cs.get("frames"), "empty_frames": cs.get("empty_frames"),
                        "missed": cs.get("missed_ticks"), "expected": expected,
                        "kept": handled / expected if expected else math.nan,
                        "fixes": cs.get("fixes")}
    probe = run.probe or {}
    epoch = physics.get("epoch")
    lateness = (world_rates(probe.get("camera", []), epoch, _speed(s), 0.0, dur)
                if epoch and probe.get("camera") else {})
    rms = [r.rms_error_last10pct_m for r in robots.values()]
    red = [r.reduction for r in robots.values() if r.reduction is not None]
    ticks = sum(r.ticks for r in robots.values())
    return {
        "late_starts": sum(1 for t in started.values() if t > 0.0),
        "barrier": s.barrier or {},
        "missed_ticks": sum(r.missed_ticks for r in robots.values()),
        "executed_frac": sum(r.executed_ticks for r in robots.values()) / ticks,
        "min_executed_frac": min(r.executed_ticks / r.ticks for r in robots.values()),
        "physics_steps_kept": (physics.get("truth_msgs", 0) / expected_steps
                               if expected_steps else math.nan),
        "physics_steps_caught_up": physics.get("steps_caught_up"),
        "cameras": cams,
        "camera_frames_kept_min": min((c["kept"] for c in cams.values()), default=math.nan),
        "fix_lateness_ms": {k: lateness.get(k) for k in ("lag_p50_ms", "lag_p99_ms",
                                                         "lag_max_ms")},
        "localized": sum(1 for r in robots.values() if r.localized_t is not None),
        "failures": msgspec.to_builtins(s.failures),
        "converged": len(robots) - len({f.robot for f in s.failures
                                        if f.robot is not None}),   # None: run-level
        "rms_max_m": max(rms), "rms_mean_m": float(np.mean(rms)),
        "wire_reduction_mean": float(np.mean(red)) if red else math.nan,
        "contacts": s.collisions, "exit_code": run.bench["exit_code"],
    }


def targets_table(data: dict[str, Any]) -> str:
    """The issue's table: one row per size."""
    rows = []
    for r in sorted(data["runs"], key=lambda r: r["n_robots"]):
        tg = r.get("targets")
        if not tg:
            continue
        lat = tg["fix_lateness_ms"]
        robot_names = [f"robot{rid}" for rid in range(1, r["n_robots"] + 1)]
        pss = [r["steady"].get(x, {}).get("pss_mb", math.nan) for x in robot_names]
        rows.append([
            r["n_robots"], len(tg["cameras"]),
            f"{tg['barrier'].get('wait_s', math.nan):.1f}", tg["late_starts"],
            tg["missed_ticks"], f"{100 * tg['min_executed_frac']:.1f} %",
            f"{100 * tg['physics_steps_kept']:.1f} %",
            " / ".join(f"{100 * c['kept']:.0f}" for c in tg["cameras"].values()) + " %",
            f"{fnum(lat.get('lag_p50_ms'), '.0f')} / {fnum(lat.get('lag_p99_ms'), '.0f')}",
            f"{r['cpu_pct']['robot_mean']:.1f}", f"{r['robot_startup_cpu_s_mean']:.2f}",
            fnum(float(np.nanmean(pss)), ".0f"),
            f"{100 * tg['wire_reduction_mean']:.1f} %",
            f"{tg['rms_max_m']:.3f}", f"{tg['localized']}/{r['n_robots']}",
            f"{tg['converged']}/{r['n_robots']}", tg["contacts"], tg["exit_code"],
            f"{r['loadavg_before'][0] if r['loadavg_before'] else '?'}"])
    return md_table(["robots", "camera processes", "barrier wait s", "late starts",
                     "missed ticks", "ticks run, worst robot", "physics steps kept",
                     "camera frames kept, per camera", "fix lateness ms p50 / p99",
                     "CPU %/robot", "start-up CPU s/robot", "PSS MB/robot",
                     "wire reduction", "RMS last 10 %, worst (m)", "localized",
                     "converged", "contacts", "exit", "load before"], rows)


def fit(xs: list[float], ys: list[float]) -> tuple[float, float]:
    """Least-squares ``y = a + b·x``: (a, b)."""
    x, y = np.array(xs, float), np.array(ys, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return math.nan, math.nan
    b, a = np.polyfit(x[ok], y[ok], 1)
    return float(a), float(b)


def holds(r: dict[str, Any]) -> bool:
    """Real time once running: < 1 % of control ticks skipped, nobody died, and the
    robots did run (a steady window of at least 10 s after the last one started)."""
    return (r["missed_frac"] < HOLD and not r["deaths"]
            and r.get("steady_window_s", 0.0) >= 10.0)


def holds_with_startup(r: dict[str, Any]) -> bool:
    """Also counting the ticks lost to a late start (the robots' own ``missed_ticks``)."""
    return holds(r) and r["missed_incl_late_frac"] < HOLD


def world_holds(r: dict[str, Any]) -> bool | None:
    """Physics and camera keep their rate in the steady window: ≥ 99 % of the physics
    steps (probe) and every camera tile ≥ 99 % of its frames (its own count: the probe
    sees the frame instants of all tiles at once, which would overstate any one)."""
    w = r.get("world") or {}
    ph = w.get("physics_steady", {})
    kept = (r.get("targets") or {}).get("camera_frames_kept_min")
    if not ph.get("n") or kept is None or not math.isfinite(kept):
        return None
    return ph["per_s"] >= 0.99 * ph["expected_per_s"] and kept >= 0.99


def analyse(runs: list[dict[str, Any]]) -> dict[str, Any]:
    holding = [r for r in runs if holds(r)]
    largest = max((r["n_robots"] for r in holding), default=None)
    failing = sorted({r["n_robots"] for r in runs} - {r["n_robots"] for r in holding})
    largest_su = max((r["n_robots"] for r in runs if holds_with_startup(r)), default=None)
    largest_world = max((r["n_robots"] for r in runs if holds(r) and world_holds(r)),
                        default=None)
    ns = [r["n_robots"] for r in runs]
    fits = {}
    for k in ("robot_mean", "robots_sum", "router", "wire", "physics", "cameras_sum",
              "leader"):
        fits[f"cpu_pct.{k}"] = fit(ns, [r["cpu_pct"].get(k, math.nan) for r in runs])
    fits["cores_used_steady"] = fit(ns, [r["cores_used_steady"] for r in runs])
    fits["robot_startup_cpu_s_mean"] = fit(ns, [r["robot_startup_cpu_s_mean"] for r in runs])
    fits["rss_total_mb"] = fit(ns, [r["rss_total_mb"] for r in runs])
    for k in ("camera", "truth", "state", "cmd", "telemetry"):
        fits[f"wire_bytes_per_s.{k}"] = fit(ns, [r["wire_bytes_per_s"].get(k, 0.0) for r in runs])
    return {"largest_holding": largest, "sizes_failing": failing, "hold_threshold": HOLD,
            "largest_holding_incl_startup": largest_su,
            "largest_holding_with_world": largest_world,
            "fits_a_plus_b_n": fits}


def plot(data: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = sorted(data["runs"], key=lambda r: r["n_robots"])
    ns = [r["n_robots"] for r in runs]
    fig, ax = plt.subplots(1, 4, figsize=(21, 4.6), layout="constrained")
    for k, style in (("robots_sum", "o-"), ("camera", "s-"), ("router", "^-"),
                     ("physics", "v-"), ("wire", "d-"), ("leader", "x-")):
        ax[0].plot(ns, [r["cpu_pct"][k] for r in runs], style, label=k)
    ax[0].axhline(100 * (data["machine"]["nproc"] or 1), color="k", ls=":", label="all cores")
    ax[0].set(xlabel="robots", ylabel="CPU, % of one core", title="CPU per process group")
    ax[0].legend(fontsize=8)
    ax[1].plot(ns, [100 * r["missed_frac"] for r in runs], "o-", label="robots: skipped ticks")
    ax[1].plot(ns, [100 * r["missed_incl_late_frac"] for r in runs], "s--",
               label="robots: skipped + late start")
    ax[1].axhline(100 * HOLD, color="r", ls=":", label="1 % (real-time limit)")
    ax[1].set_yscale("symlog", linthresh=0.1)
    ax[1].set_ylim(bottom=0)
    ax[1].set(xlabel="robots", ylabel="% of the scheduled ticks", title="robots' control ticks")
    ax[1].legend(fontsize=8)
    for key, style, label in (("physics_steady", "v-", "physics steps (100 Hz), steady"),
                              ("camera_steady", "s-", "fixes per robot (median), steady"),
                              ("physics_startup", "v:", "physics steps, start-up"),
                              ("camera_startup", "s:", "fixes per robot, start-up")):
        field = "robot_fixes_per_s_median" if key.startswith("camera") else "per_s"
        ok = [r for r in runs if (r.get("world") or {}).get(key, {}).get(field) is not None]
        ax[3].plot([r["n_robots"] for r in ok],
                   [100 * r["world"][key][field] / r["world"][key]["expected_per_s"]
                    for r in ok], style, label=label)
    ax[3].plot([r["n_robots"] for r in runs],
               [100 * (r.get("targets") or {}).get("camera_frames_kept_min", math.nan)
                for r in runs], "s--", label="camera frames kept, worst tile")
    ax[3].axhline(100, color="k", ls=":")
    ax[3].set(xlabel="robots", ylabel="% of the nominal rate", ylim=(0, 105),
              title="world processes: rate kept")
    ax[3].legend(fontsize=8)
    for k in ("camera", "truth", "state", "cmd", "telemetry"):
        ax[2].plot(ns, [r["wire_bytes_per_s"].get(k, 0.0) / 1e3 for r in runs], "o-", label=k)
    ax[2].set(xlabel="robots", ylabel="kB/s (payload)", title="wire traffic per class")
    ax[2].legend(fontsize=8)
    fig.suptitle(f"swarm launch, generated trees, real time, cold start "
                 f"({data['duration_s'] or 'whole mission'} s), {data['machine']['nproc']} cores")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fnum(x: float | None, spec: str) -> str:
    return "–" if x is None or not math.isfinite(x) else format(x, spec)


def lat3(d: dict[str, Any]) -> str:
    """``p50 / p99 / max`` ms of an aggregated latency."""
    if not d:
        return "–"
    return f"{d['p50_ms_median']:.1f} / {d['p99_ms_max']:.1f} / {d['max_ms']:.1f}"


def report(data: dict[str, Any]) -> str:
    rows, rows2 = [], []
    for r in sorted(data["runs"], key=lambda r: r["n_robots"]):
        c = r["cpu_pct"]
        ls, lf = r["latency"]["parent_state"], r["latency"]["camera_frame_to_command"]
        om = r["other_missed"]
        rows.append([r["n_robots"], f"{r['tick_hz']:g}", f"{100 * r['missed_frac']:.2f} %",
                     f"{r['late_start_s_mean']:.2f} / {r['late_start_s_max']:.2f}",
                     f"{100 * r['waiting_frac']:.2f} %", f"{om.get('physics', '–')}",
                     f"{om.get('camera', '–')}", f"{r['cores_used_steady']:.2f}",
                     f"{r['robot_startup_cpu_s_mean']:.1f}",
                     f"{c['robot_mean']:.1f}",
                     fnum(c.get("cameras_sum", c.get("camera")), ".1f"),
                     f"{c['router']:.1f}",
                     f"{c['physics']:.1f}", f"{c['wire']:.1f}",
                     f"{r['rss_mb']['robot_mean_peak']:.0f}", f"{r['rss_total_mb'] / 1024:.2f}",
                     fnum((r.get("pss_mb") or {}).get("robot_mean"), ".0f"),
                     fnum(((r.get("pss_mb") or {}).get("total") or math.nan) / 1024, ".2f"),
                     f"{r.get('steady_window_s', math.nan):.0f}", len(r["deaths"])])
        wb = r["wire_bytes_per_s"]
        rows2.append([r["n_robots"], *(f"{wb.get(k, 0.0) / 1e3:.1f}" for k in
                                       ("state", "cmd", "telemetry", "camera", "truth")),
                      f"{sum(wb.values()) / 1e3:.1f}",
                      lat3(ls), lat3(lf),
                      f"{100 * r['reduction_mean']:.1f} %",
                      f"{r['loadavg_before'][0] if r['loadavg_before'] else '?'}"])
    t1 = md_table(["robots", "tick Hz", "skipped ticks (running)", "late start s mean / max",
                   "waiting ticks", "physics skipped",
                   "camera skipped", "cores used", "start-up CPU s/robot", "CPU %/robot",
                   "cameras %", "router %", "physics %", "wire %", "RSS MB/robot",
                   "RSS total GB", "PSS MB/robot", "PSS total GB", "steady window s",
                   "deaths"], rows)
    t2 = md_table(["robots", "state kB/s", "cmd kB/s", "telemetry kB/s", "camera kB/s",
                   "truth kB/s", "total kB/s", "parent→child ms p50/p99/max",
                   "frame→cmd ms p50/p99/max", "wire reduction", "load before"], rows2)
    rows3 = []
    for r in sorted(data["runs"], key=lambda r: r["n_robots"]):
        w = r.get("world") or {}
        if "physics_steady" not in w:
            continue
        cells = [r["n_robots"]]
        for key in ("physics_startup", "physics_steady"):
            x = w[key]
            cells.append(f"{x['per_s']:.1f} / {x['expected_per_s']:g}" if x.get("n") else "–")
        for key in ("camera_startup", "camera_steady"):
            x = w[key]
            cells.append(f"{x['robot_fixes_per_s_median']:.1f} / "
                         f"{x['robot_fixes_per_s_min']:.1f} / {x['expected_per_s']:g}"
                         if x.get("robot_fixes_per_s_median") is not None else "–")
        for key in ("physics_steady", "camera_steady"):
            x = w[key]
            cells.append(f"{x['lag_p50_ms']:.1f} / {x['lag_p99_ms']:.1f} / {x['lag_max_ms']:.1f}"
                         if x.get("n") else "–")
        rows3.append(cells)
    t3 = md_table(["robots", "physics steps/s, start-up", "physics steps/s, steady",
                   "fixes/s per robot, start-up: median / min / camera rate",
                   "fixes/s per robot, steady: median / min / camera rate",
                   "physics truth lateness ms p50/p99/max", "camera fix lateness ms "
                   "p50/p99/max"], rows3) if rows3 else ""
    a = data["analysis"]
    f = a["fits_a_plus_b_n"]
    fits = "\n".join(f"- {k}: {v[0]:.3g} + {v[1]:.3g}·N" for k, v in f.items())
    return (f"{targets_table(data)}\n\n{t1}\n\n{t2}\n\n{t3}\n\n"
            f"largest swarm holding real time once running (skipped < "
            f"{100 * a['hold_threshold']:g} % of control ticks): {a['largest_holding']} robots;"
            f" sizes failing: {a['sizes_failing']}; counting the ticks lost to late starts "
            f"too: {a.get('largest_holding_incl_startup')} robots; with physics and camera at "
            f"their rate too (steady state): {a.get('largest_holding_with_world')} robots"
            f"\n\nlinear fits over N:\n"
            f"{fits}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 16, 32, 64])
    ap.add_argument("--duration", type=float, default=None,
                    help="s of steady state wanted after the last robot started (default: "
                         "the generated scenario's whole mission)")
    ap.add_argument("--hand-camera", action="store_true",
                    help="the hand-made following camera of the earlier runs, not the "
                         "derived tiles")
    ap.add_argument("--startup-allowance", type=float, default=0.5, metavar="S",
                    help="s per robot added to the run for late starts (default 0.5: "
                         "start-up takes ~1.3 CPU s per robot, 2 cores, and the launcher's "
                         "lead is 3 + 0.3 N s)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--launch-arg", action="append", default=[], metavar="ARG",
                    help="pass ARG to swarm launch (repeatable; e.g. --launch-arg=--rt-priority "
                         "--launch-arg=10)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--stop-after-fail", type=int, default=2,
                    help="stop after this many consecutive sizes fail real time")
    ap.add_argument("--cooldown", type=float, default=15.0,
                    help="s to wait between runs (the previous run's processes wind down)")
    ap.add_argument("--out", default="scale")
    ap.add_argument("--report", action="store_true",
                    help="print the tables of the recorded results/<out>.json, no runs")
    args = ap.parse_args(argv)
    if args.report:
        data = json.loads((RESULTS / f"{args.out}.json").read_text())
        for r in data["runs"]:          # as the current code computes it
            if r.get("steady"):
                r["rss_total_mb"] = sum(v["rss_mb"] for v in r["steady"].values())
        data["analysis"] = analyse(data["runs"])
        plot(data, RESULTS / f"{args.out}.png")
        print(report(data))
        return 0
    data: dict[str, Any] = {"bench": "scale", "argv": sys.argv[1:], "machine": machine_info(),
                            "duration_s": args.duration, "runs": []}
    t0 = time.time()
    fails = 0
    for n in args.sizes:
        ok_any = False
        for k in range(args.repeat):
            if data["runs"]:
                time.sleep(args.cooldown)
            print(f"scale: launch tree of {n} robots ({args.duration or 'whole mission'} s), "
                  f"run {k + 1} "
                  f"(load {loadavg()})", file=sys.stderr, flush=True)
            r = one(n, args.duration, args.startup_allowance, args.seed + k,
                    hand_camera=args.hand_camera, extra=args.launch_arg)
            print(f"scale:   skipped {100 * r['missed_frac']:.2f} % of control ticks, "
                  f"{r['cores_used_steady']:.2f} cores in the run", file=sys.stderr, flush=True)
            data["runs"].append(r)
            ok_any |= holds(r)
        fails = 0 if ok_any else fails + 1
        if fails >= args.stop_after_fail:
            print(f"scale: {fails} sizes in a row failed real time; stopping", file=sys.stderr)
            break
    data["analysis"] = analyse(data["runs"])
    data["wall_s"] = time.time() - t0
    path = write_results(args.out, data)
    plot(data, RESULTS / f"{args.out}.png")
    print(report(data))
    print(f"wrote {path} in {data['wall_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
