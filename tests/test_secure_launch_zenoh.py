"""``swarm launch SCENARIO --secure [tls]``: one switch, per-run credentials.

The launcher generates the run's passwords (and certificates), runs the router with
the scenario's access control and every process with its own client config, and
removes the secrets at the end. While the swarm runs, the test tries what an intruder
on the pool-side network would: no credentials (refused), and another process's
credentials (robot 2's) to command robot 1 and forge its state (delivered to nobody:
physics, which decodes every command and state, drops nothing).
"""

from __future__ import annotations

import json
import re
import stat
import time
from pathlib import Path

import pytest
import zenoh
from conftest import holds_for, wait_until
from launched import LaunchedSwarm

from swarm.net import keys
from swarm.net.transport import load_config

pytestmark = pytest.mark.zenoh

SECRETS = re.compile(r"launch: secure \((\w+)\): secrets in (\S+), router (\S+)")


def _launch(tmp_path: Path, mode: str, duration: float) -> tuple[LaunchedSwarm, Path]:
    out = tmp_path / "s.json"
    flag = ["--secure"] if mode == "usrpwd" else ["--secure", "tls"]
    swarm = LaunchedSwarm(["paper_pool", "--headless", *flag, "--duration", str(duration),
                           "--summary-json", str(out)], robots=["robot1", "robot2"])
    return swarm, out


def _secrets_line(swarm: LaunchedSwarm) -> tuple[str, Path, str]:
    for line in swarm.lines:
        if m := SECRETS.match(line):
            return m.group(1), Path(m.group(2)), m.group(3)
    raise AssertionError(f"no secrets line in {swarm.lines}")


def _finished(out: Path, mode: str, root: Path) -> dict:
    """The run's summary, after checking it ran secured and left no secrets behind."""
    s = json.loads(out.read_text())
    assert s["secure"] == {"mode": mode, "secrets_removed": True}
    assert not root.exists()
    assert s["deaths"] == [] and s["restarts"] == []
    assert s["collisions"] == 0
    for rid, r in s["robots"].items():
        # the wire monitor (a listen-only user) saw exactly what each robot sent
        assert r["state_msgs"] == r["own_state_msgs"] > 0, (rid, r)
        assert r["cmd_msgs"] == r["own_cmd_msgs"] > 0, (rid, r)
    return s


def _client(root: Path, user: str, endpoint: str, timeout: float = 20.0) -> zenoh.Session:
    """A session with ``user``'s generated credentials, retried until the router is up."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return zenoh.open(load_config(root / "clients" / f"{user}.json5", role="client",
                                          connect=[endpoint]))
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _wait_joined(root: Path, ns: str, port_a: int, port_b: int) -> None:
    """Until robot 1's put on router A reaches the wire monitor on router B: the two
    secured routers have authenticated to each other and relay."""
    got: list[str] = []
    wire = _client(root, "wire", f"tcp/127.0.0.1:{port_b}")
    robot1 = _client(root, "robot1", f"tcp/127.0.0.1:{port_a}")
    try:
        wire.declare_subscriber(keys.state_key(ns, 1), lambda s: got.append(
            s.payload.to_string()))
        deadline = time.monotonic() + 20.0
        while "probe" not in got:
            assert time.monotonic() < deadline, "secured routers did not join"
            robot1.put(keys.state_key(ns, 1), "probe")
            time.sleep(0.1)       # the put's period while waiting, not a settle
    finally:
        wire.close()
        robot1.close()


@pytest.mark.slow
def test_launch_secure_converges_refuses_intruders_and_removes_secrets(tmp_path: Path) -> None:
    """Kills: a launcher that forgets --config for a process (it cannot connect), an
    ACL that lets robot 2 put robot 1's keys, secrets left behind."""
    swarm, out = _launch(tmp_path, "usrpwd", 10.0)
    try:
        mode, root, endpoint = _secrets_line(swarm)
        assert mode == "usrpwd"
        assert stat.S_IMODE(root.stat().st_mode) == 0o700
        assert stat.S_IMODE((root / "passwords.txt").stat().st_mode) == 0o600
        swarm.wait_sim(4.0)
        with pytest.raises(zenoh.ZError):              # no credentials: refused
            zenoh.open(load_config(None, role="client", connect=[endpoint])).close()
        ns = _ns_of(root)
        forger = _client(root, "robot2", endpoint)
        watcher = _client(root, "wire", endpoint)     # may read robot 1's keys
        heard: list[int] = []
        forged: list[bytes] = []
        try:    # connected and hearing the swarm (robot 2 may read everything)...
            sub = forger.declare_subscriber(keys.truth_key(ns), lambda _s: heard.append(1))
            for key in (keys.cmd_key(ns, 1), keys.state_key(ns, 1)):
                watcher.declare_subscriber(key, lambda s: forged.append(
                    s.payload.to_bytes()) if s.payload.to_bytes() == b"\x00forged" else None)
            wait_until(lambda: len(heard) > 10, 10.0, what="robot 2 hears the truth")
            for _ in range(20):        # ...but its garbage would be counted as invalid
                forger.put(keys.cmd_key(ns, 1), b"\x00forged")
                forger.put(keys.state_key(ns, 1), b"\x00forged")
            # a put the router denies has no event to wait for: watch for a bounded time
            holds_for(lambda: not forged, 0.5, what="no forged sample is delivered")
            sub.undeclare()
        finally:
            forger.close()
            watcher.close()
        rc = swarm.wait(timeout=120)
    finally:
        swarm.kill()
    assert rc == 0
    s = _finished(out, "usrpwd", root)
    for rid, r in s["robots"].items():
        assert r["final_error_m"] < 0.1, (rid, r)
    physics = _summary(Path(s["logdir"]) / "physics.log")
    # physics decodes every command and state: none of the forged ones reached it
    assert physics["dropped"] == {}, physics["dropped"]


