"""What the safety filter and the current observer cost the engine, µs per robot-tick.

Times (CPU time of the process, which a loaded machine distorts less than wall time)
``Engine.run`` (no trace, no noise, event trigger) of paper_sim (3 robots, 100 Hz)
and of a generated 10-robot tree (20 Hz), for three variants, in one run and
interleaved (round-robin, best of ``--rounds``), so the load of a shared machine hits
all three alike:

* ``before``: the source tree given with ``--before`` (the revision before the safety
  work), imported through ``PYTHONPATH``;
* ``safety off``: this tree with ``--no-safety`` semantics (``Scenario.without_safety``);
* ``safety on``: this tree, the default.

    git archive ae7d018 | (mkdir -p /tmp/before && tar -x -C /tmp/before)
    .venv/bin/python bench/safety_cost.py --before /tmp/before

Writes ``bench/results/safety_cost.json`` and prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from _common import ROOT, loadavg, machine_info, md_table, write_results

CHILD = r"""
import json, sys, time
from simulator.engine import Engine
from swarm.config.scenario import load_scenario
from swarm.config.generate import generate_tree
safety = sys.argv[1]
cases = {"paper_sim": load_scenario("paper_sim"), "tree10": generate_tree(10, seed=0)}
out = {}
for name, sc in cases.items():
    if safety == "off":
        sc = sc.without_safety()
    e = Engine(sc, "event")
    t0 = time.process_time()
    e.run()
    cpu = time.process_time() - t0
    ticks = sum(c.counters.ticks for c in e.ctrl.values())
    out[name] = cpu / ticks * 1e6
print(json.dumps(out))
"""


def one(variant: str, before: Path) -> dict[str, float]:
    env = dict(os.environ)
    if variant == "before":
        env["PYTHONPATH"] = str(before)
        arg = "on"
    else:
        env["PYTHONPATH"] = str(ROOT)
        arg = variant.split()[-1]
    out = subprocess.run([sys.executable, "-c", CHILD, arg], env=env, check=True,
                         capture_output=True, text=True, cwd="/", timeout=600).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, required=True,
                    help="source tree of the revision before the safety filter")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    variants = ["before", "safety off", "safety on"]
    load0 = loadavg()
    samples: dict[str, list[dict[str, float]]] = {v: [] for v in variants}
    for _ in range(args.rounds):
        for v in variants:
            samples[v].append(one(v, args.before))
    best = {v: {c: min(s[c] for s in samples[v]) for c in samples[v][0]} for v in variants}
    info = machine_info()
    info["loadavg_start"], info["loadavg_end"] = load0, loadavg()
    write_results("safety_cost", {
        "benchmark": "engine µs per robot-tick: before / safety off / safety on",
        "command": f"python bench/safety_cost.py --before {args.before} --rounds "
                   f"{args.rounds}",
        "machine": info, "samples_us": samples, "best_us": best})
    cases = list(best["before"])
    rows = []
    for c in cases:
        b = best["before"][c]
        rows.append([c, f"{b:.1f}", f"{best['safety off'][c]:.1f}",
                     f"{best['safety on'][c]:.1f}",
                     f"{100 * (best['safety on'][c] / b - 1):+.0f} %"])
    print(md_table(["case", "before (µs/robot-tick)", "safety off", "safety on",
                    "on vs before"], rows))


if __name__ == "__main__":
    main()
