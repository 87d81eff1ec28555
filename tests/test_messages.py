"""Wire schemas: round trips, strict validation and its wording, fuzzing, receiver bookkeeping."""

from __future__ import annotations

import math
import numbers
import random
import threading
import time
from array import array
from collections.abc import Callable
from fractions import Fraction

import msgpack
import msgspec
import numpy as np
import pytest

from swarm.errors import MessageError
from swarm.net import messages as m
from swarm.net import receive as r


def sample_messages() -> list[m.Message]:
    """One valid message of every kind (some fields with edge values)."""
    return [
        m.RobotState(id=3, seq=12, t=1.25, p=(1.0, -2.0, 3.5), u=(0.1, 0.2, -0.3),
                     A=0.5, B=-0.25, mode=1, events=4),
        m.RobotState(id=0, seq=0, t=-1e7, p=(1e4, -1e4, 0.0), u=(50.0, -50.0, 0.0),
                     A=0.0, B=0.0, mode=0, events=0),
        m.Command(id=65535, seq=2**63 - 1, t=1e7, u=(0.0, 0.0, 1.0)),
        m.CameraFix(id=1, seq=9, t=0.5, p=(0.0, 1.0, 2.0), std=(0.01, 0.01, 0.02),
                    near=[(2, 1.0, 2.0, 3.0), (5, -1.0, 0.0, 0.5)], obstacles=["rock", "wall"]),
        m.CameraFix(id=1, seq=10, t=0.5, p=(0.0, 1.0, 2.0), std=(0.0, 0.0, 0.0)),
        m.Truth(seq=7, t=0.01, ids=[0, 1, 2], p=[(0, 0, 0), (1, 1, 1), (2, 2, 2)],
                v=[(0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, -0.5, 0.0)], contacts=1,
                min_clearance=0.25),
        m.Truth(seq=0, t=0.0, ids=[], p=[], v=[], contacts=0, min_clearance=m.POS_MAX),
        m.Telemetry(id=2, seq=5, t=3.0, mode=0, ticks=300, events=12, avoidance_ticks=0,
                    updates=10, state_msgs=12, cmd_msgs=3, err=0.05,
                    link=(0.1, -0.2, 1.5), link_d=(0.1, -0.2, 1.4), p_hat=(1.0, 2.0, 0.0),
                    p_des=(1.1, 2.0, 0.0), kf_std=0.02,
                    dropped={"state.stale": 2, "camera.invalid": 1}, missed_ticks=1,
                    last_event_t=2.9),
        m.ClockInfo(epoch=1.7e9, speed=4.0),
    ]


def payloads() -> list[bytes]:
    return [msg.encode() for msg in sample_messages()]


# --------------------------------------------------------------------------- round trips

@pytest.mark.parametrize("msg", sample_messages(), ids=lambda x: type(x).__name__)
def test_round_trip_every_kind(msg):
    data = msg.encode()
    assert isinstance(data, bytes) and len(data) <= m.MAX_PAYLOAD
    back = m.decode(data)
    assert back == msg
    assert type(back) is type(msg)
    assert m.decode(data, msg.KIND) == msg
    assert back.encode() == data  # canonical: re-encoding gives the same bytes


def test_wire_layout_is_a_versioned_map():
    for msg in sample_messages():
        raw = msgpack.unpackb(msg.encode())
        assert raw["v"] == m.SCHEMA_VERSION == 1
        assert raw["k"] == msg.KIND
        assert m.KINDS[msg.KIND] is type(msg)
    truth = msgpack.unpackb(sample_messages()[5].encode())
    assert "vel" in truth and truth["v"] == 1  # Truth.v travels as "vel"


def test_kinds_are_the_documented_ones():
    assert set(m.KINDS) == {"state", "cmd", "camera", "truth", "telemetry", "clock"}


def test_decoded_vectors_are_tuples_of_float():
    msg = m.RobotState(id=1, seq=1, t=0, p=np.array([1, 2, 3]), u=[0, 0, 0], A=0, B=0,
                       mode=0, events=np.int64(3))
    for value in (msg, m.decode(msg.encode())):
        assert value.p == (1.0, 2.0, 3.0)
        assert all(type(x) is float for x in value.p + value.u + (value.t, value.A))
        assert type(value.events) is int
    truth = m.Truth(seq=1, t=0.0, ids=np.arange(2), p=np.zeros((2, 3)), v=np.ones((2, 3)),
                    contacts=0, min_clearance=1.0)
    assert truth.ids == (0, 1) and truth.v == ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert type(truth.p[0]) is tuple


