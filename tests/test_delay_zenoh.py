"""Delay and jitter on every robot's link: the TCP proxy (swarm/ops/tcpproxy.py).

Each robot reaches the router through its own :class:`ProxyThread` adding 100 ms ± 30
ms each way (so a parent's state reaches its child ~200 ms after it was sent, and a
camera fix ~100 ms later than without). Event-triggered states carry their time ``t``
and fixes their frame time, so a child's extrapolation and the Kalman filter's latency
compensation absorb the delay: paper_pool still converges with no contact. The
breaking delays of both triggers are measured by ``bench/netfaults.py`` (BENCHMARKS.md).
"""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest
from conftest import start_router
from netfault_swarm import finish_swarm, start_swarm, wire_equals_own

from swarm.ops.tcpproxy import ProxyThread

SCENARIO = "paper_pool"
MISSION_S = 31.8    # paper_pool's whole mission: the RMS of its last 10 % (the must-show)


def _echo_server() -> tuple[socket.socket, threading.Thread]:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()

    def serve() -> None:
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            threading.Thread(target=_echo, args=(conn,), daemon=True).start()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    return srv, t


def _echo(conn: socket.socket) -> None:
    with conn:
        try:
            while data := conn.recv(65536):
                conn.sendall(data)
        except OSError:
            pass


def _round_trip(sock: socket.socket, payload: bytes = b"x") -> float:
    t0 = time.monotonic()
    sock.sendall(payload)
    got = b""
    while len(got) < len(payload):
        got += sock.recv(65536)
    return time.monotonic() - t0


def test_proxy_delays_in_order_stalls_and_resets() -> None:
    """Round trip = 2 × delay (± 2 × jitter); bytes arrive in order; a stall holds
    them; a reset is an RST at the client (kills: a proxy that forwards at once,
    reorders chunks under jitter, ignores stall, or closes gracefully)."""
    srv, _ = _echo_server()
    try:
        with ProxyThread(srv.getsockname(), delay_s=0.05, jitter_s=0.02, seed=1) as proxy:
            with socket.create_connection(("127.0.0.1", proxy.port), timeout=5) as c:
                trips = [_round_trip(c) for _ in range(10)]
                assert 0.06 <= min(trips) and max(trips) <= 0.2, trips
                blob = bytes(range(256)) * 400
                for k in range(0, len(blob), 1000):        # many chunks, jittered
                    c.sendall(blob[k:k + 1000])
                got = b""
                while len(got) < len(blob):
                    got += c.recv(65536)
                assert got == blob
                proxy.stall()
                time.sleep(0.05)
                c.sendall(b"held")
                c.settimeout(0.4)
                with pytest.raises(TimeoutError):
                    c.recv(10)
                proxy.resume()
                c.settimeout(5)
                assert c.recv(10) == b"held"
                proxy.reset()
                with pytest.raises(ConnectionResetError):
                    for _ in range(50):
                        c.sendall(b"y")
                        if not c.recv(10):
                            break
                        time.sleep(0.01)
    finally:
        srv.close()


@pytest.mark.zenoh
@pytest.mark.slow
def test_paper_pool_converges_with_100ms_jittered_robot_links(procs, tmp_path: Path) -> None:
    """100 ± 30 ms on every robot's link, both ways, the whole mission: RMS error over
    the last 10 % < 0.05 m, no contact, nothing lost (other delays: bench/netfaults.py;
    a shorter run ends while the formation still moves, errors 0.07 m under delay).
    Kills: a child that ignores the state's time t, a fix not compensated for its
    latency, a stale filter dropping delayed samples."""
    router = start_router(procs)
    host, port = router.endpoint.split("/")[1].rsplit(":", 1)
    proxies = {name: ProxyThread((host, int(port)), 0.1, 0.03, seed=k).start()
               for k, name in enumerate(("robot1", "robot2"))}
    try:
        started = start_swarm(procs, scenario=SCENARIO, tmp=tmp_path, duration=None,
                              endpoint=lambda n: [proxies[n].endpoint if n in proxies
                                                  else router.endpoint])
        result = finish_swarm(started, timeout=MISSION_S + 60.0)
    finally:
        for p in proxies.values():
            p.close()
    physics = result["physics"]
    assert physics["collisions"] == 0, physics["contacts"]
    for rid in ("1", "2"):
        rms = physics["robots"][rid]["rms_error_last10pct_m"]
        own = result[f"robot{rid}"]
        assert rms < 0.05, (rid, rms, {k: own.get(k) for k in (
            "router_cuts", "held_ticks", "waiting_ticks", "missed_ticks", "started_t",
            "rejoined_t", "reattachments", "events", "fixes")})
    wire_equals_own(result)
    for name, p in proxies.items():
        s = p.proxy.stats.summary()
        assert s["connections"] >= 1 and s["resets"] == 0, s
        assert 65.0 <= s["p50_ms"] <= 135.0 and s["max_ms"] >= 100.0, (name, s)
    # the delay reached the robot: its parent's state arrives ~2 x 100 ms late
    lat = result["robot2"]["latency"]["parent_state"]
    assert lat["p50_ms"] > 150.0, lat
