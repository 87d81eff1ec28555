"""The secured deployment on a real router: authentication and the generated ACL.

Credentials come from the deployment scripts themselves (``scripts/make-credentials.sh``
and, for the TLS variant, ``scripts/make-certs.sh``) in a temporary directory; the
router is ``swarm router --config DIR/router-secure.json5`` on a free loopback port;
every process connects with its own generated client config.

A denied put is dropped silently (docs/ZENOH.md): the checks are on what arrives at
subscribers of other users, never on an error at the publisher.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import zenoh
from conftest import holds_for, wait_matching, wait_until

from swarm.config.scenario import load_scenario
from swarm.net import keys
from swarm.net.transport import free_tcp_port, load_config
from swarm.ops import compose

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = [pytest.mark.zenoh, pytest.mark.xdist_group("security_zenoh")]

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"
SCENARIO = "paper_pool"
USERS = ["physics", "camera", "leader", "robot1", "robot2", "wire", "dashboard", "record"]
DURATION = 12.0     # simulated s of the full-swarm runs
QUIET = 0.3         # s a listener is watched for denied samples after a fence arrived


def run_script(name: str, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHON": sys.executable}
    return subprocess.run(["bash", str(SCRIPTS / name), *args], env=env, text=True,
                          capture_output=True, timeout=120)


@dataclass
class Deployment:
    root: Path
    ns: str
    tls: bool
    passwords: dict[str, str] = field(default_factory=dict)

    @property
    def router_config(self) -> Path:
        return self.root / ("router-secure-tls.json5" if self.tls else "router-secure.json5")

    def client_config(self, user: str) -> Path:
        return self.root / "clients" / f"{user}.json5"

    def key(self, rest: str) -> str:
        return f"swarm/{self.ns}/{rest}"


def make_deployment(root: Path, tls: bool) -> Deployment:
    ns = f"sec{uuid.uuid4().hex[:8]}"
    if tls:
        done = run_script("make-certs.sh", str(root), SCENARIO)
        assert done.returncode == 0, done.stderr
    args = [str(root), SCENARIO, "--ns", ns, *(["--tls"] if tls else [])]
    done = run_script("make-credentials.sh", *args)
    assert done.returncode == 0, done.stderr
    dep = Deployment(root, ns, tls)
    for line in (root / "passwords.txt").read_text().splitlines():
        user, _, password = line.partition(":")
        dep.passwords[user] = password
    return dep


@pytest.fixture(scope="module")
def deployment(tmp_path_factory) -> Deployment:
    return make_deployment(tmp_path_factory.mktemp("secrets"), tls=False)


@pytest.fixture(scope="module")
def tls_deployment(tmp_path_factory) -> Deployment:
    return make_deployment(tmp_path_factory.mktemp("secrets-tls"), tls=True)


@dataclass
class SecureRouter:
    dep: Deployment
    endpoint: str
    sessions: list[zenoh.Session] = field(default_factory=list)

    def config(self, user: str) -> zenoh.Config:
        return load_config(self.dep.client_config(user), role="client",
                           connect=[self.endpoint])

    def open(self, user: str) -> zenoh.Session:
        """A session with ``user``'s generated client config (closed at teardown)."""
        session = zenoh.open(self.config(user))
        self.sessions.append(session)
        return session

    def open_raw(self, config: zenoh.Config) -> zenoh.Session:
        session = zenoh.open(config)
        self.sessions.append(session)
        return session


def start_secure_router(procs, dep: Deployment) -> SecureRouter:
    port = free_tcp_port()
    proto = "tls" if dep.tls else "tcp"
    proc = procs.swarm("router", "--config", str(dep.router_config),
                       "--listen", f"{proto}/127.0.0.1:{port}")
    proc.wait_line("router listening on ")
    # the certificate names localhost (and 127.0.0.1); clients verify it
    router = SecureRouter(dep, f"{proto}/localhost:{port}" if dep.tls
                          else f"tcp/127.0.0.1:{port}")
    def answers() -> bool:   # wait_for_router() has no credentials: try with the wire's
        try:
            zenoh.open(router.config("wire")).close()
            return True
        except zenoh.ZError:
            return False

    wait_until(answers, 20.0, interval=0.1,
               what=lambda: f"secured router answering:\n{proc.output()}")
    return router