def test_messages_are_frozen():
    msg = sample_messages()[0]
    with pytest.raises(AttributeError):  # msgspec: "immutable type"
        msg.seq = 5  # type: ignore[misc]
    tel = sample_messages()[7]
    with pytest.raises(TypeError):
        tel.dropped["x"] = 1  # type: ignore[index]
    assert hash(msg) == hash(m.decode(msg.encode()))


def test_decode_accepts_bytearray_memoryview_and_zbytes():
    zenoh = pytest.importorskip("zenoh")
    data = payloads()[0]
    expected = m.decode(data)
    assert m.decode(bytearray(data)) == expected
    assert m.decode(memoryview(data)) == expected
    assert m.decode(zenoh.ZBytes(data)) == expected


def test_telemetry_defaults():
    tel = m.Telemetry(id=1, seq=0, t=0.0, mode=0, ticks=0, events=0, avoidance_ticks=0,
                      updates=0, state_msgs=0, cmd_msgs=0, err=0.0, link=(0, 0, 1),
                      link_d=(0, 0, 1), p_hat=(0, 0, 0), p_des=(0, 0, 0), kf_std=0.0)
    assert dict(tel.dropped) == {} and tel.missed_ticks == 0
    assert m.decode(tel.encode()) == tel


# --------------------------------------------------------------------------- invalid values

STATE = {"id": 3, "seq": 1, "t": 1.0, "p": (1.0, 2.0, 3.0), "u": (0.0, 0.0, 0.0),
         "A": 0.0, "B": 0.0, "mode": 0, "events": 0}


@pytest.mark.parametrize("field,value,match", [
    ("p", (1.0, math.nan, 0.0), "finite"),
    ("p", (math.inf, 0.0, 0.0), "finite"),
    ("p", (1e4 + 1, 0.0, 0.0), "-10000..10000"),
    ("p", (1.0, 2.0), "3 numbers"),
    ("p", (1.0, 2.0, 3.0, 4.0), "3 numbers"),
    ("p", "abc", "3 numbers"),
    ("p", {"x": 1}, "3 numbers"),
    ("p", (1.0, "2", 3.0), "number"),
    ("p", (True, 0.0, 0.0), "number"),
    ("u", (50.5, 0.0, 0.0), "-50..50"),
    ("A", math.nan, "finite"),
    ("B", -math.inf, "finite"),
    ("t", 1e7 + 1, "range|-1e"),
    ("t", None, "number"),
    ("id", -1, "0..65535"),
    ("id", 65536, "0..65535"),
    ("id", True, "int"),
    ("id", 1.0, "int"),
    ("seq", -1, "0.."),
    ("seq", 2**64, "0.."),
    ("mode", 2, "0..1"),
    ("events", "1", "int"),
])
def test_invalid_fields_raise_on_construction_and_decode(field, value, match):
    with pytest.raises(MessageError, match=match) as info:
        m.RobotState(**{**STATE, field: value})
    assert f"state.{field}" in str(info.value)
    raw = {"v": 1, "k": "state", **STATE, field: value}
    try:
        data = msgpack.packb(raw, use_bin_type=True)
    except (TypeError, OverflowError):  # not representable in msgpack at all
        return
    with pytest.raises(MessageError):
        m.decode(data)


