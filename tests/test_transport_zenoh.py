"""Zenoh foundation: configs, embedded router, wire counting, across real processes."""

from __future__ import annotations

import json
import signal
import threading
import time
import uuid
from pathlib import Path

import pytest
import zenoh
from conftest import wait_matching, wait_until

from swarm.errors import ConfigError
from swarm.net import keys, messages, transport
from swarm.ops.router import READY_PREFIX, serve
from swarm.ops.wire import (
    DATA_CLASSES,
    FRAME_BYTES,
    ROBOT_CLASSES,
    SESSION_BYTES,
    WireCounter,
    listen,
)

pytestmark = pytest.mark.zenoh

REPO = Path(__file__).resolve().parents[1]


def fresh_ns() -> str:
    return f"t{uuid.uuid4().hex[:10]}"


# --------------------------------------------------------------------------- configs

def test_default_configs_load_with_the_documented_settings():
    router = transport.load_config(None, role="router")
    assert json.loads(router.get_json("mode")) == "router"
    assert json.loads(router.get_json("listen/endpoints")) == ["tcp/127.0.0.1:7447"]
    assert json.loads(router.get_json("scouting/multicast/enabled")) is False
    assert json.loads(router.get_json("scouting/gossip/enabled")) is False
    assert json.loads(router.get_json("adminspace/enabled")) is True
    client = transport.load_config(None, role="client")
    assert json.loads(client.get_json("mode")) == "client"
    assert json.loads(client.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]
    assert json.loads(client.get_json("scouting/multicast/enabled")) is False
    for role in ("router", "client"):
        path = transport.default_config_path(role)
        assert path == REPO / "broker_configs" / f"{role}.json5"
        zenoh.Config.from_file(str(path))  # exactly what zenohd would parse


def test_overrides_replace_endpoints():
    conf = transport.load_config(None, role="router", listen=["tcp/127.0.0.1:1234"],
                                 connect=["tcp/127.0.0.1:5678", "tcp/127.0.0.1:5679"])
    assert transport.config_endpoints(conf, "listen") == ["tcp/127.0.0.1:1234"]
    assert transport.config_endpoints(conf, "connect") == ["tcp/127.0.0.1:5678",
                                                          "tcp/127.0.0.1:5679"]
    client = transport.load_config(REPO / "broker_configs" / "client.json5", role="client",
                                   connect=["tcp/127.0.0.1:9"])
    assert transport.config_endpoints(client, "connect") == ["tcp/127.0.0.1:9"]


def test_config_errors_name_the_file_or_endpoint(tmp_path, monkeypatch):
    missing = tmp_path / "nope.json5"
    with pytest.raises(ConfigError, match=r"nope\.json5"):
        transport.load_config(missing, role="client")
    bad = tmp_path / "bad.json5"
    bad.write_text('{ mode: "client", no_such_key: 1 }')
    with pytest.raises(ConfigError, match=r"bad\.json5.*no_such_key"):
        transport.load_config(bad, role="client")
    broken = tmp_path / "broken.json5"
    broken.write_text("{ mode: ")
    with pytest.raises(ConfigError, match=r"broken\.json5"):
        transport.load_config(broken, role="client")
    with pytest.raises(ConfigError, match=r"client\.json5.*mode.*router"):
        transport.load_config(REPO / "broker_configs" / "client.json5", role="router")
    with pytest.raises(ConfigError, match="'localhost:7447'"):
        transport.load_config(None, role="client", connect=["localhost:7447"])
    with pytest.raises(ConfigError, match="role"):
        transport.load_config(None, role="peer")  # type: ignore[arg-type]
    nomode = tmp_path / "nomode.json5"
    nomode.write_text("{}")
    assert json.loads(transport.load_config(nomode, role="client").get_json("mode")) == "client"
    monkeypatch.setattr(transport, "CONFIG_DIR", tmp_path / "gone")
    with pytest.raises(ConfigError, match=r"gone.*--config"):
        transport.load_config(None, role="router")