@contextmanager
def router_sessions(router: SecureRouter) -> Iterator[SecureRouter]:
    try:
        yield router
    finally:
        for s in reversed(router.sessions):
            s.close()


@pytest.fixture
def secure_router(procs, deployment) -> Iterator[SecureRouter]:
    with router_sessions(start_secure_router(procs, deployment)) as router:
        yield router


@pytest.fixture
def tls_router(procs, tls_deployment) -> Iterator[SecureRouter]:
    with router_sessions(start_secure_router(procs, tls_deployment)) as router:
        yield router


class Collector:
    """A subscriber callback keeping (key, payload) of every sample (tiny, thread-safe)."""

    def __init__(self) -> None:
        self.samples: list[tuple[str, str, str]] = []

    def __call__(self, sample: zenoh.Sample) -> None:
        self.samples.append((str(sample.key_expr), sample.payload.to_string(),
                             str(sample.kind)))

    def payloads(self) -> set[str]:
        return {p for _, p, _ in self.samples}

    def wait_for(self, expected: set[str], timeout: float = 5.0) -> None:
        """Wait until every payload of ``expected`` arrived (the test fails if not)."""
        wait_until(lambda: expected <= self.payloads(), timeout,
                   what=lambda: f"payloads {sorted(expected - self.payloads())} arriving")


# --------------------------------------------------------------------------------------
# Generated files
# --------------------------------------------------------------------------------------
def test_credentials_files(deployment: Deployment) -> None:
    root = deployment.root
    assert set(deployment.passwords) == set(USERS)
    assert len(set(deployment.passwords.values())) == len(USERS), "passwords must differ"
    for pw in deployment.passwords.values():
        assert len(pw) == 48 and int(pw, 16) >= 0      # 192 random bits, hex
    assert stat.S_IMODE(root.stat().st_mode) == 0o700
    files = [root / "passwords.txt", deployment.router_config,
             root / "docker-compose.secure.yml", *(deployment.client_config(u) for u in USERS)]
    for f in files:
        assert stat.S_IMODE(f.stat().st_mode) == 0o600, f
    router = zenoh.Config.from_file(str(deployment.router_config))
    assert json.loads(router.get_json("transport/auth/usrpwd/dictionary_file")) == str(
        root / "passwords.txt")
    for user in USERS:
        conf = zenoh.Config.from_file(str(deployment.client_config(user)))
        assert json.loads(conf.get_json("mode")) == "client"   # peers would bypass the ACL
        assert json.loads(conf.get_json("transport/auth/usrpwd/user")) == user
        assert json.loads(conf.get_json("transport/auth/usrpwd/password")) == \
            deployment.passwords[user]


def test_credentials_rerun_keeps_or_rotates(tmp_path: Path) -> None:
    assert run_script("make-credentials.sh", str(tmp_path)).returncode == 0
    first = (tmp_path / "passwords.txt").read_text()
    assert run_script("make-credentials.sh", str(tmp_path)).returncode == 0
    assert (tmp_path / "passwords.txt").read_text() == first
    assert run_script("make-credentials.sh", str(tmp_path), "--force").returncode == 0
    assert (tmp_path / "passwords.txt").read_text() != first


def test_credentials_refuse_a_tracked_directory() -> None:
    target = ROOT / f"not-ignored-{uuid.uuid4().hex[:8]}"
    done = run_script("make-credentials.sh", str(target))
    assert done.returncode != 0 and "not git-ignored" in done.stderr
    assert not target.exists()