@pytest.mark.parametrize("build", [
    lambda: m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(-0.1, 0, 0)),
    lambda: m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(0, 0, 0), near=[(1, 0, 0)]),
    lambda: m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(0, 0, 0), near=[(70000, 0, 0, 0)]),
    lambda: m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(0, 0, 0), obstacles=[""]),
    lambda: m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(0, 0, 0), obstacles="rock"),
    lambda: m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(0, 0, 0), obstacles=[3]),
    lambda: m.Truth(seq=1, t=0, ids=[1, 1], p=[(0, 0, 0)] * 2, v=[(0, 0, 0)] * 2,
                    contacts=0, min_clearance=0),
    lambda: m.Truth(seq=1, t=0, ids=[1, 2], p=[(0, 0, 0)], v=[(0, 0, 0)] * 2,
                    contacts=0, min_clearance=0),
    lambda: m.Truth(seq=1, t=0, ids=[1], p=[(0, 0, 0)], v=[(0, 0, 60)],
                    contacts=0, min_clearance=0),
    lambda: m.Truth(seq=1, t=0, ids=[1], p=[(0, 0, 0)], v=[(0, 0, 0)],
                    contacts=-1, min_clearance=0),
    lambda: m.Truth(seq=1, t=0, ids=[], p=[], v=[], contacts=0, min_clearance=math.inf),
    lambda: m.ClockInfo(epoch=-1.0, speed=1.0),
    lambda: m.ClockInfo(epoch=1.7e9, speed=0.0),
    lambda: m.ClockInfo(epoch=1.7e9, speed=math.nan),
    lambda: msgspec.structs.replace(sample_messages()[7], err=-0.1),
    lambda: msgspec.structs.replace(sample_messages()[7], link=(0.0, 0.0, -1.0)),
    lambda: msgspec.structs.replace(sample_messages()[7], kf_std=math.nan),
    lambda: msgspec.structs.replace(sample_messages()[7], dropped={"x": -1}),
    lambda: msgspec.structs.replace(sample_messages()[7], dropped={3: 1}),
    lambda: msgspec.structs.replace(sample_messages()[7], dropped={"x" * 65: 1}),
    lambda: msgspec.structs.replace(sample_messages()[7], dropped=[("x", 1)]),
    lambda: msgspec.structs.replace(sample_messages()[7], mode=-1),
])
def test_invalid_messages_of_other_kinds(build):
    with pytest.raises(MessageError):
        build()


def _raw(msg: m.Message) -> dict:
    return msgpack.unpackb(msg.encode(), raw=False)


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d.pop("v"), "version"),
    (lambda d: d.update(v=2), r"missing fields \['plan'\]"),   # a v2 state carries its plan
    (lambda d: d.update(v=3), "version 3"),
    (lambda d: d.update(v=True), "version"),
    (lambda d: d.update(v="1"), "version"),
    (lambda d: d.pop("k"), "kind"),
    (lambda d: d.update(k="pose"), "kind 'pose'"),
    (lambda d: d.update(k=1), "kind"),
    (lambda d: d.pop("seq"), r"missing fields \['seq'\]"),
    (lambda d: d.update(extra=1), "unexpected fields"),
])
def test_envelope_errors(mutate, match):
    d = _raw(sample_messages()[0])
    mutate(d)
    with pytest.raises(MessageError, match=match):
        m.decode(msgpack.packb(d, use_bin_type=True))


def test_bytes_keys_and_non_map_payloads_are_rejected():
    d = _raw(sample_messages()[-1])
    d[b"speed"] = d.pop("speed")
    with pytest.raises(MessageError):
        m.decode(msgpack.packb(d, use_bin_type=True))
    for obj in ([1, 2], 3, "x", None, 1.5, b"raw"):
        with pytest.raises(MessageError, match="map"):
            m.decode(msgpack.packb(obj, use_bin_type=True))


def test_expected_kind():
    data = payloads()[0]
    with pytest.raises(MessageError, match="expected kind 'cmd'"):
        m.decode(data, "cmd")
    with pytest.raises(MessageError, match="expected_kind"):
        m.decode(data, "pose")


def test_payload_size_limit():
    assert m.MAX_PAYLOAD == 16 * 1024
    with pytest.raises(MessageError, match="MAX_PAYLOAD"):
        m.decode(b"\x80" + b"\x00" * m.MAX_PAYLOAD)
    with pytest.raises(MessageError, match="empty"):
        m.decode(b"")
    near = [(i, 0.0, 0.0, 0.0) for i in range(1000)]
    big = m.CameraFix(id=1, seq=1, t=0, p=(0, 0, 0), std=(0, 0, 0), near=near)
    with pytest.raises(MessageError, match="MAX_PAYLOAD"):
        big.encode()


