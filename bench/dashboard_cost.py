"""What the live dashboard costs: its CPU at 16 and 64 robots, and the robots' missed
ticks with and without it.

Two parts, in one run:

* ``replay`` (cheap, no process): the dashboard's UI thread — the encoded traffic of N
  robots at the rates a launched tree sends or more (truth at the physics rate, 100 Hz
  for a generated tree, with every robot; a camera fix per robot at 10 Hz; telemetry
  per robot at 1 Hz and a state and a command per robot at 2 Hz, above what cruising
  robots send) through its ``Feeder`` (key class, byte counts, the Inbox's decoding and
  validation, the model), and a frame every 0.2 s (the default 5 frames/s) at 80 × 24
  and 200 × 60, rendered and written to a rich console of that size; CPU time
  (``time.process_time``) per second of traffic, i.e. the share of one core. Zenoh's
  own receive threads are not in it (the launch part has them).
* ``launch`` (``--launch N [N ...]``, heavy: ``2 × --pairs`` launches of each N):
  ``swarm launch`` of a generated tree (``generate_tree(N, seed=7)``, what
  ``swarm generate tree --robots N --seed 7`` writes), headless, alternately without
  and with ``swarm dashboard`` drawing in a detached 80 × 24 tmux session on the same
  router, back to back in one run (pairs in the order without/with, then with/without,
  …, so that a drift of the machine's load falls on both); the dashboard's CPU read
  from /proc over the mission, and each robot's missed ticks from the launcher's
  summary, for every launch; per N, the medians and minimums of both and the ratio
  with / without of the medians and of the minimums (``paired``).

    nice -n 19 .venv/bin/python bench/dashboard_cost.py                  # replay only
    nice -n 19 .venv/bin/python bench/dashboard_cost.py --launch 16      # and 2 launches
    nice -n 19 .venv/bin/python bench/dashboard_cost.py --no-replay --launch 64 \
        --pairs 2 --duration 20 --append          # 4 launches, added to the results

Writes ``bench/results/dashboard_cost.json`` (the command included) and prints a
markdown table; with ``--append`` the results already there are kept and this run is
added under ``"runs"`` (its own command, machine and load).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import msgspec
from _common import RESULTS, ROOT, _proc_sample, finish, launch, loadavg, machine_info, md_table

from dashboards.model import DashboardModel
from dashboards.render import render
from dashboards.view import ViewState
from swarm.config.generate import generate_tree
from swarm.net.messages import CameraFix, Command, RobotState, Telemetry, Truth

SIZES = ((80, 24), (200, 60))
FPS = 5.0


# --------------------------------------------------------------------------- replay

def _traffic(sc: Any, k: int, ns: str, hz: int) -> list[tuple[str, bytes]]:
    """The encoded samples of physics step ``k`` (at ``hz``) of ``sc``'s robots, at the
    rates of a launched tree (module docstring)."""
    from swarm.net import keys

    ids = tuple(r.id for r in sc.robots)
    n = len(ids)
    t = k / hz
    pos = tuple((r.initial[0] + 0.01 * t, r.initial[1], r.initial[2]) for r in sc.robots)
    out = [(keys.truth_key(ns), Truth(k, t, ids, pos, ((0.01, 0.0, 0.0),) * n, 0,
                                      0.3).encode())]
    if k % (hz // 10) == 0:
        out += [(keys.camera_key(ns, i), CameraFix(i, k, t, p, (0.003, 0.003, 0.005)).encode())
                for i, p in zip(ids, pos)]
    if k % (hz // 2) == 0:
        for i, p in zip(ids, pos):
            out.append((keys.state_key(ns, i), RobotState(
                i, k, t, p, (0.01, 0, 0), 1.0, 0.0, int(i % 5 == 0), k).encode()))
            out.append((keys.cmd_key(ns, i), Command(i, k, t, (0.01, 0.0, 0.0)).encode()))
    if k % hz == 0:
        out += [(keys.telemetry_key(ns, i), Telemetry(
            i, k, t, int(i % 5 == 0), int(20 * t), k, 0, k, k, k, 0.01 * (i % 7),
            (1.0, 0.0, 0.8), (1.0, 0.0, 0.8), p, p, 0.004, {}, 0, t, 0, 0).encode())
            for i, p in zip(ids, pos)]
    return out


def replay(n: int, seconds: float, width: int, height: int) -> dict[str, Any]:
    """CPU of the dashboard's UI thread for ``seconds`` of the traffic of ``n`` robots:
    each sample through the :class:`Feeder` (key class, bytes, the Inbox's decoding and
    validation, the model), and a frame every 1/FPS s rendered to a console of
    ``width × height`` (the escape codes a terminal would be sent)."""
    from types import SimpleNamespace

    from rich.console import Console

    from dashboards.live import Feeder

    sc = generate_tree(n, seed=7)
    model = DashboardModel(sc, ns="bench")
    feeder = Feeder(model, clock=lambda: 0.0)
    view = ViewState()
    console = Console(width=width, height=height, file=io.StringIO(), force_terminal=True,
                      color_system="truecolor", legacy_windows=False)
    for r in sc.robots:
        model.on_alive("robot", r.id, True, now=0.0)
    model.on_alive("leader", sc.leader.id, True, now=0.0)
    frames = samples = 0
    ingest = draw = 0.0
    next_frame = 0.0
    hz = int(round(sc.physics.rate_hz))
    for k in range(int(seconds * hz) + 1):
        t = k / hz
        batch = [SimpleNamespace(key_expr=key, payload=payload)
                 for key, payload in _traffic(sc, k, "bench", hz)]
        c0 = time.process_time()
        for sample in batch:
            feeder.sample(sample, t)       # type: ignore[arg-type]
        c1 = time.process_time()
        ingest += c1 - c0
        samples += len(batch)
        if t >= next_frame:
            next_frame += 1.0 / FPS
            model.advance(t)
            console.print(render(model, width, height, view))
            console.file = io.StringIO()
            frames += 1
            draw += time.process_time() - c1
    return {"robots": n, "size": f"{width}x{height}", "seconds": seconds, "frames": frames,
            "samples": samples, "dropped_by_inbox": dict(feeder.inbox.drops.as_dict()),
            "ingest_cpu_s": ingest, "frames_cpu_s": draw,
            "ms_per_frame": 1e3 * draw / max(1, frames),
            "us_per_sample": 1e6 * ingest / max(1, samples),
            "cpu_share_of_one_core": (ingest + draw) / seconds}


# --------------------------------------------------------------------------- launch

def _tmux(sock: str, *args: str) -> subprocess.CompletedProcess[str]:
    tmux = shutil.which("tmux")
    if tmux is None:
        raise RuntimeError("tmux is not installed: the launch part needs a terminal")
    return subprocess.run([tmux, "-u", "-S", sock, *args], capture_output=True, text=True,
                          timeout=15)


def launched(n: int, duration: float, with_dashboard: bool) -> dict[str, Any]:
    """One ``swarm launch`` of a generated tree of ``n`` robots (headless), with the
    dashboard in a detached 80 × 24 tmux session on its router or without."""
    from swarm.config.generate import generate_tree as gen
    from swarm.net.transport import free_tcp_port, wait_for_router

    raw = dict(gen(n, seed=7).raw)
    import yaml

    fd, path = tempfile.mkstemp(prefix=f"bench-tree{n}-", suffix=".yaml")
    os.close(fd)
    Path(path).write_text(yaml.safe_dump(raw, sort_keys=False))
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    ns = f"dashcost{os.getpid()}{int(with_dashboard)}"
    sock = tempfile.mktemp(prefix="bench-tmux-")
    dash: dict[str, Any] = {"pid": None, "samples": [], "screens": []}
    stop = threading.Event()

    def watch() -> None:
        # the dashboard, once the router is up; its CPU from /proc every 0.5 s
        try:
            wait_for_router(endpoint, timeout=60)
        except Exception as exc:  # the launch failed: it will say why
            dash["error"] = str(exc)
            return
        cmd = "exec " + " ".join(shlex.quote(a) for a in (
            sys.executable, "-m", "swarm", "dashboard", "--connect", endpoint, "--ns", ns,
            "--scenario", path, "--duration", str(duration + 120), "--end-t", repr(duration)))
        made = _tmux(sock, "new-session", "-d", "-s", "d", "-x", "80", "-y", "24",
                     "-c", str(ROOT), cmd)
        if made.returncode != 0:
            dash["error"] = made.stderr
            return
        pid = int(_tmux(sock, "display", "-p", "-t", "d", "#{pane_pid}").stdout.strip())
        dash["pid"] = pid
        k = 0
        while not stop.is_set():
            got = _proc_sample(pid)
            if got is not None:
                dash["samples"].append([time.time(), got[0], got[1]])
            if k % 4 == 0:      # the screen every 2 s; one of the mission is kept below
                dash["screens"].append(
                    (time.time(), _tmux(sock, "capture-pane", "-p", "-t", "d").stdout))
            k += 1
            stop.wait(0.5)

    watcher = threading.Thread(target=watch, daemon=True)
    if with_dashboard:
        watcher.start()
    try:
        run = launch(path, duration=duration, extra=["--listen", endpoint, "--ns", ns],
                     timeout=duration * 4 + 120)
    finally:
        stop.set()
        if with_dashboard:
            watcher.join(20)
            _tmux(sock, "kill-server")
        Path(path).unlink(missing_ok=True)
    summary = run.summary
    missed = {rid: r.missed_ticks for rid, r in summary.robots.items()}
    ticks = {rid: r.ticks for rid, r in summary.robots.items()}
    out: dict[str, Any] = {
        "robots": n, "dashboard": with_dashboard, "duration_s": duration,
        "wall_s": summary.wall_s, "missed_ticks_total": sum(missed.values()),
        "missed_ticks_max": max(missed.values(), default=0),
        "ticks_total": sum(ticks.values()),
        "missed_share": sum(missed.values()) / max(1, sum(ticks.values()) + sum(missed.values())),
        "missed_ticks": missed, "failures": msgspec.to_builtins(summary.failures),
        "loadavg_before": run.bench["loadavg_before"],
        "loadavg_after": run.bench["loadavg_after"],
        "argv": run.bench["argv"],
    }
    barrier = summary.barrier or {}
    out["startup_wait_s"] = barrier.get("wait_s")     # until every worker was ready
    out["late_robots"] = barrier.get("late")
    rows = dash["samples"]
    if with_dashboard and len(rows) >= 2:
        # over the mission (the clock's epoch to its end) when the summary has the epoch,
        # else from 5 s after the dashboard started; and over its whole life
        epoch = barrier.get("epoch")
        win = ([r for r in rows if epoch <= r[0] <= epoch + duration] if epoch else
               [r for r in rows if r[0] >= rows[0][0] + 5.0])
        if len(win) < 2:
            win = rows
        out["dashboard_cpu_pct"] = 100 * (win[-1][1] - win[0][1]) / max(1e-9,
                                                                          win[-1][0] - win[0][0])
        out["dashboard_cpu_window"] = "mission" if epoch and win is not rows else "life"
        out["dashboard_cpu_s_total"] = rows[-1][1]
        out["dashboard_cpu_pct_life"] = 100 * rows[-1][1] / max(1e-9, rows[-1][0] - rows[0][0])
        out["dashboard_startup_cpu_s"] = rows[0][1]
        out["dashboard_rss_mb"] = rows[-1][2]
        # the screen nearest 0.8 of the mission: a frame of it, not its end
        at = (epoch or rows[0][0]) + 0.8 * duration
        out["dashboard_screen"] = min(dash["screens"], key=lambda x: abs(x[0] - at),
                                      default=(0, ""))[1]
    elif with_dashboard:
        out["dashboard_error"] = dash.get("error", "no /proc samples of the dashboard")
    return out


# --------------------------------------------------------------------------- main

def paired(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per robot count, the launches without and with the dashboard of one run side by
    side: missed ticks (total over the robots) and the dashboard's CPU, median and
    minimum, and the ratios with / without of the medians and of the minimums."""
    out = []
    for n in sorted({r["robots"] for r in runs}):
        ok = [r for r in runs if r["robots"] == n and "error" not in r]
        off = [r["missed_ticks_total"] for r in ok if not r["dashboard"]]
        on = [r["missed_ticks_total"] for r in ok if r["dashboard"]]
        cpu = [r["dashboard_cpu_pct"] for r in ok if "dashboard_cpu_pct" in r]
        row: dict[str, Any] = {
            "robots": n, "launches": len([r for r in runs if r["robots"] == n]),
            "failed_launches": len([r for r in runs if r["robots"] == n and "error" in r]),
            "missed_without": off, "missed_with": on,
            "ticks_per_launch": statistics.median([r["ticks_total"] for r in ok])
            if ok else None,
            "dashboard_cpu_pct": cpu}
        if off and on:
            row |= {"missed_without_median": statistics.median(off),
                    "missed_without_min": min(off),
                    "missed_with_median": statistics.median(on),
                    "missed_with_min": min(on),
                    "ratio_of_medians": statistics.median(on) / max(1, statistics.median(off)),
                    "ratio_of_minimums": min(on) / max(1, min(off))}
        if cpu:
            row |= {"dashboard_cpu_pct_median": statistics.median(cpu),
                    "dashboard_cpu_pct_min": min(cpu)}
        out.append(row)
    return out


