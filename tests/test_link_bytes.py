"""The byte accounting of issue 11: the counting TCP proxy of bench/link_bytes.py and the
launcher's savings against a continuous baseline (swarm.ops.launch.add_savings)."""

from __future__ import annotations

import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from swarm.net.transport import free_tcp_port
from swarm.ops.launch import add_savings

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
from link_bytes import CountingProxy


def test_counting_proxy_counts_each_direction_exactly() -> None:
    """Kills: the proxy counting both directions as one, dropping bytes, or counting
    what it did not forward (the TCP-level check of the wire monitor rests on it)."""
    target = free_tcp_port()
    srv = socket.create_server(("127.0.0.1", target))
    received = bytearray()

    def serve() -> None:
        conn, _ = srv.accept()
        with conn:
            while len(received) < 70000:
                data = conn.recv(65536)
                if not data:
                    break
                received.extend(data)
            conn.sendall(b"r" * 1234)

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    proxy = CountingProxy(free_tcp_port(), target)
    try:
        with socket.create_connection(("127.0.0.1", proxy.port), timeout=5) as c:
            c.sendall(b"u" * 70000)
            got = b""
            while len(got) < 1234:
                chunk = c.recv(65536)
                if not chunk:
                    break
                got += chunk
        th.join(5)
        deadline = time.monotonic() + 5
        while proxy.down < 1234 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        proxy.close()
        srv.close()
    assert bytes(received) == b"u" * 70000 and got == b"r" * 1234
    assert (proxy.up, proxy.down, proxy.connections) == (70000, 1234, 1)


def test_add_savings_against_the_continuous_run() -> None:
    """Kills: savings computed on the state messages only, on payload instead of link
    bytes, against the wrong robot, or a made-up 0 when the baseline saw nothing."""
    from swarm.ops.summary import load_summary

    def run_of(counts: dict[str, tuple[int, int]]) -> Any:
        robot = {"ticks": 10, "executed_ticks": 10, "waiting_ticks": 0, "missed_ticks": 0,
                 "localized_t": 0.0, "events": 0, "avoidance_ticks": 0, "updates": 0,
                 "reduction": None, "final_error_m": 0.0, "rms_error_last10pct_m": 0.0}
        safety = {"enabled": False, "filter": False, "current_rejection": False,
                  "interventions": 0, "infeasible": 0, "robots": {}}
        return load_summary({
            "scenario": "s", "trigger": "event", "trigger_spec": "event",
            "duration_s": 1.0, "tick_hz": 10.0, "wall_s": 1.0, "collisions": 0,
            "min_clearance_m": 1.0, "obstacles_triggering_avoidance": [], "leader": {},
            "tolerance_m": 0.1, "safety": safety, "violations": {}, "blocked_goals": {},
            "failures": [], "robots": {rid: {**robot, "total_msgs": m, "link_bytes_est": b}
                                       for rid, (m, b) in counts.items()}})

    run = run_of({"1": (30, 9_000), "2": (10, 5_000)})
    add_savings(run, run_of({"1": (1_000, 100_000), "2": (0, 0)}))
    assert run.robots["1"].msg_saving == pytest.approx(0.97)
    assert run.robots["1"].byte_saving == pytest.approx(0.91)
    assert run.robots["2"].msg_saving is None
    assert run.robots["2"].byte_saving is None


def test_catch_up_replies_are_counted_and_added_to_the_link_estimate() -> None:
    """A robot's link also carries its replies to late joiners' catch-up queries, which
    no subscriber (the wire monitor) sees: ``LatestState`` counts them, and the launcher
    adds them (payload + framing) to the monitor's per-robot estimate. With plans a state
    is 170-300 B and a robot answers its parent and each child once at start: without
    this the estimate of a quiet tree robot's link was 5 % short of the TCP count.

    Kills: replies not counted, counted without a payload to send, or left out of
    ``link_bytes_est``.
    """
    from swarm.net.node import LatestState
    from swarm.ops.launch import _robot_summary
    from swarm.ops.wire import FRAME_BYTES

    class Query:                # what LatestState.answer calls on a zenoh.Query
        def __init__(self) -> None:
            self.sent: list[bytes] = []

        def reply(self, key: str, payload: bytes) -> None:
            self.sent.append(payload)

    latest = LatestState("swarm/t/robot/1/state")
    q = Query()
    latest.answer(q)                        # nothing published yet: no reply
    assert latest.replies == 0 and q.sent == []
    latest.set(b"x" * 171)
    latest.answer(q)
    latest.answer(q)
    assert latest.replies == 2 and latest.reply_bytes == 342 and len(q.sent) == 2
    own = {"query_replies": latest.replies, "query_reply_bytes": latest.reply_bytes}
    row = _robot_summary(own, {}, {"link_bytes_est": 5000}, 100, 20.0, False)
    assert row["link_bytes_est"] == 5000 + 342 + 2 * FRAME_BYTES
    assert row["query_replies"] == 2


def test_versus_is_the_reference_bytes_over_the_run_s_per_robot() -> None:
    """Kills: the ratio inverted, robots paired with the wrong robot of the reference
    run, a run compared with itself, the median or minimum over the wrong robots."""
    from link_bytes import versus

    def run(trigger: str, ups: dict[str, int]) -> dict:
        return {"scenario": "s", "trigger": trigger, "passed": True, "robots": {
            rid: {"tcp_up": up, "msgs": up // 100, "rms_error_last10pct_m": 0.01}
            for rid, up in ups.items()}}

    runs = [run("predictive", {"1": 1000, "2": 4000, "3": 3000}),
            run("periodic-plans:1", {"1": 3000, "2": 4000, "3": 1500})]
    [v] = versus(runs, "periodic-plans:1")
    assert v["trigger"] == "predictive" and v["ref"] == "periodic-plans:1"
    assert {rid: x["ratio"] for rid, x in v["robots"].items()} == pytest.approx(
        {"1": 3.0, "2": 1.0, "3": 0.5})
    assert (v["ratio_min"], v["ratio_median"], v["ratio_max"]) == pytest.approx((0.5, 1.0, 3.0))
