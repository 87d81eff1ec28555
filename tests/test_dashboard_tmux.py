"""The live dashboard against real Zenoh traffic: in-process with a capture console,
as a process stopped by a signal, and in a real terminal (tmux) on a launched swarm."""

from __future__ import annotations

import io
import re
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest
import zenoh
from rich.console import Console

from dashboards import live
from swarm.net import keys
from swarm.net.messages import Telemetry, Truth
from swarm.net.transport import free_tcp_port, load_config, wait_for_router

pytestmark = pytest.mark.zenoh

REPO = Path(__file__).resolve().parents[1]
TMUX = shutil.which("tmux")


def fresh_ns() -> str:
    return f"dash{uuid.uuid4().hex[:10]}"


def wait_matching(publisher: zenoh.Publisher, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not publisher.matching_status.matching:
        if time.monotonic() > deadline:
            raise AssertionError(f"no subscriber for {publisher.key_expr} within {timeout} s")
        time.sleep(0.02)


def publish_swarm(endpoint: str, ns: str, seconds: float, stop: threading.Event,
                  lose_robot_at: float | None = None) -> None:
    """A fake swarm: truth at 50 Hz, telemetry at 5 Hz, a token per process, one bad
    payload on a state key."""
    conf = load_config(None, role="client", connect=[endpoint])
    with zenoh.open(conf) as s:
        tokens = {name: s.liveliness().declare_token(keys.alive_key(ns, role, ident))
                  for name, role, ident in (("r1", "robot", 1), ("r2", "robot", 2),
                                            ("leader", "leader", 3))}
        truth = s.declare_publisher(keys.truth_key(ns))
        tel = {rid: s.declare_publisher(keys.telemetry_key(ns, rid)) for rid in (1, 2)}
        bad = s.declare_publisher(keys.state_key(ns, 2))
        wait_matching(truth)
        bad.put(b"\xc1 not msgpack")
        t0 = time.monotonic()
        k = 0
        while not stop.is_set() and (t := time.monotonic() - t0) < seconds:
            p = ((-1.0 + 0.1 * t, 0.2, 0.0), (0.5, -0.3 + 0.05 * t, 0.0))
            truth.put(Truth(k, t, (1, 2), p, ((0.1, 0, 0), (0, 0.05, 0)), 0, 0.4).encode())
            if k % 10 == 0:
                for rid in (1, 2):
                    tel[rid].put(Telemetry(
                        rid, k, t, 0, int(20 * t), 2, 0, 3, 2, 2, 0.02, (-2.5, 0.0, 0.8),
                        (3.8, 0.0, 0.8), p[rid - 1], (0.0, 0.0, 0.0), 0.003).encode())
            if lose_robot_at is not None and t > lose_robot_at and "r2" in tokens:
                tokens.pop("r2").undeclare()
            k += 1
            time.sleep(0.02)
        for token in tokens.values():
            token.undeclare()


# --------------------------------------------------------------------------- in process

def test_main_draws_published_traffic_on_an_injected_console(zenoh_router):
    ns = fresh_ns()
    stop = threading.Event()
    pub = threading.Thread(target=publish_swarm,
                           args=(zenoh_router.endpoint, ns, 30.0, stop, 1.5), daemon=True)
    console = Console(width=100, height=30, file=io.StringIO(), record=True,
                      color_system=None, force_terminal=False)
    frames: list[int] = []
    conf = load_config(None, role="client", connect=[zenoh_router.endpoint])
    pub.start()
    try:
        model = live.main(conf, ns, None, console, time.monotonic, duration=4.0,
                          on_frame=lambda m: frames.append(m.truths))
    finally:
        stop.set()
        pub.join(timeout=10)
    assert len(frames) >= 5 * 3                      # >= 5 frames/s over ~4 s
    assert model.truths > 50 and frames[-1] > frames[0]
    assert model.robots[1].ticks is not None and model.robots[2].err == pytest.approx(0.02)
    assert model.drops == {"state.invalid": 1}        # counted by the Inbox, not in the model
    assert model.robots[2].state is None
    assert model.total("state") == (1, len(b"\xc1 not msgpack"))
    assert model.processes[("robot", "1")] is True
    assert model.processes[("robot", "2")] is False   # its token went away at 1.5 s
    assert model.leader_id == 3
    text = console.export_text()                      # the last frame, printed at stop
    assert "robot 2 lost" in text and "dropped here 1" in text and "msgs/s" in text


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_dashboard_process_stops_on_a_signal(procs, zenoh_router, sig):
    ns = fresh_ns()
    proc = procs.swarm("dashboard", "--connect", zenoh_router.endpoint, "--ns", ns,
                       "--scenario", "paper_pool")
    time.sleep(3.0)
    assert proc.popen.poll() is None, proc.output()
    proc.signal(sig)
    assert proc.wait(timeout=10) == 0, proc.output()
    out = "\n".join(proc.stdout_lines)
    assert "swarm dashboard" in out and "paper_pool" in out and "alerts:" in out


# --------------------------------------------------------------------------- tmux

def _numbers(text: str) -> list[str]:
    return re.findall(r"\d+(?:\.\d+)?", text)


def _parts(screen: list[str]) -> dict[str, list[str]]:
    """Split a captured screen into header, map, wire panel and table lines."""
    top = next(k for k, line in enumerate(screen) if line.startswith("┌"))
    bottom = next(k for k, line in enumerate(screen) if line.startswith("└"))
    head = next(k for k, line in enumerate(screen) if re.match(r"^\s*id mode", line))
    mid = screen[top: head]
    split = [line.index("│", 1) + 1 if line.startswith("│") else len(line) for line in mid]
    return {
        "header": screen[:top],
        "map": [line[:s] for line, s in zip(mid, split)][: bottom - top + 1],
        "wire": [line[s:] for line, s in zip(mid, split)],
        "table": screen[head: head + 4],
    }


@pytest.mark.skipif(TMUX is None, reason="tmux is not installed")
def test_dashboard_in_tmux_follows_a_launched_swarm(procs, tmp_path):
    t_start = time.monotonic()
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    ns = fresh_ns()
    sock = str(tmp_path / "tmux.sock")                 # a private tmux server
    session = "dash"
    launch = procs.swarm("launch", "paper_pool", "--headless", "--duration", "20",
                         "--listen", endpoint, "--ns", ns)

    def tmux(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([TMUX, "-u", "-S", sock, *args], capture_output=True,
                              text=True, timeout=10)

    def capture() -> list[str]:
        return tmux("capture-pane", "-p", "-t", session).stdout.split("\n")

    try:
        wait_for_router(endpoint, timeout=20)
        cmd = " ".join(shlex.quote(a) for a in (
            sys.executable, "-m", "swarm", "dashboard", "--connect", endpoint, "--ns", ns,
            "--scenario", "paper_pool", "--duration", "40"))
        made = tmux("new-session", "-d", "-s", session, "-x", "100", "-y", "30",
                    "-c", str(REPO), cmd)
        assert made.returncode == 0, made.stderr
        # wait until both robots report (telemetry needs the parent's state)
        first: list[str] = []
        while time.monotonic() - t_start < 35:
            screen = capture()
            text = "\n".join(screen)
            if "id mode" in text and re.search(r"^\s*2 (cruise|avoid)\s+\d", text, re.M):
                first = screen
                break
            time.sleep(0.5)
        assert first, "the dashboard never showed robot 2:\n" + "\n".join(capture()) + \
            "\n" + launch.output()
        time.sleep(3.0)
        second = capture()
        a, b = _parts(first), _parts(second)
        for parts in (a, b):
            body = "\n".join(parts["map"])
            assert "paper_pool" in body and "1" in body and "2" in body and "O" in body
            header = parts["table"][0]
            for col in ("id", "mode", "ev", "upd", "err m", "α°", "ticks"):
                assert col in header, "\n".join(first) + "\n----\n" + "\n".join(second)
            rows = {int(r.split()[0]) for r in parts["table"][1:] if r.strip()}
            assert {1, 2, 3} <= rows, parts["table"]
            wire = "\n".join(parts["wire"])
            assert "msgs/s" in wire and "truth" in wire and "savings vs continuous" in wire
        # the numbers move: simulation time, the table (ticks) and the wire totals
        assert _numbers(a["header"][0]) != _numbers(b["header"][0])
        assert _numbers("\n".join(a["table"][1:3])) != _numbers("\n".join(b["table"][1:3]))
        truth_a = next(line for line in a["wire"] if " truth " in line)
        truth_b = next(line for line in b["wire"] if " truth " in line)
        assert _numbers(truth_a) != _numbers(truth_b)
        assert float(_numbers(truth_b)[0]) > 10.0      # msgs/s of the 50 Hz truth
    finally:
        tmux("kill-session", "-t", session)
        tmux("kill-server")
        launch.stop(timeout=15)
    assert time.monotonic() - t_start < 60