def test_free_port_and_wait_for_router_timeout():
    port = transport.free_tcp_port()
    assert 0 < port < 65536
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match=f"127.0.0.1:{port}"):
        transport.wait_for_router(f"tcp/127.0.0.1:{port}", timeout=0.5)
    assert time.monotonic() - t0 < 5.0


def test_open_session_without_router_is_a_config_error():
    port = transport.free_tcp_port()
    conf = transport.load_config(None, role="client", connect=[f"tcp/127.0.0.1:{port}"])
    with pytest.raises(ConfigError, match=str(port)), transport.open_session(conf):
        pass


# --------------------------------------------------------------------------- in process

def test_serve_and_listen_in_process():
    port = transport.free_tcp_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    stop = threading.Event()
    ready: list[list[str]] = []
    is_ready = threading.Event()

    def on_ready(endpoints: list[str]) -> None:
        ready.append(endpoints)
        is_ready.set()

    router = threading.Thread(
        target=serve,
        args=(transport.load_config(None, role="router", listen=[endpoint]), stop),
        kwargs={"on_ready": on_ready}, daemon=True,
    )
    router.start()
    try:
        assert is_ready.wait(10)
        assert ready == [[endpoint]]
        transport.wait_for_router(endpoint, timeout=10)
        ns = fresh_ns()
        client = transport.load_config(None, role="client", connect=[endpoint])
        result: dict = {}
        subscribed = threading.Event()
        updates: list[int] = []
        wire_stop = threading.Event()
        listener = threading.Thread(target=lambda: result.update(listen(
            client, ns, None, lambda c: updates.append(c.totals().get("truth", {}).get("msgs", 0)),
            stop_event=wire_stop,
            on_ready=lambda _k: subscribed.set(), update_interval=0.1)), daemon=True)
        listener.start()
        assert subscribed.wait(10)
        with transport.open_session(client) as session:
            pub = session.declare_publisher(keys.truth_key(ns))
            wait_matching(pub)
            data = messages.Truth(seq=1, t=0.0, ids=[0], p=[(0, 0, 0)], v=[(0, 0, 0)],
                                  contacts=0, min_clearance=1.0).encode()
            for _ in range(5):
                pub.put(data)
            wait_until(lambda: updates and updates[-1] == 5, 10.0,
                       what=lambda: f"the listener counting 5 truths (updates {updates[-3:]})")
        wire_stop.set()
        listener.join(10)
        assert not listener.is_alive()
        assert result["wire"]["truth"] == {"msgs": 5, "bytes": 5 * len(data)}
        assert result["robots"] == {}
        assert updates
    finally:
        stop.set()
        router.join(10)
    assert not router.is_alive()


# --------------------------------------------------------------------------- processes

def test_router_prints_its_line_and_exits_cleanly_on_sigterm(zenoh_router):
    line = zenoh_router.proc.wait_line(READY_PREFIX)
    assert line == READY_PREFIX + zenoh_router.endpoint
    zenoh_router.proc.signal(signal.SIGTERM)
    assert zenoh_router.proc.wait(timeout=10) == 0


def test_router_exits_cleanly_on_sigint_with_clients_connected(zenoh_router):
    client = transport.load_config(None, role="client", connect=[zenoh_router.endpoint])
    with transport.open_session(client):
        zenoh_router.proc.signal(signal.SIGINT)
        assert zenoh_router.proc.wait(timeout=10) == 0


def test_router_port_in_use_fails_with_status_2(zenoh_router, procs):
    second = procs.swarm("router", "--listen", zenoh_router.endpoint)
    assert second.wait(timeout=20) == 2
    assert any("Address already in use" in line for line in second.stderr_lines)


