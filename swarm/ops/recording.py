"""Recordings of a swarm in MCAP, and the ``swarm record`` / ``swarm replay`` tools.

A recording is one `MCAP <https://mcap.dev>`_ file (the container of ROS 2 bags since
Iron, opened as it is by Foxglove and Lichtblick) that keeps every sample of one
namespace as it was on the wire, so it can be published again (:func:`run_replay`),
turned into figures (``swarm report``) or looked at in a viewer (docs/RECORDING.md):

- **a Metadata record** ``"swarm"``, first in the data section, with string values::

      format "swarm-mcap", version "1",
      scenario          scenario name or path ("" if unknown)
      scenario_source   its YAML text (absent if unknown)
      ns                namespace of every wire key
      start_time        wall time (s since 1970, repr of a float) of t_rel = 0
      versions          JSON map {"swarm", "zenoh", "mcap", "foxglove_sdk", "python"}
      source            "zenoh" (recorded off the wire) or "engine" (swarm simulate)
      trigger           trigger spec of the run ("" if unknown)
      seed              seed of the run ("" if unknown)
      time_base         "simulation" (and publish_time, scene_stamps, log_time: what
                        each time of the file is, in words)

- **one raw channel per wire key**: topic = the key (``swarm/<ns>/robot/1/state``...,
  what replay publishes again), message encoding ``msgpack`` (an MCAP well-known
  encoding), no schema (the schemas are those of :mod:`swarm.net.messages`), channel
  metadata ``{"class": <key class>, "wire": "raw", "viewer_twin": <twin topic>}``. Each
  message is the sample's payload, byte for byte (not decoded: a recording also keeps
  what receivers would drop), with ``log_time`` = receive time (``start_time + t_rel``,
  ns since 1970) and ``publish_time`` = the simulation time of the data (ns): the
  message's own ``t``; for a ClockInfo the simulation time it gives at its receipt;
  otherwise the latest simulation time seen (one time base for the file).
- **a viewer twin per wire channel** (:mod:`swarm.ops.viewer`): the decoded message as
  JSON with a JSON Schema generated from its msgspec definition, on a ROS 2 style topic
  without the namespace (``/robot_1/state``, ``/robot_1/camera``, ``/sim/truth``...),
  with the sample's ``log_time`` and ``publish_time``; channel metadata ``{"derived":
  "viewer", "wire_key": <key below swarm/<ns>/>}``.
- **the scene and plot channels** of :mod:`swarm.ops.scene` (``/scene/pool``,
  ``/scene/robots``, ``/robot_<id>/stats``, ``/robot_<id>/events``), derived while
  recording, with the ``log_time`` of the sample they were derived from.

Messages are written in receive order into zstd-compressed chunks of at most
:data:`CHUNK_SIZE` bytes; the recorder also closes a chunk every :data:`FLUSH_S`, so a
recorder killed with SIGKILL loses at most that much: :class:`RecordingReader` reads
such a file up to its last complete chunk (and reports the offset where it stops).
A file closed normally ends with the summary (schemas, channels, statistics, chunk,
message and metadata indexes), a data-section CRC and the footer, as any MCAP tool
expects; :func:`repair` (``swarm record --repair``) rewrites a cut one that way.

The former home-made msgpack "swarm-bag" format is not read any more (one format in
the code): :class:`RecordingReader` recognises such a file and says so.

Output contract of :func:`run_record` (for launchers and tests): once subscribed, one
line on stderr, flushed::

    record listening on swarm/<ns>/** -> FILE

and at the end (``--duration``, SIGINT or SIGTERM) a :func:`swarm.net.node.summary_line`
on stdout with the counts per key class. :func:`run_replay` prints
``replay publishing FILE -> swarm/<ns>/**`` on stderr when it starts and its own
``SUMMARY`` line at the end.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import platform
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import ExitStack
from importlib import metadata
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, NamedTuple

from swarm.config.scenario import Scenario
from swarm.errors import MessageError, SwarmError
from swarm.net import keys
from swarm.net.messages import ClockInfo, decode
from swarm.net.tally import Tally
from swarm.ops.viewer import SCHEMA_ENCODING, TWIN_ENCODING, twin_topic
from swarm.ops.viewer import twin as viewer_twin

__all__ = [
    "CHUNK_SIZE",
    "FLUSH_S",
    "FORMAT",
    "MESSAGE_ENCODING",
    "METADATA_NAME",
    "PROFILE",
    "SOURCES",
    "TIME_BASE",
    "VERSION",
    "Record",
    "RecordingReader",
    "RecordingWriter",
    "class_counts",
    "read_recording",
    "record",
    "repair",
    "replay",
    "rewrite_ns",
    "run_record",
    "run_repair",
    "run_replay",
    "runtime_versions",
]

FORMAT = "swarm-mcap"
"""Value of the metadata's ``"format"`` field."""

VERSION = 1
"""Version of the layout this build writes and the only one it reads."""

SOURCES = ("zenoh", "engine")
"""Where the samples of a recording come from: the wire, or an in-process engine run."""

METADATA_NAME = "swarm"
"""Name of the MCAP Metadata record holding the header."""

MESSAGE_ENCODING = "msgpack"
"""MCAP message encoding of the wire channels."""

PROFILE = "swarm"
"""The MCAP header's ``profile`` (no well-known profile fits: the wire is msgpack)."""

TIME_BASE = "simulation"
"""Time base of every ``publish_time`` and scene stamp of a recording (metadata
``time_base``): the run's simulation time, s since its ``t = 0`` (as ns)."""

CHUNK_SIZE = 1 << 20   # bytes of messages per chunk at most (before compression)
FLUSH_S = 1.0          # s between two chunk closes of the recorder (what a crash can lose)

RECORD_READY_PREFIX = "record listening on "
REPLAY_READY_PREFIX = "replay publishing "

_POLL_S = 0.01       # s the writer thread sleeps when its queue is empty
_HEADER_TYPES: dict[str, tuple[type, ...]] = {
    "scenario": (str,),
    "scenario_source": (str, type(None)),
    "ns": (str,),
    "start_time": (float, int),
    "versions": (dict,),
    "source": (str,),
    "trigger": (str,),
    "seed": (int, type(None)),
}


