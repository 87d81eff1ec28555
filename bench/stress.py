"""Stress benchmark of the safety filter: random trees with spheres ON robots' paths.

For each size (6 and 24 robots) and seed, :func:`swarm.config.generate.generate_tree`
builds a random tree; its two beside-the-path spheres are replaced by three spheres
(radius 0.2 m) placed *on* robots' nominal paths, 0–0.15 m off them (what issue 12's
reporter tried). Every scenario runs in the in-process engine under each trigger, with
the safety filter and current rejection on (the default) and off (``--no-safety``, the
paper's controller: the artificial potential field alone), and under each condition:
``plain`` (exact positions, still water), ``noise`` (the engine's localization noise:
the scenario's 1 cm fixes at 10 Hz through each robot's Kalman filter) and ``current``
(a steady 3 cm/s current across the path, ``bench._common.CROSS_CURRENT``). Per run it
records the run's **verdict** (``failures``: a robot that did not run control or ended
above the tolerance, swarm/ops/verdict.py), contacts (onsets), the smallest clearance,
the control updates (events + avoidance ticks, the messages a robot sends), commands,
the RMS formation error over the last 10 % and the filter's interventions and
infeasible solves. The table puts the runs that pass their verdict beside those with a
contact, per condition: a contact-free run whose robots did not converge is not a
success.

    .venv/bin/python bench/stress.py                       # 6 and 24 robots, 100 seeds
    .venv/bin/python bench/stress.py --sizes 6 --seeds 10  # a quick look

Writes ``bench/results/stress.json`` and prints a markdown table (BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import msgspec
import numpy as np
from _common import (
    CROSS_CURRENT,
    RECORDED_TREES,
    loadavg,
    machine_info,
    md_table,
    with_current,
    write_results,
)

from simulator.engine import Engine
from swarm.config.generate import LEADER_SPEED, PATH_TIME, generate_tree
from swarm.config.scenario import Scenario, parse_scenario
from swarm.control.trigger import parse_policy
from swarm.errors import ConfigError
from swarm.ops.summary import load_summary

SPHERES = 3
RADIUS = 0.2
OFF_PATH = (0.0, 0.15)      # m, centre of a sphere to the nominal path of its robot
FROM_START = 1.0            # m, least distance of a sphere's centre to any initial position
APART = 1.0                 # m between sphere centres
CONDITIONS = ("plain", "noise", "current")
"""``plain``: exact positions, still water; ``noise``: the engine's localization noise;
``current``: a steady :data:`CROSS_CURRENT`."""


def on_path_scenario(n_robots: int, seed: int, condition: str = "plain") -> Scenario:
    """``generate_tree(n_robots, seed)`` with three spheres on robots' nominal paths (and
    the steady current of ``condition == "current"``)."""
    base = generate_tree(n_robots, seed, top_view_spacing=RECORDED_TREES)   # as recorded
    raw = dict(base.raw)
    rng = np.random.default_rng(10_000 + seed)
    offsets = base.desired_offsets()
    desired = np.array([offsets[r.id] for r in base.robots])
    initial = np.array([r.initial for r in base.robots])
    length = LEADER_SPEED * PATH_TIME
    spheres: list[dict[str, Any]] = []
    centres: list[np.ndarray] = []
    for k in range(SPHERES):
        for _ in range(2000):
            row = int(rng.integers(len(desired)))
            along = rng.uniform(0.2, 0.9) * length
            phi = rng.uniform(0.0, 2.0 * math.pi)
            side = np.array([0.0, math.cos(phi), math.sin(phi)]) * rng.uniform(*OFF_PATH)
            c = desired[row] + np.array([along, 0.0, 0.0]) + side
            if (np.linalg.norm(initial - c, axis=1).min() >= FROM_START
                    and all(np.linalg.norm(c - o) >= APART for o in centres)):
                break
        else:
            continue
        centres.append(c)
        spheres.append({"name": f"sphere_{k}", "type": "sphere",
                        "center": [float(v) for v in c], "radius": RADIUS})
    raw["obstacles"] = spheres
    raw["name"] = f"stress{n_robots}"
    if condition == "current":
        raw = with_current(raw, CROSS_CURRENT)
    return parse_scenario(raw, source=f"<stress({n_robots}, seed={seed}, {condition})>")


def one_run(job: tuple[int, int, str, bool, str]) -> dict[str, Any]:
    """One engine run: a size, a seed, a trigger, safety on or off, a condition."""
    n, seed, trigger, safety, condition = job
    if condition not in CONDITIONS:
        raise ValueError(f"condition: expected one of {CONDITIONS}, got {condition!r}")
    sc = on_path_scenario(n, seed, condition)
    if not safety:
        sc = sc.without_safety()
    engine = Engine(sc, trigger, seed=seed, noise=condition == "noise")
    t0 = time.perf_counter()
    s = load_summary(engine.run().summary)
    wall = time.perf_counter() - t0
    rs = s.robots.values()
    v = s.violations                  # typed (swarm/ops/summary.py Violations)
    contacts = msgspec.to_builtins(v.contacts or [])
    clear = [c for c in (v.min_clearance_m or {}).values() if c is not None]
    return {
        "robots": n, "seed": seed, "trigger": trigger, "safety": safety,
        "condition": condition,
        "failures": [f.reason for f in s.failures],
        "passed": not s.failures,
        "contacts": s.collisions,
        "robot_robot_contacts": sum(1 for c in contacts if c["b"].startswith("robot")),
        "first_contact": contacts[0] if contacts else None,
        "min_clearance_m": min(clear) if clear else None,
        "updates": sum(r.updates for r in rs),
        "commands": sum(engine.ctrl[int(k)].counters.commands for k in s.robots),
        "ticks": sum(r.ticks for r in rs),
        "rms_mean_m": float(np.mean([r.rms_error_last10pct_m for r in rs])),
        "rms_max_m": float(np.max([r.rms_error_last10pct_m for r in rs])),
        "interventions": s.safety.interventions,
        "infeasible": s.safety.infeasible,
        "wall_s": wall,
    }


def aggregate(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (size, trigger, safety, condition): runs passing their verdict, runs with a
    contact, runs passing without a contact, contacts, clearance, messages, RMS."""
    out = []

    def key(r: dict[str, Any]) -> tuple[int, str, bool, str]:
        return r["robots"], r["trigger"], r["safety"], r.get("condition", "plain")

    keys = sorted({key(r) for r in runs},
                  key=lambda k: (k[0], k[1], not k[2], CONDITIONS.index(k[3])))
    for n, trig, safety, cond in keys:
        rr = [r for r in runs if key(r) == (n, trig, safety, cond)]
        clear = [r["min_clearance_m"] for r in rr if r["min_clearance_m"] is not None]
        out.append({
            "robots": n, "trigger": trig, "safety": safety, "condition": cond, "runs": len(rr),
            "runs_passing": sum(r["passed"] for r in rr),
            "runs_passing_without_contact": sum(r["passed"] and r["contacts"] == 0
                                                for r in rr),
            "runs_with_contact": sum(r["contacts"] > 0 for r in rr),
            "contacts": sum(r["contacts"] for r in rr),
            "robot_robot_contacts": sum(r["robot_robot_contacts"] for r in rr),
            "min_clearance_m": min(clear) if clear else None,
            "median_min_clearance_m": float(np.median(clear)) if clear else None,
            "updates_per_robot": float(np.mean([r["updates"] / r["robots"] for r in rr])),
            "commands_per_robot": float(np.mean([r["commands"] / r["robots"] for r in rr])),
            "reduction": 1.0 - sum(r["updates"] for r in rr) / sum(r["ticks"] for r in rr),
            "rms_mean_m": float(np.mean([r["rms_mean_m"] for r in rr])),
            "rms_max_m": float(np.max([r["rms_max_m"] for r in rr])),
            "interventions": sum(r["interventions"] for r in rr),
            "infeasible": sum(r["infeasible"] for r in rr),
            "wall_s": sum(r["wall_s"] for r in rr),
        })
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[6, 24])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--triggers", nargs="+", default=["event", "predictive", "continuous"],
                    help="triggers the engine does not know are skipped (and said so)")
    ap.add_argument("--conditions", nargs="+", default=list(CONDITIONS), choices=CONDITIONS,
                    help="plain, noise (localization noise), current (3 cm/s across)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="stress")
    args = ap.parse_args()
    triggers = []
    for t in args.triggers:
        try:
            parse_policy(t)
            triggers.append(t)
        except ConfigError:
            print(f"stress: trigger {t!r} not in this tree, skipped")
    jobs = [(n, seed, t, safety, cond) for n in args.sizes for seed in range(args.seeds)
            for t in triggers for safety in (True, False) for cond in args.conditions]
    load0 = loadavg()
    t0 = time.time()
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(one_run, jobs, chunksize=4))
    rows = aggregate(runs)
    info = machine_info()
    info["loadavg_start"] = load0
    info["loadavg_end"] = loadavg()
    write_results(args.out, {
        "benchmark": "safety stress: random trees, 3 spheres on robots' paths",
        "command": "python bench/stress.py " + " ".join(
            f"--{k} {' '.join(map(str, v)) if isinstance(v, list) else v}"
            for k, v in vars(args).items()),
        "machine": info, "elapsed_s": time.time() - t0,
        "summary": rows, "runs": runs,
    })

    print(report(rows))


