"""Fuzz a running swarm: malformed and hostile-but-valid payloads on every key class.

1. 10,000+ **malformed** payloads (random bytes, truncated, NaN, unknown version and
   kind, missing field, out of range, oversize), each built from a real message of the
   kind its key carries, so that field validation runs (not only the kind check).
2. **Hostile but valid** payloads on each key (docs/ARCHITECTURE.md, "Hostile-but-valid
   messages"): a spoofed id, a time far in the future, positions (velocities for a
   command) at the schema's range limits, and a sequence jump (an exact copy of the key's
   last real message with ``seq`` at its maximum).

Every process must survive; every receiver of a key (robots, physics, camera, and a
dashboard feeder run here) must have dropped exactly what the rules say, for the reason
they say; the sequence jump costs each receiver ``RESYNC_AFTER - 1`` real
messages at most (none where the receiver has a clock and the real stream's next ``t``
is newer) and one resynchronisation; the formation must still converge without contact.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter, defaultdict
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zenoh
from conftest import wait_until
from launched import LaunchedSwarm

from dashboards.live import Feeder
from dashboards.model import DashboardModel
from swarm.config.scenario import load_scenario
from swarm.errors import MessageError
from swarm.net import keys
from swarm.net.messages import MAX_COUNT, POS_MAX, VEL_MAX, Command, decode
from swarm.net.receive import RESYNC_AFTER
from swarm.net.transport import free_tcp_port

pytestmark = [pytest.mark.zenoh, pytest.mark.slow]

PER_KEY = 1200  # malformed payloads per key; 9 keys → 10,800
HOSTILE_AT = 8.0  # simulated s: the hostile payloads, after the malformed flood
FUTURE_T = 1.0e6  # s: valid (|t| <= T_MAX) but far ahead of every clock


def malformed(base: dict, rng: np.random.Generator, k: int) -> bytes:
    """A payload no schema accepts, made from ``base`` (a real message's wire map)."""
    good = msgpack.packb(base)
    kind = k % 8
    m = dict(base)
    if kind == 0:
        return rng.bytes(int(rng.integers(1, 200)))                     # random bytes
    if kind == 1:
        return good[: int(rng.integers(1, len(good) - 1))]              # truncated
    if kind == 2:
        m["t"] = math.nan                                                # NaN
    elif kind == 3:
        m["v"] = 99                                                      # unknown version
    elif kind == 4:
        return b"\x00" * 20000                                           # oversize
    elif kind == 5:
        m["k"] = "nonsense"                                              # unknown kind
    elif kind == 6:
        del m["seq"]                                                     # missing field
    else:
        m["t"] = 1e9                                                     # out of range
    return msgpack.packb(m)


def hostile(klass: str, rid: int | None, base: dict) -> dict[str, bytes]:
    """The hostile-but-valid payloads for one key (``base``: its last real message)."""
    out: dict[str, bytes] = {}
    low = {"seq": 1}                        # below the real stream: never accepted as new
    if rid is not None:
        out["spoofed"] = msgpack.packb({**base, "id": 2 if rid == 1 else 1})
    out["future"] = msgpack.packb({**base, **low, "t": FUTURE_T})
    edge = (POS_MAX, -POS_MAX, POS_MAX)
    if klass in ("state", "camera"):
        limits = {"p": edge}
    elif klass == "truth":
        limits = {"p": [edge, *base["p"][1:]]}
    elif klass == "telemetry":
        limits = {"p_hat": edge}
    else:                                   # a command: velocities at the limits
        limits = {"u": (VEL_MAX, -VEL_MAX, VEL_MAX)}
    out["limits"] = msgpack.packb({**base, "seq": 2, **limits})
    out["jump"] = msgpack.packb({**base, "seq": MAX_COUNT})
    for p in out.values():
        decode(p, klass)                    # every one is valid
    return out


def test_malformed_and_hostile_payloads_are_dropped_as_defined(tmp_path: Path) -> None:
    """Kills: an Inbox that stores a message whose body id differs from its key's
    (``spoofed`` count 0), one without the future or arena checks (``future`` /
    ``outside`` counts 0), a SeqGuard that never resynchronises (no ``seq_resyncs``,
    the robots' states refused to the end), and any receiver letting a malformed
    payload through (``invalid`` counts below the injected ones)."""
    port = free_tcp_port()
    ns = f"fuzz{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{port}"
    summary_file = tmp_path / "s.json"
    scenario = load_scenario("paper_pool")
    swarm = LaunchedSwarm(["paper_pool", "--headless", "--listen", endpoint, "--ns", ns,
                           "--summary-json", str(summary_file)], robots=["robot1", "robot2"])
    proc, pids = swarm.proc, swarm.pids
    targets = {keys.state_key(ns, 1): ("state", 1), keys.state_key(ns, 2): ("state", 2),
               keys.state_key(ns, 3): ("state", 3), keys.cmd_key(ns, 1): ("cmd", 1),
               keys.cmd_key(ns, 2): ("cmd", 2), keys.camera_key(ns, 1): ("camera", 1),
               keys.camera_key(ns, 2): ("camera", 2), keys.truth_key(ns): ("truth", None),
               keys.telemetry_key(ns, 1): ("telemetry", 1)}
    # Who decodes each key: robot 2 follows 1, robot 1 follows the leader (3) and watches
    # its child 2; physics takes every state and command; the camera takes the truth; the
    # dashboard feeder here takes everything. Only the processes have a clock and know
    # the tank (the feeder has neither).
    receivers = {keys.state_key(ns, 1): ("robot2", "physics", "dash"),
                 keys.state_key(ns, 2): ("robot1", "physics", "dash"),
                 keys.state_key(ns, 3): ("robot1", "physics", "dash"),
                 keys.cmd_key(ns, 1): ("physics", "dash"), keys.cmd_key(ns, 2): ("physics", "dash"),
                 keys.camera_key(ns, 1): ("robot1", "dash"),
                 keys.camera_key(ns, 2): ("robot2", "dash"),
                 keys.truth_key(ns): ("camera", "dash"), keys.telemetry_key(ns, 1): ("dash",)}
    feeder = Feeder(DashboardModel(scenario, ns=ns))
    ours: set[bytes] = set()                # everything the fuzzer sent
    last_real: dict[str, bytes] = {}
    after_jump: Counter[str] = Counter()    # real messages per key after its jump
    jumped: set[str] = set()
    cmds_seen: list[bytes] = []
    sent = 0
    ours_seen = [0]                         # of the fuzzer's payloads, back from the router
    # Real messages that repeat or go back in seq (a camera renders one truth twice:
    # its fix keeps the truth's sequence number): every receiver drops them as stale.
    top_seq: dict[str, int] = {}
    repeats: Counter[str] = Counter()

    def observe(sample: zenoh.Sample) -> None:
        key, payload = str(sample.key_expr), sample.payload.to_bytes()
        feeder.sample(sample)
        if key in targets and keys.parse(key).klass == "cmd":
            cmds_seen.append(payload)
        if payload in ours:
            ours_seen[0] += 1
            return
        last_real[key] = payload
        seq = msgpack.unpackb(payload)["seq"]
        if seq <= top_seq.get(key, -1):
            repeats[key] += 1
        top_seq[key] = max(seq, top_seq.get(key, -1))
        if key in jumped:
            after_jump[key] += 1

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    try:
        with zenoh.open(conf) as observer, zenoh.open(conf) as fuzzer:
            sub = observer.declare_subscriber(f"swarm/{ns}/**", observe)
            pubs = {k: fuzzer.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
                    for k in targets}
            wait_until(lambda: set(last_real) >= set(targets), 60.0,
                       what="a real message on every key")
            bases = {k: msgpack.unpackb(last_real[k]) for k in targets}
            # 1. the malformed flood, paced by the observer seeing it come back
            rng = np.random.default_rng(1)
            for k in range(PER_KEY):
                for key, pub in pubs.items():
                    payload = malformed(bases[key], rng, k)
                    ours.add(payload)
                    pub.put(payload)
                    sent += 1
                if k % 100 == 99:
                    wait_until(lambda n=sent: ours_seen[0] >= n, 30.0,
                               what="the router forwarding the flood")
            # 2. the hostile-but-valid payloads, on the latest real message of each key
            swarm.wait_sim(HOSTILE_AT)
            for key, pub in pubs.items():
                klass, rid = targets[key]
                payloads = hostile(klass, rid, msgpack.unpackb(last_real[key]))
                jump = payloads.pop("jump")
                for payload in payloads.values():
                    ours.add(payload)
                    pub.put(payload)
                ours.add(jump)
                jumped.add(key)
                pub.put(jump)
            # each key's publisher goes on: its next real message resynchronises the
            # receivers that have a clock (SeqGuard rule 2a)
            wait_until(lambda: all(after_jump[k] >= 1 for k in targets), 60.0,
                       what=lambda: f"a real message on every key after its jump (so far "
                                    f"{dict(after_jump)})")
            # Every process is still alive while the run goes on.
            dead = [n for n, p in pids.items() if proc.poll() is None and not _alive(p)]
            assert dead == [], dead
            assert swarm.wait(timeout=120) == 0     # the observer sees the run to its end
            feeder.sync_drops()
            sub.undeclare()
        assert sent >= 10_000
    finally:
        swarm.kill()
    s = json.loads(summary_file.read_text())
    assert s["deaths"] == [], s["deaths"]
    assert s["collisions"] == 0
    for rid, r in s["robots"].items():
        assert r["final_error_m"] < 0.1, (rid, r)
    # The robots' commands (on the cmd keys, not the fuzzer's) are finite and within the
    # speed limit: none was driven by bad data.
    robots_cmds = [decode(p, "cmd") for p in cmds_seen if p not in ours]
    for cmd in robots_cmds:
        assert isinstance(cmd, Command)
        assert all(math.isfinite(v) and abs(v) <= 0.6 + 1e-9 for v in cmd.u)
    for key, (klass, _rid) in targets.items():     # each kind of malformed is invalid
        for k in range(8):
            with pytest.raises(MessageError):
                decode(malformed(bases[key], rng, k), klass)
    # What each receiver must have dropped, key by key (the rules of Inbox/SeqGuard).
    logdir = Path(s["logdir"])
    got: dict[str, dict] = {name: _summary(logdir / f"{name}.log")
                            for name in ("robot1", "robot2", "physics", "camera")}
    got["dash"] = {"dropped": feeder.inbox.drops.as_dict(),
                   "seq_resyncs": feeder.inbox.resync_counts()}
    want: dict[str, Counter[str]] = defaultdict(Counter)
    want_resyncs: dict[str, dict[str, int]] = defaultdict(dict)
    slack: dict[str, Counter[str]] = defaultdict(Counter)
    for key, (klass, rid) in targets.items():
        for name in receivers[key]:
            checks = name != "dash"             # a process: clock and tank known
            w = want[name]
            w[f"{klass}.invalid"] += PER_KEY
            w[f"{klass}.stale"] += repeats[key]
            if rid is not None:
                w[f"{klass}.spoofed"] += 1
            w[f"{klass}.future" if checks else f"{klass}.stale"] += 1
            w[f"{klass}.outside" if checks and klass != "cmd" else f"{klass}.stale"] += 1
            # Real ones refused before the resync: without a clock, rule 2b exactly
            # (the leader's rare states may end the run first); with one, the first
            # real message newer than the forged copy resyncs (2a), so none, or up to
            # RESYNC_AFTER - 1 if it repeats the copy's t.
            n = after_jump[key]
            if checks:
                slack[name][f"{klass}.stale"] += min(n, RESYNC_AFTER) - 1
                want_resyncs[name][f"{klass}.{rid}"] = 1
            else:
                w[f"{klass}.stale"] += min(n, RESYNC_AFTER - 1)
                if n >= RESYNC_AFTER:
                    want_resyncs[name][f"{klass}.{rid}"] = 1
    for name in ("robot1", "robot2"):       # a catch-up query may repeat a state
        slack[name]["state.stale"] += 1
    for name, w in want.items():
        dropped = got[name]["dropped"]
        for reason, n in w.items():
            extra = dropped.get(reason, 0) - n
            assert 0 <= extra <= slack[name][reason], (name, reason, dropped.get(reason), n)
        # nothing dropped for another reason; every expected reason seen
        assert set(dropped) <= set(w) and {k for k, n in w.items() if n} <= set(dropped), (
            name, dropped, dict(w))
        assert got[name]["seq_resyncs"] == want_resyncs[name], (name, got[name]["seq_resyncs"])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _summary(log: Path) -> dict:
    for line in reversed(log.read_text().splitlines()):
        if line.startswith("SUMMARY "):
            return json.loads(line[len("SUMMARY "):])
    raise AssertionError(f"no SUMMARY line in {log}")
