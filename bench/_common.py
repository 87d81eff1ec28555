"""Shared helpers of the benchmark scripts: machine facts, scenario variants, launched runs.

Not a benchmark itself. Every script in ``bench/`` writes ``bench/results/<name>.json``
with a ``"machine"`` block (:func:`machine_info`) so a figure always travels with the
conditions it was measured under (load average before and after, git revision, dirty
files: other engineers edit the tree while these run).
"""

from __future__ import annotations

import copy
import json
import math
import os
import platform
import re
import shlex
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import yaml

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"
if str(ROOT) not in sys.path:              # `python bench/x.py` from anywhere
    sys.path.insert(0, str(ROOT))

from swarm.config.scenario import Scenario, parse_scenario  # noqa: E402
from swarm.ops.summary import (  # noqa: E402
    RobotSummary,
    RunSummary,
    SummaryError,
    load_summary,
)


# --------------------------------------------------------------------------------------
# Machine and load
# --------------------------------------------------------------------------------------
def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


def _mem_gb() -> float:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                return int(line.split()[1]) / 1024 / 1024
    except OSError:
        pass
    return math.nan


def loadavg() -> list[float]:
    """1, 5 and 15 minute load averages (empty where unavailable)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def _git(*args: str) -> str:
    try:
        out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                             timeout=10).stdout
        return out.rstrip("\n") if "--porcelain" in args else out.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def machine_info() -> dict[str, Any]:
    """nproc, CPU model, memory, Python / numpy / zenoh versions, load, git revision."""
    import numpy

    try:
        from importlib.metadata import version

        zenoh_v = version("eclipse-zenoh")
    except Exception:  # pragma: no cover - zenoh missing
        zenoh_v = "?"
    dirty = [line[3:] for line in _git("status", "--porcelain").splitlines()
             if line[:2].strip() and not line[3:].startswith("bench/")]
    return {
        "nproc": os.cpu_count(),
        "cpu": _cpu_model(),
        "mem_gb": round(_mem_gb(), 1),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "zenoh": zenoh_v,
        "platform": platform.platform(),
        "loadavg_start": loadavg(),
        "git": _git("rev-parse", "--short", "HEAD"),
        "git_dirty_outside_bench": dirty,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
    }


def write_results(name: str, data: dict[str, Any]) -> Path:
    """Write ``bench/results/<name>.json`` (machine block's end load added, and the
    command line when the result records neither ``"command"`` nor ``"argv"``)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    if "command" not in data and "argv" not in data:       # bench/report.py shows it
        data["command"] = " ".join(["python", *(shlex.quote(a) for a in (
            os.path.relpath(sys.argv[0], ROOT), *sys.argv[1:]))])
    data.setdefault("machine", machine_info())
    data["machine"]["loadavg_end"] = loadavg()
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(_finite(data), indent=2, default=_json_default) + "\n")
    return path


def finish(name: str, data: dict[str, Any], report: Callable[[dict[str, Any]], str],
           note: str = "") -> int:
    """The end of a benchmark's ``main``: write ``bench/results/<name>.json``, print the
    report, say on stderr where the results went (``note`` after it); exit status 0."""
    path = write_results(name, data)
    print(report(data))
    print(f"wrote {path}{note}", file=sys.stderr)
    return 0


def _finite(o: Any) -> Any:
    """NaN and infinities as null (strict JSON)."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


def _json_default(o: Any) -> Any:
    if isinstance(o, msgspec.Struct):      # a typed summary's part (e.g. a Death)
        return msgspec.to_builtins(o)
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub markdown table."""
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


# --------------------------------------------------------------------------------------
# Scenarios and their variants
# --------------------------------------------------------------------------------------
def raw_scenario(name: str) -> dict[str, Any]:
    """The YAML mapping of a shipped scenario (a fresh copy, free to edit)."""
    path = ROOT / "swarm" / "config" / "scenarios" / f"{name}.yaml"
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def variant(raw: dict[str, Any], **trigger: float) -> dict[str, Any]:
    """A copy of a scenario mapping with some ``trigger:`` fields replaced."""
    out = copy.deepcopy(raw)
    out.setdefault("trigger", {}).update(trigger)
    return out


def build(raw: dict[str, Any], source: str | None = None) -> Scenario:
    """Validate a scenario mapping."""
    return parse_scenario(raw, source=source or f"{raw.get('name', 'scenario')}.yaml")


