"""Wire schemas: round trips, strict validation, fuzzing, receiver bookkeeping."""

from __future__ import annotations

import math
import random
import time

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