def test_non_bytes_payloads():
    for obj in (None, "text", 12, [1], object()):
        with pytest.raises(MessageError):
            m.decode(obj)

    class Broken:
        def to_bytes(self):
            raise RuntimeError("boom")

    with pytest.raises(MessageError, match="boom"):
        m.decode(Broken())


def test_every_truncation_is_rejected():
    for data in payloads():
        for n in range(len(data)):
            with pytest.raises(MessageError):
                m.decode(data[:n])
        with pytest.raises(MessageError, match="msgpack"):
            m.decode(data + b"\x00")  # trailing bytes


# --------------------------------------------------------------------------- fuzzing

def _random_obj(rng: random.Random, depth: int = 0):
    choice = rng.randrange(12 if depth < 3 else 8)
    if choice == 0:
        return rng.randint(-(2**63), 2**64 - 1)
    if choice == 1:
        return rng.choice([0.0, -0.0, math.nan, math.inf, -math.inf, 1e300, rng.uniform(-1e5, 1e5)])
    if choice == 2:
        return rng.choice([True, False, None])
    if choice == 3:
        return "".join(rng.choice("abcvk\u00e9\U0001f600") for _ in range(rng.randrange(6)))
    if choice == 4:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(6)))
    if choice == 5:
        return msgpack.ExtType(rng.randrange(128), b"\x00" * rng.randrange(4))
    if choice == 6:
        return rng.randint(-5, 70000)
    if choice == 7:
        return rng.uniform(-100, 100)
    if choice in (8, 9):
        return [_random_obj(rng, depth + 1) for _ in range(rng.randrange(5))]
    return {rng.choice(["v", "k", "id", "p", "x", "seq"]): _random_obj(rng, depth + 1)
            for _ in range(rng.randrange(5))}


def _mutate_fields(rng: random.Random, msg: m.Message) -> bytes:
    d = _raw(msg)
    for _ in range(rng.randint(1, 3)):
        key = rng.choice(list(d))
        action = rng.randrange(4)
        if action == 0:
            d[key] = _random_obj(rng)
        elif action == 1:
            del d[key]
        elif action == 2:
            d[rng.choice(["zz", "p", "t", "ids", "vel", "near"])] = _random_obj(rng)
        else:
            value = d[key]
            if isinstance(value, list) and value:
                value[rng.randrange(len(value))] = _random_obj(rng)
            else:
                d[key] = [value, value]
    return msgpack.packb(d, use_bin_type=True)


def _mutate_bytes(rng: random.Random, data: bytes) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        action = rng.randrange(4)
        pos = rng.randrange(len(buf) + 1)
        if action == 0 and buf:
            buf[min(pos, len(buf) - 1)] ^= 1 << rng.randrange(8)
        elif action == 1:
            buf.insert(pos, rng.randrange(256))
        elif action == 2 and buf:
            del buf[min(pos, len(buf) - 1)]
        else:
            buf[pos:pos] = rng.choice([b"\xdd\xff\xff\xff\xff", b"\xdf\x7f\xff\xff\xff",
                                       b"\xcb\x7f\xf8\x00\x00\x00\x00\x00\x00", b"\xc1",
                                       b"\xd9\xff", b"\x91" * 50])
    return bytes(buf)


def test_fuzz_only_message_errors():
    rng = random.Random(20240601)
    valid = sample_messages()
    outcomes = {"ok": 0, "error": 0}
    for i in range(6000):
        kind = i % 4
        if kind == 0:
            data = _mutate_bytes(rng, rng.choice(valid).encode())
        elif kind == 1:
            data = _mutate_fields(rng, rng.choice(valid))
        elif kind == 2:
            data = msgpack.packb(_random_obj(rng), use_bin_type=True)
        else:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(64)))
        try:
            msg = m.decode(data, rng.choice([None, None, "state", "truth"]))
        except MessageError:
            outcomes["error"] += 1
            continue
        except Exception as exc:  # pragma: no cover - the property under test
            pytest.fail(f"decode raised {type(exc).__name__}: {exc} for {data!r}")
        outcomes["ok"] += 1
        assert m.decode(msg.encode()) == msg  # whatever is accepted is valid
    assert outcomes["error"] > 5000


