"""Recordings ("bags") of a swarm's samples, and the ``swarm record`` / ``swarm replay`` tools.

Like a rosbag, a recording keeps every sample of one namespace as it was on the wire, so
it can be published again (:func:`run_replay`) or turned into figures
(``swarm report``). It is one file, a plain msgpack stream:

1. a header map::

       {"format": "swarm-bag", "version": 1,
        "scenario": str,               # scenario name or path ("" if unknown)
        "scenario_source": str | None, # the scenario's YAML text, if known
        "ns": str,                     # namespace of every key below
        "start_time": float,           # wall time (s since 1970) of t_rel = 0
        "versions": {"swarm": str, "zenoh": str, "python": str},
        "source": "zenoh" | "engine"}

2. then one array per sample, in time order::

       [t_rel: float, key: str, payload: bytes]

   ``t_rel`` is wall seconds since ``start_time`` (non-decreasing; for an ``engine``
   recording it is the simulation time, i.e. the run played at speed 1), ``key`` a
   concrete key under ``swarm/<ns>/``, ``payload`` the sample's bytes, unmodified
   (normally one of the :mod:`swarm.net.messages` schemas; a recording does not decode
   them, so it also keeps what receivers would drop).

The stream can be read with any msgpack library (``msgpack.Unpacker(f, raw=False)``).
A recorder killed with SIGKILL leaves at most a partial last record: :class:`BagReader`
reports it (offset included) and can be told to accept it.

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

import msgpack

from swarm.errors import SwarmError
from swarm.net import keys
from swarm.net.tally import Tally

__all__ = [
    "FORMAT",
    "SOURCES",
    "VERSION",
    "BagReader",
    "BagWriter",
    "Record",
    "class_counts",
    "read_bag",
    "record",
    "replay",
    "rewrite_ns",
    "run_record",
    "run_replay",
    "runtime_versions",
]

FORMAT = "swarm-bag"
"""Value of the header's ``"format"`` field."""

VERSION = 1
"""Version of the format this build writes and the only one it reads."""

SOURCES = ("zenoh", "engine")
"""Where the samples of a recording come from: the wire, or an in-process engine run."""

RECORD_READY_PREFIX = "record listening on "
REPLAY_READY_PREFIX = "replay publishing "

_FLUSH_S = 0.5       # s between two flushes of the recorder's file
_POLL_S = 0.01       # s the writer thread sleeps when its queue is empty
_READ_SIZE = 1 << 16  # bytes per read of BagReader
_HEADER_TYPES: dict[str, tuple[type, ...]] = {
    "scenario": (str,),
    "scenario_source": (str, type(None)),
    "ns": (str,),
    "start_time": (float, int),
    "versions": (dict,),
    "source": (str,),
}