class Record(NamedTuple):
    """One wire sample of a recording.

    Attributes
    ----------
    t_rel : float
        Seconds since the header's ``start_time`` (receive time; simulation time for an
        engine recording).
    key : str
        The concrete key, under ``swarm/<ns>/``.
    payload : bytes
        The sample's payload, unmodified.
    """

    t_rel: float
    key: str
    payload: bytes


def runtime_versions() -> dict[str, str]:
    """Versions of this process's swarm, zenoh, mcap, foxglove-sdk and Python."""

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "unknown"

    return {"swarm": version("swarm-linkage"), "zenoh": version("eclipse-zenoh"),
            "mcap": version("mcap"), "foxglove_sdk": version("foxglove-sdk"),
            "python": platform.python_version()}


def _ns(t: float) -> int:
    """Seconds -> integer nanoseconds (MCAP times are u64)."""
    return max(0, int(round(t * 1e9)))


def _check_header(header: Any, where: str) -> dict[str, Any]:
    """Validate a header map; SwarmError naming the field otherwise."""
    if header.get("format") != FORMAT:
        raise SwarmError(f"{where}: not a swarm recording: metadata format is "
                         f"{header.get('format')!r}, expected {FORMAT!r}")
    version = header.get("version")
    if type(version) is not int or version != VERSION:
        raise SwarmError(f"{where}: unsupported swarm-mcap version {version!r} "
                         f"(this build reads version {VERSION})")
    for name, types in _HEADER_TYPES.items():
        if name not in header:
            raise SwarmError(f"{where}: header: missing field {name!r}")
        value = header[name]
        if not isinstance(value, types) or isinstance(value, bool):
            expected = " or ".join("None" if t is type(None) else t.__name__ for t in types)
            raise SwarmError(f"{where}: header.{name}: expected {expected}, "
                             f"got {type(value).__name__}")
    if header["source"] not in SOURCES:
        raise SwarmError(f"{where}: header.source: expected one of {SOURCES}, "
                         f"got {header['source']!r}")
    if not math.isfinite(header["start_time"]):
        raise SwarmError(f"{where}: header.start_time: expected a finite number, "
                         f"got {header['start_time']!r}")
    try:
        keys.validate_ns(header["ns"])
    except SwarmError as exc:
        raise SwarmError(f"{where}: header.ns: {exc}") from None
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in header["versions"].items()):
        raise SwarmError(f"{where}: header.versions: expected a map of str to str")
    return header


def _header_to_metadata(header: Mapping[str, Any]) -> dict[str, str]:
    out = {
        "format": FORMAT, "version": str(VERSION), "scenario": header["scenario"],
        "ns": header["ns"], "start_time": repr(float(header["start_time"])),
        "versions": json.dumps(header["versions"], sort_keys=True),
        "source": header["source"], "trigger": header["trigger"],
        "seed": "" if header["seed"] is None else str(header["seed"]),
    }
    if header["scenario_source"] is not None:
        out["scenario_source"] = header["scenario_source"]
    out.update(_TIME_METADATA)
    return out


_TIME_METADATA = {
    "time_base": TIME_BASE,
    "publish_time": "simulation time of the data (ns since the run's t = 0), every channel",
    "scene_stamps": "simulation time of the data (SceneEntity.timestamp), as publish_time",
    "log_time": "receive time (ns since 1970: start_time + t_rel; for an engine recording "
                "t_rel is the simulation time)",
}
"""Metadata entries saying which clock each time of the file is on (written by this
build; a reader takes them as they are)."""


def _metadata_to_header(data: Mapping[str, str], where: str) -> dict[str, Any]:
    """The typed header of a ``"swarm"`` Metadata record (SwarmError if malformed)."""
    header: dict[str, Any] = dict(data)
    if data.get("format") != FORMAT:
        raise SwarmError(f"{where}: not a swarm recording: metadata format is "
                         f"{data.get('format')!r}, expected {FORMAT!r}")
    try:
        header["version"] = int(data.get("version", ""))
    except ValueError:
        raise SwarmError(f"{where}: header.version: expected an integer, got "
                         f"{data.get('version')!r}") from None
    for name, parse in (("start_time", float), ("versions", json.loads)):
        if name in data:
            try:
                header[name] = parse(data[name])
            except ValueError:
                raise SwarmError(f"{where}: header.{name}: cannot parse "
                                 f"{data[name][:60]!r}") from None
    header.setdefault("scenario_source", None)
    seed = data.get("seed")
    if seed is not None:
        try:
            header["seed"] = int(seed) if seed else None
        except ValueError:
            raise SwarmError(f"{where}: header.seed: expected an integer or '', got "
                             f"{seed!r}") from None
    return _check_header(header, where)


