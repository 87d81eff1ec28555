"""A launched swarm's recording as a viewer meets it, and the repair of a killed recorder.

``swarm launch paper_pool --record full.mcap`` runs a swarm on a real router (loopback,
free port) and records it; beside it a second ``swarm record`` of the same namespace is
killed with SIGKILL mid-run. The launcher's complete recording is checked channel by
channel (tests/viewercheck.py: documented encodings or raw wire beside its twin, every
JSON message valid against its declared schema and equal to the msgpack map of its wire
sample, one time base). ``swarm record --repair`` then rewrites the killed one: an
indexed file with every message of every complete chunk — as many as the streaming
reader finds in the cut file — whose wire samples are, key by key, a contiguous run of
the complete recording's.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import ProcessGroup, wait_until
from mcap.reader import make_reader
from tsreader import node_dir, ts_reader  # noqa: F401 - fixtures
from viewercheck import check_viewer_channels

from swarm.errors import SwarmError
from swarm.net import keys
from swarm.net.node import parse_summary_line
from swarm.net.transport import free_tcp_port, wait_for_router
from swarm.ops.recording import RecordingReader, read_recording

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = [pytest.mark.zenoh, pytest.mark.xdist_group("viewer_zenoh")]

NS = "viewer"
DURATION_S = 10.0   # simulated s of the launched run (speed 1)


def _readable(path: Path) -> int:
    """Wire samples in the complete chunks of a recording being written."""
    try:
        with RecordingReader(path, allow_truncated=True) as growing:
            return sum(1 for _ in growing)
    except (OSError, SwarmError):
        return 0


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Iterator[dict[str, Path]]:
    """One launched run: its own complete recording and a killed recorder's file."""
    tmp = tmp_path_factory.mktemp("viewer")
    full, killed = tmp / "full.mcap", tmp / "killed.mcap"
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    group = ProcessGroup()
    try:
        launch = group.swarm("launch", "paper_pool", "--headless", "--duration",
                             repr(DURATION_S), "--listen", endpoint, "--ns", NS,
                             "--record", str(full))
        wait_for_router(endpoint, timeout=60.0)
        recorder = group.swarm("record", str(killed), "--connect", endpoint, "--ns", NS,
                               "--scenario", "paper_pool")
        recorder.wait_line("record listening on", stream="stderr", timeout=60.0)
        wait_until(lambda: _readable(killed) >= 300, 60.0,
                   what="300 samples in complete chunks of the second recorder", interval=0.2)
        recorder.signal(signal.SIGKILL)
        assert recorder.wait(timeout=10.0) == -signal.SIGKILL
        assert launch.wait(timeout=180.0) == 0, launch.output()
        yield {"full": full, "killed": killed, "tmp": tmp}
    finally:
        group.stop_all()


def test_launched_recording_every_channel_readable(run) -> None:
    """Kills: a wire kind without a twin (camera, cmd), a twin whose values or times
    differ from its wire sample, a JSON schema Lichtblick rejects, a topic with the
    namespace in it or a token starting with a digit, the sim/clock or scene stamps on
    the wall clock while the rest is on simulation time."""
    seen = check_viewer_channels(run["full"])
    topics = seen["channels"]
    kinds = {keys.parse(t).klass for t, (enc, _, _) in topics.items() if enc == "msgpack"}
    assert {"state", "cmd", "telemetry", "camera", "truth"} <= kinds
    for name in ("/robot_1/state", "/robot_1/cmd", "/robot_1/telemetry", "/robot_1/camera",
                 "/sim/truth", "/robot_1/stats", "/robot_1/events"):
        assert topics[name][0] == "json" and topics[name][2] > 0, name
    assert seen["twinned"] == seen["wire"] > 500
    assert seen["metadata"]["swarm"]["ns"] == NS


def test_repair_of_a_killed_recorder(run) -> None:
    """Kills: a repair that drops the last complete chunk or duplicates one, loses a
    channel or a schema, rewrites times, writes no index, or calls the cut file
    complete; and a cut recording that the strict reader would take as whole."""
    killed, full = run["killed"], run["full"]
    with pytest.raises(SwarmError, match="no MCAP footer"):
        read_recording(killed)
    with RecordingReader(killed, allow_truncated=True) as rec:    # the streaming reader
        streamed = list(rec.messages())
        cut_at = rec.truncated_at
    assert cut_at is not None and streamed
    out = run["tmp"] / "repaired.mcap"
    import subprocess

    proc = subprocess.run([sys.executable, "-m", "swarm", "record", "--repair", str(killed),
                           "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    summary = next(d for line in proc.stdout.splitlines()
                   if (d := parse_summary_line(line)) is not None)
    assert summary["complete"] is False and summary["kept_bytes"] == cut_at
    assert summary["lost_bytes"] == killed.stat().st_size - cut_at
    assert summary["messages"] == len(streamed)
    assert "kept" in proc.stderr and "lost" in proc.stderr
    with out.open("rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        assert s is not None and s.chunk_indexes and s.statistics.message_count == len(streamed)
        assert s.statistics.chunk_count == len(s.chunk_indexes)
        repaired = [(c.topic, m.log_time, m.publish_time, m.data)
                    for _, c, m in reader.iter_messages(log_time_order=False)]
    assert repaired == [(t, lt, pt, d) for t, _enc, lt, pt, d in streamed]
    # the repaired file reads strictly and is as readable in a viewer as a complete one
    header, wire = read_recording(out)
    assert header["ns"] == NS and header["scenario"] == "paper_pool"
    check_viewer_channels(out)
    # key by key, its wire samples are a contiguous run of the launcher's own recording
    _, complete = read_recording(full)
    by_key: dict[str, list[bytes]] = {}
    for r in complete:
        by_key.setdefault(r.key, []).append(r.payload)
    mine: dict[str, list[bytes]] = {}
    for r in wire:
        mine.setdefault(r.key, []).append(r.payload)
    assert set(mine) <= set(by_key)
    for key, payloads in mine.items():
        ref = by_key[key]
        start = ref.index(payloads[0])
        assert ref[start:start + len(payloads)] == payloads, key
    assert sum(map(len, mine.values())) < len(complete)      # it was cut mid-run
    # a second repair of the repaired file: nothing to do
    again = subprocess.run([sys.executable, "-m", "swarm", "record", "--repair", str(out)],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 0 and "nothing written" in again.stderr


def test_typescript_reader_reads_launched_and_repaired(run, ts_reader) -> None:  # noqa: F811
    """The launcher's recording and the repaired one, read by ``@mcap/core`` through
    node: indexes, CRCs (chunks and data section), every message decoded with its
    declared encoding, twins equal to their samples (kills: a repaired file only the
    Python reader accepts, a data-section CRC not recomputed by the repair)."""
    full = ts_reader(run["full"])
    assert full["messages"] == full["streamed"] and full["twinned"] > 500
    out = run["tmp"] / "repaired-ts.mcap"
    import subprocess

    proc = subprocess.run([sys.executable, "-m", "swarm", "record", "--repair",
                           str(run["killed"]), "--out", str(out)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    repaired = ts_reader(out)
    assert repaired["messages"] == repaired["streamed"] > 0
    assert repaired["metadata"]["swarm"]["ns"] == NS