@pytest.mark.slow
def test_launch_secure_tls_converges(tmp_path: Path) -> None:
    """mTLS + usrpwd: every process connects with its certificate and runs (a short
    run: the usrpwd test above checks convergence); the certificates are removed too."""
    swarm, out = _launch(tmp_path, "tls", 5.0)
    try:
        mode, root, endpoint = _secrets_line(swarm)
        assert mode == "tls" and endpoint.startswith("tls/localhost:")
        assert (root / "tls" / "ca.pem").is_file()
        rc = swarm.wait(timeout=120)
    finally:
        swarm.kill()
    assert rc == 0
    _finished(out, "tls", root)


def _ns_of(root: Path) -> str:
    """The run's namespace, read from the generated policy (swarm/<ns>/**)."""
    text = (root / "router-secure.json5").read_text()
    m = re.search(r'"swarm/([^/"]+)/\*\*"', text)
    assert m, "no namespace in the router config"
    return m.group(1)


def _summary(log: Path) -> dict:
    for line in reversed(log.read_text().splitlines()):
        if line.startswith("SUMMARY "):
            return json.loads(line[len("SUMMARY "):])
    raise AssertionError(f"no SUMMARY in {log}")


def test_secured_router_pair_joins_and_keeps_the_policy(procs) -> None:
    """The multi-host set-up secured: two routers authenticate to each other
    (generated users and ids), robot 1's state on router A reaches the wire monitor on
    router B, robot 2's forgery of it on A reaches nobody (kills: router-to-router
    traffic denied by the default-deny policy, or a relay rule that lets everything
    through)."""
    from swarm.net.transport import free_tcp_port
    from swarm.ops.secure import SecureRun, router_pair_configs

    ns = "pair" + str(free_tcp_port())
    port_a, port_b = free_tcp_port(), free_tcp_port()
    with SecureRun.create("paper_pool", ns, port_a) as run:
        conf_a, conf_b = router_pair_configs("paper_pool", ns, run.root, port_a=port_a,
                                             port_b=port_b)
        for conf in (conf_a, conf_b):
            procs.swarm("router", "--config", str(conf)).wait_line("router listening on ")

        _wait_joined(run.root, ns, port_a, port_b)
        got: list[str] = []
        wire = _client(run.root, "wire", f"tcp/127.0.0.1:{port_b}")
        robot1 = _client(run.root, "robot1", f"tcp/127.0.0.1:{port_a}")
        robot2 = _client(run.root, "robot2", f"tcp/127.0.0.1:{port_a}")
        try:
            wire.declare_subscriber(keys.all_keys(ns), lambda s: got.append(
                s.payload.to_string()))
            wait_until(lambda: robot1.put(keys.state_key(ns, 1), "real") or "real" in got,
                       20.0, what="the wire monitor on B hears robot 1 on A", interval=0.1)
            n_real = got.count("real")
            for _ in range(10):
                robot2.put(keys.state_key(ns, 1), "forged")
                robot1.put(keys.state_key(ns, 1), "real")
            # robot 2's own key is allowed: once its probe is through, so were (or were
            # not) its forgeries, sent before it on the same session
            wait_until(lambda: robot2.put(keys.state_key(ns, 2), "probe2") or "probe2" in got,
                       10.0, what="robot 2's allowed put reaches B", interval=0.1)
            wait_until(lambda: got.count("real") >= n_real + 10, 10.0,
                       what="robot 1's ten states reach B")
        finally:
            for s in (wire, robot1, robot2):
                s.close()
        assert "forged" not in got and got.count("real") >= 10, got
    assert not run.root.exists()