class RecordingWriter:
    """Write a recording: the header at once, then :meth:`write` one wire sample at a time.

    A context manager: on exit the last chunk, the summary and the footer are written,
    and the file is ``fsync``-ed and closed.

    Parameters
    ----------
    path : str or Path
        File to create (truncated if it exists).
    ns : str
        Namespace of every key written.
    scenario : str
        Scenario name or path, ``""`` if unknown.
    scenario_source : str, optional
        The scenario's YAML text.
    source : {"zenoh", "engine"}
    start_time : float, optional
        Wall time of ``t_rel = 0`` (default: now).
    versions : mapping, optional
        Default :func:`runtime_versions`.
    trigger : str
        Trigger spec of the run (``""`` if unknown).
    seed : int, optional
        Seed of the run.
    scene : Scenario or False or None
        Derive the scene and plot channels (:class:`swarm.ops.scene.SceneBuilder`) with
        this scenario (None: without one, no pool); ``False``: none.
    twins : bool
        Write each wire message's viewer twin (:mod:`swarm.ops.viewer`; default).
    chunk_size : int
        Bytes of messages per chunk at most.

    Attributes
    ----------
    header : dict
        The header written.
    count : int
        Wire samples written.
    payload_bytes : int
        Sum of their payload sizes.
    derived : int
        Messages written on the scene and plot channels.
    twinned : int
        Viewer twins written.

    Raises
    ------
    ValueError
        Invalid arguments (``ConfigError`` for the namespace).
    """

    def __init__(self, path: str | Path, *, ns: str, scenario: str = "",
                 scenario_source: str | None = None, source: str = "zenoh",
                 start_time: float | None = None,
                 versions: Mapping[str, str] | None = None, trigger: str = "",
                 seed: int | None = None, scene: Scenario | bool | None = None,
                 twins: bool = True, chunk_size: int = CHUNK_SIZE) -> None:
        from mcap.writer import CompressionType, IndexType, Writer

        header = {
            "format": FORMAT,
            "version": VERSION,
            "scenario": scenario,
            "scenario_source": scenario_source,
            "ns": ns,
            "start_time": float(time.time() if start_time is None else start_time),
            "versions": dict(runtime_versions() if versions is None else versions),
            "source": source,
            "trigger": trigger,
            "seed": seed,
        }
        try:
            self.header = _check_header(header, "RecordingWriter")
        except SwarmError as exc:
            raise ValueError(str(exc)) from None
        self.path = Path(path)
        self._prefix = f"{keys.PREFIX}/{ns}/"
        self._start_ns = _ns(self.header["start_time"])
        self._file: BinaryIO | None = self.path.open("wb")
        self._mcap = Writer(self._file, chunk_size=chunk_size,
                            compression=CompressionType.ZSTD, index_types=IndexType.ALL,
                            enable_data_crcs=True)
        swarm_version = self.header["versions"].get("swarm", "unknown")
        self._mcap.start(profile=PROFILE, library=f"swarm-linkage {swarm_version} (mcap-python)")
        self._mcap.add_metadata(METADATA_NAME, _header_to_metadata(self.header))
        self._file.flush()     # the header on disk at once: a recorder killed early leaves it
        self._channels: dict[str, int] = {}
        self._schemas: dict[tuple[str, str], int] = {}
        self._scene: Any = None
        if scene is not False:
            from swarm.ops.scene import SceneBuilder

            self._scene = SceneBuilder(scene if isinstance(scene, Scenario) else None,
                                       trigger=trigger.split(":")[0] or "event")
        self._twins = bool(twins)
        self._last_t = 0.0
        self._sim_t = 0.0      # latest simulation time seen (s): the publish time of the rest
        self.count = 0
        self.payload_bytes = 0
        self.derived = 0
        self.twinned = 0

    @property
    def last_t(self) -> float:
        """``t_rel`` of the last sample written (0 before the first)."""
        return self._last_t

    def _channel(self, topic: str, encoding: str, schema: tuple[str, str, bytes] | None,
                 meta: dict[str, str]) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = 0
            if schema is not None:
                sid = self._schemas.get(schema[:2], 0)
                if not sid:
                    sid = self._schemas[schema[:2]] = self._mcap.register_schema(*schema)
            cid = self._channels[topic] = self._mcap.register_channel(topic, encoding, sid, meta)
        return cid

    def write(self, t_rel: float, key: str, payload: bytes | bytearray | memoryview) -> None:
        """Append one wire sample, its viewer twin and what the scene derives from it.

        Parameters
        ----------
        t_rel : float
            Seconds since ``start_time``; finite, >= 0 and not less than the previous.
        key : str
            A key under ``swarm/<ns>/``.
        payload : bytes-like
        """
        if self._file is None:
            raise ValueError(f"{self.path}: the writer is closed")
        t = float(t_rel)
        if not (math.isfinite(t) and t >= self._last_t):
            raise ValueError(f"t_rel: expected a finite number >= {self._last_t!r} (times "
                             f"never decrease), got {t_rel!r}")
        if not isinstance(key, str) or not key.startswith(self._prefix):
            raise ValueError(f"key: expected a key under {self._prefix}, got {key!r}")
        data = bytes(payload)
        log_ns = self._start_ns + _ns(t)
        cid = self._channels.get(key)
        if cid is None:
            twin = twin_topic(key)
            meta = {"class": keys.parse(key).klass, "wire": "raw"}
            if twin is not None and self._twins:
                meta["viewer_twin"] = twin
            cid = self._channel(key, MESSAGE_ENCODING, None, meta)
        try:
            msg: Any = decode(data)
        except MessageError:
            msg = None
        pub_ns = _ns(self._sim_time(msg, t))
        self._mcap.add_message(cid, log_ns, data, pub_ns)
        self._last_t = t
        self.count += 1
        self.payload_bytes += len(data)
        if msg is not None and self._twins:
            self._write_twin(key, msg, log_ns, pub_ns)
        if self._scene is not None and msg is not None:
            for out in self._scene.on_message(msg):
                ch = out.channel
                ocid = self._channels.get(ch.topic)
                if ocid is None:
                    ocid = self._channel(ch.topic, ch.message_encoding,
                                         (ch.schema_name, ch.schema_encoding, ch.schema_data),
                                         {"derived": "foxglove"})
                self._mcap.add_message(ocid, log_ns, out.data, _ns(out.t))
                self.derived += 1

    def _sim_time(self, msg: Any, t_rel: float) -> float:
        """The simulation time of a sample (s), the file's one time base for
        ``publish_time``: a message's own ``t``; for a :class:`ClockInfo`, the
        simulation time it gives at the receive time; otherwise (a payload that is not
        a valid message) the latest simulation time seen."""
        t = getattr(msg, "t", None)
        if t is None and isinstance(msg, ClockInfo):
            wall = self.header["start_time"] + t_rel
            t = (wall - msg.epoch) * msg.speed
        if t is None:
            return self._sim_t
        self._sim_t = max(self._sim_t, float(t))
        return float(t)

    def _write_twin(self, key: str, msg: Any, log_ns: int, pub_ns: int) -> None:
        """The viewer twin of a wire message (:mod:`swarm.ops.viewer`): JSON on the key's
        ROS 2 style topic, same times. Only a message of the key's own kind is twinned
        (a channel has one schema)."""
        topic = twin_topic(key)
        if topic is None or msg.KIND != keys.parse(key).klass:
            return
        tw = viewer_twin(msg)
        cid = self._channels.get(topic)
        if cid is None:
            cid = self._channel(topic, TWIN_ENCODING,
                                (tw.schema_name, SCHEMA_ENCODING, tw.schema_data),
                                {"derived": "viewer", "wire_key": key[len(self._prefix):]})
        self._mcap.add_message(cid, log_ns, tw.encode(msg), pub_ns)
        self.twinned += 1

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS (a reader then sees it)."""
        if self._file is not None:
            self._mcap.flush()

    def close(self) -> None:
        """Write the summary and footer, ``fsync`` and close (idempotent)."""
        if self._file is None:
            return
        f, self._file = self._file, None
        try:
            self._mcap.finish()
            f.flush()
            os.fsync(f.fileno())
        finally:
            f.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class RecordingReader:
    """Read a recording: the validated :attr:`header`, then iterate over its wire samples.

    The file is read front to back (MCAP's streaming reader, chunk CRCs checked), so a
    file without summary — a recorder that was killed — is read up to its last
    complete record.

    Parameters
    ----------
    path : str or Path
    allow_truncated : bool
        Accept a file that stops before its footer (a recorder that was killed):
        iteration stops after the last complete chunk and :attr:`truncated_at` gives the
        offset where the incomplete rest starts. By default that is an error.

    Attributes
    ----------
    header : dict
    channels : dict
        Topic -> ``(message_encoding, schema name)`` of every channel seen so far (all of
        them once iteration is done).
    derived : int
        Messages on the derived channels (viewer twins, scene, plots) skipped by the
        iteration (see :meth:`messages`).
    truncated_at : int or None
        Byte offset after the last complete record, once iteration reached the end of a
        file without footer.

    Raises
    ------
    SwarmError
        On opening: unreadable file, not MCAP, no swarm header, unsupported version, a
        former swarm-bag file. While iterating: a corrupt record (bad CRC, bad
        compression), a wire message on a key outside the namespace or with times that
        decrease, a file that ends early (unless ``allow_truncated``). The message names
        the file and the byte offset.

    Examples
    --------
    >>> with RecordingReader("run.mcap") as rec:          # doctest: +SKIP
    ...     for t_rel, key, payload in rec:
    ...         ...
    """

    def __init__(self, path: str | Path, *, allow_truncated: bool = False) -> None:
        from mcap.exceptions import McapError
        from mcap.records import Header, Metadata
        from mcap.stream_reader import StreamReader

        self.path = Path(path)
        self.allow_truncated = allow_truncated
        self.truncated_at: int | None = None
        self.channels: dict[str, tuple[str, str]] = {}
        self.derived = 0
        try:
            self._file: BinaryIO = self.path.open("rb")
        except OSError as exc:
            raise SwarmError(f"{self.path}: cannot open the recording: {exc.strerror}") from None
        try:
            self._size = os.fstat(self._file.fileno()).st_size
            if self._size == 0:
                raise SwarmError(f"{self.path}: empty file, expected an MCAP recording")
            magic = self._file.read(64)
            self._file.seek(0)
            if not magic.startswith(b"\x89MCAP0\r\n"):
                if b"swarm-bag" in magic:
                    raise SwarmError(f"{self.path}: a swarm-bag file of the former format, "
                                     "which is no longer read: record the run again (MCAP)")
                raise SwarmError(f"{self.path}: not an MCAP file (bad magic "
                                 f"{magic[:8]!r})")
            self._stream = StreamReader(self._file, emit_chunks=True, validate_crcs=True)
            self._records = self._stream.records
            header = None
            self._offset = 0
            try:
                for rec in self._records:
                    self._offset = self._file.tell()
                    if isinstance(rec, Header):
                        continue
                    if isinstance(rec, Metadata) and rec.name == METADATA_NAME:
                        header = rec.metadata
                    break
            except McapError as exc:
                raise SwarmError(f"{self.path}: cannot read the MCAP header "
                                 f"({type(exc).__name__}: {exc})") from None
            if header is None:
                raise SwarmError(f"{self.path}: not a swarm recording: no {METADATA_NAME!r} "
                                 "metadata record at the start of the file")
            self.header = _metadata_to_header(header, str(self.path))
        except BaseException:
            self._file.close()
            raise
        self._prefix = f"{keys.PREFIX}/{self.header['ns']}/"
        self._start_ns = _ns(self.header["start_time"])
        self._started = False

    @property
    def ns(self) -> str:
        """The namespace of the recording."""
        return str(self.header["ns"])

    def __iter__(self) -> Iterator[Record]:
        """The wire samples, in receive order (the derived channels are skipped)."""
        for topic, encoding, log_ns, _pub, data in self.messages():
            if encoding != MESSAGE_ENCODING:
                self.derived += 1
                continue
            yield Record((log_ns - self._start_ns) / 1e9, topic, data)

    def messages(self) -> Iterator[tuple[str, str, int, int, bytes]]:
        """Every message of the file in order: ``(topic, message_encoding, log_time ns,
        publish_time ns, data)``, the derived channels included."""
        from mcap.exceptions import EndOfFile, McapError

        if self._started:
            raise SwarmError(f"{self.path}: a RecordingReader iterates once; open another one")
        self._started = True
        self._schemas: dict[int, str] = {}
        self._chans: dict[int, tuple[str, str]] = {}
        self._last_log = self._start_ns
        self._index = 0
        footer = False
        try:
            for rec in self._flat_records():
                if rec is None:
                    footer = True
                    break
                yield from self._handle(rec)
        except EndOfFile:
            pass
        except (McapError, ValueError) as exc:   # CRC (a ValueError), compression, record
            raise SwarmError(f"{self.path}: corrupt record after offset {self._offset} (file "
                             f"is {self._size} bytes): {type(exc).__name__}: {exc}") from None
        if not footer:
            if not self.allow_truncated:
                raise SwarmError(
                    f"{self.path}: truncated at offset {self._offset}: the file is "
                    f"{self._size} bytes and has no MCAP footer; the records after the last "
                    "complete chunk are lost (a recorder that was killed?)")
            self.truncated_at = self._offset

    def _flat_records(self) -> Iterator[Any]:
        """The file's records, each chunk's opened in its place (CRC checked); None at the
        footer."""
        from mcap.records import Chunk, Footer
        from mcap.stream_reader import breakup_chunk

        for rec in self._records:
            if isinstance(rec, Chunk):
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except Exception as exc:  # zstd/lz4 errors, CRC (ValueError), records
                    raise SwarmError(
                        f"{self.path}: corrupt chunk ending at offset {self._file.tell()} "
                        f"(file is {self._size} bytes): {type(exc).__name__}: "
                        f"{exc}") from None
                self._offset = self._file.tell()
                yield from inner
                continue
            self._offset = self._file.tell()
            if isinstance(rec, Footer):
                yield None
                return
            yield rec

    def _handle(self, rec: Any) -> Iterator[tuple[str, str, int, int, bytes]]:
        """Note a schema or a channel; check and yield a message."""
        from mcap.records import Channel, Message, Schema

        if isinstance(rec, Schema):
            self._schemas[rec.id] = rec.name
        elif isinstance(rec, Channel):
            self._chans[rec.id] = (rec.topic, rec.message_encoding)
            self.channels[rec.topic] = (rec.message_encoding,
                                        self._schemas.get(rec.schema_id, ""))
        elif isinstance(rec, Message):
            ch = self._chans.get(rec.channel_id)
            if ch is None:
                raise self._fail(self._index, f"message on unknown channel {rec.channel_id}")
            topic, encoding = ch
            if encoding == MESSAGE_ENCODING:
                if not topic.startswith(self._prefix):
                    raise self._fail(self._index, f"key: expected a key under {self._prefix}, "
                                                  f"got {topic!r}")
                if rec.log_time < self._last_log:
                    raise self._fail(self._index, f"log_time {rec.log_time} before the "
                                                  f"previous {self._last_log} (times never "
                                                  "decrease)")
                self._last_log = rec.log_time
            self._index += 1
            yield topic, encoding, rec.log_time, rec.publish_time, rec.data

    def _fail(self, index: int, problem: str) -> SwarmError:
        return SwarmError(f"{self.path}: bad message #{index} in the record ending at offset "
                          f"{self._file.tell()} (file is {self._size} bytes): {problem}")

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> RecordingReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def read_recording(path: str | Path, *, allow_truncated: bool = False
                   ) -> tuple[dict[str, Any], list[Record]]:
    """The header and every wire sample of a recording (see :class:`RecordingReader`)."""
    with RecordingReader(path, allow_truncated=allow_truncated) as rec:
        return rec.header, list(rec)


def class_counts(records: Any) -> dict[str, dict[str, int]]:
    """``{class: {"msgs", "bytes"}}`` of ``(t_rel, key, payload)`` records (key classes of
    :func:`swarm.net.keys.parse`), classes in display order."""
    tally = Tally()
    for _t, key, payload in records:
        tally.add(keys.classify(key).klass, len(payload))
    return tally.as_dict()


def rewrite_ns(key: str, old_ns: str, new_ns: str) -> str:
    """``swarm/<old_ns>/rest`` -> ``swarm/<new_ns>/rest`` (other keys unchanged)."""
    prefix = f"{keys.PREFIX}/{old_ns}/"
    if old_ns == new_ns or not key.startswith(prefix):
        return key
    return f"{keys.PREFIX}/{new_ns}/{key[len(prefix):]}"


# ---------------------------------------------------------------------------
# swarm record --repair
# ---------------------------------------------------------------------------

_MAGIC = b"\x89MCAP0\r\n"
_CHUNK_OPCODE = 0x06


def _torn_chunk(tail: bytes, on_disk: int) -> dict[str, int] | None:
    """What the header of an incomplete chunk record says (``opcode u8, length u64,
    message_start_time u64, message_end_time u64, uncompressed_size u64``), if that much
    of it is there."""
    if len(tail) < 33 or tail[0] != _CHUNK_OPCODE:
        return None
    length, start, end, size = (int.from_bytes(tail[i:i + 8], "little") for i in (1, 9, 17, 25))
    return {"record_bytes": length + 9, "on_disk": on_disk, "message_start_time": start,
            "message_end_time": end, "uncompressed_size": size}


def repair(path: str | Path, out: str | Path | None = None) -> dict[str, Any]:
    """Rewrite a recording without summary and footer (a recorder that was killed) as a
    complete, indexed MCAP file.

    The file is read front to back with MCAP's streaming reader (every chunk's CRC
    checked); every record up to the last complete one — the header, the metadata,
    schemas, channels, every message of every complete chunk, attachments — is written
    again, in order and with its times, by mcap's ``Writer``, which adds the chunk,
    message and metadata indexes, the statistics, the summary and the footer. What
    follows the last complete record (the chunk being written when the recorder died)
    is lost; the result says how much.

    Parameters
    ----------
    path : str or Path
        The recording to repair (not modified).
    out : str or Path, optional
        Where to write; default ``<name>.repaired.mcap`` beside it. Must not exist.

    Returns
    -------
    dict
        ``{"file", "out", "complete", "messages", "chunks", "channels": {topic: n},
        "kept_bytes", "lost_bytes", "stopped", "torn_chunk"}``: ``complete`` is True when
        the file already had its footer (then nothing is written and ``out`` is None);
        ``stopped`` says why reading stopped; ``torn_chunk`` what the header of the
        incomplete chunk says (log times of its messages, ns; None if not even that
        header is on disk).

    Raises
    ------
    SwarmError
        The file cannot be read, is not MCAP, or ``out`` exists.
    """
    src = Path(path)
    size, base = _check_recording(src)
    if base["complete"]:
        return base
    dst = Path(out) if out is not None else src.with_name(src.stem + ".repaired.mcap")
    if dst.exists():
        raise SwarmError(f"{dst}: exists; give another --out (the repair never overwrites)")
    tmp = dst.with_name(dst.name + ".part")
    with src.open("rb") as f, tmp.open("wb") as g:
        rewriter = _Rewriter(g)
        chunks, kept, stopped = _copy_records(f, rewriter)
        rewriter.finish()
        g.flush()
        os.fsync(g.fileno())
        f.seek(kept)
        torn = _torn_chunk(f.read(64), size - kept)
    os.replace(tmp, dst)
    counts = rewriter.counts
    return {**base, "out": str(dst), "messages": sum(counts.values()), "chunks": chunks,
            "channels": dict(sorted(counts.items())), "kept_bytes": kept,
            "lost_bytes": size - kept, "stopped": stopped, "torn_chunk": torn}


def _check_recording(src: Path) -> tuple[int, dict[str, Any]]:
    """The file's size and the base of :func:`repair`'s result (``complete`` set, with
    ``out`` None, when the file ends with its footer); a :class:`SwarmError` when it
    cannot be read or is not MCAP."""
    try:
        size = src.stat().st_size
        with src.open("rb") as f:
            magic = f.read(len(_MAGIC))
            f.seek(max(0, size - len(_MAGIC)))
            end_magic = f.read()
    except OSError as exc:
        raise SwarmError(f"{src}: cannot open the recording: {exc.strerror}") from None
    if magic != _MAGIC:
        raise SwarmError(f"{src}: not an MCAP file (bad magic {magic!r})")
    base = {"file": str(src), "complete": False, "messages": 0, "chunks": 0, "channels": {},
            "kept_bytes": size, "lost_bytes": 0, "stopped": "", "torn_chunk": None}
    if size > 2 * len(_MAGIC) and end_magic == _MAGIC:
        return size, {**base, "out": None, "complete": True,
                      "stopped": "the file ends with its footer: nothing to repair"}
    return size, base


def _copy_records(f: BinaryIO, rewriter: _Rewriter) -> tuple[int, int, str]:
    """Feed every record of ``f`` (chunks broken up, CRCs checked) to ``rewriter`` up to
    the footer or the first incomplete or corrupt record; the complete chunks, the
    offset after the last complete record, and why reading stopped."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Chunk, DataEnd, Footer
    from mcap.stream_reader import StreamReader, breakup_chunk

    chunks, kept, stopped = 0, 0, "end of file"
    try:
        for rec in StreamReader(f, emit_chunks=True, validate_crcs=True).records:
            if isinstance(rec, Footer):
                stopped = "footer"
                break
            if isinstance(rec, DataEnd):
                kept = f.tell()
                continue
            if isinstance(rec, Chunk):
                for r in breakup_chunk(rec, validate_crc=True):
                    rewriter.handle(r)
                chunks += 1
            else:
                rewriter.handle(rec)
            kept = f.tell()
    except EndOfFile:
        stopped = "end of file inside a record"
    except Exception as exc:  # a CRC (ValueError), compression, a bad record (McapError)
        stopped = f"corrupt record ({type(exc).__name__}: {exc})"
    return chunks, kept, stopped