class Record(NamedTuple):
    """One sample of a recording.

    Attributes
    ----------
    t_rel : float
        Seconds since the header's ``start_time`` (wall time; simulation time for an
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
    """``{"swarm", "zenoh", "python"}`` versions of this process, for the header."""

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "unknown"

    return {"swarm": version("swarm-linkage"), "zenoh": version("eclipse-zenoh"),
            "python": platform.python_version()}


def _check_header(header: Any, where: str) -> dict[str, Any]:
    """Validate a header map; SwarmError naming the field otherwise."""
    if not isinstance(header, dict):
        raise SwarmError(f"{where}: not a swarm bag: the first object is a "
                         f"{type(header).__name__}, expected the header map")
    if header.get("format") != FORMAT:
        raise SwarmError(f"{where}: not a swarm bag: header format is "
                         f"{header.get('format')!r}, expected {FORMAT!r}")
    version = header.get("version")
    if type(version) is not int or version != VERSION:
        raise SwarmError(f"{where}: unsupported swarm-bag version {version!r} "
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


class BagWriter:
    """Write a recording: the header at once, then :meth:`write` one sample at a time.

    A context manager: on exit the file is flushed, ``fsync``-ed and closed.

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

    Attributes
    ----------
    header : dict
        The header written.
    count : int
        Samples written.
    payload_bytes : int
        Sum of their payload sizes.

    Raises
    ------
    ValueError
        Invalid arguments (``ConfigError`` for the namespace).
    """

    def __init__(self, path: str | Path, *, ns: str, scenario: str = "",
                 scenario_source: str | None = None, source: str = "zenoh",
                 start_time: float | None = None,
                 versions: Mapping[str, str] | None = None) -> None:
        header = {
            "format": FORMAT,
            "version": VERSION,
            "scenario": scenario,
            "scenario_source": scenario_source,
            "ns": ns,
            "start_time": float(time.time() if start_time is None else start_time),
            "versions": dict(runtime_versions() if versions is None else versions),
            "source": source,
        }
        try:
            self.header = _check_header(header, "BagWriter")
        except SwarmError as exc:
            raise ValueError(str(exc)) from None
        self.path = Path(path)
        self._prefix = f"{keys.PREFIX}/{ns}/"
        self._packer = msgpack.Packer(use_bin_type=True)
        self._file: BinaryIO | None = self.path.open("wb")
        self._file.write(self._packer.pack(self.header))
        self._last_t = 0.0
        self.count = 0
        self.payload_bytes = 0

    @property
    def last_t(self) -> float:
        """``t_rel`` of the last sample written (0 before the first)."""
        return self._last_t

    def write(self, t_rel: float, key: str, payload: bytes | bytearray | memoryview) -> None:
        """Append one sample.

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
        self._file.write(self._packer.pack((t, key, data)))
        self._last_t = t
        self.count += 1
        self.payload_bytes += len(data)

    def flush(self) -> None:
        """Hand the buffered records to the OS (a reader then sees them)."""
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Flush, ``fsync`` and close (idempotent)."""
        if self._file is None:
            return
        f, self._file = self._file, None
        try:
            f.flush()
            os.fsync(f.fileno())
        finally:
            f.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class BagReader:
    """Read a recording: the validated :attr:`header`, then iterate over its records.

    Parameters
    ----------
    path : str or Path
    allow_truncated : bool
        Accept a file whose last record is incomplete (a recorder that was killed):
        iteration stops before it and :attr:`truncated_at` gives its offset. By
        default that is an error.

    Attributes
    ----------
    header : dict
    truncated_at : int or None
        Byte offset of the incomplete last record, once iteration reached it.

    Raises
    ------
    SwarmError
        On opening: unreadable file, no or invalid header, unsupported version. While
        iterating: a record that is not ``[t_rel, key, payload]`` with the types and
        ranges of the format, bytes that are not msgpack, an incomplete last record
        (unless ``allow_truncated``). The message names the file and the byte offset.

    Examples
    --------
    >>> with BagReader("run.bag") as bag:          # doctest: +SKIP
    ...     for t_rel, key, payload in bag:
    ...         ...
    """

    def __init__(self, path: str | Path, *, allow_truncated: bool = False) -> None:
        self.path = Path(path)
        self.allow_truncated = allow_truncated
        self.truncated_at: int | None = None
        try:
            self._file: BinaryIO = self.path.open("rb")
        except OSError as exc:
            raise SwarmError(f"{self.path}: cannot open the recording: {exc.strerror}") from None
        try:
            self._size = os.fstat(self._file.fileno()).st_size
            self._unpacker = msgpack.Unpacker(self._file, raw=False, use_list=False,
                                              strict_map_key=True, read_size=_READ_SIZE)
            if self._size == 0:
                raise SwarmError(f"{self.path}: empty file, expected a swarm-bag header")
            try:
                header = self._unpacker.unpack()
            except msgpack.OutOfData:
                raise SwarmError(f"{self.path}: truncated header at offset 0 (file is "
                                 f"{self._size} bytes)") from None
            except Exception as exc:
                raise SwarmError(f"{self.path}: not a swarm bag: invalid msgpack at offset 0 "
                                 f"({type(exc).__name__}: {exc})") from None
            self.header = _check_header(header, str(self.path))
            self._offset = self._unpacker.tell()
        except BaseException:
            self._file.close()
            raise
        self._prefix = f"{keys.PREFIX}/{self.header['ns']}/"
        self._started = False

    @property
    def ns(self) -> str:
        """The namespace of the recording."""
        return str(self.header["ns"])

    def __iter__(self) -> Iterator[Record]:
        if self._started:
            raise SwarmError(f"{self.path}: a BagReader iterates once; open another one")
        self._started = True
        return self._records()

    def _fail(self, offset: int, index: int, problem: str) -> SwarmError:
        return SwarmError(f"{self.path}: corrupt record #{index} at offset {offset} "
                          f"(file is {self._size} bytes): {problem}")

    def _records(self) -> Iterator[Record]:
        unpacker = self._unpacker
        last_t = 0.0
        index = 0
        while True:
            offset = self._offset
            try:
                obj = unpacker.unpack()
            except msgpack.OutOfData:
                break
            except Exception as exc:  # FormatError, StackError, UnicodeDecodeError, ...
                raise self._fail(offset, index,
                                 f"invalid msgpack ({type(exc).__name__}: {exc})") from None
            self._offset = unpacker.tell()
            if not (isinstance(obj, tuple) and len(obj) == 3):
                raise self._fail(offset, index, f"expected [t_rel, key, payload], got "
                                 f"{type(obj).__name__} {str(obj)[:60]}")
            t, key, payload = obj
            if isinstance(t, bool) or not isinstance(t, (float, int)):
                raise self._fail(offset, index, f"t_rel: expected a number, got "
                                 f"{type(t).__name__}")
            if not (math.isfinite(t) and t >= last_t):
                raise self._fail(offset, index, f"t_rel: expected a finite number >= "
                                 f"{last_t!r} (times never decrease), got {t!r}")
            if not isinstance(key, str) or not key.startswith(self._prefix):
                raise self._fail(offset, index, f"key: expected a key under {self._prefix}, "
                                 f"got {key!r}")
            if not isinstance(payload, bytes):
                raise self._fail(offset, index, f"payload: expected bytes, got "
                                 f"{type(payload).__name__}")
            last_t = float(t)
            index += 1
            yield Record(last_t, key, payload)
        if self._offset < self._size:
            if not self.allow_truncated:
                raise SwarmError(
                    f"{self.path}: truncated or corrupt record #{index} at offset "
                    f"{self._offset}: the file is {self._size} bytes, the last "
                    f"{self._size - self._offset} do not form a complete record (a recorder "
                    "that was killed?)")
            self.truncated_at = self._offset

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def read_bag(path: str | Path, *, allow_truncated: bool = False
             ) -> tuple[dict[str, Any], list[Record]]:
    """The header and every record of a recording (see :class:`BagReader`)."""
    with BagReader(path, allow_truncated=allow_truncated) as bag:
        return bag.header, list(bag)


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
# swarm record
# ---------------------------------------------------------------------------

def _scenario_header(name: str | None) -> tuple[str, str | None]:
    """``(scenario, scenario_source)`` for ``--scenario NAME``: validated, YAML text kept.

    The name is kept as given (a shipped name or a path, what
    :func:`swarm.config.scenario.load_scenario` accepts); the source is the file's text.
    """
    if not name:
        return "", None
    from swarm.config.scenario import load_scenario, scenario_dir

    load_scenario(name)  # a clear ScenarioError before anything is recorded
    path = Path(name)
    if not (path.suffix in (".yaml", ".yml") or "/" in name):
        path = scenario_dir() / f"{name}.yaml"
    try:
        return name, path.read_text(encoding="utf-8")
    except OSError:
        return name, None


def record(config: Any, ns: str, path: str | Path, *, duration: float | None = None,
           stop_event: threading.Event | None = None, scenario: str = "",
           scenario_source: str | None = None,
           on_ready: Any = None) -> dict[str, Any]:
    """Record every sample of ``swarm/<ns>/**`` to ``path`` until ``duration`` or ``stop``.

    The Zenoh callback only appends ``(monotonic time, key, payload)`` to a deque
    (ZENOH-NOTES: callbacks of a session share one FIFO); a writer thread packs and
    writes, flushing every 0.5 s. No liveliness token is declared: the recorder is
    invisible to the swarm.

    Parameters
    ----------
    config : zenoh.Config
        A client config.
    ns : str
        Namespace.
    path : str or Path
        Recording to write.
    duration : float, optional
        Seconds from the subscription; None until ``stop_event``.
    stop_event : threading.Event, optional
    scenario, scenario_source : str
        Header fields.
    on_ready : callable, optional
        Called with the key expression once subscribed.

    Returns
    -------
    dict
        ``{"file", "ns", "duration_s", "samples", "bytes", "deletes_ignored",
        "classes": {class: {"msgs", "bytes"}}}``.
    """
    from swarm.net.transport import open_session

    if duration is None and stop_event is None:
        raise ValueError("record: give a duration or a stop_event")
    key_expr = keys.all_keys(ns)
    stop = stop_event if stop_event is not None else threading.Event()
    with open_session(config) as session:
        mono0 = time.monotonic()
        with BagWriter(path, ns=ns, scenario=scenario, scenario_source=scenario_source,
                       source="zenoh", start_time=time.time()) as writer:
            rec = _Recorder(writer, mono0)
            try:
                with session.declare_subscriber(key_expr, rec.on_sample):
                    start = time.monotonic()
                    if on_ready is not None:
                        on_ready(key_expr)
                    _wait(stop, None if duration is None else start + duration, rec.failed)
            finally:
                rec.stop()
            rec.finish(path)
            elapsed = time.monotonic() - start
    samples, nbytes = rec.counts.total()
    return {
        "file": str(path), "ns": ns, "duration_s": elapsed,
        "samples": samples, "bytes": nbytes,
        "deletes_ignored": rec.deletes, "classes": rec.counts.as_dict(),
    }


class _Recorder:
    """The moving parts of :func:`record`: Zenoh's callback queues, a thread writes.

    The callback only appends ``(monotonic time, key, payload)`` to a deque (callbacks
    of a session share one thread); the writer thread writes the queue to ``writer``,
    flushing every :data:`_FLUSH_S`, and counts what it wrote per key class.
    """

    def __init__(self, writer: BagWriter, mono0: float) -> None:
        import zenoh

        self.writer = writer
        self.mono0 = mono0              # monotonic time of t_rel = 0
        self.pending: collections.deque[tuple[float, str, bytes]] = collections.deque()
        self.counts = Tally()
        self.deletes = 0                # DELETE samples: not recorded, counted
        self.error: BaseException | None = None
        self._put = zenoh.SampleKind.PUT
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._write_loop, name="bag-writer",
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
        next_flush = time.monotonic() + _FLUSH_S
        try:
            while not self._done.is_set():
                if self.pending:
                    self.drain()
                else:
                    self._done.wait(_POLL_S)
                if time.monotonic() >= next_flush:
                    self.writer.flush()
                    next_flush = time.monotonic() + _FLUSH_S
        except BaseException as exc:  # reported by the main thread (finish)
            self.error = exc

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


def _wait(stop: threading.Event, deadline: float | None, failed: Any) -> None:
    """Wait until ``deadline`` (monotonic s; None: none), ``stop`` or ``failed()``."""
    while not stop.is_set() and not failed():
        now = time.monotonic()
        if deadline is not None and now >= deadline:
            break
        stop.wait(0.1 if deadline is None else max(0.0, min(0.1, deadline - now)))


def run_record(args: argparse.Namespace) -> int:
    """Handler of ``swarm record FILE [--connect E] [--ns NS] [--duration S] [--scenario N]``."""
    from swarm.net.node import session_config, summary_line
    from swarm.net.transport import handle_stop_signals

    keys.validate_ns(args.ns)
    scenario, source = _scenario_header(getattr(args, "scenario", None))
    config = session_config(args)
    stop = threading.Event()

    def ready(key_expr: str) -> None:
        print(f"{RECORD_READY_PREFIX}{key_expr} -> {args.file}", file=sys.stderr, flush=True)

    with handle_stop_signals(stop):
        summary = record(config, args.ns, args.file, duration=args.duration, stop_event=stop,
                         scenario=scenario, scenario_source=source, on_ready=ready)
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
        The recording (a truncated last record is skipped, with a warning on stderr).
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
    with BagReader(path, allow_truncated=True) as bag, open_session(config) as session:
        old_ns = bag.ns
        new_ns = keys.validate_ns(ns) if ns is not None else old_ns
        if on_ready is not None:
            on_ready(new_ns)
        with ExitStack() as pubs:
            player = _Player(session, pubs, lambda key: rewrite_ns(key, old_ns, new_ns),
                             speed, stop)
            complete = all(player.play(t_rel, key, payload) for t_rel, key, payload in bag)
            if bag.truncated_at is not None:
                print(f"replay: warning: {path}: incomplete last record at offset "
                      f"{bag.truncated_at} skipped", file=sys.stderr, flush=True)
            stop.wait(linger)   # let the last puts leave before the session closes
        elapsed = time.monotonic() - player.start
    samples, nbytes = player.counts.total()
    return {
        "file": str(path), "ns": new_ns, "source_ns": old_ns, "speed": speed,
        "samples": samples, "bytes": nbytes,
        "late": player.late, "max_late_s": player.max_late, "duration_s": elapsed,
        "complete": complete, "classes": player.counts.as_dict(),
    }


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
