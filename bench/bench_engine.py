"""In-process engine speed: simulated seconds per wall second, paper_sim and large trees.

Runs :class:`simulator.engine.Engine` (what ``swarm simulate`` runs) in this process,
event trigger, no trace, no localization noise, and times ``Engine.run`` alone (scenario
generation and engine construction are timed apart). Each case is run ``repeat`` times;
the best wall time is the figure (the others, and the CPU time, are kept in the JSON:
on a shared machine the spread says how loaded it was).

Cases: ``paper_sim`` (3 robots at 100 Hz, its full 66.7 s mission) and generated trees
(:func:`swarm.config.generate.generate_tree`, 20 Hz) of 10, 100, 300 and 1,000 robots, the
larger ones over a shorter stretch of their 42 s mission.

    .venv/bin/python bench/bench_engine.py                 # ~1-2 min
    .venv/bin/python bench/bench_engine.py --sizes 10 100 --repeat 2
    .venv/bin/python bench/bench_engine.py --no-trees      # paper_sim only

The engine is imported from the installed package, or from ``PYTHONPATH`` when set, so
another source tree can be measured with the same script:
``PYTHONPATH=/path/to/tree .venv/bin/python bench/bench_engine.py --no-trees --out X``.

Writes ``bench/results/engine.json`` (``--out NAME`` for another name) and prints a
markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
try:
    import swarm  # noqa: F401  (installed, or on PYTHONPATH)
except ImportError:                         # `python bench/bench_engine.py` from a checkout
    sys.path.insert(0, str(ROOT))


from _common import _git, loadavg, machine_info  # noqa: E402

from simulator.engine import Engine  # noqa: E402
from swarm.config.scenario import Scenario, load_scenario  # noqa: E402
from swarm.ops.summary import RunSummary, load_summary  # noqa: E402

#: Simulated seconds per tree size (the trees' mission is 42 s; big ones run a stretch).
TREE_DURATION = {10: 42.0, 100: 20.0, 300: 10.0, 1000: 5.0}
TREE_REPEAT = {10: 3, 100: 3, 300: 2, 1000: 2}


def machine() -> dict[str, Any]:
    """The conditions of the measurement: the shared machine block, plus the engine's."""
    info = machine_info()
    info["OPENBLAS_CORETYPE"] = os.environ.get("OPENBLAS_CORETYPE")
    info["engine_module"] = sys.modules[Engine.__module__].__file__
    info["engine_sources_modified"] = [
        line[3:] for line in _git("status", "--porcelain", "--", "swarm", "simulator")
        .splitlines() if line[:2].strip()]
    return info


def measure(name: str, scenario: Scenario, duration: float, repeat: int,
            setup_s: float = 0.0) -> dict[str, Any]:
    """Best-of-``repeat`` timing of ``Engine(scenario).run(duration)``."""
    walls, cpus, builds = [], [], []
    summary: RunSummary | None = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        engine = Engine(scenario, "event")
        builds.append(time.perf_counter() - t0)
        w0, c0 = time.perf_counter(), time.process_time()
        summary = load_summary(engine.run(duration).summary)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    n_robots = len(scenario.robots)
    ticks = int(round(duration * scenario.tick_hz))
    wall = min(walls)
    if summary is None:
        raise ValueError(f"repeat must be at least 1, got {repeat}")
    robots = summary.robots.values()
    return {
        "case": name,
        "robots": n_robots,
        "tick_hz": scenario.tick_hz,
        "duration_s": duration,
        "mission_s": scenario.duration_s,
        "ticks": ticks,
        "repeat": repeat,
        "wall_s": wall,
        "wall_s_all": walls,
        "cpu_s_all": cpus,
        "sim_s_per_wall_s": duration / wall,
        "ticks_per_s": ticks / wall,
        "us_per_robot_tick": wall / (ticks * n_robots) * 1e6,
        "scenario_setup_s": setup_s,
        "engine_build_s": min(builds),
        "collisions": summary.collisions,
        "min_clearance_m": summary.min_clearance_m,
        "events": sum(r.events for r in robots),
        "avoidance_ticks": sum(r.avoidance_ticks for r in robots),
    }


def table(runs: list[dict[str, Any]]) -> str:
    """The markdown table of the runs."""
    head = ("case", "robots", "tick Hz", "simulated s", "ticks", "wall s (best of)",
            "× real time", "ticks/s", "µs per robot-tick", "CPU / wall", "collisions")
    rows = []
    for r in runs:
        k = r["wall_s_all"].index(r["wall_s"])
        rows.append((r["case"], r["robots"], f"{r['tick_hz']:g}", f"{r['duration_s']:.1f}",
                     r["ticks"], f"{r['wall_s']:.3f} ({r['repeat']})",
                     f"{r['sim_s_per_wall_s']:.1f}", f"{r['ticks_per_s']:.0f}",
                     f"{r['us_per_robot_tick']:.1f}",
                     f"{r['cpu_s_all'][k] / r['wall_s']:.2f}", r["collisions"]))
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=sorted(TREE_DURATION),
                    help="tree sizes (default: 10 100 300 1000)")
    ap.add_argument("--no-trees", action="store_true", help="paper_sim only")
    ap.add_argument("--repeat", type=int, default=None,
                    help="runs per case (default: 5 for paper_sim, 3 or 2 for trees)")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated seconds of every tree (default: per size)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the generated trees")
    ap.add_argument("--out", default="engine", help="results/<OUT>.json (default: engine)")
    args = ap.parse_args(argv)

    info = machine()
    runs = []
    paper = load_scenario("paper_sim")
    runs.append(measure("paper_sim", paper, paper.duration_s, args.repeat or 5))
    print(f"paper_sim: {runs[-1]['sim_s_per_wall_s']:.1f}× real time", flush=True)
    if not args.no_trees:
        from swarm.config.generate import generate_tree

        for n in args.sizes:
            t0 = time.perf_counter()
            sc = generate_tree(n, seed=args.seed)
            setup = time.perf_counter() - t0
            duration = args.duration or TREE_DURATION.get(n, 5.0)
            repeat = args.repeat or TREE_REPEAT.get(n, 2)
            runs.append(measure(f"tree{n}", sc, min(duration, sc.duration_s), repeat, setup))
            print(f"tree{n}: {runs[-1]['sim_s_per_wall_s']:.2f}× real time, "
                  f"{runs[-1]['us_per_robot_tick']:.1f} µs per robot-tick", flush=True)
    info["loadavg_end"] = loadavg()
    command = " ".join([Path(sys.executable).name, "bench/bench_engine.py",
                        *(argv if argv is not None else sys.argv[1:])])
    data = {"benchmark": "in-process engine speed (event trigger, no trace, no noise)",
            "command": command, "machine": info, "runs": runs}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{args.out}.json"
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    print()
    print(table(runs))
    print()
    print(f"{info['cpu']}, {info['nproc']} CPUs, Python {info['python']}, numpy "
          f"{info['numpy']}; load average {info['loadavg_start']} -> {info['loadavg_end']}")
    print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