class _Rewriter:
    """Writes the records of a torn recording again with mcap's ``Writer`` (which adds
    the indexes, statistics, summary and footer), its schema and channel ids mapped to
    the new file's; counts the messages per topic."""

    def __init__(self, g: BinaryIO) -> None:
        from mcap.writer import CompressionType, IndexType, Writer

        self.writer = Writer(g, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD,
                             index_types=IndexType.ALL, enable_data_crcs=True)
        self.started = False
        self.counts: collections.Counter[str] = collections.Counter()
        self.topics: dict[int, str] = {}
        self.schema_ids: dict[int, int] = {}
        self.channel_ids: dict[int, int] = {}

    def _start(self, profile: str = PROFILE, library: str = "swarm-linkage (repaired)"
               ) -> None:
        self.writer.start(profile=profile, library=library)
        self.started = True

    def handle(self, rec: Any) -> None:
        """Write one record (a header starts the file; anything else starts it with
        this project's profile if no header came first)."""
        from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema

        w = self.writer
        if isinstance(rec, Header):
            self._start(rec.profile, rec.library)
            return
        if not self.started:
            self._start()
        if isinstance(rec, Schema):
            if rec.id not in self.schema_ids:
                self.schema_ids[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
        elif isinstance(rec, Channel):
            self._channel(rec)
        elif isinstance(rec, Message):
            self._message(rec)
        elif isinstance(rec, Metadata):
            w.add_metadata(rec.name, dict(rec.metadata))
        elif isinstance(rec, Attachment):
            w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type,
                             rec.data)

    def _channel(self, rec: Any) -> None:
        if rec.id not in self.channel_ids:
            self.channel_ids[rec.id] = self.writer.register_channel(
                rec.topic, rec.message_encoding, self.schema_ids.get(rec.schema_id, 0),
                dict(rec.metadata))
            self.topics[rec.id] = rec.topic

    def _message(self, rec: Any) -> None:
        from mcap.exceptions import McapError

        cid = self.channel_ids.get(rec.channel_id)
        if cid is None:
            raise McapError(f"message on unknown channel {rec.channel_id}")
        self.writer.add_message(cid, rec.log_time, rec.data, rec.publish_time, rec.sequence)
        self.counts[self.topics[rec.channel_id]] += 1

    def finish(self) -> None:
        """Start the file if nothing did, then write the summary and the footer."""
        if not self.started:
            self._start()
        self.writer.finish()