#: ``top_view_spacing`` of the engine benchmarks' trees (frontier, stress, link bytes):
#: 0, the generator before its top-view rule, with which their figures were recorded
#: (BENCHMARKS.md §1, §7, §8); the engine has no camera, so the rule does not matter there.
RECORDED_TREES = 0.0


def tree_scenario(n_robots: int, seed: int = 0, top_view_spacing: float | None = None
                  ) -> tuple[dict[str, Any], str]:
    """A generated tree of ``n_robots``: ``(mapping, generator)``.

    Uses ``swarm.config.generate.generate_tree`` when the package has it, else the fallback
    :func:`fallback_tree` below (so the benchmarks do not depend on its arrival).
    ``top_view_spacing``: None for the generator's default (what ``swarm generate``
    writes), :data:`RECORDED_TREES` for the trees the engine benchmarks were recorded on.
    """
    try:
        from swarm.config.generate import generate_tree  # type: ignore[import-not-found]
    except ImportError:
        return fallback_tree(n_robots, seed), "bench._common.fallback_tree"
    if top_view_spacing is None:
        tree = generate_tree(n_robots, seed)
        gen = "swarm.config.generate.generate_tree"
    else:
        tree = generate_tree(n_robots, seed, top_view_spacing=top_view_spacing)
        gen = f"swarm.config.generate.generate_tree(top_view_spacing={top_view_spacing:g})"
    if isinstance(tree, Scenario):
        return dict(tree.raw), gen
    return copy.deepcopy(dict(tree)), gen


TURNS = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [5.0, 2.0, 0.0], [7.0, 2.0, 0.0], [9.0, 0.0, 0.0],
         [11.0, 0.0, 0.0]]
"""A leader path with four 45° turns (12.7 m), for :func:`with_turns`."""


def with_turns(raw: dict[str, Any]) -> dict[str, Any]:
    """A copy of a scenario whose leader follows :data:`TURNS` instead of its own path.

    The generated trees' leader goes straight at constant speed, where a robot fed its
    parent's velocity (feedforward) needs almost no updates; the turns make it need them.
    """
    out = copy.deepcopy(raw)
    out["leader"] = {**out["leader"], "waypoints": copy.deepcopy(TURNS)}
    out["name"] = f"{out['name']}turn"
    return out


def chain_scenario(n_robots: int, seed: int = 0) -> tuple[dict[str, Any], str]:
    """A generated chain of ``n_robots`` (``generate_tree(n, seed, branching=1)``)."""
    from swarm.config.generate import generate_tree

    raw = copy.deepcopy(dict(generate_tree(n_robots, seed, branching=1).raw))
    raw["name"] = f"chain{n_robots}"
    return raw, f"swarm.config.generate.generate_tree({n_robots}, {seed}, branching=1)"


CROSS_CURRENT = (0.0, 0.03, 0.0)
"""m/s: a steady current across the generated trees' straight path (+x), for
:func:`with_current`."""


def with_current(raw: dict[str, Any], mean: Sequence[float] = CROSS_CURRENT) -> dict[str, Any]:
    """A copy of a scenario with a steady current ``mean`` (m/s, no random part)."""
    out = copy.deepcopy(raw)
    phys = out.setdefault("physics", {})
    phys["current"] = {**phys.get("current", {}), "mean": [float(v) for v in mean], "std": 0.0}
    out["name"] = f"{out['name']}cross"
    return out


def frontier_scenario(name: str, seed: int = 0) -> tuple[dict[str, Any], str]:
    """A frontier scenario by name: a shipped one, ``treeN``, ``treeNturn``, ``treeNcross``
    (steady cross current :data:`CROSS_CURRENT`) or ``chainN``."""
    if name.startswith("chain"):
        return chain_scenario(int(name[5:]), seed)
    if name.startswith("tree"):
        body = name[4:]
        mod = next((m for m in ("turn", "cross") if body.endswith(m)), "")
        raw, gen = tree_scenario(int(body.removesuffix(mod) if mod else body), seed,
                                 top_view_spacing=RECORDED_TREES)
        if mod == "turn":
            return with_turns(raw), f"{gen} + bench._common.with_turns"
        if mod == "cross":
            return with_current(raw), f"{gen} + bench._common.with_current{CROSS_CURRENT}"
        return raw, gen
    return raw_scenario(name), f"swarm/config/scenarios/{name}.yaml"