def test_random_values_in_every_field_never_escape_as_other_errors():
    rng = random.Random(7)
    for msg in sample_messages():
        names = list(msg.__struct_fields__)
        for _ in range(300):
            changes = {rng.choice(names): _random_obj(rng) for _ in range(rng.randint(1, 2))}
            try:
                built = msgspec.structs.replace(msg, **changes)
            except MessageError:
                continue
            assert m.decode(built.encode()) == built


# --------------------------------------------------------------------------- hot path cost

@pytest.mark.serial     # a wall-clock measurement: alone on the machine (docs/DEVELOPMENT.md)
def test_encode_decode_cost_is_small():
    kw = {"id": 3, "seq": 12345, "t": 123.456, "p": (1.0, 2.0, 3.0), "u": (0.1, 0.2, 0.0),
          "A": 0.5, "B": -0.1, "mode": 0, "events": 17}
    n = 5000
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            m.decode(m.RobotState(**kw).encode(), "state")
        best = min(best, (time.perf_counter() - t0) / n)
    print(f"RobotState construct+encode+decode: {best * 1e6:.1f} us")
    assert best < 200e-6  # ~20 us on the 2-core dev machine; generous for CI noise


# --------------------------------------------------------------------------- receivers

def test_drop_counter():
    drops = r.DropCounter()
    assert drops.total == 0 and drops.as_dict() == {}
    drops.count("state", m.DROP_STALE)
    drops.count("state", m.DROP_STALE, 2)
    drops.count("camera", m.DROP_INVALID)
    assert drops.total == 4
    assert drops.get("state", "stale") == 3 and drops.get("cmd", "stale") == 0
    assert drops.as_dict() == {"camera.invalid": 1, "state.stale": 3}
    assert drops.by_class() == {"state": 3, "camera": 1}
    assert drops.by_reason() == {"stale": 3, "invalid": 1}
    tel = msgspec.structs.replace(sample_messages()[7], dropped=drops.as_dict())
    assert m.decode(tel.encode()).dropped == drops.as_dict()


def test_decode_or_drop():
    drops = r.DropCounter()
    good = payloads()[0]
    assert r.decode_or_drop(good, "state", drops) == m.decode(good)
    assert r.decode_or_drop(b"\xc1", "state", drops) is None
    assert r.decode_or_drop(good, "cmd", drops) is None
    assert r.decode_or_drop(b"", None, drops, klass="camera") is None
    assert r.decode_or_drop(b"", None, drops) is None
    assert drops.as_dict() == {"camera.invalid": 1, "cmd.invalid": 1, "state.invalid": 1,
                               "unknown.invalid": 1}


def test_seq_guard_drops_stale_and_duplicates():
    guard = r.SeqGuard()
    assert guard.last(1) is None
    assert guard.accept(1, 5)
    assert not guard.accept(1, 5)  # duplicate
    assert not guard.accept(1, 4)  # reordered
    assert guard.accept(1, 9)  # gaps are fine (lost samples)
    assert guard.accept(2, 0)  # sources are independent
    assert guard.last(1) == 9 and len(guard) == 2
    assert not guard.accept(1, 1)  # a restarted publisher is refused...
    guard.reset(1)  # ...until its liveliness loss resets it
    assert guard.accept(1, 1)
    guard.reset()
    assert len(guard) == 0 and guard.accept(2, 0)


# --------------------------- error wording, conversions and the payload limit's boundary
# The wording is what an operator reads in a receiver's drop log, so it is asserted
# exactly, one case per branch of ``_expected`` / ``_field_error``; the boundary cases hit
# the payload limit to the byte.
CAM = {"id": 1, "seq": 1, "t": 0.0, "p": (0.0, 0.0, 0.0), "std": (0.0, 0.0, 0.0)}
TEL = m.Telemetry(id=2, seq=5, t=3.0, mode=0, ticks=300, events=12, avoidance_ticks=0,
                  updates=10, state_msgs=12, cmd_msgs=3, err=0.05, link=(0.1, -0.2, 1.5),
                  link_d=(0.1, -0.2, 1.4), p_hat=(1.0, 2.0, 0.0), p_des=(1.1, 2.0, 0.0),
                  kf_std=0.02)