def test_policy_is_generated_from_the_scenario() -> None:
    sc = load_scenario("paper_sim")               # robots 1, 2, 3 and leader 4
    acl = compose.access_control(sc, "x")
    subjects = {s["id"] for s in acl["subjects"]}
    assert {"robot1", "robot2", "robot3", "leader"} <= subjects
    rules = {r["id"]: r for r in acl["rules"]}
    assert rules["robot3_put"]["key_exprs"] == [
        "swarm/x/robot/3/state", "swarm/x/robot/3/cmd", "swarm/x/robot/3/telemetry"]
    assert rules["leader_put"]["key_exprs"] == ["swarm/x/robot/4/state"]
    assert acl["default_permission"] == "deny"
    for role in ("wire", "dashboard", "record"):
        for r in (rules[rid] for p in acl["policies"] if role in p["subjects"]
                  for rid in p["rules"]):
            assert "put" not in r["messages"] or r["flows"] == ["egress"], (role, r)


# --------------------------------------------------------------------------------------
# Authentication
# --------------------------------------------------------------------------------------
def test_no_credentials_cannot_connect(secure_router: SecureRouter) -> None:
    dep = secure_router.dep
    plain = load_config(None, role="client", connect=[secure_router.endpoint])
    with pytest.raises(zenoh.ZError):
        secure_router.open_raw(plain)
    # A peer's open does not fail (it keeps retrying its endpoints in the background),
    # but it never gets a session with the router: no router, nothing delivered.
    got = Collector()
    secure_router.open("physics").declare_subscriber(keys.all_keys(dep.ns), got)
    peer = load_config(None, role="client", connect=[secure_router.endpoint])
    peer.insert_json5("mode", '"peer"')
    peer_session = secure_router.open_raw(peer)
    holds_for(lambda: list(peer_session.info.routers_zid()) == [], 1.0,
              what="the peer without credentials having no router")
    peer_session.put(dep.key("robot/1/cmd"), "peer")
    holds_for(lambda: got.samples == [], QUIET, what="nothing from the peer")
    wrong = secure_router.config("robot1")
    wrong.insert_json5("transport/auth/usrpwd/password", json.dumps("not-the-password"))
    with pytest.raises(zenoh.ZError):
        secure_router.open_raw(wrong)
    swapped = secure_router.config("robot1")     # robot1 with the dashboard's password
    swapped.insert_json5("transport/auth/usrpwd/password",
                         json.dumps(dep.passwords["dashboard"]))
    with pytest.raises(zenoh.ZError):
        secure_router.open_raw(swapped)
    secure_router.open("robot1")                  # and the real one works


# --------------------------------------------------------------------------------------
# Access control
# --------------------------------------------------------------------------------------
def test_dashboard_cannot_make_a_robot_move(secure_router: SecureRouter) -> None:
    dep = secure_router.dep
    cmd = dep.key("robot/1/cmd")
    physics = secure_router.open("physics")
    got = Collector()
    sub = physics.declare_subscriber(keys.cmd_key(dep.ns, keys.ANY), got)
    dashboard = secure_router.open("dashboard")
    robot1 = secure_router.open("robot1")
    pub = dashboard.declare_publisher(cmd)
    fence = robot1.declare_publisher(cmd)
    wait_matching(pub, 10.0, what="physics' cmd subscriber, seen by the dashboard")
    wait_matching(fence, 10.0, what="physics' cmd subscriber, seen by robot 1")
    for i in range(20):
        pub.put(f"dashboard-pub-{i}")
        dashboard.put(cmd, f"dashboard-put-{i}")
        dashboard.delete(cmd)
    fence.put("robot1-fence")
    got.wait_for({"robot1-fence"})
    holds_for(lambda: got.payloads() == {"robot1-fence"}, QUIET,
              what=lambda: f"only robot 1's command arriving ({got.samples})")
    assert all(kind == "SampleKind.PUT" for _, _, kind in got.samples)
    sub.undeclare()


