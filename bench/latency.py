"""Latency on the embedded router, and CPU and memory per process, from launched runs.

Each configuration is one ``swarm launch SCENARIO --headless --trigger T`` (real time,
camera noise on). Every robot measures, against the shared clock, and prints in its
``SUMMARY`` line (``<logdir>/robotN.log``):

- ``parent_state``: from the tick its parent published a state at to this robot's
  reception of it (Zenoh publish → router → subscriber callback);
- ``camera_frame_to_command``: from a camera frame's instant (the truth the camera
  rendered) to the command this robot published using that frame's fix. It includes the
  wait for the robot's next control tick: frames are taken on tick instants, so a fix
  reaches the robot just after the tick of its own instant and is used one tick later.

``--trigger continuous`` on ``paper_pool`` makes every tick produce a command (so every
frame is timed); the event trigger shows what the robots see in the real mode. The
launcher samples each child's CPU time and RSS from /proc once a second.

    .venv/bin/python bench/latency.py                 # 4 runs, ~4 min
    .venv/bin/python bench/latency.py --configs paper_pool:continuous --repeat 3

Writes ``bench/results/latency.json``, prints markdown tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (
    RESULTS,
    all_summaries,
    finish,
    launch,
    loadavg,
    machine_info,
    md_table,
    steady_usage,
)

DEFAULT = ["paper_pool:continuous", "paper_pool:event", "paper_sim:continuous",
           "paper_sim:event"]


def one(scenario: str, trigger: str, seed: int, duration: float | None) -> dict[str, Any]:
    run = launch(scenario, trigger=trigger, seed=seed, duration=duration, timeout=600)
    s = run.summary
    robots = {}
    for rid, r in s.robots.items():
        own = run.robot_logs.get(rid, {})
        robots[rid] = {"latency": own.get("latency", {}), "missed_ticks": r.missed_ticks,
                       "executed_ticks": r.executed_ticks, "state_msgs": r.state_msgs,
                       "cmd_msgs": r.cmd_msgs, "fixes": own.get("fixes")}
    epoch = all_summaries(run.logdir).get("physics", {}).get("epoch")
    # steady state: from 2 s after the swarm's t = 0 to 1 s before its end (imports and
    # session set-up excluded), from the script's own /proc samples
    steady = (steady_usage(run.samples, epoch + 2.0, epoch + s.duration_s - 1.0)
              if epoch else {})
    return {"scenario": scenario, "trigger": trigger, "seed": seed,
            "duration_s": s.duration_s, "tick_hz": s.tick_hz, "wall_s": s.wall_s,
            "robots": robots, "processes": s.processes, "steady": steady,
            "wire": s.wire,
            "collisions": s.collisions, "deaths": s.deaths,
            "loadavg_before": run.bench["loadavg_before"],
            "loadavg_after": run.bench["loadavg_after"], "logdir": run.logdir}


def lat(d: dict[str, Any]) -> list[str]:
    if not d or not d.get("n"):
        return ["0", "–", "–", "–"]
    return [str(d["n"]), f"{d['p50_ms']:.1f}", f"{d['p99_ms']:.1f}", f"{d['max_ms']:.1f}"]


def report(data: dict[str, Any]) -> str:
    rows, prow = [], []
    for run in data["runs"]:
        tag = f"{run['scenario']} {run['trigger']}"
        for rid, r in run["robots"].items():
            L = r["latency"]
            rows.append([tag, rid, *lat(L.get("parent_state", {})),
                         *lat(L.get("camera_frame_to_command", {})),
                         f"{r['missed_ticks']}/{r['executed_ticks']}"])
        steady = run.get("steady", {})
        for name, p in run["processes"].items():
            if "cpu_s" not in p:
                continue
            st = steady.get(name, {})
            # RSS 0: the last sample caught the process exiting (no VmRSS in /proc)
            prow.append([tag, name, f"{p['cpu_s']:.2f}",
                         f"{st['startup_cpu_s']:.2f}" if st else "–",
                         f"{st['cpu_pct']:.1f} %" if st else "–",
                         f"{p['peak_rss_mb']:.0f}" if p["peak_rss_mb"] else "–",
                         f"{st['pss_mb']:.0f}" if st and st.get("pss_mb") else "–"])
    t1 = md_table(["run", "robot", "parent→child n", "p50 ms", "p99 ms", "max ms",
                   "frame→cmd n", "p50 ms", "p99 ms", "max ms", "missed ticks"], rows)
    t2 = md_table(["run", "process", "CPU s, whole life", "CPU s at t = 2 s (start-up)",
                   "CPU % of one core, steady", "peak RSS MB", "PSS MB"], prow)
    loads = "\n".join(f"- {r['scenario']} {r['trigger']}: {r['duration_s']:.1f} s at "
                      f"{r['tick_hz']:g} Hz, load {r['loadavg_before']} → {r['loadavg_after']}"
                      f", collisions {r['collisions']}, deaths {len(r['deaths'])}"
                      for r in data["runs"])
    return (f"{t1}\n\nCPU and memory per process (steady: from t = 2 s to 1 s before the "
            f"end):\n\n{t2}\n\n{loads}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", nargs="+", default=DEFAULT, metavar="SCENARIO:TRIGGER")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--duration", type=float, default=None, help="simulated s (default: mission)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="latency")
    ap.add_argument("--report", action="store_true",
                    help="print the tables of the recorded results/<out>.json, no runs")
    args = ap.parse_args(argv)
    if args.report:
        print(report(json.loads((RESULTS / f"{args.out}.json").read_text())))
        return 0
    data: dict[str, Any] = {"bench": "latency", "argv": sys.argv[1:], "machine": machine_info(),
                            "runs": []}
    t0 = time.time()
    for k in range(args.repeat):
        for cfg in args.configs:
            scenario, _, trigger = cfg.partition(":")
            print(f"latency: launch {scenario} --trigger {trigger or 'event'} (load "
                  f"{loadavg()})", file=sys.stderr, flush=True)
            data["runs"].append(one(scenario, trigger or "event", args.seed + k, args.duration))
    data["wall_s"] = time.time() - t0
    return finish(args.out, data, report, f" in {data['wall_s']:.0f} s")


if __name__ == "__main__":
    sys.exit(main())
