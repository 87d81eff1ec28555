"""What the formation error of the disturbed scenarios is made of, and what no timing removes.

    .venv/bin/python bench/error_floor.py                       # the frontier's disturbed ones
    .venv/bin/python bench/error_floor.py --scenarios lake_gusts --period 0.1
    .venv/bin/python bench/error_floor.py --report              # print the recorded tables

A frontier compares triggers at equal error; where the error hardly changes with how often
the robots talk (a plateau), it is set by something else, and a ratio "at equal error"
says little. This runs each disturbed scenario of the frontier in the engine as shipped
and with its disturbances taken out one at a time: without the obstacles on its paths
(``obstacles_on_paths`` and ``obstacles``), without the water current
(``physics.current``), and without both, each under the same-content schedule at its
shortest period of the frontier's sweep (``periodic-plans:0.1``: as close to talking
every tick as the sweep goes) and under the predictive trigger at its defaults. The
difference between variants at the shortest period is what that disturbance costs a
formation that talks all the time: no firing rule can remove it. Errors are the engine's
true link errors ``‖Δe_l‖``: the mean over the whole run and robots (split into the
leader's followers, which no robot parent shares a current with, and the others), and the
RMS over the last 10 %. Bytes are the real encoders' (bench/engine_wire.py), per robot.

Writes ``bench/results/<--out>.json`` (default ``error_floor``): every run and the machine
block; prints the table BENCHMARKS.md §1b shows.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from _common import RESULTS, build, finish, frontier_scenario, machine_info, md_table
from engine_wire import EngineWire
from frontier import DISTURBED

from swarm.ops.summary import load_summary

VARIANTS = ("as shipped", "no obstacles", "no current", "neither")


def without(raw: dict[str, Any], variant: str) -> dict[str, Any] | None:
    """A copy of the scenario mapping with the variant's disturbances taken out; None
    when the scenario has none of them to take out (the row would repeat "as shipped")."""
    out = copy.deepcopy(raw)
    rocks = bool(out.get("obstacles_on_paths") or out.get("obstacles"))
    current = bool((out.get("physics") or {}).get("current"))
    if variant in ("no obstacles", "neither"):
        if not rocks:
            return None
        out.pop("obstacles_on_paths", None)
        out.pop("obstacles", None)
    if variant in ("no current", "neither"):
        if not current:
            return None
        out["physics"].pop("current")
    return out


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """One engine run (in a worker process): its errors, split by robot kind, and bytes."""
    from simulator.engine import Engine

    sc = build(task["raw"])
    eng = Engine(sc, task["trigger"], seed=0, noise=False)
    meter = EngineWire(eng)
    t0 = time.perf_counter()
    summary = load_summary(eng.run(None).summary)
    errs = np.array(eng.err_hist)                        # (ticks, robots), eng.ids order
    leader = sc.leader.id
    first = np.array([eng.ctrl[rid].parent_id == leader for rid in eng.ids])
    return {"scenario": task["scenario"], "variant": task["variant"],
            "trigger": task["trigger"],
            "err_run_mean_m": float(errs.mean()),
            "err_run_mean_followers_m": float(errs[:, first].mean()),
            "err_run_mean_others_m": float(errs[:, ~first].mean()) if (~first).any() else None,
            # the frontier's own last-10 % error (bench/frontier.py run_point)
            "err_last10_m": float(np.mean([r.rms_error_last10pct_m
                                           for r in summary.robots.values()])),
            "link_bytes_per_robot": meter.summary()["link_bytes_per_robot"],
            "failures": [f.reason for f in summary.failures],
            "wall_s": time.perf_counter() - t0}


def tasks(scenarios: list[str], period: float) -> list[dict[str, Any]]:
    """Every run: scenario × variant (those that apply) × {periodic-plans, predictive}."""
    out = []
    for name in scenarios:
        raw, _ = frontier_scenario(name)
        for variant in VARIANTS:
            v = raw if variant == "as shipped" else without(raw, variant)
            if v is None:
                continue
            for trigger in (f"periodic-plans:{period:g}", "predictive"):
                out.append({"scenario": name, "variant": variant, "trigger": trigger,
                            "raw": v})
    return out


def report(data: dict[str, Any]) -> str:
    """Per scenario and variant: each trigger's whole-run error (followers / others),
    last-10 % error and bytes."""
    rows = []
    by = {(r["scenario"], r["variant"], r["trigger"].split(":")[0]): r for r in data["runs"]}
    for name in dict.fromkeys(r["scenario"] for r in data["runs"]):
        for variant in VARIANTS:
            per, pred = by.get((name, variant, "periodic-plans")), by.get(
                (name, variant, "predictive"))
            if per is None or pred is None:
                continue

            def cell(r: dict[str, Any]) -> str:
                others = r["err_run_mean_others_m"]
                split = (f" ({1e3 * r['err_run_mean_followers_m']:.1f} / "
                         f"{1e3 * others:.1f})" if others is not None else "")
                flag = "" if not r["failures"] else f", FAIL ({len(r['failures'])})"
                return f"{1e3 * r['err_run_mean_m']:.1f}{split}{flag}"

            rows.append([name, variant, cell(per), f"{1e3 * per['err_last10_m']:.1f}",
                         f"{per['link_bytes_per_robot'] / 1e3:.1f}", cell(pred),
                         f"{1e3 * pred['err_last10_m']:.1f}",
                         f"{pred['link_bytes_per_robot'] / 1e3:.1f}"])
    p = f"periodic-plans:{data['period']:g}"
    return md_table(["scenario", "disturbances", f"{p}: whole-run mean error, mm "
                     "(leader's followers / others)", "last-10 % RMS, mm", "kB per robot",
                     "predictive: whole-run mean error, mm (followers / others)",
                     "last-10 % RMS, mm", "kB per robot"], rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", nargs="+", default=list(DISTURBED))
    ap.add_argument("--period", type=float, default=0.1,
                    help="the same-content schedule's period, s (default 0.1: the "
                         "frontier's shortest)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="error_floor")
    ap.add_argument("--report", action="store_true", help="print the recorded result")
    args = ap.parse_args(argv)
    if args.report:
        print(report(json.loads((RESULTS / f"{args.out}.json").read_text())))
        return 0
    info = machine_info()
    todo = tasks(args.scenarios, args.period)
    with ProcessPoolExecutor(args.jobs) as ex:
        runs = list(ex.map(run_one, todo))
    return finish(args.out, {"benchmark": "error floor: the disturbances taken out one at "
                             "a time", "machine": info, "period": args.period,
                             "runs": runs}, report)


if __name__ == "__main__":
    sys.exit(main())
