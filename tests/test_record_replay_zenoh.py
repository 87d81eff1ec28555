"""``swarm record`` and ``swarm replay`` on a real Zenoh router (loopback, free port).

A synthetic recording is replayed into namespace ``a`` while ``swarm record`` records
it; that recording is replayed into namespace ``b`` while recording again. Nothing may
be lost or changed on the way: same samples, in the same order, per key. A recorder
killed with SIGKILL mid-run leaves a file that reads up to its last complete chunk.
"""

from __future__ import annotations

import random
import signal
import time
from collections import defaultdict
from pathlib import Path

import pytest
from conftest import wait_until

from swarm.errors import SwarmError
from swarm.net import keys
from swarm.net.messages import CameraFix, RobotState, Telemetry, Truth
from swarm.net.node import parse_summary_line
from swarm.net.transport import load_config, open_session
from swarm.ops.recording import RecordingReader, RecordingWriter, read_recording, rewrite_ns

pytestmark = pytest.mark.zenoh

SPAN_S = 1.2  # s of synthetic traffic


def _synthetic(path: Path) -> Path:
    """~370 samples over SPAN_S s: every message class, plus raw bytes on another key."""
    rng = random.Random(7)
    ns = "src"
    with RecordingWriter(path, ns=ns, scenario="paper_pool", start_time=1.0e9) as bag:
        seq = 0
        for k in range(120):
            t = k * SPAN_S / 120
            seq += 1
            bag.write(t, keys.truth_key(ns), Truth(seq, t, (1, 2), ((t, 0.0, 0.0), (0.0, t, 0.0)),
                                                   ((1.0, 0, 0), (0, 1.0, 0)), 0, 0.5).encode())
            for rid in (1, 2):
                seq += 1
                bag.write(t, keys.camera_key(ns, rid),
                          CameraFix(rid, seq, t, (t, rid, 0.0), (0.01, 0.01, 0.01),
                                    ((3 - rid, 0.0, 1.0, 0.0),), ("virtual_sphere",)).encode())
            if k % 10 == 0:
                for rid in (1, 2):
                    seq += 1
                    bag.write(t, keys.state_key(ns, rid),
                              RobotState(rid, seq, t, (t, 0, 0), (0, 0, 0), 0.1, 0.0, k % 2,
                                         k).encode())
            if k % 24 == 0:
                seq += 1
                bag.write(t, keys.telemetry_key(ns, 1),
                          Telemetry(1, seq, t, 0, k, 1, 0, 1, 1, 1, 0.01, (3.8, 0, 0.8),
                                    (3.8, 0, 0.8), (t, 0, 0), (t, 0, 0), 0.01).encode())
            if k % 15 == 0:
                bag.write(t, f"swarm/{ns}/debug/blob", rng.randbytes(rng.randint(1, 3000)))
    return path


def _by_key(records, old_ns: str, new_ns: str) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = defaultdict(list)
    for r in records:
        out[rewrite_ns(r.key, old_ns, new_ns)].append(r.payload)
    return dict(out)


def _summary(proc) -> dict:
    for line in reversed(proc.stdout_lines):
        data = parse_summary_line(line)
        if data is not None:
            return data
    pytest.fail(f"no SUMMARY line from {proc.argv}:\n{proc.output()}")


def _readable(path: Path) -> int:
    """Wire samples in the complete chunks of a recording being written (0 before the
    file exists)."""
    try:
        with RecordingReader(path, allow_truncated=True) as growing:
            return sum(1 for _ in growing)
    except (OSError, SwarmError):         # the recorder is still creating the file
        return 0


def _record_replay(procs, endpoint: str, source: Path, out: Path, ns: str,
                   speed: float) -> tuple[dict, dict]:
    """Record ``ns`` to ``out`` while ``source`` is replayed into it; both summaries.

    The recorder is stopped only once every sample of ``source`` is in a complete chunk
    of ``out`` (it closes one every FLUSH_S s), not after a fixed sleep."""
    common = ["--connect", endpoint, "--ns", ns]
    expected = len(read_recording(source)[1])
    recorder = procs.swarm("record", str(out), *common, "--scenario", "paper_pool")
    player = None
    try:
        recorder.wait_line("record listening on swarm/" + ns + "/**", stream="stderr")
        player = procs.swarm("replay", str(source), *common, "--speed", repr(speed))
        assert player.wait(timeout=30.0) == 0, player.output()
        wait_until(lambda: _readable(out) >= expected, 10.0,
                   what=lambda: f"{expected} samples in {out.name} (has {_readable(out)})",
                   interval=0.1)
        recorder.signal(signal.SIGTERM)
        assert recorder.wait(timeout=15.0) == 0, recorder.output()
        return _summary(recorder), _summary(player)
    finally:
        for proc in (player, recorder):
            if proc is not None:
                proc.stop()                   # by PID: SIGTERM, then SIGKILL


