"""The key space of docs/ARCHITECTURE.md: builders, validation, parse."""

from __future__ import annotations

import random
import string

import pytest

from swarm.errors import ConfigError
from swarm.net import keys
from swarm.net.keys import KeyInfo


def test_builders_match_the_architecture_table():
    assert keys.state_key("default", 3) == "swarm/default/robot/3/state"
    assert keys.cmd_key("default", 3) == "swarm/default/robot/3/cmd"
    assert keys.telemetry_key("ns1", 0) == "swarm/ns1/robot/0/telemetry"
    assert keys.camera_key("ns1", 65535) == "swarm/ns1/camera/65535"
    assert keys.truth_key("ns1") == "swarm/ns1/sim/truth"
    assert keys.clock_key("ns1") == "swarm/ns1/sim/clock"
    assert keys.alive_key("ns1", "robot", 7) == "swarm/ns1/alive/robot/7"
    assert keys.alive_key("ns1", "physics", "main") == "swarm/ns1/alive/physics/main"
    assert keys.all_keys("ns1") == "swarm/ns1/**"


def test_wildcards_for_subscribers():
    assert keys.state_key("a", keys.ANY) == "swarm/a/robot/*/state"
    assert keys.camera_key("a", "*") == "swarm/a/camera/*"
    assert keys.alive_key("a", "*", "*") == "swarm/a/alive/*/*"
    assert keys.alive_key("a", "robot", "*") == "swarm/a/alive/robot/*"


@pytest.mark.parametrize("ns", ["", "a/b", "a*", "**", "x$y", "a#", "q?", " a", "a ", ".", "..",
                                None, 3])
def test_invalid_namespaces_raise_config_error(ns):
    with pytest.raises(ConfigError, match="namespace"):
        keys.state_key(ns, 1)
    with pytest.raises(ConfigError):
        keys.all_keys(ns)


@pytest.mark.parametrize("rid", [-1, 65536, True, 1.0, "1", "**", None])
def test_invalid_robot_ids_raise_config_error(rid):
    with pytest.raises(ConfigError, match="robot id"):
        keys.state_key("ns", rid)


@pytest.mark.parametrize("role,ident", [("", 1), ("a/b", 1), ("robot", ""), ("robot", "x/y"),
                                        ("robot", "a$"), ("robot", -3)])
def test_invalid_alive_parts(role, ident):
    with pytest.raises(ConfigError):
        keys.alive_key("ns", role, ident)


def test_parse_inverts_every_builder():
    ns = "run-42_x"
    cases = {
        keys.state_key(ns, 5): KeyInfo(ns, "state", 5),
        keys.cmd_key(ns, 0): KeyInfo(ns, "cmd", 0),
        keys.telemetry_key(ns, 65535): KeyInfo(ns, "telemetry", 65535),
        keys.camera_key(ns, 12): KeyInfo(ns, "camera", 12),
        keys.truth_key(ns): KeyInfo(ns, "truth", None),
        keys.clock_key(ns): KeyInfo(ns, "clock", None),
        keys.alive_key(ns, "robot", 9): KeyInfo(ns, "alive", 9, "robot"),
        keys.alive_key(ns, "physics", "main"): KeyInfo(ns, "alive", None, "physics"),
    }
    for key, expected in cases.items():
        assert keys.parse(key) == expected, key
        assert keys.parse(key).klass in keys.CLASSES


@pytest.mark.parametrize("key,ns", [
    ("swarm/ns/robot/3/pose", "ns"),
    ("swarm/ns/robot/3", "ns"),
    ("swarm/ns/robot/3/state/extra", "ns"),
    ("swarm/ns/robot/x/state", "ns"),
    ("swarm/ns/robot/07/state", "ns"),  # one spelling per id
    ("swarm/ns/robot/65536/state", "ns"),
    ("swarm/ns/robot/-1/state", "ns"),
    ("swarm/ns/robot/²/state", "ns"),
    ("swarm/ns/camera", "ns"),
    ("swarm/ns/sim/other", "ns"),
    ("swarm/ns/alive/robot", "ns"),
    ("swarm/ns/whatever", "ns"),
    ("swarm/ns", None),
    ("other/ns/robot/1/state", None),
    ("swarm/a*/robot/1/state", None),
    ("", None),
    ("/", None),
])
def test_parse_classifies_the_rest_as_other(key, ns):
    info = keys.parse(key)
    assert info.klass == "other"
    assert info.robot_id is None
    assert info.ns == ns


def test_parse_never_raises():
    rng = random.Random(1)
    alphabet = string.ascii_letters + string.digits + "/*$#?-_ .²"
    for _ in range(3000):
        parts = ["swarm", "ns", "robot", "camera", "sim", "truth", "alive", "3", "state", ""]
        if rng.random() < 0.5:
            key = "/".join(rng.choice(parts) for _ in range(rng.randint(0, 6)))
        else:
            key = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 30)))
        info = keys.parse(key)
        assert info.klass in keys.CLASSES
    assert keys.parse(None).klass == "other"  # type: ignore[arg-type]
    assert keys.parse(b"swarm/a/sim/truth").klass == "other"  # type: ignore[arg-type]
