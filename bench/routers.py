"""Several joined Zenoh routers on loopback, the robots spread over them (docs/SCALING.md §6).

A generated tree (``swarm generate tree --robots N --seed S``) runs twice at real time:

1. ``swarm launch TREE.yaml --headless`` — one router;
2. ``R`` routers on free loopback ports, each connected to every other (as hosts would
   be, ``broker_configs/router-host*.json5``); router 0 serves physics (clock master
   with its start-up barrier, ``--barrier``), the cameras, the leader and the wire
   monitor; robot *i* is a client of router ``i mod R`` (so most parent–child links
   and most cameras' fixes cross a router link). Every process is started from the
   compose process table (``swarm.ops.compose.services``).

Recorded: the referee's RMS error (last 10 %) per robot, contacts, state + cmd messages
on the wire against the robots' own counts (nothing lost across the links), and the
wire reduction.

    .venv/bin/python bench/routers.py                   # 12 robots, 3 routers, ~3 min
    .venv/bin/python bench/routers.py --robots 24 --routers 3

Writes ``bench/results/routers.json``; prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import launch, loadavg, machine_info, md_table, write_results

from swarm.config.generate import dump_yaml, generate_tree
from swarm.config.scenario import load_scenario
from swarm.net.node import parse_summary_line
from swarm.net.transport import free_tcp_port, wait_for_router
from swarm.ops import compose


def _swarm(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen([sys.executable, "-m", "swarm", *args], stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)


def _summary(log: Path) -> dict[str, Any]:
    for line in reversed(log.read_text(errors="replace").splitlines()):
        data = parse_summary_line(line)
        if data is not None:
            return data
    return {}


def split_run(path: Path, n_routers: int, logdir: Path) -> dict[str, Any]:
    """The swarm of ``path`` over ``n_routers`` joined routers; its numbers."""
    sc = load_scenario(str(path))
    eps = [f"tcp/127.0.0.1:{free_tcp_port()}" for _ in range(n_routers)]
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for k, ep in enumerate(eps):
            others = [a for e in eps if e != ep for a in ("--connect", e)]
            procs.append(_swarm(["router", "--listen", ep, *others], logdir / f"router{k}.log"))
        for ep in eps:
            wait_for_router(ep, timeout=30.0)
        ns = f"routers{uuid.uuid4().hex[:8]}"
        host = {f"robot{r.id}": k % n_routers for k, r in enumerate(sc.robots)}
        table = {s.name: s for k, ep in enumerate(eps)
                 for s in compose.services(str(path), sc, ns=ns, endpoint=ep, client_config=None)
                 if host.get(s.name, 0) == k}
        wire_json = logdir / "wire.json"
        wire = _swarm([*table["wire"].args, "--json", str(wire_json)], logdir / "wire.log")
        procs.append(wire)
        time.sleep(2.0)
        workers = ["physics", *(c.name for c in sc.cameras), "leader",
                   *(f"robot{r.id}" for r in sc.robots)]
        t0 = time.time()
        running = {name: _swarm(list(table[name].args), logdir / f"{name}.log")
                   for name in workers}
        procs += running.values()
        deadline = time.time() + sc.duration_s + 300.0
        codes = {name: p.wait(timeout=max(1.0, deadline - time.time()))
                 for name, p in running.items()}
        wall = time.time() - t0
        wire.send_signal(signal.SIGINT)
        wire.wait(30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
    physics = _summary(logdir / "physics.log")
    w = json.loads(wire_json.read_text()) if wire_json.is_file() else {}
    robots = {}
    for r in sc.robots:
        own = _summary(logdir / f"robot{r.id}.log")
        seen = w.get("robots", {}).get(str(r.id), {})
        robots[str(r.id)] = {
            "host": host[f"robot{r.id}"],
            "own_state_msgs": own.get("state_msgs"), "own_cmd_msgs": own.get("cmd_msgs"),
            "state_msgs": seen.get("state", {}).get("msgs", 0),
            "cmd_msgs": seen.get("cmd", {}).get("msgs", 0),
            "executed_ticks": own.get("executed_ticks"), "started_t": own.get("started_t"),
            "rms_error_last10pct_m": physics.get("robots", {}).get(str(r.id), {}).get(
                "rms_error_last10pct_m"),
        }
    return {"routers": n_routers, "exit_codes": codes, "wall_s": wall,
            "collisions": physics.get("collisions"), "robots": robots,
            "wire": w.get("wire", {})}


def digest(run: dict[str, Any]) -> dict[str, Any]:
    """RMS error, reduction over executed ticks, wire vs own counts."""
    rs = run["robots"].values()
    rms = [r["rms_error_last10pct_m"] for r in rs]
    red = [1 - (r["state_msgs"] + r["cmd_msgs"]) / (2 * r["executed_ticks"])
           for r in rs if r.get("executed_ticks")]
    lost = sum(max(0, (r["own_state_msgs"] or 0) + (r["own_cmd_msgs"] or 0)
                   - r["state_msgs"] - r["cmd_msgs"]) for r in rs)
    return {"rms_max_m": max(rms), "rms_mean_m": float(np.mean(rms)),
            "reduction_mean": float(np.mean(red)) if red else None,
            "state_cmd_on_wire": sum(r["state_msgs"] + r["cmd_msgs"] for r in rs),
            "state_cmd_own": sum((r["own_state_msgs"] or 0) + (r["own_cmd_msgs"] or 0)
                                 for r in rs),
            "lost_on_the_wire": lost, "contacts": run.get("collisions")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=12)
    ap.add_argument("--routers", type=int, default=3)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default="routers")
    args = ap.parse_args(argv)
    sc = generate_tree(args.robots, seed=args.seed)
    tmp = Path(tempfile.mkdtemp(prefix="bench-routers-"))
    path = tmp / f"tree{args.robots}.yaml"
    path.write_text(dump_yaml(sc))
    data: dict[str, Any] = {"bench": "routers", "argv": sys.argv[1:], "machine": machine_info(),
                            "robots": args.robots, "seed": args.seed}
    load0 = loadavg()
    one = launch(path, trigger="event", seed=0, timeout=900)
    one_run = {"routers": 1, "collisions": one.summary.collisions, "robots": {
        rid: msgspec.to_builtins(r) for rid, r in one.summary.robots.items()},
        "exit_code": one.bench["exit_code"]}
    time.sleep(10.0)
    split = split_run(path, args.routers, tmp)
    data["runs"] = [{**one_run, "digest": digest(one_run), "load_before": load0},
                    {**split, "digest": digest(split)}]
    data["loadavg_after"] = loadavg()
    out = write_results(args.out, data)
    rows = []
    for r in data["runs"]:
        d = r["digest"]
        rows.append([r["routers"], f"{d['rms_max_m']:.3f} / {d['rms_mean_m']:.3f}",
                     f"{100 * d['reduction_mean']:.1f} %" if d["reduction_mean"] else "–",
                     f"{d['state_cmd_on_wire']} / {d['state_cmd_own']}",
                     d["lost_on_the_wire"], d["contacts"]])
    print(md_table(["routers", "RMS last 10 % max / mean (m)", "wire reduction",
                    "state+cmd on the wire / sent", "lost", "contacts"], rows))
    print(f"wrote {out}; load {load0} -> {data['loadavg_after']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