def run_repair(args: argparse.Namespace) -> int:
    """``swarm record --repair FILE [--out OUT]``: :func:`repair`, a line saying what was
    kept and lost on stderr, the ``SUMMARY`` on stdout."""
    from swarm.net.node import summary_line

    result = repair(args.file, getattr(args, "out", None))
    if result["complete"]:
        print(f"repair: {args.file}: complete (it has its footer); nothing written",
              file=sys.stderr, flush=True)
    else:
        torn = result["torn_chunk"]
        lost = (f"; lost: {result['lost_bytes']} bytes after offset {result['kept_bytes']}"
                if result["lost_bytes"] else "; nothing lost")
        if torn is not None:
            span = (torn["message_end_time"] - torn["message_start_time"]) / 1e9
            lost += (f" (an incomplete chunk, {torn['on_disk']} of its "
                     f"{torn['record_bytes']} bytes on disk, with the messages logged in "
                     f"{span:.3f} s from log time {torn['message_start_time']} ns)")
        print(f"repair: {args.file} -> {result['out']}: kept {result['messages']} messages "
              f"in {result['chunks']} complete chunks on {len(result['channels'])} "
              f"channels{lost}; stopped at: {result['stopped']}", file=sys.stderr, flush=True)
    print(summary_line("repair", None, result), flush=True)
    return 0


