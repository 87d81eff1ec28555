"""The safety filter launched: contacts, clearance and each robot's error on the wire.

    .venv/bin/python bench/safety_launch.py                 # lagoon, event trigger, twice
    .venv/bin/python bench/safety_launch.py --scenario crossing --runs 3 --trigger predictive

Runs ``swarm launch SCENARIO --headless`` (every robot its own process, camera noise on,
safety as the scenario says) ``--runs`` times one after the other and records, per run,
the launcher's verdict (exit code, failure lines), the contacts and the smallest
clearance the physics referee counted, and per robot its RMS error over the last 10 % of
the run, its missed ticks and its safety-filter counts, with the load around the run.
Writes ``bench/results/<--out>.json`` (default ``safety_launch_<scenario>``) and prints
the table BENCHMARKS.md §8 shows.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from _common import finish, launch, machine_info, md_table

from swarm.ops.summary import to_data


def one_run(scenario: str, trigger: str) -> dict[str, Any]:
    """One launched run, as the table reads it."""
    got = launch(scenario, trigger=trigger, camera_noise=True)
    s = got.summary
    robots = {rid: {"rms_error_last10pct_m": r.rms_error_last10pct_m,
                    "final_error_m": r.final_error_m, "missed_ticks": r.missed_ticks,
                    "safety_interventions": r.safety_interventions,
                    "safety_infeasible": r.safety_infeasible}
              for rid, r in s.robots.items()}
    return {"exit_code": got.bench["exit_code"], "wall_s": got.bench["wall_s"],
            "loadavg_1min_start_end": [got.bench["loadavg_before"][0],
                                       got.bench["loadavg_after"][0]],
            "summary": {k: v for k, v in to_data(s).items()
                        if k in ("scenario", "trigger", "duration_s", "wall_s", "collisions",
                                 "min_clearance_m", "failures")},
            "robots": robots}


def report(data: dict[str, Any]) -> str:
    """One row per run: verdict, contacts, clearance, per-robot error and missed ticks."""
    rows = []
    for k, run in enumerate(data["runs"], 1):
        s, robots = run["summary"], run["robots"]
        verdict = "pass" if not s["failures"] else f"FAIL ({len(s['failures'])})"
        clearance = s["min_clearance_m"]
        rows.append([k, verdict, s["collisions"],
                     "—" if clearance is None else f"{clearance:.3f}",
                     " / ".join(f"{r['rms_error_last10pct_m']:.3f}" for r in robots.values()),
                     " / ".join(str(r["missed_ticks"]) for r in robots.values()),
                     " → ".join(f"{x:g}" for x in run["loadavg_1min_start_end"])])
    return md_table(["run", "verdict", "contacts", "min clearance (m)",
                     "RMS last 10 % per robot (m)", "missed ticks per robot",
                     "load (1 min)"], rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="lagoon")
    ap.add_argument("--trigger", default="event")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--out", default=None, help="result name (default safety_launch_SCENARIO)")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    info = machine_info()
    runs = [one_run(args.scenario, args.trigger) for _ in range(args.runs)]
    data = {"benchmark": f"launched {args.scenario}, {args.trigger} trigger, camera noise on",
            "machine": info, "runs": runs}
    return finish(args.out or f"safety_launch_{args.scenario}", data, report)


if __name__ == "__main__":
    sys.exit(main())