@pytest.mark.slow
def test_split_swarm_converges_over_two_secured_routers(procs, tmp_path: Path) -> None:
    """The multi-host set-up secured end to end: physics, camera, leader and robot 1 on
    router A, robot 2 and the wire on router B, every process with its own credentials,
    the routers authenticated to each other; the swarm converges and the wire on B
    counts exactly what robot 1 sent on A (kills: a policy that drops the routers'
    relayed traffic, a client config that does not reach its host's router)."""
    from netfault_swarm import finish_swarm, start_swarm

    from swarm.net.transport import free_tcp_port
    from swarm.ops.secure import SecureRun, router_pair_configs

    ns = f"secpair{free_tcp_port()}"
    port_a, port_b = free_tcp_port(), free_tcp_port()
    host_b = ("robot2", "wire")
    with SecureRun.create("paper_pool", ns, port_a) as run:
        conf_a, conf_b = router_pair_configs("paper_pool", ns, run.root, port_a=port_a,
                                             port_b=port_b)
        for conf in (conf_a, conf_b):
            procs.swarm("router", "--config", str(conf)).wait_line("router listening on ")
        _wait_joined(run.root, ns, port_a, port_b)
        names = ("physics", "camera", "leader", "robot1", "robot2", "wire")
        started = start_swarm(
            procs, scenario="paper_pool", tmp=tmp_path, duration=10.0, ns=ns,
            endpoint=lambda n: [f"tcp/127.0.0.1:{port_b if n in host_b else port_a}"],
            extra={n: ["--config", str(run.root / "clients" / f"{n}.json5")] for n in names})
        result = finish_swarm(started, timeout=70.0)
    physics = result["physics"]
    assert physics["collisions"] == 0 and physics["dropped"] == {}, physics
    for rid in ("1", "2"):
        assert physics["robots"][rid]["final_error_m"] < 0.1, physics["robots"]
    wire = result["wire"]["robots"]
    assert wire["1"]["state"]["msgs"] == result["robot1"]["state_msgs"] > 0
    assert wire["1"]["cmd"]["msgs"] == result["robot1"]["cmd_msgs"] > 0
    assert wire["2"]["cmd"]["msgs"] == result["robot2"]["cmd_msgs"] > 0


def test_secure_tls_launcher_reads_the_scenario_once(tmp_path: Path, monkeypatch) -> None:
    """``swarm launch --secure tls`` in this process (its children are processes of their
    own): the launcher parses the scenario file once — the run plan, the credentials,
    the router's policy and the launcher's own rule all use that one Scenario.

    Mutation killed: ``SecureRun.create``, ``write_secure_files``,
    ``router_config_text`` or ``_add_launcher`` loading the scenario again by name (it
    was read 5 times)."""
    import swarm.config.scenario as scenario_mod
    from swarm.cli import build_parser
    from swarm.ops import launch

    loads: list[str] = []
    parse = scenario_mod.parse_scenario

    def counting(data, source="<scenario>", **kw):
        loads.append(str(source))
        return parse(data, source, **kw)

    monkeypatch.setattr(scenario_mod, "parse_scenario", counting)
    out = tmp_path / "s.json"
    args = build_parser().parse_args(["launch", "paper_pool", "--headless", "--secure",
                                      "tls", "--duration", "3", "--summary-json", str(out)])
    launch.run(args)
    assert len(loads) == 1, loads
    s = json.loads(out.read_text())
    assert s["secure"] == {"mode": "tls", "secrets_removed": True}
    assert s["processes"] and all(p["exit_code"] is not None for p in s["processes"].values())
