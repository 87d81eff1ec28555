"""The wire bytes are frozen: today's encoder writes what the msgpack encoder wrote.

``tests/data/wire_v1.json`` holds the payloads that the hand-written msgpack encoder
(before the schemas moved to msgspec) produced for the messages of :func:`fixed_messages`,
as hex. Each is compared byte for byte with today's ``encode()``, and decodes back to the
same message, so a recording or a peer of the old build interoperates with this one.

Kills: a reordered field or map key (``"k"`` before ``"v"``), a float sent as float32 or
as an int, an int in a wider format, a renamed wire field (``Truth.v`` as ``"v"``), the
defaulted Telemetry fields omitted from the map.
"""

from __future__ import annotations

import json
from pathlib import Path

import msgspec
import numpy as np
import pytest

from swarm.errors import MessageError
from swarm.net import messages as m

FIXTURES = Path(__file__).parent / "data" / "wire_v1.json"


def fixed_messages() -> dict[str, m.Message]:
    """Named messages covering every kind, edge values and normalised inputs."""
    n = 30
    return {
        "state": m.RobotState(id=3, seq=12, t=1.25, p=(1.0, -2.0, 3.5), u=(0.1, 0.2, -0.3),
                              A=0.5, B=-0.25, mode=1, events=4),
        "state_edges": m.RobotState(id=65535, seq=2**63 - 1, t=-1e7, p=(1e4, -1e4, -0.0),
                                    u=(50.0, -50.0, 0.0), A=-1e300, B=1e300, mode=0,
                                    events=2**32),
        "state_numpy": m.RobotState(id=np.int64(7), seq=np.uint32(300), t=np.float64(2.5),
                                    p=np.array([1, 2, 3]), u=np.zeros(3), A=0, B=1,
                                    mode=0, events=np.int16(-0 + 128)),
        "cmd": m.Command(id=1, seq=70000, t=0.0, u=(0.0, 0.0, 1.0)),
        "camera": m.CameraFix(id=1, seq=9, t=0.5, p=(0.0, 1.0, 2.0), std=(0.01, 0.01, 0.02),
                              near=[(2, 1.0, 2.0, 3.0), (5, -1.0, 0.0, 0.5)],
                              obstacles=["rock", "wall", "\u00e9t\u00e9"]),
        "camera_bare": m.CameraFix(id=0, seq=0, t=0, p=(0, 0, 0), std=(0, 0, 0)),
        "truth": m.Truth(seq=7, t=0.01, ids=[0, 1, 2], p=[(0, 0, 0), (1, 1, 1), (2, 2, 2)],
                         v=[(0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, -0.5, 0.0)], contacts=1,
                         min_clearance=0.25),
        "truth_empty": m.Truth(seq=0, t=0.0, ids=[], p=[], v=[], contacts=0,
                               min_clearance=m.POS_MAX),
        "truth_30": m.Truth(seq=1000, t=10.0, ids=np.arange(n), p=np.arange(3.0 * n).reshape(n, 3),
                            v=np.full((n, 3), 0.25), contacts=3, min_clearance=-0.01),
        "telemetry": m.Telemetry(id=2, seq=5, t=3.0, mode=0, ticks=300, events=12,
                                 avoidance_ticks=0, updates=10, state_msgs=12, cmd_msgs=3,
                                 err=0.05, link=(0.1, -0.2, 1.5), link_d=(0.1, -0.2, 1.4),
                                 p_hat=(1.0, 2.0, 0.0), p_des=(1.1, 2.0, 0.0), kf_std=0.02,
                                 dropped={"state.stale": 2, "camera.invalid": 1},
                                 missed_ticks=1, last_event_t=2.9),
        "telemetry_defaults": m.Telemetry(id=1, seq=0, t=0.0, mode=1, ticks=0, events=0,
                                          avoidance_ticks=0, updates=0, state_msgs=0,
                                          cmd_msgs=0, err=0.0, link=(0, 0, 1),
                                          link_d=(0, 0, 1), p_hat=(0, 0, 0),
                                          p_des=(0, 0, 0), kf_std=0.0),
        "clock": m.ClockInfo(epoch=1.7e9, speed=4.0),
        "clock_slow": m.ClockInfo(epoch=0.0, speed=1e-6),
    }


def write_fixtures() -> None:  # pragma: no cover - run once, with the old encoder
    FIXTURES.write_text(json.dumps({name: msg.encode().hex()
                                    for name, msg in fixed_messages().items()}, indent=1)
                        + "\n")


def _fixtures() -> dict[str, str]:
    return json.loads(FIXTURES.read_text())


def test_fixture_set_is_complete():
    """Kills: a fixture file that silently lost entries (the loop below would pass)."""
    assert set(_fixtures()) == set(fixed_messages())
    assert {type(msg).KIND for msg in fixed_messages().values()} == set(m.KINDS)


@pytest.mark.parametrize("name", sorted(fixed_messages()))
def test_encode_is_byte_identical_to_the_old_encoder(name):
    """Kills: any change of the bytes on the wire for an unchanged message."""
    msg = fixed_messages()[name]
    old = bytes.fromhex(_fixtures()[name])
    assert msg.encode() == old
    assert m.decode(old, type(msg).KIND) == msg