# ---------------------------------------------------------------------------
# swarm record
# ---------------------------------------------------------------------------

def _scenario_header(name: str | None) -> tuple[str, str | None, Scenario | None]:
    """``(scenario, scenario_source, Scenario)`` for ``--scenario NAME``: validated, YAML
    text kept.

    The name is kept as given (a shipped name or a path, what
    :func:`swarm.config.scenario.load_scenario` accepts); the source is the file's text.
    """
    if not name:
        return "", None, None
    from swarm.config.scenario import load_scenario, scenario_dir

    scenario = load_scenario(name)  # a clear ScenarioError before anything is recorded
    path = Path(name)
    if not (path.suffix in (".yaml", ".yml") or "/" in name):
        path = scenario_dir() / f"{name}.yaml"
    try:
        return name, path.read_text(encoding="utf-8"), scenario
    except OSError:
        return name, None, scenario


def record(config: Any, ns: str, path: str | Path, *, duration: float | None = None,
           stop_event: threading.Event | None = None, scenario: str = "",
           scenario_source: str | None = None, scenario_obj: Scenario | None = None,
           trigger: str = "", seed: int | None = None, scene: bool = True,
           on_ready: Any = None) -> dict[str, Any]:
    """Record every sample of ``swarm/<ns>/**`` to ``path`` until ``duration`` or ``stop``.

    The Zenoh callback only appends ``(monotonic time, key, payload)`` to a deque
    (callbacks of a Zenoh session share one FIFO: a slow one delays every other); a
    writer thread writes the MCAP file, closing a chunk every :data:`FLUSH_S`. No
    liveliness token is declared: the recorder is invisible to the swarm.

    Parameters
    ----------
    config, ns, path : zenoh.Config, str, str or Path
        A client config, the namespace, the recording to write.
    duration : float, optional
        Seconds from the subscription; None until ``stop_event``.
    stop_event : threading.Event, optional
    scenario, scenario_source : str
        Header fields.
    scenario_obj : Scenario, optional
        For the Foxglove channels (the pool, radii, links, trigger threshold).
    trigger : str
        Trigger spec of the run (header).
    seed : int, optional
        Seed of the run (header).
    scene : bool
        Derive the scene and plot channels (default); the wire channels and their
        viewer twins are always written.
    on_ready : callable, optional
        Called with the key expression once subscribed.

    Returns
    -------
    dict
        ``{"file", "ns", "duration_s", "samples", "bytes", "derived",
        "deletes_ignored", "classes": {class: {"msgs", "bytes"}}}``.
    """
    from swarm.net.transport import open_session

    if duration is None and stop_event is None:
        raise ValueError("record: give a duration or a stop_event")
    key_expr = keys.all_keys(ns)
    stop = stop_event if stop_event is not None else threading.Event()
    with open_session(config) as session:
        mono0 = time.monotonic()
        with RecordingWriter(path, ns=ns, scenario=scenario, scenario_source=scenario_source,
                             source="zenoh", start_time=time.time(), trigger=trigger,
                             seed=seed, scene=scenario_obj if scene else False) as writer:
            rec = _Recorder(writer, mono0)
            elapsed = rec.listen(session, key_expr, stop, duration, on_ready)
            rec.finish(path)
            derived = writer.derived
    return rec.summary(path, ns, elapsed, derived)