@pytest.mark.parametrize("build,text", [
    (lambda: m.RobotState(**{**STATE, "p": (1.0, "2", 3.0)}),
     "state.p[1]: expected a number, got str"),
    (lambda: m.RobotState(**{**STATE, "t": None}), "state.t: expected a number, got NoneType"),
    (lambda: m.RobotState(**{**STATE, "id": 1.0}), "state.id: expected an int, got float"),
    (lambda: m.RobotState(**{**STATE, "p": "abc"}), "state.p: expected 3 numbers, got str"),
    (lambda: m.RobotState(**{**STATE, "p": (1.0, 2.0)}),
     "state.p: expected 3 numbers, got 2 items"),
    (lambda: m.CameraFix(**CAM, obstacles=[3]),
     "camera.obstacles[0]: expected a string, got int"),
    (lambda: m.CameraFix(**CAM, obstacles=[""]),
     "camera.obstacles[0]: expected 1..128 characters, got 0"),
    (lambda: m.CameraFix(**CAM, obstacles="rock"), "camera.obstacles: expected a list, got str"),
    (lambda: m.CameraFix(**CAM, near=[(1, 0, 0)]),
     "camera.near[0]: expected (id, x, y, z), got 3 items"),
    (lambda: m.CameraFix(**CAM, near=[5]), "camera.near[0]: expected (id, x, y, z), got int"),
    (lambda: m.CameraFix(**CAM, near=5), "camera.near: expected a list, got int"),
    (lambda: msgspec.structs.replace(TEL, dropped=[("x", 1)]),
     "telemetry.dropped: expected `object`, got `array`"),
    (lambda: msgspec.structs.replace(TEL, dropped={3: 1}),
     "telemetry.dropped key: expected `str`, got `int`"),
    (lambda: m.Truth(seq=1, t=0, ids=[1, 1], p=[(0, 0, 0)] * 2, v=[(0, 0, 0)] * 2,
                     contacts=0, min_clearance=0),
     "truth: truth.ids: expected unique ids, got [1, 1]"),
    (lambda: m.Truth(seq=1, t=0, ids=[1, 2], p=[(0, 0, 0)], v=[(0, 0, 0)] * 2,
                     contacts=0, min_clearance=0),
     "truth: truth: expected as many p and v as ids (2), got 1 and 2"),
    (lambda: m.CameraFix(**CAM, obstacles=["r"] * (m._MAX_ROBOTS + 1)),
     f"camera.obstacles: expected a list of at most {m._MAX_ROBOTS} items, "
     f"got {m._MAX_ROBOTS + 1}"),
    (lambda: msgspec.structs.replace(TEL, link=(0.0, 0.0, -1.0)),
     "telemetry: telemetry.link[2]: expected a distance >= 0, got -1.0"),
    (lambda: m.decode(msgspec.msgpack.encode({"v": 1, "k": "state", **STATE, "extra": 1})),
     "state: missing fields [], unexpected fields [\"'extra'\"]"),
    (lambda: m.decode(object()), "expected a bytes payload, got object"),
    (lambda: m.decode(b""), "empty payload"),
    (lambda: m.decode(b"\x05"), "expected a msgpack map, got int"),
])
def test_rejections_say_what_was_expected_and_what_came(build, text) -> None:
    """Each message names the field (with its index), what the schema expects and what
    was found, in the words of ``_expected``.

    Kills (``messages.py``): every ``_tname(None)`` ("got NoneType" everywhere),
    ``_tname``'s ``type(None)``, ``MessageError(None)``, ``"XX…XX"`` and case mutants of
    "3 numbers", "(id, x, y, z)", "a list", "1..{max} characters", "empty payload";
    ``_expected``'s tuple tests (``and``/``or`` swapped, ``args[+1]``, ``args[-2]``,
    ``.get(len, None)``, key 5 for 4); ``type(x) is not str`` on ``None``; the
    ``list`` / ``map`` branch mutants (``get_origin(None)``, ``not in``, ``is not
    dict``); ``_field_error``'s ``path and type is None`` and the key message's
    ``upper()`` / ``[:2]`` / ``[2:]``; ``Truth._check_more``'s two messages and
    ``list(None)``; ``decode``'s type and map messages.
    """
    with pytest.raises(MessageError) as info:
        build()
    assert str(info.value) == text


