"""The recording format (swarm/ops/bag.py) and engine recordings (simulator/recording.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import msgpack
import pytest

from swarm.errors import SwarmError
from swarm.net import keys
from swarm.net.messages import RobotState, Telemetry, Truth, decode
from swarm.ops.bag import FORMAT, VERSION, BagReader, BagWriter, class_counts, read_bag, rewrite_ns

NS = "t1"


def _samples() -> list[tuple[float, str, bytes]]:
    state = RobotState(1, 7, 0.5, (1.0, 2.0, 0.0), (0.1, 0.0, 0.0), 0.3, 0.0, 0, 2).encode()
    return [
        (0.0, keys.state_key(NS, 1), state),
        (0.01, keys.truth_key(NS), b"\x00" * 200),
        (0.01, keys.camera_key(NS, 2), b""),                # empty payloads are kept too
        (1.5, f"swarm/{NS}/something/else", bytes(range(256)) * 8),
    ]


def _write(path: Path, samples=None, **kw) -> Path:
    with BagWriter(path, ns=NS, scenario="paper_pool", **kw) as bag:
        for t, key, payload in samples if samples is not None else _samples():
            bag.write(t, key, payload)
    return path


def test_round_trip(tmp_path: Path) -> None:
    path = _write(tmp_path / "a.bag", scenario_source="name: x\n", start_time=1234.5)
    with BagReader(path) as bag:
        header = bag.header
        records = list(bag)
    assert header["format"] == FORMAT and header["version"] == VERSION
    assert header["scenario"] == "paper_pool" and header["scenario_source"] == "name: x\n"
    assert header["ns"] == NS and header["start_time"] == 1234.5
    assert header["source"] == "zenoh"
    assert set(header["versions"]) == {"swarm", "zenoh", "python"}
    assert [tuple(r) for r in records] == _samples()
    assert decode(records[0].payload).p == (1.0, 2.0, 0.0)
    assert class_counts(records) == {
        "state": {"msgs": 1, "bytes": len(_samples()[0][2])},
        "camera": {"msgs": 1, "bytes": 0},
        "truth": {"msgs": 1, "bytes": 200},
        "other": {"msgs": 1, "bytes": 2048},
    }


def test_plain_msgpack_stream(tmp_path: Path) -> None:
    """Any msgpack reader can read a recording: a header map, then [t, key, bytes]."""
    path = _write(tmp_path / "a.bag")
    objs = list(msgpack.Unpacker(path.open("rb"), raw=False))
    assert objs[0]["format"] == "swarm-bag"
    assert [tuple(o) for o in objs[1:]] == _samples()


def test_writer_rejects_bad_input(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "a.bag", ns=NS) as bag:
        bag.write(1.0, keys.truth_key(NS), b"x")
        with pytest.raises(ValueError, match="never decrease"):
            bag.write(0.5, keys.truth_key(NS), b"x")
        with pytest.raises(ValueError, match="finite"):
            bag.write(float("nan"), keys.truth_key(NS), b"x")
        with pytest.raises(ValueError, match="under swarm/t1/"):
            bag.write(2.0, keys.truth_key("other"), b"x")
    with pytest.raises(ValueError, match="source"):
        BagWriter(tmp_path / "b.bag", ns=NS, source="tape")
    with pytest.raises(ValueError, match="namespace"):
        BagWriter(tmp_path / "c.bag", ns="a/b")


def _record_offsets(path: Path) -> list[int]:
    """Byte offset where each object of the file starts (header first)."""
    unpacker = msgpack.Unpacker(path.open("rb"), raw=False)
    offsets = [0]
    for _ in unpacker:
        offsets.append(unpacker.tell())
    return offsets[:-1]


def test_truncated_file_names_the_offset(tmp_path: Path) -> None:
    path = _write(tmp_path / "a.bag")
    last = _record_offsets(path)[-1]
    data = path.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[:-7])
    with pytest.raises(SwarmError, match=rf"truncated or corrupt record #3 at offset {last}\b"):
        read_bag(cut)
    # A killed recorder's file stays usable on request.
    with BagReader(cut, allow_truncated=True) as bag:
        assert len(list(bag)) == 3
        assert bag.truncated_at == last
    # A header cut short.
    short = tmp_path / "short.bag"
    short.write_bytes(data[:10])
    with pytest.raises(SwarmError, match="truncated header at offset 0"):
        BagReader(short)


def test_corrupt_file_names_the_offset(tmp_path: Path) -> None:
    path = _write(tmp_path / "a.bag")
    offsets = _record_offsets(path)
    data = bytearray(path.read_bytes())
    bad = tmp_path / "bad.bag"
    data[offsets[2]] = 0xC1          # the one byte msgpack never uses
    bad.write_bytes(bytes(data))
    with pytest.raises(SwarmError, match=rf"corrupt record #1 at offset {offsets[2]}.*msgpack"):
        read_bag(bad)
    # Valid msgpack, but not a record.
    wrong = tmp_path / "wrong.bag"
    header = path.read_bytes()[:offsets[1]]
    wrong.write_bytes(header + msgpack.packb([0.0, keys.truth_key(NS)]))
    with pytest.raises(SwarmError, match=rf"record #0 at offset {offsets[1]}.*t_rel, key, payload"):
        read_bag(wrong)
    wrong.write_bytes(header + msgpack.packb([0.0, keys.truth_key("zz"), b""]))
    with pytest.raises(SwarmError, match="key: expected a key under swarm/t1/"):
        read_bag(wrong)
    wrong.write_bytes(header + msgpack.packb([2.0, keys.truth_key(NS), b""], use_bin_type=True)
                      + msgpack.packb([1.0, keys.truth_key(NS), b""], use_bin_type=True))
    with pytest.raises(SwarmError, match=r"record #1 .*never decrease"):
        read_bag(wrong)


@pytest.mark.parametrize(("content", "problem"), [
    (b"", "empty file"),
    (msgpack.packb([1, 2, 3]), "not a swarm bag: the first object is a tuple"),
    (msgpack.packb({"format": "rosbag"}), "header format is 'rosbag'"),
    (msgpack.packb({"format": "swarm-bag", "version": 2}), "unsupported swarm-bag version 2"),
    (msgpack.packb({"format": "swarm-bag", "version": 1}), "missing field 'scenario'"),
    (b"\xc1garbage", "invalid msgpack at offset 0"),
])
def test_not_a_bag(tmp_path: Path, content: bytes, problem: str) -> None:
    path = tmp_path / "x.bag"
    path.write_bytes(content)
    with pytest.raises(SwarmError, match=problem):
        read_bag(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(SwarmError, match="cannot open the recording"):
        read_bag(tmp_path / "nope.bag")


def test_rewrite_ns() -> None:
    assert rewrite_ns("swarm/a/robot/1/state", "a", "b") == "swarm/b/robot/1/state"
    assert rewrite_ns("swarm/ab/sim/truth", "a", "b") == "swarm/ab/sim/truth"
    assert rewrite_ns("swarm/a/sim/truth", "a", "a") == "swarm/a/sim/truth"


def test_simulate_record_writes_a_valid_bag(tmp_path: Path) -> None:
    """``swarm simulate paper_pool --record F --quiet``: a schema-valid engine recording
    whose state messages are exactly the engine's control updates."""
    bag_path, summary_path = tmp_path / "pool.bag", tmp_path / "pool.json"
    proc = subprocess.run(
        [sys.executable, "-m", "swarm", "simulate", "paper_pool", "--record", str(bag_path),
         "--json", str(summary_path), "--quiet"],
        capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(summary_path.read_text())
    header, records = read_bag(bag_path)
    assert header["source"] == "engine" and header["ns"] == "sim"
    assert header["scenario"] == "paper_pool" and "paper_pool" in header["scenario_source"]
    msgs = [(r, decode(r.payload)) for r in records]        # every payload is schema-valid
    assert all(keys.parse(r.key).ns == "sim" for r, _ in msgs)
    truth = [m for _, m in msgs if isinstance(m, Truth)]
    ticks = summary["robots"]["1"]["ticks"]
    assert len(truth) == ticks
    assert [m.seq for m in truth] == sorted(m.seq for m in truth)
    states = [m for _, m in msgs if isinstance(m, RobotState)]
    for rid, r in summary["robots"].items():
        mine = [m for m in states if m.id == int(rid)]
        assert len(mine) == r["updates"], rid                 # events + avoidance ticks
        assert sum(m.mode for m in mine) == r["avoidance_ticks"]
        tel = [m for _, m in msgs if isinstance(m, Telemetry) and m.id == int(rid)]
        assert 4.5 <= len(tel) / (ticks / summary["tick_hz"]) <= 5.5   # 5 Hz
        assert tel[-1].events == r["events"]
    leader = [m for m in states if m.id not in map(int, summary["robots"])]
    assert len(leader) == summary["leader"]["events"]
    # times are simulation times; t_rel follows them and never decreases
    assert all(abs(r.t_rel - m.t) < 1e-9 for r, m in msgs)
