"""Real network faults, measured: delay sweeps behind a TCP proxy, partitions in netns.

``python bench/netfaults.py delay [--delays-ms 0,20,100,300,...] [--jitter 0.3]``
    paper_pool, full mission, every robot's link through its own
    :class:`swarm.ops.tcpproxy.ProxyThread` (delay ± jitter × delay each way), for the
    event trigger and continuous control. Per run: RMS error over the last 10 %,
    final error, contacts, messages. The *breaking delay* of a trigger is the smallest
    delay of the sweep whose run has RMS ≥ 0.05 m or a contact.
    -> ``bench/results/netfaults_delay.json``

``python bench/netfaults.py partition`` (root, ``ip netns``)
    Two cases in network namespaces (swarm/ops/netns.py), paper_pool, full mission:
    *hosts*: the multi-host set-up — host A's namespace runs router A, physics,
    camera, leader and robot 1, host B's router B and robot 2 (each process a client
    of its local router, the routers joined); the link between the hosts is cut for
    5 s at t = 10 s. *physics*: the compose topology; physics' link to the router is
    cut for 5 s at t = 10 s. Per case: contacts, watchdog stops, each robot's error
    at the return and the time it took to be within 0.1 m again, the robots' cuts.
    -> ``bench/results/netfaults_partition.json``

``--report`` prints the tables from the JSON files without running anything.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

from _common import RESULTS, ROOT, loadavg, machine_info, md_table, write_results

from swarm.net.node import parse_summary_line
from swarm.net.transport import free_tcp_port, wait_for_router
from swarm.ops import compose
from swarm.ops.tcpproxy import ProxyThread

SCENARIO = "paper_pool"
MISSION_S = 31.8
WORKERS = ("physics", "camera", "leader", "robot1", "robot2")
OBSERVER = ROOT / "tests" / "netobserver.py"
CONFIGS = ROOT / "broker_configs"


def _summary(text: str) -> dict[str, Any]:
    for line in reversed(text.splitlines()):
        data = parse_summary_line(line)
        if data is not None:
            return data
    raise RuntimeError(f"no SUMMARY line:\n{text[-2000:]}")


class Procs:
    """Processes of one run, output in files, stopped by PID."""

    def __init__(self, logdir: Path) -> None:
        self.logdir = logdir
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, argv: list[str]) -> subprocess.Popen[bytes]:
        with (self.logdir / f"{name}.log").open("wb") as out:
            p = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=out,
                                 start_new_session=True)
        self.procs[name] = p
        return p

    def log(self, name: str) -> str:
        return (self.logdir / f"{name}.log").read_text(errors="replace")

    def wait_text(self, name: str, needle: str, timeout: float = 30.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in self.log(name).splitlines():
                if needle in line:
                    return line
            if self.procs[name].poll() is not None:
                raise RuntimeError(f"{name} exited:\n{self.log(name)[-2000:]}")
            time.sleep(0.05)
        raise RuntimeError(f"{name}: no {needle!r} within {timeout} s")

    def stop(self, name: str) -> None:
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)

    def stop_all(self) -> None:
        for name in reversed(list(self.procs)):
            self.stop(name)


# --------------------------------------------------------------------------------------
# Delay sweep
# --------------------------------------------------------------------------------------
def delay_run(delay_ms: float, jitter: float, trigger: str) -> dict[str, Any]:
    logdir = Path(tempfile.mkdtemp(prefix="netfaults-delay-"))
    procs = Procs(logdir)
    load_before = loadavg()
    ns = f"nd{uuid.uuid4().hex[:8]}"
    port = free_tcp_port()
    router_ep = f"tcp/127.0.0.1:{port}"
    proxies = {name: ProxyThread(("127.0.0.1", port), delay_ms / 1e3,
                                 jitter * delay_ms / 1e3, seed=k)
               for k, name in enumerate(("robot1", "robot2"))}
    py = [sys.executable, "-m", "swarm"]
    try:
        procs.start("router", [*py, "router", "--listen", router_ep])
        procs.wait_text("router", "router listening")
        wait_for_router(router_ep)
        for p in proxies.values():
            p.start()
        wire_json = logdir / "wire.json"
        # one clock for all, as `swarm launch` gives it: the compose-style clock query
        # (1 s per try) would fail first once the round trip exceeds 1 s
        clock = ["--epoch", repr(time.time() + 6.0), "--speed", "1.0"]
        for svc in compose.services(SCENARIO, ns=ns, client_config=None):
            if svc.role in ("router", "dashboard"):
                continue
            args = list(svc.args)
            if svc.role in ("physics", "camera", "leader", "robot"):
                args += clock
            args[args.index("--connect") + 1] = (proxies[svc.name].endpoint
                                                 if svc.name in proxies else router_ep)
            if svc.role == "robot":
                args += ["--trigger", trigger]
            if svc.role == "wire":
                args += ["--json", str(wire_json)]
            procs.start(svc.name, [*py, *args])
            if svc.role == "wire":
                procs.wait_text("wire", "wire listening")
        deadline = time.monotonic() + MISSION_S + 90
        for name in WORKERS:
            procs.procs[name].wait(max(1.0, deadline - time.monotonic()))
        procs.stop("wire")
        sums = {n: _summary(procs.log(n)) for n in WORKERS}
        wire = json.loads(wire_json.read_text())
    finally:
        procs.stop_all()
        for p in proxies.values():
            p.close()
    physics = sums["physics"]
    return {
        "delay_ms": delay_ms, "jitter_ms": jitter * delay_ms, "trigger": trigger,
        "contacts": physics["collisions"],
        "rms_last10pct_m": {r: v["rms_error_last10pct_m"] for r, v in physics["robots"].items()},
        "final_error_m": {r: v["final_error_m"] for r, v in physics["robots"].items()},
        "state_msgs": {r: wire["robots"][r]["state"]["msgs"] for r in ("1", "2")},
        "cmd_msgs": {r: wire["robots"][r]["cmd"]["msgs"] for r in ("1", "2")},
        "parent_state_latency_p50_ms": sums["robot2"]["latency"]["parent_state"].get("p50_ms"),
        "exit_codes": {n: procs.procs[n].returncode for n in WORKERS},
        "proxy": {n: p.proxy.stats.summary() for n, p in proxies.items()},
        "load_before": load_before, "load_after": loadavg(),
    }


def broke(run: dict[str, Any]) -> bool:
    """A run that did not finish, had a contact, or left a robot 5 cm off (an error not
    measured — None or NaN — counts as broken)."""
    rms = run["rms_last10pct_m"].values()
    return "error" in run or run["contacts"] > 0 or any(
        v is None or not (v < 0.05) for v in rms)


def _pair(values: dict[str, Any]) -> str:
    """Robots 1 and 2's values in metres, "—" for one not measured."""
    return " / ".join("—" if values.get(k) is None else f"{values[k]:.3f}" for k in ("1", "2"))