def report(data: dict[str, Any]) -> str:
    lines = []
    if data.get("replay"):
        lines += ["Dashboard replay: samples through the Feeder + frames at 5 frames/s", "",
                  md_table(["robots", "size", "samples/s", "µs/sample", "ms/frame",
                            "CPU % of a core"],
                           [[r["robots"], r["size"], f"{r['samples'] / r['seconds']:.0f}",
                             f"{r['us_per_sample']:.0f}", f"{r['ms_per_frame']:.1f}",
                             f"{100 * r['cpu_share_of_one_core']:.1f}"]
                            for r in data["replay"]])]
    if data.get("launch"):
        lines += ["", "Launched (generated tree, dashboard in tmux 80 × 24), in order", "",
                  md_table(["robots", "dashboard", "dashboard CPU %", "missed ticks",
                            "max per robot", "share", "load before"],
                           [[r["robots"], "yes" if r["dashboard"] else "no",
                             f"{r.get('dashboard_cpu_pct', float('nan')):.1f}"
                             if r["dashboard"] else "–",
                             r.get("missed_ticks_total", r.get("error", "?")),
                             r.get("missed_ticks_max", "–"),
                             f"{100 * r['missed_share']:.2f} %" if "missed_share" in r
                             else "–",
                             " ".join(f"{x:.1f}" for x in r["loadavg_before"])]
                            for r in data["launch"]])]
    if data.get("paired"):
        def m(row: dict[str, Any], key: str, fmt: str = "{}") -> str:
            return fmt.format(row[key]) if row.get(key) is not None else "–"

        lines += ["", "Without / with the dashboard, in this run (median, min)", "",
                  md_table(["robots", "launches", "ticks each", "missed without",
                            "missed with", "ratio (medians, minimums)",
                            "dashboard CPU % (median, min)"],
                           [[p["robots"], p["launches"], m(p, "ticks_per_launch"),
                             f"{m(p, 'missed_without_median')}, {m(p, 'missed_without_min')}",
                             f"{m(p, 'missed_with_median')}, {m(p, 'missed_with_min')}",
                             f"{m(p, 'ratio_of_medians', '{:.2f}')}, "
                             f"{m(p, 'ratio_of_minimums', '{:.2f}')}",
                             f"{m(p, 'dashboard_cpu_pct_median', '{:.1f}')}, "
                             f"{m(p, 'dashboard_cpu_pct_min', '{:.1f}')}"]
                            for p in data["paired"]])]
    for run in data.get("runs", []):
        lines += ["", f"(kept run: {run['command']})", report(run)]
    return "\n".join(lines)


