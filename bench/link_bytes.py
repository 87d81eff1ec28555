"""Bytes on each robot's TCP link to the router: a counting proxy against the wire monitor.

Each robot process of a ``swarm launch`` connects to its own counting TCP proxy
(:class:`CountingProxy`, Python sockets, loopback only) instead of the router; the proxy
forwards to the router and counts the bytes in each direction. What a robot's
connection carries upwards (robot → router) is everything it publishes — states,
commands, telemetry, its liveliness token — plus Zenoh's framing and session traffic
(handshake, declarations, keep-alives, its queries for late-join catch-up). The wire
monitor (``swarm.ops.wire``) sees only the payloads; its per-robot ``link_bytes_est``
adds ``FRAME_BYTES`` per message and ``SESSION_BYTES`` per session (fitted on
paper_sim's continuous and predictive runs of this benchmark). This benchmark measures
how close that estimate is (the issue's bar: within 5 %) and the byte savings of each
trigger against continuous control, counted on the TCP link itself.

    .venv/bin/python bench/link_bytes.py                         # paper_sim and tree20, ~8 min
    .venv/bin/python bench/link_bytes.py --scenarios paper_sim --triggers continuous predictive
    .venv/bin/python bench/link_bytes.py --report
    .venv/bin/python bench/link_bytes.py --scenarios lake_gusts --out link_bytes_lake \\
        --triggers predictive periodic-plans:2 --versus periodic-plans:2

Writes ``bench/results/link_bytes.json`` and prints the tables of BENCHMARKS.md §7.
"""

from __future__ import annotations

import argparse
import json
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (
    RESULTS,
    finish,
    frontier_scenario,
    loadavg,
    machine_info,
    md_table,
    tree_scenario,
    with_camera,
    write_results,
    write_temp_yaml,
)

from swarm.net.transport import free_tcp_port
from swarm.ops.launch import LaunchOptions
from swarm.ops.launch import launch as launch_swarm
from swarm.ops.summary import load_summary
from swarm.ops.wire import FRAME_BYTES, SESSION_BYTES

TOLERANCE = 0.05
"""The wire monitor's link estimate must be within 5 % of the TCP count."""


