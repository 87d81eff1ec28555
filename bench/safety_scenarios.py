"""The lagoon and crossing scenarios with the safety filter on and off (docs/SAFETY.md).

Each scenario runs in the in-process engine under the paper's event trigger and under
continuous control, with safety on (the default) and off (``--no-safety``), without and
with the localization-noise model (``--noise``). Per run: the swarm's reduction
(1 − updates / ticks over all robots) and each robot's, every robot's RMS formation error
over the last 10 %, contacts with their onsets, the smallest clearance, the filter's
interventions and infeasible solves.

    .venv/bin/python bench/safety_scenarios.py        # ~1 min

Writes ``bench/results/safety_scenarios.json`` and prints a markdown table.
"""

from __future__ import annotations

from typing import Any

import msgspec
from _common import machine_info, md_table, write_results

from simulator.engine import Engine
from swarm.config.scenario import load_scenario
from swarm.ops.summary import load_summary


def main() -> None:
    runs: list[dict[str, Any]] = []
    for name in ("lagoon", "crossing"):
        sc = load_scenario(name)
        for trigger in ("event", "continuous"):
            for safety in (True, False):
                for noise in (False, True):
                    s = load_summary(Engine(sc if safety else sc.without_safety(),
                                            trigger, noise=noise).run().summary)
                    rs = s.robots
                    clear = [c for c in (s.violations.min_clearance_m or {}).values()
                             if c is not None]
                    runs.append({
                        "scenario": name, "trigger": trigger, "safety": safety,
                        "noise": noise,
                        "reduction": 1 - sum(r.updates for r in rs.values())
                        / sum(r.ticks for r in rs.values()),
                        "reduction_per_robot": {k: r.reduction for k, r in rs.items()},
                        "rms_last10pct_m": {k: r.rms_error_last10pct_m
                                            for k, r in rs.items()},
                        "contacts": msgspec.to_builtins(s.violations.contacts or []),
                        "min_clearance_m": min(clear),
                        "interventions": s.safety.interventions,
                        "infeasible": s.safety.infeasible,
                    })
    write_results("safety_scenarios", {
        "benchmark": "lagoon and crossing, safety on/off",
        "command": "python bench/safety_scenarios.py", "machine": machine_info(),
        "runs": runs})
    print(md_table(
        ["scenario", "trigger", "safety", "noise", "reduction (swarm)", "RMS last 10 % max (m)",
         "contacts (onset)", "min clearance (m)", "interventions", "infeasible"],
        [[r["scenario"], r["trigger"], "on" if r["safety"] else "off",
          "on" if r["noise"] else "off", f"{100 * r['reduction']:.1f} %",
          f"{max(r['rms_last10pct_m'].values()):.4f}",
          ", ".join(f"{c['a']}–{c['b']} {c['t']:.2f} s" for c in r["contacts"]) or "0",
          f"{r['min_clearance_m']:.3f}", r["interventions"], r["infeasible"]]
         for r in runs]))


if __name__ == "__main__":
    main()
