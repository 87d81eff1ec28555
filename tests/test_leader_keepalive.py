"""The leader's keep-alive (agents/leader.py): its last state again after S s of silence.

A unit test of the shell's publishing rule with a publisher that only collects payloads;
the launched proof is tests/test_reliability_zenoh.py (30 % state loss).
"""

from __future__ import annotations

from itertools import pairwise

from agents.leader import LeaderProcess
from swarm.config.scenario import load_scenario
from swarm.net.messages import decode


class _Collect:
    """Stands in for the zenoh publisher: keeps (tick time, decoded message)."""

    def __init__(self) -> None:
        self.now = 0.0
        self.sent: list[tuple[float, object]] = []

    def put(self, payload: bytes) -> None:
        self.sent.append((self.now, decode(payload)))


def _run(keepalive_s: float) -> list:
    sc = load_scenario("paper_pool")
    leader = LeaderProcess(sc, ns="t", keepalive_s=keepalive_s)
    pub = _Collect()
    leader.pub = pub  # type: ignore[assignment]
    for k in range(int(sc.duration_s / sc.tick)):
        pub.now = k * sc.tick
        leader.tick(pub.now)
    return pub.sent


def test_keepalive_repeats_the_last_state_with_a_new_sequence_number() -> None:
    """Kills: no keep-alive (a lost stop is never repaired), a keep-alive that carries a
    new time or position (children would re-extrapolate from the wrong instant), one that
    reuses the sequence number (receivers drop it as a duplicate), a silence longer than
    S + one tick, and keep-alives with --keepalive 0."""
    tick = load_scenario("paper_pool").tick
    plain = [m for _, m in _run(0.0)]
    assert len(plain) >= 2 and all(now == m.t for now, m in _run(0.0))
    kept = _run(1.0)
    seqs = [m.seq for _, m in kept]
    assert seqs == sorted(set(seqs))
    # every message is one of the plain run's events, sent at it or repeated after it
    events = {(e.t, e.p, e.u, e.events) for e in plain}
    assert all((m.t, m.p, m.u, m.events) in events and now >= m.t for now, m in kept)
    assert len(kept) > len(plain)
    sends = [now for now, _ in kept]
    assert max(b - a for a, b in pairwise(sends)) <= 1.0 + tick + 1e-9
    last = plain[-1]
    assert sum(m.t == last.t for _, m in kept) > 1   # the stop itself is repeated