def _publish_known_traffic(endpoint: str, ns: str) -> dict:
    """Publish a known set of messages; return the expected wire summary parts."""
    sent: dict = {"wire": {}, "robots": {}}

    def account(klass: str, robot: int | None, nbytes: int) -> None:
        c = sent["wire"].setdefault(klass, {"msgs": 0, "bytes": 0})
        c["msgs"] += 1
        c["bytes"] += nbytes
        if robot is not None:
            r = sent["robots"].setdefault(str(robot), {}).setdefault(klass,
                                                                     {"msgs": 0, "bytes": 0})
            r["msgs"] += 1
            r["bytes"] += nbytes

    conf = transport.load_config(None, role="client", connect=[endpoint])
    seen: list[str] = []
    observer = zenoh.open(conf)
    observer.declare_subscriber(f"swarm/{ns}/**", lambda s: seen.append(str(s.key_expr)))
    with transport.open_session(conf) as session:
        pubs = {
            ("state", 1): session.declare_publisher(keys.state_key(ns, 1)),
            ("state", 2): session.declare_publisher(keys.state_key(ns, 2)),
            ("cmd", 1): session.declare_publisher(keys.cmd_key(ns, 1)),
        }
        other_ns = session.declare_publisher(keys.state_key(fresh_ns(), 1))
        for pub in pubs.values():
            wait_matching(pub)
        for seq in range(40):
            for rid in (1, 2):
                data = messages.RobotState(
                    id=rid, seq=seq, t=seq * 0.1, p=(seq, rid, 0.5), u=(0.1, 0, 0),
                    A=0.0, B=0.0, mode=seq % 2, events=seq).encode()
                pubs[("state", rid)].put(data)
                account("state", rid, len(data))
            if seq % 4 == 0:
                data = messages.Command(id=1, seq=seq, t=seq * 0.1, u=(0.1, 0.0, 0.0)).encode()
                pubs[("cmd", 1)].put(data)
                account("cmd", 1, len(data))
            other_ns.put(b"not counted: other namespace")
        for size in (1, 100, 1000, 10000):  # raw payloads of known sizes
            pubs[("cmd", 1)].put(b"x" * size)
            account("cmd", 1, size)
        session.put(keys.camera_key(ns, 2), b"c" * 33)
        account("camera", 2, 33)
        session.put(f"swarm/{ns}/misc/thing", b"o" * 5)
        account("other", None, 5)
        # the last batches reached the router: another subscriber of the namespace has
        # everything (the router forwards each sample to every subscriber at once)
        total = sum(c["msgs"] for c in sent["wire"].values())
        wait_until(lambda: len(seen) >= total, 10.0,
                   what=lambda: f"all {total} samples at an observer ({len(seen)})")
        observer.close()
    return sent


def _with_totals(robots: dict) -> dict:
    """Per robot, what it published in total (state, cmd, telemetry, alive; not camera
    fixes, which the camera publishes about it) and its estimated link bytes."""
    out = {}
    for rid, per in robots.items():
        msgs = sum(c["msgs"] for k, c in per.items() if k in ROBOT_CLASSES)
        nbytes = sum(c["bytes"] for k, c in per.items() if k in ROBOT_CLASSES)
        out[rid] = {**per, "total": {"msgs": msgs, "bytes": nbytes},
                    "link_bytes_est": nbytes + FRAME_BYTES * msgs + SESSION_BYTES}
    return out


def _expected_wire(sent_wire: dict) -> dict:
    expected = {k: {"msgs": 0, "bytes": 0} for k in DATA_CLASSES}
    expected.update(sent_wire)
    return expected


def test_wire_counts_exactly_what_was_published(zenoh_router, procs, tmp_path):
    ns = fresh_ns()
    out = tmp_path / "wire.json"
    wire = procs.swarm("wire", "--connect", zenoh_router.endpoint, "--ns", ns,
                       "--duration", "6", "--json", str(out), "--quiet")
    wire.wait_line("wire listening on ", stream="stderr")
    sent = _publish_known_traffic(zenoh_router.endpoint, ns)
    assert wire.wait(timeout=30) == 0, wire.output()
    summary = json.loads(out.read_text())
    assert set(summary) == {"duration_s", "wire", "robots"}
    assert 5.5 <= summary["duration_s"] <= 10.0
    assert summary["wire"] == _expected_wire(sent["wire"])
    assert summary["robots"] == _with_totals(sent["robots"])
    assert any("state" in line for line in wire.stdout_lines)  # the printed summary