def launch_pairs(sizes: list[int], pairs: int, duration: float) -> list[dict[str, Any]]:
    """``pairs`` pairs of launches of each size, alternating without/with the dashboard
    (without first in even pairs, with first in odd ones); a launch that fails is kept
    with its error and the others go on."""
    out = []
    for n in sizes:
        for i in range(pairs):
            for with_dash in ((False, True) if i % 2 == 0 else (True, False)):
                load0 = loadavg()
                try:
                    out.append(launched(n, duration, with_dash) | {"pair": i})
                except Exception as exc:  # recorded, never called a success
                    out.append({"robots": n, "dashboard": with_dash, "pair": i,
                                "duration_s": duration, "error": str(exc)[-2000:],
                                "loadavg_before": load0, "loadavg_after": loadavg()})
                print(f"launch {n} robots, dashboard {with_dash}, pair {i}: "
                      f"{out[-1].get('missed_ticks_total', out[-1].get('error'))}",
                      file=sys.stderr, flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[16, 64],
                    help="replay sizes (default 16 64)")
    ap.add_argument("--seconds", type=float, default=20.0, help="replayed traffic, s")
    ap.add_argument("--no-replay", action="store_true", help="skip the replay part")
    ap.add_argument("--launch", type=int, nargs="+", default=None, metavar="N",
                    help="also launch N robots (each N given), without and with the "
                         "dashboard, --pairs times")
    ap.add_argument("--pairs", type=int, default=1,
                    help="pairs of launches (without, with) of each N (default 1)")
    ap.add_argument("--duration", type=float, default=30.0,
                    help="simulated s of each launch (default 30)")
    ap.add_argument("--append", action="store_true",
                    help="keep the results already in bench/results/dashboard_cost.json "
                         "and add this run under \"runs\"")
    args = ap.parse_args()
    if args.pairs < 1:
        ap.error("--pairs must be at least 1")
    data: dict[str, Any] = {
        "command": " ".join(["nice -n 19 python bench/dashboard_cost.py", *sys.argv[1:]]),
        "what": __doc__.split("\n\n")[1].strip(),
        "replay": [], "launch": []}
    if not args.no_replay:
        load0 = loadavg()
        for n in args.robots:
            for w, h in SIZES:
                data["replay"].append(replay(n, args.seconds, w, h))
        data["replay_loadavg"] = [load0, loadavg()]
    if args.launch:
        data["machine"] = machine_info()
        data["launch"] = launch_pairs(args.launch, args.pairs, args.duration)
        data["paired"] = paired(data["launch"])
    if args.append:
        path = RESULTS / "dashboard_cost.json"
        kept = json.loads(path.read_text())
        data.setdefault("machine", machine_info())
        data["machine"]["loadavg_end"] = loadavg()
        kept.setdefault("runs", []).append(data)
        data = kept
    return finish("dashboard_cost", data, report)


if __name__ == "__main__":
    raise SystemExit(main())