def delay_report(data: dict[str, Any]) -> None:
    rows = []
    for r in data["runs"]:
        rows.append([r["trigger"], f"{r['delay_ms']:g} ± {r['jitter_ms']:g}",
                     _pair(r["rms_last10pct_m"]), _pair(r["final_error_m"]),
                     r["contacts"],
                     " / ".join(str(r["state_msgs"][k] + r["cmd_msgs"][k]) for k in ("1", "2")),
                     f"{r['parent_state_latency_p50_ms']:.0f}" if r.get(
                         "parent_state_latency_p50_ms") else "—",
                     "broken" if broke(r) else "ok", f"{r['load_before'][0]:.1f}"])
    print(md_table(["trigger", "delay each way (ms)", "RMS last 10 % r1 / r2 (m)",
                    "final error r1 / r2 (m)", "contacts", "state + cmd msgs r1 / r2",
                    "parent state latency p50 (ms)", "verdict", "load"], rows))
    for trig, b in data["breaking_delay_ms"].items():
        print(f"\nbreaking delay, {trig}: {b if b is not None else 'none in the sweep'}")


def run_delay(args: argparse.Namespace) -> None:
    delays = [float(x) for x in args.delays_ms.split(",")]
    runs = []
    for trigger in args.triggers.split(","):
        for d in delays:
            try:
                r = delay_run(d, args.jitter, trigger)
            except Exception as exc:    # a run that could not finish is broken, recorded
                r = {"delay_ms": d, "jitter_ms": args.jitter * d, "trigger": trigger,
                     "error": str(exc)[-1500:], "contacts": -1,
                     "rms_last10pct_m": {"1": math.nan, "2": math.nan},
                     "final_error_m": {"1": math.nan, "2": math.nan},
                     "state_msgs": {"1": 0, "2": 0}, "cmd_msgs": {"1": 0, "2": 0},
                     "load_before": loadavg()}
            runs.append(r)
            print(json.dumps({k: r[k] for k in ("trigger", "delay_ms", "contacts",
                                                 "rms_last10pct_m")}), flush=True)
    breaking = {}
    for trigger in args.triggers.split(","):
        mine = sorted((r for r in runs if r["trigger"] == trigger), key=lambda r: r["delay_ms"])
        breaking[trigger] = next((r["delay_ms"] for r in mine if broke(r)), None)
    data = {"machine": machine_info(), "scenario": SCENARIO, "jitter_fraction": args.jitter,
            "runs": runs, "breaking_delay_ms": breaking,
            "command": "python bench/netfaults.py delay " + " ".join(sys.argv[2:])}
    write_results(args.name or "netfaults_delay", data)
    delay_report(data)


