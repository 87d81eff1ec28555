"""What the safety filter and the current observer cost the engine, µs per robot-tick.

Times (CPU time of the process, which a loaded machine distorts less than wall time)
``Engine.run`` (no trace, no noise, event trigger) of paper_sim (3 robots, 100 Hz)
and of a generated 10-robot tree (20 Hz), for three variants, in one run and
interleaved (round-robin, best of ``--rounds``), so the load of a shared machine hits
all three alike:

* ``safety off``: this tree with ``--no-safety`` semantics (``Scenario.without_safety``);
* ``safety on``: this tree, the default;
* ``before`` (only with ``--before DIR``): another source tree, e.g. the revision before
  a change, imported through ``PYTHONPATH``.

    .venv/bin/python bench/safety_cost.py                     # safety off / on
    git archive ae7d018 | (mkdir -p /tmp/before && tar -x -C /tmp/before)
    .venv/bin/python bench/safety_cost.py --before /tmp/before  # and that tree

Writes ``bench/results/safety_cost.json`` and prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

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


def one(variant: str, before: Path | None) -> dict[str, float]:
    env = dict(os.environ)
    if variant == "before":
        assert before is not None
        env["PYTHONPATH"] = str(before)
        arg = "on"
    else:
        env["PYTHONPATH"] = str(ROOT)
        arg = variant.split()[-1]
    out = subprocess.run([sys.executable, "-c", CHILD, arg], env=env, check=True,
                         capture_output=True, text=True, cwd="/", timeout=600).stdout
    return json.loads(out.strip().splitlines()[-1])


def table(data: dict[str, Any]) -> str:
    """The markdown table of a recorded result: per case and variant, the best and the
    median µs per robot-tick over the rounds, and what the filter and the observer add
    (safety on against off; against ``before`` too when it was run)."""
    samples, best = data["samples_us"], data["best_us"]
    variants = [v for v in ("before", "safety off", "safety on") if v in best]
    rows = []
    for case in best["safety on"]:
        cells = [case]
        for v in variants:
            med = statistics.median(s[case] for s in samples[v])
            cells.append(f"{best[v][case]:.1f} / {med:.1f}")
        cells.append(f"{100 * (best['safety on'][case] / best['safety off'][case] - 1):+.0f} %")
        if "before" in best:
            cells.append(f"{100 * (best['safety on'][case] / best['before'][case] - 1):+.0f} %")
        rows.append(cells)
    head = ["case", *(f"{v} (µs/robot-tick, best / median)" for v in variants), "on vs off"]
    return md_table(head + (["on vs before"] if "before" in best else []), rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, default=None,
                    help="another source tree to time beside this one (optional)")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    variants = (["before"] if args.before else []) + ["safety off", "safety on"]
    load0 = loadavg()
    samples: dict[str, list[dict[str, float]]] = {v: [] for v in variants}
    for _ in range(args.rounds):
        for v in variants:
            samples[v].append(one(v, args.before))
    best = {v: {c: min(s[c] for s in samples[v]) for c in samples[v][0]} for v in variants}
    info = machine_info()
    info["loadavg_start"], info["loadavg_end"] = load0, loadavg()
    before = f" --before {args.before}" if args.before else ""
    data = {"benchmark": f"engine µs per robot-tick: {' / '.join(variants)}",
            "command": f"python bench/safety_cost.py{before} --rounds {args.rounds}",
            "machine": info, "samples_us": samples, "best_us": best}
    write_results("safety_cost", data)
    print(table(data))


if __name__ == "__main__":
    main()