def report(rows: list[dict[str, Any]]) -> str:
    """The verdict table (per condition: runs passing, with a contact, passing without
    one) and the detailed table."""

    def f(x: float | None, fmt: str) -> str:
        return "–" if x is None else format(x, fmt)

    conds = [c for c in CONDITIONS if any(r["condition"] == c for r in rows)]
    groups = sorted({(r["robots"], r["trigger"], r["safety"]) for r in rows},
                    key=lambda k: (k[0], k[1], not k[2]))
    verdict = []
    for n, trig, safety in groups:
        cells: list[Any] = [n, trig, "on" if safety else "off"]
        for c in conds:
            r = next((r for r in rows if (r["robots"], r["trigger"], r["safety"],
                                          r["condition"]) == (n, trig, safety, c)), None)
            cells.append("–" if r is None else
                         f"{r['runs_passing']}/{r['runs']} pass, {r['runs_with_contact']} "
                         f"with a contact, {r['runs_passing_without_contact']} both")
        verdict.append(cells)
    head = md_table(["robots", "trigger", "safety",
                     *(f"{c}: verdict passed, contact, passed without contact" for c in conds)],
                    verdict)
    detail = md_table(
        ["robots", "trigger", "safety", "condition", "runs", "runs passing the verdict",
         "runs with a contact", "contacts (robot–robot)",
         "min clearance (m)", "updates / robot", "commands / robot", "reduction",
         "RMS mean / max (m)", "interventions", "infeasible"],
        [[r["robots"], r["trigger"], "on" if r["safety"] else "off", r["condition"], r["runs"],
          r["runs_passing"], r["runs_with_contact"],
          f"{r['contacts']} ({r['robot_robot_contacts']})",
          f(r["min_clearance_m"], ".3f"), f"{r['updates_per_robot']:.0f}",
          f"{r['commands_per_robot']:.0f}", f"{100 * r['reduction']:.1f} %",
          f"{r['rms_mean_m']:.3f} / {r['rms_max_m']:.3f}", r["interventions"],
          r["infeasible"]] for r in rows])
    return head + "\n\n" + detail


if __name__ == "__main__":
    main()