def test_robot2_cannot_publish_robot1_state(secure_router: SecureRouter) -> None:
    """(A session's own subscribers get its puts locally, without the router: a forger
    can only fool itself. The listeners here are other sessions, as processes are.)"""
    dep = secure_router.dep
    state = dep.key("robot/1/state")
    robot2 = secure_router.open("robot2")
    got = Collector()   # robot 2 is robot 1's child: its process listens to robot 1
    secure_router.open("robot2").declare_subscriber(state, got)
    physics_got = Collector()
    secure_router.open("physics").declare_subscriber(keys.state_key(dep.ns, keys.ANY),
                                                     physics_got)
    robot1 = secure_router.open("robot1")
    forger, own = robot2.declare_publisher(state), robot2.declare_publisher(
        dep.key("robot/2/state"))
    real = robot1.declare_publisher(state)
    for pub in (forger, own, real):
        wait_matching(pub, 10.0)
    forger.put("forged-pub")
    robot2.put(state, "forged-put")
    own.put("robot2-own")
    real.put("robot1-real")
    got.wait_for({"robot1-real"})
    physics_got.wait_for({"robot1-real", "robot2-own"})
    holds_for(lambda: got.payloads() == {"robot1-real"}
              and physics_got.payloads() == {"robot1-real", "robot2-own"}, QUIET,
              what=lambda: f"no forged state arriving ({got.samples}, {physics_got.samples})")


def expected_puts(ns: str) -> dict[str, set[str]]:
    """Keys each user may put (the policy, restated by hand for paper_pool)."""
    k = f"swarm/{ns}/"
    return {
        "physics": {k + "sim/truth"},
        "camera": {k + "camera/1", k + "camera/2", k + "camera/3"},   # camera/*
        "leader": {k + "robot/3/state"},
        "robot1": {k + f"robot/1/{leaf}" for leaf in ("state", "cmd", "telemetry")},
        "robot2": {k + f"robot/2/{leaf}" for leaf in ("state", "cmd", "telemetry")},
        "wire": set(), "dashboard": set(), "record": set(),
    }


def test_policy_matrix(secure_router: SecureRouter) -> None:
    """Every user puts on every key of the swarm: only its own keys get through, to any
    listener (the physics and the wire credentials)."""
    dep = secure_router.dep
    expected = expected_puts(dep.ns)
    targets = sorted(set().union(*expected.values()) | {
        dep.key("sim/clock"), dep.key("alive/robot/1"), dep.key("other/thing"),
        dep.key("robot/4/state"), dep.key("robot/1/other")})
    listeners = {}
    for who in ("physics", "wire"):
        listeners[who] = Collector()
        secure_router.open(who).declare_subscriber(keys.all_keys(dep.ns), listeners[who])
    # Subscriptions are confined to the namespace too: a wider one is refused.
    outside = Collector()
    secure_router.open("wire").declare_subscriber("swarm/**", outside)
    sessions = {u: secure_router.open(u) for u in USERS}
    pubs = {(u, t): s.declare_publisher(t) for u, s in sessions.items() for t in targets}
    for pub in pubs.values():         # both listeners' subscriptions reached the router
        wait_matching(pub, 10.0)
    allowed = set()
    for user, session in sessions.items():
        for target in targets:
            session.put(target, f"{user}|{target}|put")
            pubs[(user, target)].put(f"{user}|{target}|pub")
            if target in expected[user]:
                allowed |= {f"{user}|{target}|put", f"{user}|{target}|pub"}
    for got in listeners.values():
        got.wait_for(allowed)
    holds_for(lambda: all(got.payloads() <= allowed for got in listeners.values()), QUIET,
              what="no denied put arriving")
    for who, got in listeners.items():
        extra = got.payloads() - allowed
        missing = allowed - got.payloads()
        assert not extra, f"{who} received denied puts: {sorted(extra)}"
        assert not missing, f"{who} missed allowed puts: {sorted(missing)}"
    assert outside.samples == []


