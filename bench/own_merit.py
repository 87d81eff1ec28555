"""The predictive trigger against the same content on a fixed period (``periodic-plans:S``).

For each scenario, ``periodic-plans:S`` over a grid of periods and the predictive trigger
(defaults, and variants given as ``trigger.predictive`` overrides) run in the engine;
for each predictive point, the bytes periodic-plans needs to reach the same error,
interpolated log-linearly between the two grid periods around it, over the predictive
point's bytes (> 1: the trigger saves). Errors: the engine's true formation error
``‖Δe_l‖``, its mean over the whole run and over robots, and the RMS over the last 10 %.
Bytes: the robots' state and command messages as the real encoders write them
(swarm/net/messages.py), without telemetry, liveliness or framing. "not reached": no
period of the grid reaches the error.

    nice -n 19 .venv/bin/python bench/own_merit.py paper_sim lagoon crossing \\
        narrow_passage paper_pool --noise 0 1 --variant '{}' \\
        --variant '{"pred_filter_s": 0.5}' --name own_merit

writes ``bench/results/<name>.json`` (every run, the ratios, the machine block).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import engine_messages, write_results

from simulator.engine import Engine
from swarm.config.scenario import load_scenario
from swarm.net.messages import Command, RobotState
from swarm.ops.summary import load_summary

PERIODS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)


def run(scenario: str, trigger: str, noise: bool, overrides: dict[str, Any] | None = None,
        seed: int = 0) -> dict[str, Any]:
    """One engine run: messages and bytes per robot, whole-run and last-10 % error."""
    sc = load_scenario(scenario)
    if overrides:
        sc = replace(sc, trigger=replace(sc.trigger, predictive=replace(
            sc.trigger.predictive, **overrides)))
    eng = Engine(sc, trigger, seed, noise=noise)
    nbytes = [0]
    for rid, c in eng.ctrl.items():
        def counted(t: float, p: Any, *a: Any, _step: Any = c.step, _id: int = rid,
                    **k: Any) -> Any:
            d = _step(t, p, *a, **k)
            if d.publish:
                nbytes[0] += len(RobotState(_id, 1, t, d.p_broadcast(p), tuple(d.u_broadcast),
                                            d.A, d.B, int(d.avoidance), 1,
                                            d.plan or None).encode())
            if d.command_changed:
                nbytes[0] += len(Command(_id, 1, t, tuple(d.u), d.cmd_plan or None).encode())
            return d
        c.step = counted                                   # type: ignore[method-assign]
    res = eng.run()
    err = np.array(eng.err_hist)
    n, robots = err.shape
    summary = load_summary(res.summary)
    return {"trigger": trigger, "overrides": overrides or {},
            "messages": sum(engine_messages(r) for r in summary.robots.values()) / robots,
            "bytes": nbytes[0] / robots, "whole_mm": float(err.mean()) * 1e3,
            "last10_mm": float(np.sqrt((err[int(0.9 * n):] ** 2).mean())) * 1e3,
            "failures": len(summary.failures)}


def bytes_at(grid: list[dict[str, Any]], key: str, err: float) -> float | None:
    """periodic-plans' bytes at error ``err`` (log-linear between grid periods), or None
    when no period reaches it. The grid is read from the shortest period up; the first
    pair that brackets ``err`` counts (the cheapest schedule reaching it)."""
    pts = sorted(grid, key=lambda g: -g["bytes"])          # dearest (shortest S) first
    best = None
    for a, b in itertools.pairwise(pts):
        ea, eb = a[key], b[key]
        if ea <= err <= eb or eb <= err <= ea:
            if ea == eb:
                x = b["bytes"]
            else:
                f = (math.log(err) - math.log(ea)) / (math.log(eb) - math.log(ea))
                x = math.exp(math.log(a["bytes"]) + f * (math.log(b["bytes"]) -
                                                         math.log(a["bytes"])))
            best = x if best is None else min(best, x)
    reached = [g["bytes"] for g in pts if g[key] <= err]
    if reached:
        best = min(reached) if best is None else min(best, min(reached))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--noise", nargs="+", type=int, default=[0], choices=(0, 1),
                    help="localization noise off (0) and/or on (1)")
    ap.add_argument("--variant", action="append", default=None,
                    help="trigger.predictive overrides as JSON (repeatable; default: {})")
    ap.add_argument("--name", default=None, help="write bench/results/NAME.json")
    args = ap.parse_args()
    variants = [json.loads(v) for v in (args.variant or ["{}"])]
    out = []
    for scn, noise in ((s, bool(n)) for n in args.noise for s in args.scenarios):
        grid = [run(scn, f"periodic-plans:{s}", noise) for s in PERIODS]
        for g in grid:
            print(f"{scn:14s} noise={int(noise)} {g['trigger']:22s} msgs "
                  f"{g['messages']:7.1f} bytes {g['bytes']:8.0f} whole {g['whole_mm']:7.2f} "
                  f"last10 {g['last10_mm']:7.2f}",
                  flush=True)
        for v in variants:
            p = run(scn, "predictive", noise, v)
            ratios = {}
            for key in ("whole_mm", "last10_mm"):
                x = bytes_at(grid, key, p[key])
                ratios[key] = None if x is None else x / p["bytes"]
            p["ratio_vs_periodic_plans"] = ratios
            fmt = {k: "not reached" if r is None else f"{r:.2f}x" for k, r in ratios.items()}
            print(f"{scn:14s} noise={int(noise)} predictive {json.dumps(v):28s} msgs "
                  f"{p['messages']:7.1f} bytes {p['bytes']:8.0f} whole {p['whole_mm']:7.2f} "
                  f"last10 {p['last10_mm']:7.2f}"
                  f"  periodic-plans/predictive bytes at equal whole {fmt['whole_mm']}, "
                  f"last10 {fmt['last10_mm']}", flush=True)
            out.append({"scenario": scn, "noise": noise, "grid": grid, **p})
    if args.name:
        write_results(args.name, {"command": " ".join(["bench/own_merit.py", *sys.argv[1:]]),
                                  "periods": PERIODS, "rows": out})


if __name__ == "__main__":
    main()