def fallback_tree(n_robots: int, seed: int = 0, spacing: float = 1.2) -> dict[str, Any]:
    """A wedge of ``n_robots`` behind a virtual leader, each row hanging off the one ahead.

    Rows of ``w = ceil(sqrt(n))`` robots, ``spacing`` m apart; row 0 hangs off the
    leader, a robot of row ``i > 0`` off the robot ahead of it (so the tree is ``w``
    chains of depth ``n / w``). Planar, no tank; the leader turns once and passes two
    spheres that put the formation's flank robots into avoidance. Robots start 0.1-0.3
    m off their desired places (seeded).
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    w = max(1, math.ceil(math.sqrt(n_robots)))
    leader = n_robots + 1
    pos: dict[int, tuple[float, float]] = {leader: (0.0, 0.0)}
    parent: dict[int, int] = {}
    grid: dict[tuple[int, int], int] = {}
    for k in range(n_robots):
        rid = k + 1
        i, j = divmod(k, w)
        pos[rid] = (-(i + 1) * spacing, (j - (w - 1) / 2) * spacing)
        parent[rid] = leader if i == 0 else grid[(i - 1, j)]
        grid[(i, j)] = rid
    absolute = {leader: 0.0}
    links, robots = [], []
    for rid in range(1, n_robots + 1):
        px, py = pos[parent[rid]]
        x, y = pos[rid]
        a = math.atan2(y - py, x - px)
        absolute[rid] = a
        rel = (a - absolute[parent[rid]] + math.pi) % (2 * math.pi) - math.pi
        links.append({"parent": parent[rid], "child": rid, "alpha": float(rel), "beta": 0.0,
                      "d": float(math.hypot(x - px, y - py))})
        off = rng.uniform(0.1, 0.3) * np.array([math.cos(t := rng.uniform(0, 2 * math.pi)),
                                                 math.sin(t)])
        robots.append({"id": rid, "initial": [float(x + off[0]), float(y + off[1]), 0.0]})
    half = (w - 1) / 2 * spacing
    return {
        "name": f"tree{n_robots}",
        "description": f"fallback wedge tree of {n_robots} robots (bench/_common.py)",
        "tick_hz": 20, "settle_s": 10, "planar": True,
        "robot_defaults": {"radius": 0.15, "max_speed": 0.6},
        "leader": {"id": leader, "speed": 0.3, "start_s": 2.0,
                   "waypoints": [[0, 0, 0], [12, 0, 0], [18, 6, 0]]},
        "robots": robots, "links": links,
        "obstacles": [
            {"name": "sphere_a", "type": "sphere", "center": [6.0, half + 0.55, 0.0],
             "radius": 0.2},
            {"name": "sphere_b", "type": "sphere", "center": [14.0, -half - 2.0, 0.0],
             "radius": 0.2},
        ],
        "control": {"k": 0.5, "omega": 0.5, "feedforward": True},
        "apf": {"eta": 0.002, "d0": 0.05, "d_r": 0.5, "d_sen": 2.0, "f_max": 1.0,
                "delta": 0.1},
        "trigger": {"sigma": 1.0, "gamma": 0.2, "c0": 0.02, "reset_on_cruise": True,
                    "min_interval": 0.0},
        "pendulum": {"enabled": True, "m": 1.0, "k_g": 0.5, "max_deflection": 0.8},
        "physics": {"actuator_tau": 0.1, "rate_hz": 50},
        "localization": {"std_m": 0.005, "depth_std_m": 0.005, "rate_hz": 10, "q": 0.0002},
        "camera": {"rate_hz": 10, "follow": True, "view_m": [float(2 * half + 4),
                                                             float(n_robots / w + 4)],
                   "px_per_m": 60},
    }


def with_camera(raw: dict[str, Any], margin: float = 2.0, px_per_m: float = 90.0,
                rate_hz: float = 10.0) -> dict[str, Any]:
    """A copy of a scenario whose camera follows the swarm and sees the whole formation.

    A generated tree has no ``camera:`` section, and the default view (4.4 x 3.6 m,
    fixed at the origin) would leave most of a large formation unlocalized. The view is
    the formation's xy extent plus ``margin`` on each side. ``px_per_m = 90`` puts the
    0.3 m marker at 27 px: measured with ``simulator.camera.CameraModel`` on the
    generated trees, 60 px/m (18 px) detects only 50-70 % of the robots a frame under the
    default noise and blur, 90 and 120 px/m about 95 % (3 % are dropped on purpose).
    """
    import numpy as np

    out = copy.deepcopy(raw)
    sc = build(out)
    off = np.array([*sc.desired_offsets().values(), (0.0, 0.0, 0.0)])
    span = off[:, :2].max(0) - off[:, :2].min(0) + 2 * margin
    out["camera"] = {**out.get("camera", {}), "follow": True, "rate_hz": rate_hz,
                     "px_per_m": px_per_m,
                     "view_m": [round(float(span[0]), 2), round(float(span[1]), 2)]}
    return out


def write_temp_yaml(raw: dict[str, Any], tag: str) -> Path:
    """Write a scenario mapping to a temp YAML file (for ``swarm launch PATH``)."""
    fd, name = tempfile.mkstemp(prefix=f"bench-{tag}-", suffix=".yaml")
    with os.fdopen(fd, "w") as f:
        yaml.safe_dump(raw, f, sort_keys=False)
    return Path(name)


# --------------------------------------------------------------------------------------
# Launched runs
# --------------------------------------------------------------------------------------
def all_summaries(logdir: str | Path) -> dict[str, dict[str, Any]]:
    """The last ``SUMMARY {...}`` line of every ``<name>.log`` of a launched run."""
    out: dict[str, dict[str, Any]] = {}
    for log in sorted(Path(logdir).glob("*.log")):
        for line in reversed(log.read_text(errors="replace").splitlines()):
            if line.startswith("SUMMARY "):
                try:
                    out[log.stem] = json.loads(line[len("SUMMARY "):])
                except ValueError:
                    pass
                break
    return out


def robot_summaries(logdir: str | Path) -> dict[str, dict[str, Any]]:
    """The ``SUMMARY {...}`` line of every ``robotN.log`` of a launched run, by robot id."""
    out: dict[str, dict[str, Any]] = {}
    for log in sorted(Path(logdir).glob("robot*.log")):
        for line in reversed(log.read_text(errors="replace").splitlines()):
            if line.startswith("SUMMARY "):
                data = json.loads(line[len("SUMMARY "):])
                out[str(data.get("id", log.stem[5:]))] = data
                break
    return out


_STARTED = re.compile(r"launch: started (\S+) \(pid (\d+)\)")


def _proc_sample(pid: int, pss: bool = False) -> list[float] | None:
    """[CPU seconds, RSS MiB, PSS MiB or NaN] of a live PID from /proc, None if gone.

    PSS (proportional set size, /proc/PID/smaps_rollup) shares each page among the
    processes mapping it: unlike RSS, it adds up to the machine's memory.
    """
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        status = Path(f"/proc/{pid}/status").read_text()
        rollup = Path(f"/proc/{pid}/smaps_rollup").read_text() if pss else ""
    except OSError:
        return None
    f = stat.rsplit(")", 1)[1].split()
    cpu = (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    rss = next((int(line.split()[1]) / 1024 for line in status.splitlines()
                if line.startswith("VmRSS:")), None)
    pss_mb = next((int(line.split()[1]) / 1024 for line in rollup.splitlines()
                   if line.startswith("Pss:")), math.nan)
    return None if rss is None else [cpu, rss, pss_mb]


class Probe:
    """Listens to a launched swarm's physics truth and camera fixes.

    Records ``[arrival wall time, simulation time t]`` of every truth message (one per
    physics step) and ``[arrival, t, robot id]`` of every camera fix (one per robot seen
    per frame, from whichever camera tile owns it), decoding only the ``t`` field
    (msgpack), so that the steps and
    frames the world processes actually produced, and how late they arrive, can be
    counted over any window of the run. One more subscriber on the router, like the
    wire monitor.
    """

    def __init__(self, endpoint: str, ns: str) -> None:
        self.endpoint, self.ns = endpoint, ns
        self.truth: list[list[float]] = []
        self.camera: list[list[float]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.error: str | None = None

    @property
    def started(self) -> bool:
        return self._thread.ident is not None

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self.started:
            self._thread.join(10)

    def _run(self) -> None:
        import msgpack

        from swarm.net import keys
        from swarm.net.transport import load_config, open_session

        def recorder(rows: list[list[float]], by_robot: bool = False) -> Any:
            def on_sample(sample: Any) -> None:
                now = time.time()
                try:
                    t = msgpack.unpackb(bytes(sample.payload.to_bytes()))["t"]
                    rid = float(str(sample.key_expr).rsplit("/", 1)[1]) if by_robot else None
                except Exception:
                    return
                rows.append([now, float(t)] if rid is None else [now, float(t), rid])
            return on_sample

        try:
            conf = load_config(None, role="client", connect=[self.endpoint])
            with open_session(conf) as session:
                subs = [session.declare_subscriber(keys.truth_key(self.ns),
                                                   recorder(self.truth)),
                        session.declare_subscriber(keys.camera_key(self.ns, keys.ANY),
                                                   recorder(self.camera, by_robot=True))]
                self._stop.wait()
                for sub in subs:
                    sub.undeclare()
        except Exception as exc:   # a probe failure must not lose the run
            self.error = f"{type(exc).__name__}: {exc}"


def world_rates(rows: list[list[float]], epoch: float, speed: float, t_from: float,
                t_to: float) -> dict[str, float]:
    """Distinct instants ``t`` per second (physics steps, camera frames) and lateness
    (arrival − the wall instant of their ``t``) of the :class:`Probe` rows whose
    simulation time is in ``[t_from, t_to]``; for camera rows (with a robot id) also the
    fixes per robot per second (median, min)."""
    win = [r for r in rows if t_from <= r[1] <= t_to]
    if not win or t_to <= t_from:
        return {"n": 0}
    import numpy as np

    lag = np.array([1e3 * (r[0] - (epoch + r[1] / speed)) for r in win])
    instants = len({round(r[1], 6) for r in win})
    out = {"n": len(win), "per_s": instants / (t_to - t_from),
           "msgs_per_instant": len(win) / instants,
           "lag_p50_ms": float(np.percentile(lag, 50)),
           "lag_p99_ms": float(np.percentile(lag, 99)), "lag_max_ms": float(lag.max())}
    if win and len(win[0]) > 2:
        # camera fixes: the frame instants of several tiles coincide (one physics truth),
        # so distinct instants overstate any one camera; per robot they do not (one
        # owner at a time): the fixes each robot received per s
        per_robot: dict[float, set[float]] = {}
        for r in win:
            per_robot.setdefault(r[2], set()).add(round(r[1], 6))
        rates = np.array([len(v) for v in per_robot.values()]) / (t_to - t_from)
        out.update(robot_fixes_per_s_median=float(np.median(rates)),
                   robot_fixes_per_s_min=float(rates.min()), robots=len(per_robot))
    return out


def engine_messages(r: RobotSummary) -> int:
    """The state and command messages an engine robot sent (``publishes`` +
    ``commands``, which only an engine summary has: an error for a launched one)."""
    if r.publishes is None or r.commands is None:
        raise ValueError("not an engine summary: no publishes/commands per robot")
    return r.publishes + r.commands


@dataclass
class Launched:
    """One ``swarm launch`` as a benchmark sees it: the run's typed summary and what the
    benchmark measured around it.

    Attributes
    ----------
    summary : RunSummary
        ``--summary-json``, read with :func:`swarm.ops.summary.load_summary`.
    logdir : str
        The run's log directory (its children's logs and ``SUMMARY`` lines).
    robot_logs : dict
        Each robot's own ``SUMMARY`` line, by robot id (latencies, fixes, start time).
    samples : dict
        Every child's ``[wall time, CPU s, RSS MiB, PSS MiB]`` rows read from /proc.
    bench : dict
        ``argv``, ``exit_code``, ``wall_s``, ``git``, ``loadavg_before``/``_after``.
    probe : dict, optional
        With ``probe``: the :class:`Probe`'s ``truth`` and ``camera`` rows, ``error``.
    """

    summary: RunSummary
    logdir: str
    robot_logs: dict[str, dict[str, Any]]
    samples: dict[str, list[list[float]]]
    bench: dict[str, Any]
    probe: dict[str, Any] | None = None


def launch(scenario: str | Path, *, trigger: str = "event", duration: float | None = None,
           camera_noise: bool = True, speed: float = 1.0, seed: int = 0,
           timeout: float | None = None, sample_s: float = 0.5,
           probe: bool = False, extra: Sequence[str] = ()) -> Launched:
    """``swarm launch SCENARIO --headless --summary-json F``: its summary (typed), the
    robots' own SUMMARY lines, the load around the run and every child's ``[wall time,
    CPU s, RSS MiB, PSS MiB]`` read from /proc every ``sample_s`` (the children's PIDs
    come from the launcher's ``started NAME (pid N)`` lines), so that start-up (imports)
    and the run itself can be told apart (:class:`Launched`). With ``probe``, a
    :class:`Probe` listens to the truth and the camera fixes."""
    fd, out = tempfile.mkstemp(prefix="bench-launch-", suffix=".json")
    os.close(fd)
    argv = [sys.executable, "-m", "swarm", "launch", str(scenario), "--headless",
            "--summary-json", out, "--trigger", trigger, "--speed", repr(speed),
            "--seed", str(seed)]
    if duration is not None:
        argv += ["--duration", repr(duration)]
    if not camera_noise:
        argv.append("--no-camera-noise")
    argv += list(extra)                       # further launch options, as given
    prober = None
    if probe:
        from swarm.net.transport import free_tcp_port

        endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
        ns = f"bench{os.getpid()}x{int(time.time() * 1000) % 10**8}"
        argv += ["--listen", endpoint, "--ns", ns]
        prober = Probe(endpoint, ns)
    load0 = loadavg()
    t0 = time.time()
    pids: dict[str, int] = {}
    err: list[str] = []

    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)

    def read_stderr() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            err.append(line)
            m = _STARTED.search(line)
            if m:
                pids[m.group(1)] = int(m.group(2))

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    samples: dict[str, list[list[float]]] = {}
    k = 0
    while proc.poll() is None:
        if prober is not None and not prober.started and "wire" in pids:
            prober.start()           # the launcher starts the wire monitor once the router is up
        if timeout is not None and time.time() - t0 > timeout:
            proc.terminate()        # the launcher stops its own children on SIGTERM
            proc.wait(30)
            break
        now = time.time()
        for name, pid in list(pids.items()):
            got = _proc_sample(pid, pss=k % 4 == 0)     # PSS every 4th sample: dearer
            if got is not None:
                samples.setdefault(name, []).append([now, *got])
        k += 1
        time.sleep(sample_s)
    reader.join(5)
    if prober is not None:
        prober.stop()
    wall = time.time() - t0
    try:    # typed and validated (swarm/ops/summary.py): a missing field is an error here
        summary = load_summary(out, name="swarm launch --summary-json")
    except SummaryError as exc:
        raise RuntimeError(f"swarm launch failed (code {proc.returncode}): {exc}\n"
                           f"{''.join(err)[-3000:]}") from None
    finally:
        Path(out).unlink(missing_ok=True)
    if summary.logdir is None:
        raise RuntimeError("swarm launch wrote a summary without its logdir")
    return Launched(
        summary, summary.logdir, robot_summaries(summary.logdir), samples,
        bench={"argv": argv[1:], "exit_code": proc.returncode, "wall_s": wall,
               "git": _git("rev-parse", "--short", "HEAD"),
               "loadavg_before": load0, "loadavg_after": loadavg()},
        probe=({"truth": prober.truth, "camera": prober.camera, "error": prober.error}
               if prober is not None else None))


def steady_usage(samples: dict[str, list[list[float]]], t_from: float, t_to: float
                 ) -> dict[str, dict[str, float]]:
    """CPU (% of one core) and mean RSS of each child between two wall times.

    From the /proc samples of :func:`launch`: the CPU time a child used inside
    ``[t_from, t_to]`` over the length of its samples there (start-up excluded).
    """
    out = {}
    for name, rows in samples.items():
        win = [r for r in rows if t_from <= r[0] <= t_to]
        if len(win) < 2 or win[-1][0] <= win[0][0]:
            continue
        pss = [r[3] for r in win if len(r) > 3 and math.isfinite(r[3])]
        out[name] = {"cpu_pct": 100 * (win[-1][1] - win[0][1]) / (win[-1][0] - win[0][0]),
                     "rss_mb": sum(r[2] for r in win) / len(win),
                     "pss_mb": sum(pss) / len(pss) if pss else math.nan,
                     "window_s": win[-1][0] - win[0][0],
                     "startup_cpu_s": win[0][1]}
    return out


def pct(x: float, digits: int = 1) -> str:
    """``0.981`` → ``98.1 %``."""
    return "–" if x is None or not math.isfinite(x) else f"{100 * x:.{digits}f} %"