def test_to_bytes_returning_text_is_named() -> None:
    """A payload object whose ``to_bytes()`` returns a ``str``.

    Kills (``decode``): ``MessageError(None)``, ``_tname(None)`` in that message and in
    the "invalid msgpack" one.
    """
    class Text:
        def to_bytes(self):
            return "not bytes"

    with pytest.raises(MessageError) as info:
        m.decode(Text())
    assert str(info.value) == "payload.to_bytes() returned str, not bytes"
    with pytest.raises(MessageError) as info:          # msgspec's own words follow
        m.decode(b"\xc1")
    assert str(info.value).startswith("invalid msgpack (DecodeError: ")


def test_payload_of_exactly_max_payload_bytes_is_valid() -> None:
    """A camera fix whose encoding is exactly ``MAX_PAYLOAD`` bytes is encoded and
    decoded; one byte more is refused by both.

    Kills: ``len(data) >= MAX_PAYLOAD`` in ``encode``, ``size >= MAX_PAYLOAD`` in
    ``decode``.
    """
    near = [(i, 0.5, 0.25, 0.125) for i in range(500)]
    names = ["r" * 128] * 8                    # 15 230 + 8 · 131 bytes; the 9th fills up
    exact = None
    for n in range(1, 129):
        msg = m.CameraFix(**CAM, near=near, obstacles=[*names, "x" * n])
        try:
            size = len(msg.encode())
        except MessageError:
            break
        if size == m.MAX_PAYLOAD:
            exact = msg
            break
    assert exact is not None, "no obstacle name length gives exactly MAX_PAYLOAD"
    data = exact.encode()
    assert len(data) == m.MAX_PAYLOAD and m.decode(data) == exact
    bigger = m.CameraFix(**CAM, near=near, obstacles=[*exact.obstacles, "y"])
    with pytest.raises(MessageError, match="MAX_PAYLOAD"):
        bigger.encode()
    with pytest.raises(MessageError, match="MAX_PAYLOAD"):
        m.decode(data + b"\x00")


def test_memoryview_size_is_counted_in_bytes() -> None:
    """A memoryview of 8-byte floats: its ``len`` counts items, its size is
    ``nbytes`` (2100 items = 16 800 bytes > MAX_PAYLOAD).

    Kills (``decode``): ``payload.nbytes if … and False`` (the size read as 2100).
    """
    view = memoryview(array("d", [0.0] * 2100))
    with pytest.raises(MessageError) as info:
        m.decode(view)
    assert str(info.value) == f"payload of 16800 bytes exceeds MAX_PAYLOAD={m.MAX_PAYLOAD}"


def test_other_numbers_and_iterables_are_converted() -> None:
    """A ``Fraction`` is a real number (→ float) and a ``range`` an iterable of ints
    (→ 3 floats), as msgspec would convert them.

    Kills (``_plain``): ``float(None)`` (the Fraction handed on and refused),
    ``[_plain(None) for e in x]`` (three ``None``).
    """
    msg = m.RobotState(**{**STATE, "t": Fraction(1, 4), "p": range(1, 4)})
    assert msg.t == 0.25 and type(msg.t) is float
    assert msg.p == (1.0, 2.0, 3.0)


def test_validation_on_a_fresh_thread() -> None:
    """On a thread that has built no message yet (no ``trusted`` flag in its
    thread-local), a message built by user code is validated, and still is after a
    first valid one.

    Kills (``__post_init__``): ``getattr(_local, "trusted", True)`` and the missing
    default (an AttributeError); (``_convert``) ``before = getattr(…, True)`` (the
    flag left set: the next message not validated) and the missing default.
    """
    out: list[object] = []

    def refused(make: Callable[[], object], accepted: str) -> None:
        """Record "ok" if ``make()`` raises MessageError, else what happened."""
        try:
            make()
            out.append(accepted)
        except MessageError:
            out.append("ok")
        except Exception as exc:
            out.append(repr(exc))

    def work() -> None:
        refused(lambda: m.RobotState(**{**STATE, "id": -1}), "first invalid accepted")
        refused(lambda: (m.RobotState(**STATE), m.RobotState(**{**STATE, "id": -1})),
                "second invalid accepted")

    for _ in range(2):
        t = threading.Thread(target=work)
        t.start()
        t.join(timeout=10)
    assert out == ["ok"] * 4