def test_record_replay_round_trip(procs, zenoh_router, tmp_path: Path) -> None:
    t0 = time.monotonic()
    source = _synthetic(tmp_path / "synthetic.mcap")
    src_header, src = read_recording(source)
    first, second = tmp_path / "a.mcap", tmp_path / "b.mcap"

    rec_a, play_a = _record_replay(procs, zenoh_router.endpoint, source, first, "a", 2.0)
    header_a, got_a = read_recording(first)
    rec_b, play_b = _record_replay(procs, zenoh_router.endpoint, first, second, "b", 4.0)
    header_b, got_b = read_recording(second)

    # Nothing lost, added or reordered per key, payloads byte for byte.
    expected = _by_key(src, "src", "a")
    assert _by_key(got_a, "a", "a") == expected
    assert _by_key(got_b, "b", "a") == expected
    assert play_a["samples"] == play_b["samples"] == rec_a["samples"] == rec_b["samples"] \
        == len(src)
    assert rec_a["classes"] == rec_b["classes"]
    assert sum(c["bytes"] for c in rec_b["classes"].values()) == sum(len(r.payload) for r in src)
    assert rec_a["classes"]["other"]["msgs"] == 8
    # Headers: the recorder's namespace, source and the scenario given on its command line.
    assert header_a["ns"] == "a" and header_b["ns"] == "b"
    assert header_a["source"] == header_b["source"] == "zenoh"
    assert header_b["scenario"] == "paper_pool" and "paper_pool" in header_b["scenario_source"]
    # Relative timing kept, scaled by --speed (1.2 s -> 0.6 s -> 0.3 s).
    span_a = got_a[-1].t_rel - got_a[0].t_rel
    span_b = got_b[-1].t_rel - got_b[0].t_rel
    assert span_a == pytest.approx(SPAN_S / 2, abs=0.15)
    assert span_b == pytest.approx(SPAN_S / 8, abs=0.15)
    assert src_header["ns"] == "src"
    assert time.monotonic() - t0 < 40.0


def test_replay_stops_on_sigterm_and_record_on_duration(procs, zenoh_router,
                                                        tmp_path: Path) -> None:
    long = tmp_path / "long.mcap"
    with RecordingWriter(long, ns="src") as bag:
        for k in range(60):
            bag.write(k * 1.0, keys.truth_key("src"), b"x" * 10)   # one sample a second
    common = ["--connect", zenoh_router.endpoint, "--ns", "c"]
    seen: list[str] = []
    conf = load_config(None, role="client", connect=[zenoh_router.endpoint])
    with open_session(conf) as watcher, \
            watcher.declare_subscriber(keys.truth_key("c"),
                                       lambda sample: seen.append(str(sample.key_expr))):
        recorder = procs.swarm("record", str(tmp_path / "c.mcap"), *common,
                               "--duration", "1.5")
        player = procs.swarm("replay", str(long), *common)
        try:
            player.wait_line("replay publishing", stream="stderr")
            recorder.wait_line("record listening on", stream="stderr")
            # SIGTERM once the player has put something (its summary must count >= 1).
            wait_until(lambda: seen, 10.0, what="a first replayed sample on the router")
            started = time.monotonic()
            player.signal(signal.SIGTERM)
            assert player.wait(timeout=10.0) == 0, player.output()
            assert time.monotonic() - started < 3.0
            summary = _summary(player)
            assert summary["complete"] is False and 1 <= summary["samples"] < 60
            assert recorder.wait(timeout=10.0) == 0, recorder.output()  # --duration ends it
            rec = _summary(recorder)
            assert rec["ns"] == "c" and rec["duration_s"] == pytest.approx(1.5, abs=0.3)
            header, records = read_recording(tmp_path / "c.mcap")
            assert header["scenario"] == "" and header["scenario_source"] is None
            assert len(records) == rec["samples"]
        finally:
            player.stop()
            recorder.stop()


def test_recorder_killed_mid_run_leaves_a_readable_file(procs, zenoh_router,
                                                       tmp_path: Path) -> None:
    """SIGKILL the recorder while samples flow: no footer, no summary, yet the file reads
    up to its last complete chunk, and what it holds is, per key, exactly the first
    samples that were published (kills: chunks kept in memory until close, a reader
    that needs the summary, a torn chunk read as data)."""
    ns = "k"
    source = tmp_path / "steady.mcap"
    with RecordingWriter(source, ns="src", scene=False) as rec:
        for k in range(400):                           # 40 Hz for 10 s, two keys
            t = k * 0.025
            rec.write(t, keys.truth_key("src"), k.to_bytes(4, "little") * 8)
            if k % 4 == 0:
                rec.write(t, keys.camera_key("src", 1), k.to_bytes(4, "little"))
    _, src = read_recording(source)
    expected = _by_key(src, "src", ns)
    common = ["--connect", zenoh_router.endpoint, "--ns", ns]
    out = tmp_path / "killed.mcap"
    recorder = procs.swarm("record", str(out), *common, "--scenario", "paper_pool")
    player = None
    try:
        recorder.wait_line("record listening on", stream="stderr")
        player = procs.swarm("replay", str(source), *common)
        player.wait_line("replay publishing", stream="stderr")
        readable = wait_until(lambda: (n := _readable(out)) >= 60 and n, 20.0,
                              what="60 samples in complete chunks (the recorder closed "
                                   "no chunk while running)", interval=0.1)
        recorder.signal(signal.SIGKILL)
        assert recorder.wait(timeout=10.0) == -signal.SIGKILL
    finally:
        for proc in (player, recorder):
            if proc is not None:
                proc.stop()
    with pytest.raises(SwarmError, match="no MCAP footer"):
        read_recording(out)
    with RecordingReader(out, allow_truncated=True) as reader:
        header = reader.header
        got = list(reader)
        assert reader.truncated_at is not None and reader.truncated_at <= out.stat().st_size
    assert header["ns"] == ns and header["scenario"] == "paper_pool"
    by_key = _by_key(got, ns, ns)
    assert sum(len(v) for v in by_key.values()) >= readable  # what was on disk survived
    assert sum(len(v) for v in by_key.values()) < len(src)  # and it was cut mid-run
    for key, payloads in by_key.items():
        assert payloads == expected[key][:len(payloads)], key   # a clean prefix per key
