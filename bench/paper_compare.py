"""The paper's driving-frequency reductions beside this project's, in-process and on the wire.

Paper (docs/MATH.md §9): 98.1 %, 98.0 %, 97.8 % (simulation, robots 1-3); 87.2 %, 84.1 % (pool
experiment, robots 1-2). This project, for ``paper_sim`` and ``paper_pool``:

- in-process engine, noise off and ``--noise`` on: ``1 − updates / ticks``;
- multi-process, ``swarm launch SCENARIO --headless`` (real time, every robot its own
  process, counted by the wire monitor), camera noise on and ``--no-camera-noise``:
  ``1 − (state + cmd messages) / (2 × control ticks)``.

    .venv/bin/python bench/paper_compare.py              # ~4 min of launched runs
    .venv/bin/python bench/paper_compare.py --repeat 3   # launched runs 3 times each
    .venv/bin/python bench/paper_compare.py --no-launch  # in-process only (seconds)

Writes ``bench/results/paper_compare.json``, prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (
    RESULTS,
    build,
    launch,
    loadavg,
    machine_info,
    md_table,
    raw_scenario,
    write_results,
)

from swarm.ops.summary import load_summary

PAPER = {"paper_sim": {"1": 0.981, "2": 0.980, "3": 0.978},
         "paper_pool": {"1": 0.872, "2": 0.841}}

COLUMNS = [("inproc", "in-process, noise off"), ("inproc_noise", "in-process, noise on"),
           ("launch_noise", "launched, camera noise on"),
           ("launch_clean", "launched, --no-camera-noise")]


def in_process(name: str, noise: bool, seed: int) -> dict[str, Any]:
    from simulator.engine import Engine

    sc = build(raw_scenario(name))
    s = load_summary(Engine(sc, "event", seed=seed, noise=noise).run().summary)
    return {"robots": {rid: {"reduction": r.reduction, "updates": r.updates,
                             "ticks": r.ticks, "err_last10_m": r.rms_error_last10pct_m}
                       for rid, r in s.robots.items()},
            "collisions": s.collisions, "wall_s": s.wall_s}


def launched(name: str, camera_noise: bool, seed: int) -> dict[str, Any]:
    run = launch(name, trigger="event", camera_noise=camera_noise, seed=seed, timeout=600)
    s = run.summary
    return {"robots": {rid: {"reduction": r.reduction,
                             "update_reduction": r.update_reduction,
                             "state_msgs": r.state_msgs, "cmd_msgs": r.cmd_msgs,
                             "own_state_msgs": r.own_state_msgs,
                             "own_cmd_msgs": r.own_cmd_msgs, "ticks": r.ticks,
                             "missed_ticks": r.missed_ticks,
                             "err_last10_m": r.rms_error_last10pct_m}
                       for rid, r in s.robots.items()},
            "collisions": s.collisions, "deaths": s.deaths, "wall_s": s.wall_s,
            "exit_code": run.bench["exit_code"], "loadavg_before": run.bench["loadavg_before"],
            "loadavg_after": run.bench["loadavg_after"], "logdir": run.logdir}


def agg(runs: list[dict[str, Any]], rid: str, key: str) -> tuple[float, float, float]:
    xs = [r["robots"][rid][key] for r in runs if rid in r["robots"]]
    return (float(np.mean(xs)), float(np.min(xs)), float(np.max(xs))) if xs else (
        float("nan"),) * 3


def cell(runs: list[dict[str, Any]], rid: str, key: str, scale: float = 100.0,
         spec: str = ".1f", unit: str = " %") -> str:
    if not runs:
        return "–"
    mean, lo, hi = agg(runs, rid, key)
    if len(runs) == 1:
        return f"{scale * mean:{spec}}{unit}"
    return f"{scale * mean:{spec}}{unit} ({scale * lo:{spec}}–{scale * hi:{spec}})"


def report(data: dict[str, Any]) -> str:
    cols = [c for c, _ in COLUMNS if any(data["scenarios"][s].get(c)
                                         for s in data["scenarios"])]
    heads = dict(COLUMNS)
    rows, erows = [], []
    for name, sd in data["scenarios"].items():
        for rid, paper in PAPER[name].items():
            rows.append([name, rid, f"{100 * paper:.1f} %",
                         *(cell(sd.get(c, []), rid, "reduction") for c in cols)])
            erows.append([name, rid, *(cell(sd.get(c, []), rid, "err_last10_m", 1.0, ".4f", "")
                                       for c in cols)])
    out = [md_table(["scenario", "robot", "paper", *(heads[c] for c in cols)], rows), "",
           "RMS formation error over the last 10 % of the run (m), same runs:", "",
           md_table(["scenario", "robot", *(heads[c] for c in cols)], erows)]
    extra = []
    for name, sd in data["scenarios"].items():
        for c in ("launch_noise", "launch_clean"):
            for k, r in enumerate(sd.get(c, [])):
                missed = sum(x["missed_ticks"] for x in r["robots"].values())
                ticks = sum(x["ticks"] for x in r["robots"].values())
                own_ok = all(x["state_msgs"] == x["own_state_msgs"]
                             and x["cmd_msgs"] == x["own_cmd_msgs"] for x in r["robots"].values())
                extra.append(f"- {name} {heads[c]} run {k + 1}: collisions {r['collisions']}, "
                             f"skipped ticks {missed} ({100 * missed / ticks:.2f} %), "
                             f"wire counts = robots' own counters: "
                             f"{'yes' if own_ok else 'NO'}, deaths {len(r['deaths'])}, "
                             f"load {r['loadavg_before']} → {r['loadavg_after']}")
    return "\n".join(out + (["", *extra] if extra else []))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="launched runs per configuration")
    ap.add_argument("--no-launch", action="store_true", help="in-process only")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--report", action="store_true",
                    help="print the tables of the recorded results/paper_compare.json, no runs")
    args = ap.parse_args(argv)
    if args.report:
        print(report(json.loads((RESULTS / "paper_compare.json").read_text())))
        return 0
    data: dict[str, Any] = {"bench": "paper_compare", "argv": sys.argv[1:], "paper": PAPER,
                            "repeat": args.repeat, "machine": machine_info(), "scenarios": {}}
    t0 = time.time()
    for name in PAPER:
        sd: dict[str, Any] = {}
        sd["inproc"] = [in_process(name, False, args.seed)]
        sd["inproc_noise"] = [in_process(name, True, args.seed)]
        if not args.no_launch:
            for col, noise in (("launch_noise", True), ("launch_clean", False)):
                sd[col] = []
                for k in range(args.repeat):
                    print(f"paper_compare: launch {name} camera_noise={noise} run {k + 1} "
                          f"(load {loadavg()})", file=sys.stderr, flush=True)
                    sd[col].append(launched(name, noise, args.seed + k))
        data["scenarios"][name] = sd
    data["wall_s"] = time.time() - t0
    path = write_results("paper_compare" if not args.no_launch else "paper_compare_inproc",
                         data)
    print(report(data))
    print(f"wrote {path} in {data['wall_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