# --------------------------------------------------------------------------------------
# Partitions in network namespaces
# --------------------------------------------------------------------------------------
def _observer_argv(connect: str, ns: str, out: Path) -> list[str]:
    return [sys.executable, str(OBSERVER), "--connect", connect, "--ns", ns,
            "--scenario", SCENARIO, "--out", str(out)]


def _recovery(observed: dict[str, Any], epoch: float, back_wall: float) -> dict[str, Any]:
    back_t = back_wall - epoch
    out = {}
    for k, rid in enumerate(observed["ids"]):
        after = [(t, e[k]) for t, e, _ in observed["samples"] if t >= back_t and e[k] is not None]
        if not after:
            out[str(rid)] = {"error_at_return_m": None, "back_within_0.1m_s": None}
            continue
        back = next((t for t, e in after if e < 0.1), math.inf)
        out[str(rid)] = {"error_at_return_m": after[0][1],
                         "back_within_0.1m_s": back - back_t if back < math.inf else None}
    return out


def partition_case(case: str, cut_at: float = 10.0, seconds: float = 5.0) -> dict[str, Any]:
    from swarm.ops.netns import ComposeRun, Topology

    logdir = Path(tempfile.mkdtemp(prefix=f"netfaults-{case}-"))
    load_before = loadavg()
    observed_json = logdir / "observed.json"
    compose_file = ROOT / "docker-compose.yml"
    ns = "paper_pool"
    if case == "physics":
        names = ["router", "physics", "camera", "leader", "robot1", "robot2", "wire",
                 "dashboard", "observer"]
        victim = "physics"
    else:
        names = ["hostA", "hostB"]
        victim = "hostB"
    with Topology(names) as topo:
        procs = Procs(logdir)
        try:
            if case == "physics":
                run = ComposeRun(compose_file, topo, logdir,
                                 extra_args={"wire": ["--json", str(logdir / "wire.json")]})
                run.up()
                obs_host, connect = "observer", "tcp/router:7447"
            else:
                run = None
                from swarm.ops.netns import _entrypoint

                entry = _entrypoint()
                conf = {"A": CONFIGS / "router-hostA.json5", "B": CONFIGS / "router-hostB.json5"}
                for h, other in (("A", "hostB"), ("B", "hostA")):
                    procs.start(f"router{h}", topo.exec_argv(f"host{h}", [
                        entry, "router", "--config", str(conf[h]), "--connect",
                        f"tcp/{other}:7447"]))
                for h in ("A", "B"):
                    procs.wait_text(f"router{h}", "router listening")
                time.sleep(1.0)
                table = {s.name: s for s in compose.services(
                    SCENARIO, ns=ns, endpoint="tcp/127.0.0.1:7447", client_config=None)}
                where = {"physics": "hostA", "camera": "hostA", "leader": "hostA",
                         "robot1": "hostA", "robot2": "hostB", "wire": "hostB"}
                for name, host in where.items():
                    extra = ["--json", str(logdir / "wire.json")] if name == "wire" else []
                    procs.start(name, topo.exec_argv(host, [entry, *table[name].args, *extra]))
                obs_host, connect = "hostA", "tcp/127.0.0.1:7447"   # with physics
            procs.start("observer", topo.exec_argv(obs_host, _observer_argv(
                connect, ns, observed_json)))
            epoch = float(procs.wait_text("observer", "observer clock ", 60).split()[2])
            running = max(float(procs.wait_text("observer", f"observer alive {key}",
                                                60).split()[3])
                          for key in (f"swarm/{ns}/alive/robot/1", f"swarm/{ns}/alive/robot/2"))
            # robots started late on a loaded machine: cut once they have run 5 s
            cut_at = max(cut_at, running + 5.0 - epoch)
            time.sleep(max(0.0, epoch + cut_at - time.time()))
            topo.cut(victim)
            cut_wall = time.time()
            time.sleep(seconds)
            topo.restore(victim)
            back_wall = time.time()
            deadline = time.monotonic() + MISSION_S + 60
            logs = {}
            for name in WORKERS:
                p = run.running[name].proc if run is not None else procs.procs[name]
                p.wait(max(1.0, deadline - time.monotonic()))
                logs[name] = (run.output(name) if run is not None else procs.log(name))
            procs.stop("observer")
            sums = {n: _summary(logs[n]) for n in WORKERS}
        finally:
            procs.stop_all()
            if run is not None:
                run.stop_all()
    observed = json.loads(observed_json.read_text())
    physics = sums["physics"]
    return {
        "case": case, "cut_at_s": cut_at, "cut_s": seconds,
        "cut_sim_t": cut_wall - epoch, "back_sim_t": back_wall - epoch,
        "contacts": physics["collisions"], "watchdog_stops": physics["watchdog_stops"],
        "rms_last10pct_m": {r: v["rms_error_last10pct_m"] for r, v in physics["robots"].items()},
        "recovery": _recovery(observed, epoch, back_wall),
        "robot_cuts": {n: sums[n].get("router_cuts") for n in ("robot1", "robot2")},
        "reattachments": {n: sums[n].get("reattachments") for n in ("robot1", "robot2")},
        "physics_missed_ticks": physics["missed_ticks"],
        "load_before": load_before, "load_after": loadavg(),
    }