class _Recorder:
    """The moving parts of :func:`record`: Zenoh's callback queues, a thread writes.

    The callback only appends ``(monotonic time, key, payload)`` to a deque (callbacks
    of a session share one thread: a slow one delays every other); the writer thread
    writes the queue to ``writer``, closing a chunk every :data:`FLUSH_S`, and counts
    what it wrote per key class.
    """

    def __init__(self, writer: RecordingWriter, mono0: float) -> None:
        import zenoh

        self.writer = writer
        self.mono0 = mono0              # monotonic time of t_rel = 0
        self.pending: collections.deque[tuple[float, str, bytes]] = collections.deque()
        self.counts = Tally()
        self.deletes = 0                # DELETE samples: not recorded, counted
        self.error: BaseException | None = None
        self._put = zenoh.SampleKind.PUT
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._write_loop, name="recording-writer",
                                        daemon=True)
        self._thread.start()

    def on_sample(self, sample: Any) -> None:
        """Zenoh's callback thread: only queue."""
        if sample.kind != self._put:
            self.deletes += 1
            return
        self.pending.append((time.monotonic(), str(sample.key_expr), sample.payload.to_bytes()))

    def drain(self) -> None:
        """Write and count everything queued."""
        writer, popleft = self.writer, self.pending.popleft
        while self.pending:
            t, key, payload = popleft()
            writer.write(max(t - self.mono0, writer.last_t), key, payload)
            self.counts.add(keys.classify(key).klass, len(payload))

    def _write_loop(self) -> None:
        next_flush = time.monotonic() + FLUSH_S
        try:
            while not self._done.is_set():
                if self.pending:
                    self.drain()
                else:
                    self._done.wait(_POLL_S)
                if time.monotonic() >= next_flush:
                    self.writer.flush()
                    next_flush = time.monotonic() + FLUSH_S
        except BaseException as exc:  # reported by the main thread (finish)
            self.error = exc

    def listen(self, session: Any, key_expr: str, stop: threading.Event,
               duration: float | None, on_ready: Any) -> float:
        """Subscribe to ``key_expr`` until ``duration`` (s from the subscription; None:
        none), ``stop`` or a write error; then stop the writer thread. Returns the
        seconds subscribed."""
        try:
            with session.declare_subscriber(key_expr, self.on_sample):
                start = time.monotonic()
                if on_ready is not None:
                    on_ready(key_expr)
                _wait(stop, None if duration is None else start + duration, self.failed)
        finally:
            self.stop()
        return time.monotonic() - start

    def failed(self) -> bool:
        """Whether the writer thread stopped on an error."""
        return self.error is not None

    def stop(self) -> None:
        """Stop the writer thread (it finishes the write it is doing)."""
        self._done.set()
        self._thread.join(timeout=30.0)

    def finish(self, path: str | Path) -> None:
        """After :meth:`stop`: raise the writer thread's error, else write what is left."""
        if self.error is not None:
            raise SwarmError(f"{path}: writing the recording failed: {self.error}")
        self.drain()

    def summary(self, path: str | Path, ns: str, elapsed: float, derived: Any
                ) -> dict[str, Any]:
        """:func:`record`'s result."""
        samples, nbytes = self.counts.total()
        return {
            "file": str(path), "ns": ns, "duration_s": elapsed,
            "samples": samples, "bytes": nbytes,
            "derived": derived, "deletes_ignored": self.deletes,
            "classes": self.counts.as_dict(),
        }


def _wait(stop: threading.Event, deadline: float | None, failed: Any) -> None:
    """Wait until ``deadline`` (monotonic s; None: none), ``stop`` or ``failed()``."""
    while not stop.is_set() and not failed():
        now = time.monotonic()
        if deadline is not None and now >= deadline:
            break
        stop.wait(0.1 if deadline is None else max(0.0, min(0.1, deadline - now)))


def run_record(args: argparse.Namespace) -> int:
    """Handler of ``swarm record FILE [--connect E] [--ns NS] [--duration S] [--scenario N]
    [--trigger T] [--seed N] [--no-scene]``."""
    from swarm.net.node import session_config, summary_line
    from swarm.net.transport import handle_stop_signals

    if getattr(args, "repair", False):
        return run_repair(args)
    keys.validate_ns(args.ns)
    scenario, source, scenario_obj = _scenario_header(getattr(args, "scenario", None))
    config = session_config(args)
    stop = threading.Event()

    def ready(key_expr: str) -> None:
        print(f"{RECORD_READY_PREFIX}{key_expr} -> {args.file}", file=sys.stderr, flush=True)

    with handle_stop_signals(stop):
        summary = record(config, args.ns, args.file, duration=args.duration, stop_event=stop,
                         scenario=scenario, scenario_source=source, scenario_obj=scenario_obj,
                         trigger=getattr(args, "trigger", None) or "",
                         seed=getattr(args, "seed", None),
                         scene=not getattr(args, "no_scene", False), on_ready=ready)
    print(summary_line("record", None, summary), flush=True)
    return 0