# ------------------------------------------------------------ _plain: a foreign integral
class _Integral:
    """An integral number that is not an ``int`` and has no ``tolist``."""

    def __init__(self, v: int) -> None:
        self.v = v

    def __int__(self) -> int:
        return self.v

    def __index__(self) -> int:
        return self.v


numbers.Integral.register(_Integral)


def test_plain_converts_a_foreign_integral_to_int() -> None:
    """``_plain`` turns a :class:`numbers.Integral` that is not an int into one, and a
    message built with it holds a plain int.

    Kills ``_plain``'s ``return int(None)`` (round 3: ``x__plain__mutmut_30``).
    """
    got = m._plain(_Integral(7))
    assert got == 7 and type(got) is int
    assert m._plain([_Integral(1), 2.0]) == [1, 2.0]


# ------------------------------------------------------------------- Telemetry version 2
def _telemetry(**kw: object) -> m.Telemetry:
    base: dict[str, object] = dict(
        id=2, seq=5, t=3.0, mode=0, ticks=300, events=12, avoidance_ticks=0, updates=10,
        state_msgs=12, cmd_msgs=3, err=0.05, link=(0.1, -0.2, 1.5), link_d=(0.1, -0.2, 1.4),
        p_hat=(1.0, 2.0, 0.0), p_des=(1.1, 2.0, 0.0), kf_std=0.02)
    base.update(kw)
    return m.Telemetry(**base)  # type: ignore[arg-type]


def test_telemetry_v2_round_trip() -> None:
    """A version-2 telemetry (both safety counts) encodes as version 2 and decodes equal;
    a version-1 one (neither) as version 1.

    Kills ``_Message.encode``'s ``self.ADDED or body.endswith(...)``
    (``xǁ_Messageǁencode__mutmut_3``: every telemetry cut as version 1) and ``decode``'s
    ``obj[name] is not None`` (``x_decode__mutmut_102``: a valid version 2 refused).
    """
    t2 = _telemetry(safety_interventions=4, safety_infeasible=1)
    raw = t2.encode()
    assert m.decode(raw) == t2
    v1 = _telemetry()
    assert m.decode(v1.encode()) == v1
    assert len(raw) > len(v1.encode())


def test_telemetry_v2_with_a_safety_count_missing_is_refused() -> None:
    """A version-2 map that holds ``None`` for a count version 2 added is refused.

    Kills ``decode``'s ``version > 2`` (``x_decode__mutmut_101``: the check skipped for
    version 2).
    """
    import msgpack

    raw = _telemetry(safety_interventions=4, safety_infeasible=1).encode()
    obj = msgpack.unpackb(raw, raw=False)
    assert obj["v"] == 2
    obj["safety_infeasible"] = None
    with pytest.raises(MessageError, match=r"safety_infeasible: expected an int"):
        m.decode(msgpack.packb(obj, use_bin_type=True))


# --------------------------------------- schema versions: a kind that has only version 1
@pytest.mark.parametrize("kind,fields", [
    ("camera", dict(id=1, seq=1, t=0.5, p=(1.0, 2.0, 0.0), std=(0.01, 0.01, 0.01), near=[],
                    obstacles=[])),
    ("clock", dict(epoch=1.7e9, speed=2.0)),
])
def test_version_2_of_a_kind_that_has_only_version_1_is_refused(kind, fields) -> None:
    """A version-2 map of a kind whose schema never grew: MessageError naming the kind
    and the one version it reads. (State and command moved to version 2 with plans; the
    selection's tests of this refusal used them.)

    Kills ``decode`` 79 (``MessageError(None)``), 80, 83, 84, 85, 86, 87 (the list of
    supported versions built from ``None``: a TypeError instead of MessageError).
    """
    raw = msgpack.packb({"v": 2, "k": kind, **fields})
    with pytest.raises(MessageError, match=rf"^{kind}: unsupported schema version 2 "
                                            r"\(expected 1\)$"):
        m.decode(raw, kind)