def test_only_physics_answers_the_clock(secure_router: SecureRouter) -> None:
    dep = secure_router.dep
    clock, state1 = dep.key("sim/clock"), dep.key("robot/1/state")
    for user in ("dashboard", "robot2", "camera"):
        s = secure_router.open(user)
        s.declare_queryable(clock, lambda q, u=user: q.reply(clock, f"fake-{u}"))
        s.declare_queryable(state1, lambda q, u=user: q.reply(state1, f"fake-{u}"))
    wire = secure_router.open("wire")
    # (the forged queryables' declarations are denied at the router: nothing to wait for)
    assert [r for r in wire.get(clock, timeout=1.0) if r.ok is not None] == []
    secure_router.open("physics").declare_queryable(clock, lambda q: q.reply(clock, "real"))
    secure_router.open("robot1").declare_queryable(state1, lambda q: q.reply(state1, "r1"))
    for key in (clock, state1):       # the real queryables reached the router
        wait_matching(wire.declare_querier(key), 10.0, what=f"a queryable on {key}")
    replies = [r.ok.payload.to_string() for r in wire.get(clock, timeout=2.0)
               if r.ok is not None]
    assert replies == ["real"]
    replies = [r.ok.payload.to_string() for r in wire.get(state1, timeout=2.0)
               if r.ok is not None]
    assert replies == ["r1"]


def test_liveliness_tokens_cannot_be_forged(secure_router: SecureRouter) -> None:
    """A forged robot token, then its withdrawal, would trip physics' watchdog and stop
    the robot: only robot 1 may hold robot 1's token."""
    dep = secure_router.dep
    alive = Collector()
    physics = secure_router.open("physics")
    physics.liveliness().declare_subscriber(
        keys.alive_key(dep.ns, "robot", keys.ANY), alive, history=True)
    # the subscription reached the router: a token physics may declare is seen
    fence = physics.liveliness().declare_token(keys.alive_key(dep.ns, "physics", 0))
    watch = secure_router.open("wire")
    wait_until(lambda: list(watch.liveliness().get(keys.alive_key(dep.ns, "physics", 0),
                                                   timeout=1.0)), 10.0,
               what="physics' token at the router")
    # (kept referenced: a token is withdrawn when its Python object is collected)
    forged = [secure_router.open(user).liveliness().declare_token(
        keys.alive_key(dep.ns, "robot", 1)) for user in ("dashboard", "robot2", "leader")]
    holds_for(lambda: alive.samples == [], 1.0, what="no forged token arriving")
    token = secure_router.open("robot1").liveliness().declare_token(
        keys.alive_key(dep.ns, "robot", 1))
    wait_until(lambda: alive.samples, 5.0, what="robot 1's token")
    holds_for(lambda: len(alive.samples) == 1, QUIET, what="one token event")
    assert [(k, kind) for k, _, kind in alive.samples] == [
        (keys.alive_key(dep.ns, "robot", 1), "SampleKind.PUT")], alive.samples
    for t in forged:      # withdrawing a forged token does not delete robot 1's
        t.undeclare()
    holds_for(lambda: len(alive.samples) == 1, 0.5,
              what=lambda: f"robot 1's token staying ({alive.samples})")
    fence.undeclare()
    token.undeclare()


# --------------------------------------------------------------------------------------
# TLS variant
# --------------------------------------------------------------------------------------
def test_tls_needs_a_client_certificate(tls_router: SecureRouter) -> None:
    dep = tls_router.dep
    no_cert = tls_router.config("robot1")
    no_cert.insert_json5("transport/link/tls/enable_mtls", "false")
    with pytest.raises(zenoh.ZError):
        tls_router.open_raw(no_cert)
    no_password = tls_router.config("robot1")
    no_password.insert_json5("transport/auth/usrpwd", "{}")
    with pytest.raises(zenoh.ZError):
        tls_router.open_raw(no_password)
    # robot2's certificate with robot1's password: connects (both are valid), but is
    # neither robot1 nor robot2 for the policy, so it may publish nothing.
    mixed = tls_router.config("robot1")
    mixed.insert_json5("transport/link/tls/connect_certificate",
                       json.dumps(str(dep.root / "tls" / "robot2.pem")))
    mixed.insert_json5("transport/link/tls/connect_private_key",
                       json.dumps(str(dep.root / "tls" / "robot2.key")))
    mixed_session = tls_router.open_raw(mixed)
    got = Collector()
    tls_router.open("physics").declare_subscriber(keys.all_keys(dep.ns), got)
    dashboard = tls_router.open("dashboard")
    robot1 = tls_router.open("robot1")
    pubs = {(tag, target): session.declare_publisher(dep.key(target))
            for session, tag in ((mixed_session, "mixed"), (dashboard, "dashboard"))
            for target in ("robot/1/cmd", "robot/1/state", "robot/2/state")}
    fence = robot1.declare_publisher(dep.key("robot/1/cmd"))
    # (the mixed identity is no subject of the policy: it is told of no subscriber, but
    # the router knows physics' once robot 1 and the dashboard see it)
    for pub in (*(p for (tag, _), p in pubs.items() if tag == "dashboard"), fence):
        wait_matching(pub, 10.0)
    for (tag, _target), pub in pubs.items():
        pub.put(tag)
    fence.put("robot1")
    got.wait_for({"robot1"})
    holds_for(lambda: got.payloads() == {"robot1"}, QUIET,
              what=lambda: f"only robot 1's put arriving ({got.samples})")