class CountingProxy:
    """A TCP forwarder on ``127.0.0.1:port`` to ``127.0.0.1:target`` that counts bytes.

    Attributes
    ----------
    up, down : int
        Bytes client → target and target → client, over every connection so far.
    connections : int
    """

    def __init__(self, port: int, target: int) -> None:
        self.port, self.target = port, target
        self.up = self.down = self.connections = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._srv = socket.create_server(("127.0.0.1", port))
        self._srv.settimeout(0.2)
        self._threads: list[threading.Thread] = []
        t = threading.Thread(target=self._accept, daemon=True)
        t.start()
        self._threads.append(t)

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._srv.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                server = socket.create_connection(("127.0.0.1", self.target), timeout=5.0)
            except OSError:
                client.close()
                continue
            server.settimeout(None)
            client.settimeout(None)
            with self._lock:
                self.connections += 1
            for a, b, up in ((client, server, True), (server, client, False)):
                t = threading.Thread(target=self._pump, args=(a, b, up), daemon=True)
                t.start()
                self._threads.append(t)

    def _pump(self, src: socket.socket, dst: socket.socket, up: bool) -> None:
        try:
            while True:
                data = src.recv(65536)
                if not data:
                    break
                dst.sendall(data)
                with self._lock:
                    if up:
                        self.up += len(data)
                    else:
                        self.down += len(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()

    def close(self) -> None:
        self._stop.set()
        self._srv.close()


def scenario_file(name: str) -> tuple[str, dict[str, Any] | None]:
    """A launchable scenario: a shipped name as is; a generated one (treeN...) as a temp
    YAML with a camera that sees the whole formation.

    ``treeN`` is the *current* generator's tree (places 0.7 m apart seen from above), not
    the recorded one of the engine frontier (``RECORDED_TREES``): in that one some robots
    at different depths share a spot of the overhead image, the camera cannot tell their
    markers apart (BENCHMARKS.md §4.1c), and those robots' errors would be the camera's.
    """
    if name.startswith("tree") and name[4:].isdigit():
        raw, _ = tree_scenario(int(name[4:]), 0)
        return str(write_temp_yaml(with_camera(raw), name)), raw
    raw, _ = frontier_scenario(name)
    if name.startswith(("tree", "chain")):
        return str(write_temp_yaml(with_camera(raw), name)), raw
    return name, None


def run_one(name: str, trigger: str) -> dict[str, Any]:
    """One launched run with a counting proxy per robot."""
    arg, _raw = scenario_file(name)
    from swarm.config.scenario import load_scenario

    sc = load_scenario(arg)
    router = free_tcp_port()
    proxies = {r.id: CountingProxy(free_tcp_port(), router) for r in sc.robots}
    load0 = loadavg()
    t0 = time.time()
    try:
        summary = launch_swarm(arg, sc, LaunchOptions(
            trigger=trigger, listen=f"tcp/127.0.0.1:{router}",
            robot_connect=lambda rid: f"tcp/127.0.0.1:{proxies[rid].port}"), quiet=True)
    finally:
        time.sleep(0.5)
        for p in proxies.values():
            p.close()
    run = load_summary(summary, name=f"the {name} {trigger} run")   # typed (summary.py)
    robots = {}
    for rid, r in run.robots.items():
        px = proxies[int(rid)]
        est, payload, msgs = r.link_bytes_est, r.total_bytes, r.total_msgs
        if est is None or payload is None or msgs is None:
            raise RuntimeError(f"robot {rid}: the launched summary has no wire counts "
                               f"(wire accounting {run.wire_accounting})")
        robots[rid] = {
            "tcp_up": px.up, "tcp_down": px.down, "connections": px.connections,
            "payload_bytes": payload, "msgs": msgs, "bytes": r.bytes,
            "link_bytes_est": est,
            "est_error": (est - px.up) / px.up if px.up else None,
            "overhead_per_msg": (px.up - payload - SESSION_BYTES) / msgs if msgs else None,
            "state_msgs": r.state_msgs, "cmd_msgs": r.cmd_msgs,
            "telemetry_msgs": r.telemetry_msgs,
            "rms_error_last10pct_m": r.rms_error_last10pct_m,
            "missed_ticks": r.missed_ticks,
        }
    fails = [f.reason for f in run.failures]
    return {"scenario": name, "trigger": trigger, "wall_s": time.time() - t0,
            "failures": fails, "passed": not fails, "load_before": load0,
            "load_after": loadavg(), "collisions": run.collisions,
            "deaths": run.deaths, "duration_s": run.duration_s,
            "frame_bytes": FRAME_BYTES, "session_bytes": SESSION_BYTES, "robots": robots}


def savings(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per scenario and trigger, each robot's byte saving against the continuous run."""
    base = {r["scenario"]: r for r in runs if r["trigger"] == "continuous"}
    out = []
    for run in runs:
        b = base.get(run["scenario"])
        if b is None or run["trigger"] == "continuous":
            continue
        tcp = [1 - r["tcp_up"] / b["robots"][rid]["tcp_up"] for rid, r in run["robots"].items()]
        wire = [1 - r["link_bytes_est"] / b["robots"][rid]["link_bytes_est"]
                for rid, r in run["robots"].items()]
        msgs = [1 - r["msgs"] / b["robots"][rid]["msgs"] for rid, r in run["robots"].items()]
        out.append({"scenario": run["scenario"], "trigger": run["trigger"],
                    "tcp_saving_min": min(tcp), "tcp_saving_median": float(np.median(tcp)),
                    "tcp_saving_max": max(tcp), "wire_saving_min": min(wire),
                    "wire_saving_max": max(wire), "msg_saving_min": min(msgs),
                    "msg_saving_max": max(msgs)})
    return out


def versus(runs: list[dict[str, Any]], ref: str) -> list[dict[str, Any]]:
    """Per scenario, each run's TCP bytes up per robot against the ``ref`` trigger's run:
    ``ratio = ref bytes / run bytes`` (> 1: the run sends fewer bytes than ``ref``)."""
    base = {r["scenario"]: r for r in runs if r["trigger"] == ref}
    out = []
    for run in runs:
        b = base.get(run["scenario"])
        if b is None or run["trigger"] == ref:
            continue
        per = {rid: {"tcp_up": r["tcp_up"], "ref_tcp_up": b["robots"][rid]["tcp_up"],
                     "ratio": b["robots"][rid]["tcp_up"] / r["tcp_up"],
                     "msgs": r["msgs"], "ref_msgs": b["robots"][rid]["msgs"],
                     "err": r["rms_error_last10pct_m"],
                     "ref_err": b["robots"][rid]["rms_error_last10pct_m"]}
               for rid, r in run["robots"].items() if r["tcp_up"]}
        ratios = [v["ratio"] for v in per.values()]
        out.append({"scenario": run["scenario"], "trigger": run["trigger"], "ref": ref,
                    "ratio_median": float(np.median(ratios)), "ratio_min": min(ratios),
                    "ratio_max": max(ratios), "robots": per,
                    "passed": run.get("passed"), "ref_passed": b.get("passed")})
    return out


def versus_table(data: dict[str, Any]) -> str:
    """Per robot: TCP bytes up of each run and of the reference, their ratio, errors."""
    out = []
    for v in data.get("versus", []):
        rows = [[rid, f"{x['tcp_up'] / 1000:.1f}", f"{x['ref_tcp_up'] / 1000:.1f}",
                 f"{x['ratio']:.2f}×", str(x["msgs"]), str(x["ref_msgs"]),
                 f"{1000 * x['err']:.1f}", f"{1000 * x['ref_err']:.1f}"]
                for rid, x in sorted(v["robots"].items(), key=lambda kv: int(kv[0]))]
        out.append(f"{v['scenario']}: `{v['trigger']}` against `{v['ref']}` — ratio "
                   f"(ref bytes / trigger bytes) median {v['ratio_median']:.2f}×, min "
                   f"{v['ratio_min']:.2f}×, max {v['ratio_max']:.2f}×; verdicts: "
                   f"{'pass' if v['passed'] else 'FAIL'} / "
                   f"{'pass' if v['ref_passed'] else 'FAIL'}\n\n" + md_table(
                       ["robot", "TCP up kB (trigger)", "TCP up kB (ref)", "ratio",
                        "msgs (trigger)", "msgs (ref)", "RMS err last 10 %, mm (trigger)",
                        "… (ref)"], rows))
    return "\n\n".join(out)


def report(data: dict[str, Any]) -> str:
    rows = []
    for run in data["runs"]:
        rs = run["robots"].values()
        errs = [abs(r["est_error"]) for r in rs if r["est_error"] is not None]
        tel = [r["bytes"]["telemetry"] / r["payload_bytes"] for r in rs if r["payload_bytes"]]
        rows.append([run["scenario"], run["trigger"], len(run["robots"]),
                     f"{np.mean([r['tcp_up'] for r in rs]) / 1000:.1f}",
                     f"{np.mean([r['link_bytes_est'] for r in rs]) / 1000:.1f}",
                     f"{100 * max(errs):.1f} %" + (" ✓" if max(errs) <= TOLERANCE else " ✗"),
                     f"{np.median([r['overhead_per_msg'] for r in rs]):.1f}",
                     f"{100 * np.mean(tel):.0f} %",
                     f"{max(r['rms_error_last10pct_m'] for r in rs):.4f}",
                     str(run["collisions"]),
                     f"{run['load_before'][0]:.1f}"])
    out = [md_table(["scenario", "trigger", "robots", "TCP up kB/robot (proxy)",
                     "wire estimate kB/robot", "worst |estimate − TCP| / TCP",
                     "(TCP − payload − session) / msgs, B (median)", "telemetry share of payload",
                     "worst RMS err last 10 % (m)", "contacts", "load (1 min)"], rows)]
    srows = [[s["scenario"], s["trigger"],
              f"{100 * s['tcp_saving_min']:.1f}–{100 * s['tcp_saving_max']:.1f} %",
              f"{100 * s['wire_saving_min']:.1f}–{100 * s['wire_saving_max']:.1f} %",
              f"{100 * s['msg_saving_min']:.1f}–{100 * s['msg_saving_max']:.1f} %"]
             for s in savings(data["runs"])]
    if srows:
        out.append(md_table(["scenario", "trigger",
                             "bytes saved vs continuous, TCP (per robot)",
                             "… wire monitor's estimate", "messages saved (all it publishes)"],
                            srows))
    if data.get("versus"):
        out.append(versus_table(data))
    return "\n\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", nargs="+", default=["paper_sim", "tree20"])
    ap.add_argument("--triggers", nargs="+", default=["continuous", "event", "predictive"])
    ap.add_argument("--out", default="link_bytes")
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--versus", default=None, metavar="TRIGGER",
                    help="also compare each run's bytes per robot with this trigger's run "
                         "(one of --triggers), e.g. periodic-plans:1.5")
    ap.add_argument("--append", action="store_true",
                    help="keep the recorded runs, replacing those of the same scenario and "
                         "trigger")
    args = ap.parse_args(argv)
    if args.report:
        print(report(json.loads((RESULTS / f"{args.out}.json").read_text())))
        return 0
    data: dict[str, Any] = {"bench": "link_bytes", "argv": sys.argv[1:],
                            "machine": machine_info(), "runs": []}
    if args.append and (RESULTS / f"{args.out}.json").is_file():
        old = json.loads((RESULTS / f"{args.out}.json").read_text())
        data["runs"] = [r for r in old["runs"] if not (
            r["scenario"] in args.scenarios and r["trigger"] in args.triggers)]
        data["argv_before"] = old.get("argv")
    for name in args.scenarios:
        for trig in args.triggers:
            print(f"link_bytes: {name} --trigger {trig} (load {loadavg()[0]:.1f})",
                  file=sys.stderr, flush=True)
            data["runs"].append(run_one(name, trig))
            write_results(args.out, data)          # nothing lost if a later run fails
    data["savings"] = savings(data["runs"])
    if args.versus:
        data["versus"] = versus(data["runs"], args.versus)
    return finish(args.out, data, report)


if __name__ == "__main__":
    sys.exit(main())