def partition_report(data: dict[str, Any]) -> None:
    rows = []
    for c in data["cases"]:
        rows.append([c["case"], f"{c['cut_s']:g} s at t = {c['cut_sim_t']:.1f}",
                     c["contacts"], c["watchdog_stops"],
                     " / ".join("—" if c["recovery"][k]["error_at_return_m"] is None else
                                f"{c['recovery'][k]['error_at_return_m']:.2f}"
                                for k in ("1", "2")),
                     " / ".join("—" if c["recovery"][k]["back_within_0.1m_s"] is None else
                                f"{c['recovery'][k]['back_within_0.1m_s']:.1f}"
                                for k in ("1", "2")),
                     " / ".join(f"{c['rms_last10pct_m'][k]:.3f}" for k in ("1", "2")),
                     f"{c['load_before'][0]:.1f}"])
    print(md_table(["cut", "when", "contacts", "watchdog stops",
                    "error at return r1 / r2 (m)", "back within 0.1 m r1 / r2 (s)",
                    "RMS last 10 % r1 / r2 (m)", "load"], rows))


def run_partition(args: argparse.Namespace) -> None:
    cases = [partition_case(c) for c in args.cases.split(",")]
    data = {"machine": machine_info(), "scenario": SCENARIO, "cases": cases,
            "command": "python bench/netfaults.py partition " + " ".join(sys.argv[2:])}
    write_results(args.name or "netfaults_partition", data)
    partition_report(data)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", choices=("delay", "partition"))
    parser.add_argument("--report", action="store_true")
    parser.add_argument("--delays-ms", default="0,100,300,600,1000,1500")
    parser.add_argument("--jitter", type=float, default=0.3,
                        help="jitter as a fraction of the delay (default 0.3: 100 ± 30 ms)")
    parser.add_argument("--triggers", default="event,continuous")
    parser.add_argument("--cases", default="hosts,physics")
    parser.add_argument("--name", default=None,
                        help="results file name (default netfaults_delay / _partition)")
    args = parser.parse_args()
    if args.report:
        name = args.name or f"netfaults_{args.what}"
        data = json.loads((RESULTS / f"{name}.json").read_text())
        (delay_report if args.what == "delay" else partition_report)(data)
        return 0
    (run_delay if args.what == "delay" else run_partition)(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
