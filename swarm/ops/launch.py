"""``swarm launch SCENARIO``: a whole swarm as local processes, supervised.

The launcher starts, each as its own OS process through the ``swarm`` command line
(never by forking after a Zenoh session is open): a Zenoh router on a free loopback
port, the pool physics, the camera, the virtual leader, one process per robot, the
wire monitor (and, on request, the dashboard, a recorder and the Foxglove bridge). It
hands all of them the same clock (``--epoch``, ``--speed``), watches them, reports a
process that dies within a poll period (0.1 s), and on Ctrl-C, SIGTERM or the end of the
run stops every process it started, by PID, leaving none behind. A launcher killed
with SIGKILL leaves none behind either: each child watches a pipe only the launcher
holds open and stops when it closes (swarm/ops/lifeline.py).

Its summary has the layout of the ``swarm simulate`` JSON (one type for both,
:class:`swarm.ops.summary.RunSummary`), filled with what the wire monitor saw:
``"wire": {"<class>": {"msgs", "bytes"}}`` and, per robot, ``state_msgs``, ``cmd_msgs``
(on the wire), ``reduction = 1 − (state + cmd) / (2 × control ticks)`` (docs/MATH.md §9), the
bytes of everything the robot published (``bytes`` per class, ``total_bytes``) and
``link_bytes_est``, what its TCP link to the router carries for them (the wire monitor's
estimate plus the replies to late joiners' catch-up queries, which the robot counts
itself: no subscriber sees a reply). With
``--compare`` each robot also gets ``byte_saving`` and ``msg_saving``: 1 − its bytes
(link estimate) / messages (everything it published) over the continuous run's.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from swarm.config.scenario import Scenario, load_scenario
from swarm.errors import SwarmError
from swarm.net.transport import free_tcp_port
from swarm.ops.barrier import (
    LEAD_PER_WORKER_S,
    LEAD_S,
    StartBarrier,
    barrier_timeout,
    process_name,
)
from swarm.ops.recording import RECORD_READY_PREFIX
from swarm.ops.router import READY_PREFIX as ROUTER_READY_PREFIX
from swarm.ops.runplan import (
    DEFAULT_RT_PRIORITY,
    LaunchOptions,
    RestartPolicy,
    RunPlan,
    launch_plan,
    token_roster,
)
from swarm.ops.scene import BRIDGE_READY_PREFIX
from swarm.ops.summary import RunSummary, load_summary, to_data
from swarm.ops.supervisor import (
    POLL_S,
    Child,
    Deferred,
    Supervisor,
    proc_usage,
    start_due,
    start_plan,
)
from swarm.ops.verdict import (
    WIRE_COUNTED,
    blocked_goals,
    fmt_reduction,
    judged,
    reduction,
    wire_accounting,
)
from swarm.ops.wire import FRAME_BYTES, ROBOT_CLASSES
from swarm.ops.wire import READY_PREFIX as WIRE_READY_PREFIX

__all__ = [
    "DEFAULT_RT_PRIORITY",
    "Child",
    "LaunchOptions",
    "RestartPolicy",
    "Supervisor",
    "launch",
    "options_from_args",
    "proc_usage",
    "run",
]


class ClockMaster:
    """The launcher's Zenoh side: sees the workers' tokens, hands out the clock.

    A client session of the swarm's router with a liveliness subscriber (history on) on
    ``swarm/<ns>/alive/**`` and the clock queryable, which answers only once
    :meth:`fix` has set the epoch; :meth:`fix` also publishes it on the clock key, so the
    processes waiting at the barrier (swarm/ops/barrier.py) get it at once.
    """

    def __init__(self, endpoint: str, ns: str, roster: dict[tuple[str, int], str],
                 config: str | None = None) -> None:
        import zenoh

        from swarm.net import keys
        from swarm.net.transport import load_config

        self._keys = keys
        self.ns = ns
        self.roster = roster     # (role, token id) -> process name (runplan.token_roster)
        self.tokens: dict[str, float] = {}        # process name -> wall time seen
        self.payload: bytes | None = None
        self._lock = threading.Lock()
        # (config: the launcher's own credentials under --secure, swarm/ops/secure.py)
        self.session = zenoh.open(load_config(config, role="client", connect=[endpoint]))
        self._sub = self.session.liveliness().declare_subscriber(
            keys.alive_key(ns, keys.ANY, keys.ANY), self._on_token, history=True)
        self._queryable = self.session.declare_queryable(keys.clock_key(ns), self._answer)

    def _on_token(self, sample: Any) -> None:
        import zenoh

        if sample.kind != zenoh.SampleKind.PUT:
            return
        name = process_name(str(sample.key_expr), self.roster)
        if name is not None:
            with self._lock:
                self.tokens.setdefault(name, time.time())

    def _answer(self, query: Any) -> None:
        payload = self.payload
        if payload is not None:
            query.reply(self._keys.clock_key(self.ns), payload)

    def seen(self) -> dict[str, float]:
        """Process name -> wall time its token was first seen."""
        with self._lock:
            return dict(self.tokens)

    def fix(self, epoch: float, speed: float) -> None:
        """Set the epoch: answer the clock queries from now on, and publish it."""
        from swarm.net.messages import ClockInfo

        self.payload = ClockInfo(epoch, speed).encode()
        self.session.put(self._keys.clock_key(self.ns), self.payload)

    def close(self) -> None:
        try:
            self._sub.undeclare()
            self._queryable.undeclare()
        finally:
            self.session.close()


def launch(scenario_arg: str, scenario: Scenario, options: LaunchOptions | None = None, *,
           logdir: Path | None = None, stop: threading.Event | None = None,
           quiet: bool = False) -> dict[str, Any]:
    """Run one swarm to the end of its mission (or ``stop``) and return its summary.

    ``options`` (:class:`LaunchOptions`, default all defaults) are the run's; ``logdir``
    (default a new temporary directory) holds each process's log and the wire counts.
    The plan (:func:`swarm.ops.runplan.launch_plan`) is built once, ``--secure``
    transforms it (each process with its own client config, :func:`_secure_run`), and
    the supervisor executes it: every worker is started without an epoch and holds at
    the start-up barrier (swarm/ops/barrier.py) until all of them are ready; then the
    launcher fixes t = 0. Robots with a ``late_start`` are not waited for: they join late.
    """
    o = options or LaunchOptions()
    stop = stop or threading.Event()
    duration = o.mission_s(scenario)
    ns, endpoint, logdir = _run_place(scenario, o.ns, o.listen, logdir)
    secured = _secure_run(scenario_arg, scenario, ns, endpoint, o.secure, quiet)
    plan = _plan(scenario_arg, scenario, o, ns, endpoint, logdir, secured)
    sup = Supervisor(logdir, quiet=quiet, policy=plan.restart)   # the plan's restart rule
    masters: list[ClockMaster] = []

    def open_master() -> None:
        masters.append(ClockMaster(plan.connect, ns, token_roster(scenario),
                                   config=secured.args_for("launcher")[1] if secured else None))

    wall0 = time.time()
    try:
        epoch, barrier_info = _execute(sup, plan, open_master, masters, o.speed, duration,
                                       stop, quiet)
    finally:
        sup.stop_all()
        for master in masters:
            master.close()
        if secured is not None:
            secured.close()
    wall = time.time() - wall0
    if stop.is_set():   # interrupted: count only the simulated time that went by
        duration = max(0.0, min(duration, (time.time() - epoch) * o.speed))
    return build_summary(scenario, o.trigger, duration, o.speed, wall, sup, logdir,
                         o.camera_noise, interrupted=stop.is_set(), safety=o.safety,
                         tolerate_restarts=o.tolerate_restarts,
                         barrier={**barrier_info, "epoch": epoch,
                                  "late": _late_robots(plan, barrier_info)},
                         secure=secured.summary() if secured is not None else None)


def _plan(scenario_arg: str, scenario: Scenario, o: LaunchOptions, ns: str,
          endpoint: str, logdir: Path, secured: Any) -> RunPlan:
    """The run's plan on its endpoint; under ``--secure`` (``secured``) on the secure
    run's endpoints, each process with its own credentials."""
    listen, connect = (secured.listen, secured.connect) if secured else (endpoint, endpoint)
    plan = launch_plan(scenario_arg, scenario, o, ns=ns, listen=listen, connect=connect,
                       wire_json=str(logdir / "wire.json"), ready=READY_LINES)
    return plan if secured is None else plan.with_extra_args(secured.args_for)


def _execute(sup: Supervisor, plan: RunPlan, open_master: Callable[[], None],
             masters: list[ClockMaster], speed: float, duration: float,
             stop: threading.Event, quiet: bool) -> tuple[float, dict[str, Any]]:
    """Start the plan (the clock master opens before the first worker), hold at the
    barrier, fix the epoch and supervise to the end; the epoch and the barrier's report."""
    deferred = start_plan(sup, plan, open_master)
    if not masters:
        raise SwarmError("the run plan has no worker: nothing to give the clock to")
    barrier = _hold_at_barrier(sup, masters[0], plan, deferred, stop, quiet)
    epoch = time.time() + LEAD_S + LEAD_PER_WORKER_S * len(barrier.expected)
    masters[0].fix(epoch, speed)
    barrier_info = barrier.report()
    if not quiet:
        _print_start(barrier_info, epoch, speed, duration)
    _supervise(sup, plan, epoch + duration / speed, stop, quiet, deferred)
    return epoch, barrier_info


def _secure_run(scenario_arg: str, scenario: Scenario, ns: str, endpoint: str,
                mode: str | None, quiet: bool) -> Any:
    """``--secure``: the run's credentials (a :class:`swarm.ops.secure.SecureRun`) on
    the port of ``endpoint`` (its ``args_for(name)``: each process's own config); None
    without it."""
    if mode is None:
        return None
    from swarm.ops.secure import SecureRun

    port = int(endpoint.rsplit(":", 1)[1])
    secured = SecureRun.create(scenario_arg, ns, port, mode, scenario=scenario)
    if not quiet:
        print(f"launch: secure ({mode}): secrets in {secured.root}, router "
              f"{secured.connect}", file=sys.stderr, flush=True)
    return secured


def _run_place(scenario: Scenario, ns: str | None, listen: str | None,
               logdir: Path | None) -> tuple[str, str, Path]:
    """The run's namespace (default a fresh one), router endpoint (default a free
    loopback port) and log directory (default a new temporary one, created)."""
    ns = ns or f"run{uuid.uuid4().hex[:8]}"
    endpoint = listen or f"tcp/127.0.0.1:{free_tcp_port()}"
    logdir = logdir or Path(tempfile.mkdtemp(prefix=f"swarm-{scenario.name}-"))
    logdir.mkdir(parents=True, exist_ok=True)
    return ns, endpoint, logdir


def _late_robots(plan: RunPlan, barrier_info: dict[str, Any]) -> list[str]:
    """The robots that missed t = 0: not ready at the barrier, or started after it."""
    robots = [p for p in plan.processes if p.role == "robot"]
    late = {p.name for p in robots if p.start_after_s is not None}
    return sorted({*barrier_info.get("not_ready", []), *late} & {p.name for p in robots},
                  key=lambda n: int(n[5:]))


READY_LINES = {"router": ROUTER_READY_PREFIX, "wire": WIRE_READY_PREFIX,
               "record": RECORD_READY_PREFIX, "foxglove": BRIDGE_READY_PREFIX}
"""The line each process role prints once ready, from the modules that print it."""


def _hold_at_barrier(sup: Supervisor, master: ClockMaster, plan: RunPlan,
                     deferred: Deferred, stop: threading.Event, quiet: bool
                     ) -> StartBarrier:
    """Wait until every worker started so far declared its token (or died, or the
    barrier's time limit); start the deferred robots meanwhile."""
    names = set(plan.workers())
    workers_now = [c.name for c in sup.children if c.name in names]
    barrier = StartBarrier(workers_now, time.time(), barrier_timeout(len(workers_now)))
    if not quiet:
        print(f"launch: waiting for {len(workers_now)} workers to be ready (start-up "
              f"barrier, at most {barrier.timeout:.0f} s)", file=sys.stderr, flush=True)
    while not stop.is_set():
        now = time.time()
        for name, at in master.seen().items():
            barrier.ready(name, at)
        for c in sup.poll(restart=False):    # no restart before t = 0
            barrier.died(c.name)
        if barrier.done(now):
            break
        start_due(sup, deferred, now)
        stop.wait(0.02)
    return barrier


def _print_start(barrier_info: dict[str, Any], epoch: float, speed: float,
                 duration: float) -> None:
    print(f"launch: {barrier_info['ready']}/{barrier_info['expected']} workers ready "
          f"after {barrier_info['wait_s']:.1f} s"
          + (f"; not ready: {barrier_info['not_ready']}"
             if barrier_info["not_ready"] else ""), file=sys.stderr, flush=True)
    print(f"launch: clock epoch {epoch!r} speed {speed!r} (simulated t = 0 at the "
          f"epoch, {duration:g} s of mission)", file=sys.stderr, flush=True)


def _supervise(sup: Supervisor, plan: RunPlan, end_wall: float,
               stop: threading.Event, quiet: bool, deferred: Deferred) -> None:
    """Watch the children (restarts, CPU and memory every second; the deferred robots'
    starts) until every worker is done, ``stop``, or 20 s past ``end_wall``; then stop
    the listeners (every process but the workers and the router)."""
    workers = plan.workers()
    next_sample = 0.0
    while not stop.is_set():
        start_due(sup, deferred, time.time())
        sup.poll(expected_end=end_wall)
        if time.monotonic() >= next_sample:
            sup.sample_usage()
            next_sample = time.monotonic() + 1.0
        if sup.settled(workers) and not sup.pending_restarts() and not deferred:
            break
        if time.time() > end_wall + 20.0:
            if not quiet:
                print("launch: processes still running 20 s after the end; stopping "
                      "them", file=sys.stderr, flush=True)
            break
        stop.wait(POLL_S)
    for c in sup.alive([p.name for p in plan.processes
                        if not p.worker and p.role != "router"]):
        sup.stop(c)


def build_summary(scenario: Scenario, trigger: str, duration: float, speed: float,
                  wall: float, sup: Supervisor, logdir: Path, camera_noise: bool,
                  interrupted: bool = False, safety: bool = True,
                  tolerate_restarts: bool = False, barrier: dict[str, Any] | None = None,
                  secure: dict[str, Any] | None = None) -> dict[str, Any]:
    """The run summary (children's summaries, wire counts, ``barrier``, ``secure``; None:
    not known), typed once and judged (:func:`swarm.ops.verdict.judged`), as plain data.
    Without the wire monitor's counts (``<logdir>/wire.json`` absent, unreadable, or
    counting nothing) the robots' ``state_msgs``, ``cmd_msgs`` and ``reduction`` are None
    and the run fails (``wire_accounting``, swarm/ops/verdict.py)."""
    sums = sup.summaries()
    physics = sums.get("physics", {})
    wire_json = _read_wire(logdir / "wire.json")
    accounting = wire_accounting(wire_json)
    wire: dict[str, Any] = wire_json or {}
    ticks = int(round(duration * scenario.tick_hz))
    restarts = {c.name: c.restarts for c in sup.children}
    owns = {r.id: sums.get(f"robot{r.id}", {}) for r in scenario.robots}
    robots = {str(rid): _robot_summary(own, physics.get("robots", {}).get(str(rid), {}),
                                       wire.get("robots", {}).get(str(rid), {}), ticks,
                                       scenario.tick_hz, bool(restarts.get(f"robot{rid}")),
                                       counted=accounting == WIRE_COUNTED)
              for rid, own in owns.items()}
    out = {
        "scenario": scenario.name,
        "trigger": trigger.split(":")[0],
        "trigger_spec": trigger,
        "duration_s": duration,
        "tick_hz": scenario.tick_hz,
        "wall_s": wall,
        "speed": speed,
        "camera_noise": camera_noise,
        "collisions": physics.get("collisions", -1),
        "contacts": physics.get("contacts", []),
        "safety": _safety_summary(scenario, safety, robots),
        "violations": physics.get("violations", {}),
        "min_clearance_m": physics.get("min_clearance_m", float("nan")),
        "watchdog_stops": physics.get("watchdog_stops", 0),
        "obstacles_triggering_avoidance": sorted(
            {o for own in owns.values() for o in own.get("obstacles_triggering_avoidance", [])}),
        "wire": wire.get("wire", {}),
        "wire_accounting": accounting,
        "tolerance_m": scenario.tolerance_m,
        "robots": robots,
        "leader": sums.get("leader", {}),
        **_process_facts(scenario, sup, sums),
        "tolerate_restarts": tolerate_restarts,
        "blocked_goals": blocked_goals(scenario),
        "interrupted": interrupted,
        "logdir": str(logdir),
        "barrier": barrier,
        "secure": secure,
    }
    return to_data(judged(out, tolerance_m=scenario.tolerance_m, name="launch summary"))


def _safety_summary(scenario: Scenario, safety: bool,
                    robots: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The ``safety`` block, as the engine's: on or off (``safety`` False:
    ``--no-safety``) and the filter's counts from the robots' own summaries."""
    conf = scenario.safety if safety else scenario.without_safety().safety
    per = {rid: {"interventions": r["safety_interventions"],
                 "infeasible": r["safety_infeasible"]} for rid, r in robots.items()}
    return {"enabled": conf.enabled, "filter": conf.filter_on,
            "current_rejection": conf.current_on,
            "interventions": sum(v["interventions"] for v in per.values()),
            "infeasible": sum(v["infeasible"] for v in per.values()), "robots": per}


def _read_wire(path: Path) -> dict[str, Any] | None:
    """The wire monitor's counts; None when it left no file or an unreadable one."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _process_facts(scenario: Scenario, sup: Supervisor,
                   sums: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The summary's facts about the processes themselves: the cameras' summaries,
    physics' and the cameras' scheduling (``--rt-priority``; swarm/net/priority.py),
    every child's pids, exit code, restarts and usage, and the deaths and restarts."""
    return {
        "cameras": {c.name: sums.get(c.name, {}) for c in scenario.cameras},
        "scheduling": {name: sums.get(name, {}).get("scheduling")
                       for name in ("physics", *(c.name for c in scenario.cameras))},
        "processes": {c.name: {"pid": c.pid, "pids": c.pids, "exit_code": c.proc.returncode,
                               "restarts": c.restarts, **c.usage}
                      for c in sup.children},
        "deaths": sup.deaths,
        "restarts": sup.restarted,
    }


def _robot_summary(own: dict[str, Any], ref: dict[str, Any], seen: dict[str, Any],
                   ticks: int, tick_hz: float, restarted: bool,
                   counted: bool = True) -> dict[str, Any]:
    """One robot's row of the run summary: its own ``SUMMARY`` line (``own``), the
    referee's errors (``ref``, from physics) and what the wire monitor saw (``seen``;
    ``counted`` False: the monitor left no counts, so the wire columns are None)."""
    state_msgs = seen.get("state", {}).get("msgs", 0) if counted else None
    cmd_msgs = seen.get("cmd", {}).get("msgs", 0) if counted else None
    updates = own.get("updates", 0)
    # Reductions over the ticks that ran control only (swarm/ops/verdict.py): a robot
    # that waited the whole run saved nothing, it never flew.
    executed = own.get("executed_ticks", own.get("ticks", 0) - own.get("waiting_ticks", 0))
    return {
        "ticks": ticks,
        "events": own.get("events", 0),
        "avoidance_ticks": own.get("avoidance_ticks", 0),
        "updates": updates,
        "update_reduction": reduction(updates, executed),
        "state_msgs": state_msgs,
        "cmd_msgs": cmd_msgs,
        "reduction": (reduction(state_msgs + cmd_msgs, executed, per_tick=2)
                      if state_msgs is not None and cmd_msgs is not None else None),
        "localized_t": own.get("localized_t"),
        "summary_missing": not own,
        "started_t": own.get("started_t"),
        "unjudged_ticks": (int(round((own.get("started_t") or 0.0) * tick_hz))
                           if restarted else 0),
        "own_state_msgs": own.get("state_msgs", 0),
        "keepalive_msgs": own.get("keepalive_msgs", 0),
        "injected_loss": own.get("injected_loss", 0),
        "own_cmd_msgs": own.get("cmd_msgs", 0),
        "executed_ticks": executed,
        "waiting_ticks": own.get("waiting_ticks", 0),
        "missed_ticks": own.get("missed_ticks", 0),
        "dropped": own.get("dropped", {}),
        "safety_interventions": own.get("safety_interventions", 0),
        "safety_infeasible": own.get("safety_infeasible", 0),
        "final_error_m": ref.get("final_error_m", float("nan")),
        "rms_error_last10pct_m": ref.get("rms_error_last10pct_m", float("nan")),
        # everything the robot published, as the wire monitor saw it (swarm.ops.wire)
        "telemetry_msgs": seen.get("telemetry", {}).get("msgs", 0),
        "bytes": {k: seen.get(k, {}).get("bytes", 0) for k in ROBOT_CLASSES},
        "total_msgs": seen.get("total", {}).get("msgs", 0),
        "total_bytes": seen.get("total", {}).get("bytes", 0),
        # the monitor's estimate, plus the replies to catch-up queries the robot counted
        # itself (its link carries them; no subscriber sees them)
        "query_replies": own.get("query_replies", 0),
        "link_bytes_est": (seen.get("link_bytes_est", 0) + own.get("query_reply_bytes", 0)
                           + FRAME_BYTES * own.get("query_replies", 0)),
    }


def _count(n: int | None) -> str:
    return "—" if n is None else str(n)


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def add_savings(summary: RunSummary, baseline: RunSummary) -> None:
    """Per robot, ``msg_saving`` and ``byte_saving`` against the continuous ``baseline``:
    1 − (all messages the robot published) / baseline's, and the same for its link bytes.
    None when the baseline saw nothing of that robot (no ratio to report)."""
    for rid, r in summary.robots.items():
        b = baseline.robots.get(rid)
        bm = (b.total_msgs or 0) if b is not None else 0
        bb = (b.link_bytes_est or 0) if b is not None else 0
        r.msg_saving = 1.0 - (r.total_msgs or 0) / bm if bm else None
        r.byte_saving = 1.0 - (r.link_bytes_est or 0) / bb if bb else None


def print_summary(summary: RunSummary, other: RunSummary | None = None) -> None:
    """A table of a launched run; with ``other``, the two side by side."""
    from rich.console import Console
    from rich.table import Table

    runs = [summary] if other is None else [other, summary]
    table = Table(title=f"{summary.scenario} on Zenoh — {summary.duration_s:.1f} s at "
                        f"{summary.tick_hz:g} Hz, speed "
                        f"{'—' if summary.speed is None else format(summary.speed, 'g')}",
                  caption="messages seen on the wire; reduction = 1 − (state + cmd) / "
                          "(2 × control ticks); kB = the robot's link bytes (everything it "
                          "published: state, cmd, telemetry, liveliness, with framing); "
                          "err = RMS formation error, last 10 %")
    table.add_column("robot", justify="right")
    for run_ in runs:
        tag = run_.trigger_spec.replace("continuous", "cont.").replace("periodic", "per.")
        for col in ("state", "cmd", "reduction", "kB", "err (m)"):
            table.add_column(f"{tag}\n{col}", justify="right")
    failing = {f.robot for f in summary.failures}
    if other is not None:
        table.add_column("msgs saved\nvs cont.", justify="right")
        table.add_column("bytes saved\nvs cont.", justify="right")
    for rid, mine in summary.robots.items():
        row = [rid]
        for run_ in runs:
            r = run_.robots[rid]
            row += [_count(r.state_msgs), _count(r.cmd_msgs), fmt_reduction(r.reduction),
                    f"{(r.link_bytes_est or 0) / 1000:.1f}",
                    f"{r.rms_error_last10pct_m:.3f}"]
        if other is not None:
            row += [_pct(mine.msg_saving), _pct(mine.byte_saving)]
        table.add_row(*row, style="red" if int(rid) in failing else None)
    console = Console()
    console.print(table)
    for run_ in runs:
        _print_notes(console, run_)


def _print_notes(console: Any, run_: RunSummary) -> None:
    """Below the table, for one run: its wire totals, deaths, failures (one unwrapped
    line each), refused real-time priorities and late starts."""
    tag = run_.trigger_spec
    console.print(f"[{tag}] collisions {run_.collisions}, min clearance "      # not markup
                  f"{run_.min_clearance_m:.3f} m, wire " + ", ".join(
                      f"{k} {v['msgs']} msgs/{v['bytes']} B"
                      for k, v in (run_.wire or {}).items() if v.get("msgs")), markup=False)
    for d in run_.deaths or []:
        console.print(f"[red]{d.name} (pid {d.pid}) died with code {d.code}[/red]")
    console.file.flush()
    for f in run_.failures:
        print(f"FAIL [{tag}] {f.reason}", flush=True)
    refused = [n for n, s in (run_.scheduling or {}).items() if s and "refused" in s]
    if refused:
        print(f"note [{tag}]: real-time priority refused for {', '.join(refused)}: they "
              "ran at normal priority", flush=True)
    late = (run_.barrier or {}).get("late")
    if late:
        print(f"late start [{tag}]: {', '.join(late)} missed t = 0 (not ready at the "
              "start-up barrier)", flush=True)


def options_from_args(args: argparse.Namespace, scenario: Scenario) -> LaunchOptions:
    """The run's options from ``swarm launch``'s arguments (swarm/ops/commands.py), built
    once: the trigger defaults to the scenario's, the dashboard is on unless
    ``--headless``."""
    return LaunchOptions(
        trigger=args.trigger or scenario.default_trigger, speed=args.speed,
        duration=args.duration, seed=args.seed, ns=args.ns, listen=args.listen,
        camera_noise=not args.no_camera_noise, dashboard=not args.headless,
        record=args.record, foxglove=args.foxglove,
        restart=RestartPolicy(args.restart, args.max_restarts, args.restart_backoff),
        keepalive=args.keepalive, drop_state=args.drop_state, safety=not args.no_safety,
        secure=getattr(args, "secure", None), rt_priority=args.rt_priority,
        tolerate_restarts=getattr(args, "tolerate_restarts", False),
        camera_device=getattr(args, "camera_device", None),
        fake_firmware=getattr(args, "fake_firmware", False))


def run(args: argparse.Namespace) -> int:
    """``swarm launch SCENARIO [...]``."""
    scenario = load_scenario(args.scenario)
    for rid, why in blocked_goals(scenario).items():
        print(f"swarm launch: warning: robot {rid}'s goal is blocked: {why}",
              file=sys.stderr, flush=True)
    if args.duration is not None and args.duration > scenario.duration_s + 60:
        raise SwarmError(f"--duration {args.duration:g} s is far beyond the mission "
                         f"({scenario.duration_s:.1f} s)")
    stop = threading.Event()
    from swarm.ops.router import handle_stop_signals

    options = options_from_args(args, scenario)
    with handle_stop_signals(stop):
        baseline = None
        if args.compare:
            baseline = load_summary(launch(args.scenario, scenario, replace(
                options, trigger="continuous", dashboard=False), stop=stop),
                name="the continuous run")
        summary = load_summary(launch(args.scenario, scenario, options, stop=stop),
                               name="the run")
    if baseline is not None:
        add_savings(summary, baseline)
        summary.baseline = baseline
    print_summary(summary, baseline)
    if args.summary_json:
        Path(args.summary_json).write_text(json.dumps(to_data(summary), indent=2) + "\n")
    if stop.is_set():
        return 130
    # A robot that did not fly, missing wire counts, a death (recovered or not, unless
    # --tolerate-restarts): swarm/ops/verdict.py, in either run.
    failed = summary.failures or (baseline.failures if baseline is not None else [])
    return 1 if failed else 0


if os.name != "posix":  # pragma: no cover
    raise SwarmError("swarm launch needs a POSIX system (process groups, signals)")