def test_wire_stops_on_sigterm_and_still_writes_its_summary(zenoh_router, procs, tmp_path):
    ns = fresh_ns()
    out = tmp_path / "wire.json"
    wire = procs.swarm("wire", "--connect", zenoh_router.endpoint, "--ns", ns,
                       "--json", str(out), "--quiet")
    wire.wait_line("wire listening on ", stream="stderr")
    sent = _publish_known_traffic(zenoh_router.endpoint, ns)
    wire.signal(signal.SIGTERM)
    assert wire.wait(timeout=20) == 0, wire.output()
    summary = json.loads(out.read_text())
    assert summary["wire"] == _expected_wire(sent["wire"])
    assert summary["robots"] == _with_totals(sent["robots"])


def test_wire_without_router_fails_with_status_2(procs, free_port):
    wire = procs.swarm("wire", "--connect", f"tcp/127.0.0.1:{free_port}", "--duration", "1",
                       "--quiet")
    assert wire.wait(timeout=20) == 2
    assert any("cannot open a Zenoh session" in line for line in wire.stderr_lines)


# --------------------------------------------------------------------------- WireCounter

class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_wire_counter_totals_robots_and_rates():
    clock = FakeClock()
    wc = WireCounter(window=1.0, bucket=0.1, clock=clock)
    for i in range(10):
        clock.now = 100.0 + i * 0.1
        wc.observe("swarm/a/robot/1/state", 100)
    wc.observe("swarm/a/robot/2/cmd", 20)
    wc.observe("swarm/a/camera/2", 50)
    wc.observe("swarm/a/sim/truth", 400)
    wc.observe("swarm/a/alive/robot/2", 21)
    wc.observe("swarm/a/alive/leader/0", 22)
    wc.observe("elsewhere", 7)
    clock.now = 101.0
    summary = wc.summary()
    assert summary["duration_s"] == pytest.approx(1.0)
    assert summary["wire"]["state"] == {"msgs": 10, "bytes": 1000}
    assert summary["wire"]["telemetry"] == {"msgs": 0, "bytes": 0}
    assert summary["wire"]["other"] == {"msgs": 1, "bytes": 7}
    assert summary["wire"]["alive"] == {"msgs": 2, "bytes": 43}
    assert list(summary["wire"])[:5] == list(DATA_CLASSES)
    # Kills: a robot's total counting the camera's fixes about it, or missing its token,
    # or the leader's token counted under a robot.
    assert summary["robots"] == {
        "1": {"state": {"msgs": 10, "bytes": 1000}, "total": {"msgs": 10, "bytes": 1000},
              "link_bytes_est": 1000 + 10 * FRAME_BYTES + SESSION_BYTES},
        "2": {"cmd": {"msgs": 1, "bytes": 20}, "camera": {"msgs": 1, "bytes": 50},
              "alive": {"msgs": 1, "bytes": 21}, "total": {"msgs": 2, "bytes": 41},
              "link_bytes_est": 41 + 2 * FRAME_BYTES + SESSION_BYTES},
    }
    rates = wc.rates()
    # window [100.1, 101.0]: state samples at 100.1 .. 100.9 (the one at 100.0 left)
    assert rates["state"]["msgs_per_s"] == pytest.approx(9.0)
    assert rates["state"]["bytes_per_s"] == pytest.approx(900.0)
    clock.now = 105.0
    assert wc.rates() == {}
    assert wc.summary()["wire"]["state"]["msgs"] == 10  # totals are not windowed
    json.dumps(wc.summary())  # JSON-serialisable as is


def test_wire_counter_rates_at_start_use_elapsed_time():
    clock = FakeClock()
    wc = WireCounter(window=10.0, bucket=0.1, clock=clock)
    clock.now = 100.5
    wc.observe_many([("swarm/a/robot/1/state", 10)] * 5)
    assert wc.rates()["state"]["msgs_per_s"] == pytest.approx(10.0)
    with pytest.raises(ValueError):
        WireCounter(window=0.1, bucket=1.0)