OLD_BAG = Path(__file__).parent / "data" / "paper_sim_v1.bag"

FIXTURES_V2 = Path(__file__).parent / "data" / "wire_v2.json"


def v2_messages() -> dict[str, m.Message]:
    """Telemetry of schema version 2 (the safety filter's counters added, issue 12)."""
    base = fixed_messages()
    return {
        "telemetry_v2": msgspec.structs.replace(base["telemetry"], safety_interventions=41,
                                                safety_infeasible=2),
        "telemetry_v2_zero": msgspec.structs.replace(base["telemetry_defaults"],
                                                     safety_interventions=0,
                                                     safety_infeasible=0),
        "telemetry_v2_big": msgspec.structs.replace(base["telemetry"],
                                                    safety_interventions=2**40,
                                                    safety_infeasible=70000),
    }


def write_fixtures_v2() -> None:  # pragma: no cover - run once, when version 2 was made
    FIXTURES_V2.write_text(json.dumps({name: msg.encode().hex()
                                       for name, msg in v2_messages().items()}, indent=1)
                           + "\n")


@pytest.mark.parametrize("name", sorted(v2_messages()))
def test_telemetry_v2_bytes_are_frozen(name):
    """Version 2's bytes are frozen too (``tests/data/wire_v2.json``), and are the plain
    msgpack map ``{"v": 2, "k", <v1 fields>, safety_interventions, safety_infeasible}``
    that msgpack-python writes for the same ordered map.

    Kills: the new fields put anywhere but last, written as floats or in a wider int,
    the version byte left at 1, the v1 prefix used for a v2 message.
    """
    import msgpack

    msg = v2_messages()[name]
    data = msg.encode()
    assert data == bytes.fromhex(json.loads(FIXTURES_V2.read_text())[name])
    plain = {"v": 2, "k": "telemetry",
             **{f: getattr(msg, f) for f in msg.__struct_fields__}}
    plain["dropped"] = dict(plain["dropped"])
    assert data == msgpack.packb(plain)
    back = m.decode(data, "telemetry")
    assert back == msg and back.safety_interventions == msg.safety_interventions


def test_telemetry_v1_is_still_read_with_the_counters_absent():
    """A version-1 telemetry (frozen bytes of the previous build) decodes with both
    counters None, not 0 (not reported), and re-encodes to its version-1 bytes; a
    version-1 map that carries the new fields, or a version-2 one without them, is
    refused; so are a nil counter in version 2 and one counter without the other.

    Kills: v1 rejected after the bump, v1 decoded as zeros (a dashboard would show "no
    interventions" for a robot that does not report them), v2 accepted without its
    fields, v2 for a kind still at version 1.
    """
    import msgpack

    old = bytes.fromhex(_fixtures()["telemetry"])
    msg = m.decode(old, "telemetry")
    assert msg.safety_interventions is None and msg.safety_infeasible is None
    assert msg.encode() == old and msgpack.unpackb(old)["v"] == 1
    raw = msgpack.unpackb(old)
    with pytest.raises(MessageError, match="missing fields"):
        m.decode(msgpack.packb({**raw, "v": 2}))
    v2 = msgpack.unpackb(v2_messages()["telemetry_v2"].encode())
    with pytest.raises(MessageError, match="unexpected fields"):
        m.decode(msgpack.packb({**v2, "v": 1}))
    with pytest.raises(MessageError, match="safety_infeasible: expected an int"):
        m.decode(msgpack.packb({**v2, "safety_infeasible": None}))
    with pytest.raises(MessageError, match="safety_interventions"):
        m.decode(msgpack.packb({**v2, "safety_interventions": -1}))
    camera = msgpack.unpackb(bytes.fromhex(_fixtures()["camera"]))
    with pytest.raises(MessageError, match="camera: unsupported schema version 2"):
        m.decode(msgpack.packb({**camera, "v": 2}))
    with pytest.raises(MessageError, match="both safety counters or neither"):
        msgspec.structs.replace(msg, safety_interventions=1)


def test_an_old_recording_decodes_and_re_encodes_to_its_bytes():
    """A recording made by the old encoder (``swarm simulate paper_sim --duration 1
    --record``, before msgspec): every payload decodes, and re-encodes to the very bytes
    recorded. Read with plain msgpack (header, then ``(t, key, payload)`` records), so the
    test does not depend on the recorder's own reader.

    Kills: a decoder stricter than the old one, or an encoder that differs on real data.
    """
    import msgpack

    with OLD_BAG.open("rb") as f:
        records = list(msgpack.Unpacker(f, raw=False))
    assert records[0]["format"] == "swarm-bag" and records[0]["version"] == 1
    kinds: dict[str, int] = {}
    for _t, _key, payload in records[1:]:
        msg = m.decode(payload)
        assert msg.encode() == payload
        kinds[msg.KIND] = kinds.get(msg.KIND, 0) + 1
    assert kinds["truth"] == 100 and kinds["state"] >= 3 and kinds["telemetry"] >= 3


if __name__ == "__main__":  # pragma: no cover
    write_fixtures_v2()  # write_fixtures() only with the old (pre-msgspec) encoder