# --------------------------------------------------------------------------------------
# The whole swarm under the policy
# --------------------------------------------------------------------------------------

def run_secured_swarm(procs, router: SecureRouter, tmp_path: Path) -> None:
    dep = router.dep
    client: Callable[[str], str] = lambda name: str(dep.client_config(name))  # noqa: E731
    wire_json = tmp_path / "wire.json"
    started = {}
    for svc in compose.services(SCENARIO, ns=dep.ns, endpoint=router.endpoint,
                                client_config=client):
        if svc.role in ("router", "dashboard"):
            continue          # the router runs already; the dashboard is a terminal UI
        args = list(svc.args)
        if svc.role == "wire":
            args += ["--json", str(wire_json)]
        else:
            args += ["--duration", repr(DURATION)]
        started[svc.name] = procs.swarm(*args)
        if svc.role == "wire":
            started["wire"].wait_line("wire listening", stream="stderr")
    workers = [n for n in started if n != "wire"]
    deadline = time.monotonic() + DURATION + 60.0
    for name in workers:
        rc = started[name].wait(timeout=max(1.0, deadline - time.monotonic()))
        assert rc == 0, f"{name} exited {rc}:\n{started[name].output()}"
    started["wire"].stop()
    physics = started["physics"].summary()
    assert physics["collisions"] == 0, physics
    for rid in (1, 2):
        rms = physics["robots"][str(rid)]["rms_error_last10pct_m"]
        assert rms < 0.1, f"robot {rid}: rms error {rms:.3f} m"
    # Nothing legitimate was denied: what each process says it published is what a
    # listener saw (state and commands exactly; the 50 Hz truth within 1 %).
    wire = json.loads(wire_json.read_text())
    for rid in (1, 2):
        own = started[f"robot{rid}"].summary()
        seen = wire["robots"][str(rid)]
        assert own["state_msgs"] > 0 and own["cmd_msgs"] > 0
        assert seen["state"]["msgs"] == own["state_msgs"], (rid, seen, own)
        assert seen["cmd"]["msgs"] == own["cmd_msgs"], (rid, seen, own)
        assert seen["telemetry"]["msgs"] == own["telemetry_msgs"], (rid, seen, own)
    leader = started["leader"].summary()
    assert wire["robots"]["3"]["state"]["msgs"] == leader["state_msgs"] > 0
    assert abs(wire["wire"]["truth"]["msgs"] - physics["truth_msgs"]) <= \
        0.01 * physics["truth_msgs"]
    camera = started["camera"].summary()
    assert wire["wire"]["camera"]["msgs"] > 0.9 * camera["fixes"] > 0
    assert physics["dropped"] == {}


@pytest.mark.slow
def test_swarm_converges_under_the_policy(procs, secure_router, tmp_path) -> None:
    run_secured_swarm(procs, secure_router, tmp_path)


@pytest.mark.slow
def test_swarm_converges_under_the_tls_policy(procs, tls_router, tmp_path) -> None:
    run_secured_swarm(procs, tls_router, tmp_path)