# ---------------------------------------------------------------------------
# swarm replay
# ---------------------------------------------------------------------------

def replay(config: Any, path: str | Path, *, ns: str | None = None, speed: float = 1.0,
           stop_event: threading.Event | None = None, on_ready: Any = None,
           linger: float = 0.3) -> dict[str, Any]:
    """Publish every sample of a recording again, with its relative timing.

    Sample ``k`` is put at ``(t_rel[k] - t_rel[0]) / speed`` seconds after the start
    (the silence before the first sample is skipped); a sample that is late is put at
    once, never dropped. Each key gets a declared publisher (congestion control
    BLOCK: a replay does not lose samples to a full queue). Payloads are unchanged, so
    their ``t`` and ``seq`` fields are the original ones.

    Parameters
    ----------
    config : zenoh.Config
        A client config.
    path : str or Path
        The recording (a file cut short is played up to its last complete chunk, with a
        warning on stderr). Only the wire channels are published: the Foxglove channels
        are derived data (a recording of the replay derives them again).
    ns : str, optional
        Namespace to publish under (the ``swarm/<ns>/`` chunk of every key is
        rewritten); None keeps the recording's.
    speed : float
        Replay speed, > 0 (2 = twice as fast).
    stop_event : threading.Event, optional
        Set it to stop early.
    on_ready : callable, optional
        Called with the target namespace once the session is open.
    linger : float
        Seconds to wait after the last put before closing the session.

    Returns
    -------
    dict
        ``{"file", "ns", "samples", "bytes", "late", "max_late_s", "duration_s",
        "classes", "complete"}``.
    """
    from swarm.net.transport import open_session

    if not (speed > 0 and math.isfinite(speed)):
        raise ValueError(f"speed: expected a finite number > 0, got {speed!r}")
    stop = stop_event if stop_event is not None else threading.Event()
    with RecordingReader(path, allow_truncated=True) as rec, open_session(config) as session:
        old_ns = rec.ns
        new_ns = keys.validate_ns(ns) if ns is not None else old_ns
        if on_ready is not None:
            on_ready(new_ns)
        with ExitStack() as pubs:
            player = _Player(session, pubs, lambda key: rewrite_ns(key, old_ns, new_ns),
                             speed, stop)
            complete = player.play_all(rec, path)
            stop.wait(linger)   # let the last puts leave before the session closes
        elapsed = time.monotonic() - player.start
    return {"file": str(path), "ns": new_ns, "source_ns": old_ns,
            **player.summary(elapsed, complete)}


class _Player:
    """Puts the samples of :func:`replay` at their relative times, on one declared
    publisher per key (congestion control BLOCK), entered into ``pubs``."""

    def __init__(self, session: Any, pubs: ExitStack, target: Any, speed: float,
                 stop: threading.Event) -> None:
        import zenoh

        self.session = session
        self.pubs = pubs
        self.target = target            # recorded key -> key to publish on
        self.speed = speed
        self.stop = stop
        self.block = zenoh.CongestionControl.BLOCK
        self.publishers: dict[str, Any] = {}
        self.counts = Tally()
        self.late = 0                   # samples put more than 0.05 s after their time
        self.max_late = 0.0
        self.start = time.monotonic()   # monotonic time of the first sample
        self.t_first: float | None = None

    def play_all(self, rec: RecordingReader, path: str | Path) -> bool:
        """Play every sample of ``rec``; False if ``stop`` came first. A recording cut
        short (no footer) is played up to its last complete chunk, with a warning."""
        complete = all(self.play(t_rel, key, payload) for t_rel, key, payload in rec)
        if rec.truncated_at is not None:
            print(f"replay: warning: {path}: no footer (a recorder that was killed?): "
                  f"played up to offset {rec.truncated_at}", file=sys.stderr, flush=True)
        return complete

    def summary(self, elapsed: float, complete: bool) -> dict[str, Any]:
        """The counts of :func:`replay`'s result."""
        samples, nbytes = self.counts.total()
        return {"speed": self.speed, "samples": samples, "bytes": nbytes,
                "late": self.late, "max_late_s": self.max_late, "duration_s": elapsed,
                "complete": complete, "classes": self.counts.as_dict()}

    def play(self, t_rel: float, key: str, payload: bytes) -> bool:
        """Wait for the sample's time, then put it; False if ``stop`` came first."""
        if self.t_first is None:
            self.t_first = t_rel
            self.start = time.monotonic()
        due = self.start + (t_rel - self.t_first) / self.speed
        wait = due - time.monotonic()
        if (wait > 0 and self.stop.wait(wait)) or self.stop.is_set():
            return False
        if -wait > 0.05:
            self.late += 1
        self.max_late = max(self.max_late, -wait)
        pub = self.publishers.get(key)
        if pub is None:
            pub = self.publishers[key] = self.pubs.enter_context(
                self.session.declare_publisher(self.target(key), congestion_control=self.block))
        pub.put(payload)
        self.counts.add(keys.classify(key).klass, len(payload))
        return True


def run_replay(args: argparse.Namespace) -> int:
    """Handler of ``swarm replay FILE [--connect E] [--ns NS] [--speed X]``.

    The samples are published under ``--ns`` (default ``default``, like every other
    command): the namespace chunk of each key is rewritten when it differs from the
    recording's.
    """
    from swarm.net.node import session_config, summary_line
    from swarm.net.transport import handle_stop_signals

    keys.validate_ns(args.ns)
    config = session_config(args)
    stop = threading.Event()

    def ready(ns: str) -> None:
        print(f"{REPLAY_READY_PREFIX}{args.file} -> {keys.all_keys(ns)}", file=sys.stderr,
              flush=True)

    with handle_stop_signals(stop):
        summary = replay(config, args.file, ns=args.ns, speed=args.speed, stop_event=stop,
                         on_ready=ready)
    print(summary_line("replay", None, summary), flush=True)
    return 0
