"""Building blocks of the swarm's processes (robot, leader, physics, camera, tools).

Each process is a small ``main(...)`` doing its Zenoh work in a ``with`` session, in the
style of the zenoh-python examples. What they share lives here:

* :class:`Inbox` — subscriber callbacks that only decode, validate and store (Zenoh
  runs every callback of a session on one FIFO: keep them tiny, docs/ZENOH.md); a bad
  message is counted and dropped, never raised;
* :class:`SeqCounter` — per-publisher sequence numbers that keep increasing across a
  restart of the process (they start from the wall clock in µs), so receivers' stale
  filters accept a restarted publisher;
* :func:`resolve_clock` — the shared clock from ``--epoch/--speed`` or from physics;
* :class:`ProcessShell` — the run loop every ticking process shares: open the session,
  declare into one ``ExitStack``, take the clock, tick until the end;
* :func:`session_config` — the client config from ``--config/--connect``;
* :func:`summary_line` / :func:`parse_summary_line` — the one stable JSON line a
  process prints when it ends, which the launcher collects.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections import deque
from collections.abc import Callable, Hashable
from contextlib import ExitStack
from typing import Any

import zenoh

from swarm.errors import ConfigError
from swarm.net import keys
from swarm.net.clock import SimClock, TickSchedule
from swarm.net.faults import LossInjector
from swarm.net.messages import DROP_STALE, ClockInfo, Message, decode
from swarm.net.receive import (
    DROP_FUTURE,
    DROP_OUTSIDE,
    DROP_SPOOFED,
    FUTURE_TOLERANCE_S,
    DropCounter,
    SeqGuard,
    decode_or_drop,
    outside,
)
from swarm.net.transport import load_config, open_session

__all__ = [
    "SUMMARY_PREFIX",
    "Inbox",
    "LatestState",
    "Liveness",
    "ProcessShell",
    "SeqCounter",
    "parse_summary_line",
    "resolve_clock",
    "session_config",
    "summary_line",
]

SUMMARY_PREFIX = "SUMMARY "
"""Prefix of the JSON line each process prints to stdout when it ends."""


class SeqCounter:
    """Increasing sequence numbers for one publisher, continuing across restarts."""

    def __init__(self) -> None:
        self._next = time.time_ns() // 1000

    def __call__(self) -> int:
        value = self._next
        self._next += 1
        return value


class Inbox:
    """Latest validated message per (kind, id), filled by Zenoh subscriber callbacks.

    A sample is stored only if, in this order, it decodes as ``kind`` (else dropped as
    ``invalid``), the robot id in its body is the one of the key it came on (else
    ``spoofed``: a publisher allowed on ``robot/1/state`` cannot speak for robot 3), its
    ``t`` is not more than ``future_s`` ahead of :attr:`now` (else ``future``), its
    positions lie in the ``arena`` (else ``outside``) and its ``seq`` passes the
    :class:`~swarm.net.receive.SeqGuard` (else ``stale``). What each
    rule defends against: docs/ARCHITECTURE.md, "Hostile-but-valid messages".

    Parameters
    ----------
    drops : DropCounter
        Where dropped messages are counted, as ``(kind, reason)``.
    loss : LossInjector, optional
        Fault injection: drops samples at random before they are decoded.
    now : callable, optional
        The receiver's simulated clock; without it (until set) no time check is made.
    future_s : float
        Simulated seconds a message's ``t`` may be ahead of ``now()``.
    arena : (lo, hi), optional
        The scenario's tank (``Scenario.tank``): a message claiming a position more than
        :data:`~swarm.net.receive.ARENA_MARGIN_M` outside it is dropped. None: no check.
    """

    def __init__(self, drops: DropCounter | None = None,
                 loss: LossInjector | None = None, *,
                 now: Callable[[], float] | None = None,
                 future_s: float = FUTURE_TOLERANCE_S,
                 arena: tuple[tuple[float, ...], tuple[float, ...]] | None = None) -> None:
        self.drops = drops if drops is not None else DropCounter()
        self.loss = loss
        self.guard = SeqGuard()
        self.now = now
        """The receiver's simulated clock (``SimClock.now``), once it knows it: messages
        whose ``t`` is more than ``future_s`` ahead of it are dropped (``future``)."""
        self.future_s = future_s
        self.arena = arena
        self._key_ids: dict[str, int | None] = {}
        self.latest: dict[Hashable, Message] = {}
        self.queues: dict[Hashable, deque[Message]] = {}
        self.received = 0
        self._lock = threading.Lock()

    def handler(self, kind: str, *, queue: int = 0,
                on_message: Callable[[Message], None] | None = None
                ) -> Callable[[zenoh.Sample], None]:
        """A subscriber callback for messages of ``kind``.

        Parameters
        ----------
        kind : str
            Expected message kind; anything else is dropped as invalid.
        queue : int
            If > 0, also keep the last ``queue`` messages per source (for estimators
            that must see every fix); otherwise only the latest.
        on_message : callable, optional
            Called with each accepted message (keep it tiny).
        """

        def callback(sample: zenoh.Sample) -> None:
            if self.loss is not None and self.loss.drop(kind):
                return                  # injected loss (fault injection), counted there
            msg = decode_or_drop(sample.payload, kind, self.drops)
            if msg is None:
                return
            msg_id = getattr(msg, "id", None)
            if msg_id is not None and msg_id != self._key_id(sample):
                self.drops.count(kind, DROP_SPOOFED)
                return
            now = self.now
            if now is not None and msg.t > now() + self.future_s:  # type: ignore[attr-defined]
                self.drops.count(kind, DROP_FUTURE)
                return
            if self.arena is not None and outside(msg, self.arena):
                self.drops.count(kind, DROP_OUTSIDE)
                return
            source = (kind, msg_id)
            # the time only once checked against the clock (SeqGuard, rule 2a)
            t = msg.t if now is not None else None  # type: ignore[attr-defined]
            if not self.guard.accept(source, msg.seq, t):  # type: ignore[attr-defined]
                self.drops.count(kind, DROP_STALE)
                return
            with self._lock:
                self.latest[source] = msg
                self.received += 1
                if queue:
                    q = self.queues.get(source)
                    if q is None:
                        q = self.queues[source] = deque(maxlen=queue)
                    q.append(msg)
            if on_message is not None:
                on_message(msg)

        return callback

    def _key_id(self, sample: zenoh.Sample) -> int | None:
        """The robot id of the key ``sample`` came on (None if the key has none)."""
        key = str(sample.key_expr)
        try:
            return self._key_ids[key]
        except KeyError:
            rid = keys.parse(key).robot_id
            if len(self._key_ids) < 4096:   # keys are few; a flood of new ones is not cached
                self._key_ids[key] = rid
            return rid

    def get(self, kind: str, source_id: int | None = None) -> Message | None:
        """The latest accepted message of ``kind`` from ``source_id`` (None if none)."""
        return self.latest.get((kind, source_id))

    def drain(self, kind: str, source_id: int | None = None) -> list[Message]:
        """Take every queued message of ``kind`` from ``source_id``, oldest first."""
        with self._lock:
            q = self.queues.get((kind, source_id))
            if not q:
                return []
            out = list(q)
            q.clear()
        return out

    def resync_counts(self) -> dict[str, int]:
        """``{"<kind>.<id>": n}``: how often the sequence guard resynchronised on a source."""
        return {f"{kind}.{sid}": n for (kind, sid), n in sorted(
            self.guard.resyncs.items(), key=lambda kv: (kv[0][0], kv[0][1] or -1))}

    def forget(self, kind: str, source_id: int | None) -> None:
        """Forget a source (it left): its last message and its sequence number."""
        with self._lock:
            self.latest.pop((kind, source_id), None)
            self.queues.pop((kind, source_id), None)
        self.guard.reset((kind, source_id))


class Liveness:
    """Which robots' liveliness tokens went away, and when (wall time).

    Pass :meth:`callback` to ``session.liveliness().declare_subscriber(..., history=True)``:
    a DELETE marks the robot lost (first time only), a PUT (it is back) clears it.
    """

    def __init__(self) -> None:
        self.lost: dict[int, float] = {}

    def callback(self, sample: zenoh.Sample) -> None:
        info = keys.parse(str(sample.key_expr))
        if info.robot_id is None:
            return
        if sample.kind == zenoh.SampleKind.DELETE:
            self.lost.setdefault(info.robot_id, time.time())
        else:
            self.lost.pop(info.robot_id, None)


class LatestState:
    """The last payload a process published on a key, served to late joiners.

    Declare ``session.declare_queryable(key, latest.answer)``; :meth:`set` after each put.
    The replies are counted (``replies``, ``reply_bytes``): they travel on the process's
    link like its puts, but no subscriber (the wire monitor) sees them.
    """

    def __init__(self, key: str) -> None:
        self.key = key
        self.payload: bytes | None = None
        self.replies = 0
        self.reply_bytes = 0

    def set(self, payload: bytes) -> None:
        self.payload = payload

    def answer(self, query: zenoh.Query) -> None:
        payload = self.payload
        if payload is not None:
            query.reply(self.key, payload)
            self.replies += 1
            self.reply_bytes += len(payload)


def session_config(args: argparse.Namespace) -> zenoh.Config:
    """The client Zenoh config of a process from its ``--config`` and ``--connect``."""
    return load_config(getattr(args, "config", None), role="client",
                       connect=getattr(args, "connect", []) or [])


def resolve_clock(session: zenoh.Session, ns: str, epoch: float | None,
                  speed: float | None, timeout: float = 300.0,
                  stop: threading.Event | None = None) -> SimClock:
    """The shared clock: from ``--epoch``/``--speed`` if given, else from the clock master.

    The master (physics in a compose deployment, the launcher behind its start-up
    barrier in ``swarm launch``) answers queries on ``swarm/<ns>/sim/clock`` once the
    epoch is fixed, and the launcher also publishes it there the moment it fixes it: a
    subscriber catches that at once, the queries (every 0.2 s) catch a master that was
    there first. The default ``timeout`` is long, since a cold start of a large swarm
    holds everyone at the barrier until the last process is ready.

    Raises
    ------
    ConfigError
        If no clock was given and no master answered within ``timeout`` s.
    """
    if epoch is not None:
        return SimClock(epoch, speed if speed is not None else 1.0)
    deadline = time.monotonic() + timeout
    key = keys.clock_key(ns)
    got: list[ClockInfo] = []
    arrived = threading.Event()

    def on_put(sample: zenoh.Sample) -> None:
        try:
            info = decode(sample.payload, "clock")
        except Exception:
            return
        if isinstance(info, ClockInfo):
            got.append(info)
            arrived.set()

    sub = session.declare_subscriber(key, on_put)
    try:
        while time.monotonic() < deadline and not (stop is not None and stop.is_set()):
            if not got:
                # 3 s per try: on a slow link (round trip > 1 s) a 1 s try never
                # succeeds; with no physics yet the get returns at once anyway
                for reply in session.get(key, timeout=3.0):
                    if reply.ok is None:
                        continue
                    try:
                        info = decode(reply.ok.payload, "clock")
                    except Exception:
                        continue
                    if isinstance(info, ClockInfo):
                        got.append(info)
                        break
            if got:
                info = got[0]
                return SimClock(info.epoch, speed if speed is not None else info.speed)
            arrived.wait(0.2)
    finally:
        sub.undeclare()
    raise ConfigError(f"no clock: give --epoch, or start the physics process of namespace "
                      f"{ns!r} (nothing answered on {key} within {timeout:g} s)")


class ProcessShell:
    """The run loop of a process that ticks on the shared clock (robot, leader, camera,
    physics).

    :meth:`run` opens the session, lets :meth:`declare` put every Zenoh declaration
    into one ``ExitStack`` (undeclared in reverse order however the loop ends), takes
    the clock (:meth:`start_clock`) and the tick schedule (:meth:`schedule`), calls
    :meth:`tick` at every tick before ``end_t`` and returns :meth:`summary`. A subclass
    sets :attr:`ns` and :attr:`dt` and writes :meth:`declare`, :meth:`tick` and
    :meth:`summary`; the two hooks have defaults.
    """

    ns: str
    dt: float                           # s (simulated) between two ticks
    clock: SimClock | None = None       # set by :meth:`run` (:meth:`start_clock`)
    sched: TickSchedule | None = None   # set by :meth:`run` (:meth:`schedule`)

    def declare(self, session: zenoh.Session, stack: ExitStack) -> None:
        """Declare publishers, subscribers, queryables and tokens into ``stack``."""
        raise NotImplementedError

    def tick(self, t: float) -> None:
        """One tick's work at simulation time ``t``."""
        raise NotImplementedError

    def summary(self, end_t: float) -> dict[str, Any]:
        """The process's summary (the ``SUMMARY`` line's fields)."""
        raise NotImplementedError

    def start_clock(self, session: zenoh.Session, epoch: float | None, speed: float | None,
                    stop: threading.Event) -> SimClock:
        """The shared clock, once declared: :func:`resolve_clock` by default."""
        return resolve_clock(session, self.ns, epoch, speed, stop=stop)

    def schedule(self, session: zenoh.Session, clock: SimClock) -> TickSchedule:
        """The tick schedule: from the first tick not yet past by default."""
        return TickSchedule.from_now(clock, self.dt)

    @property
    def missed_ticks(self) -> int:
        """Ticks the schedule skipped so far (0 before :meth:`run`)."""
        return self.sched.missed if self.sched is not None else 0

    def run(self, conf: zenoh.Config, end_t: float, *, epoch: float | None = None,
            speed: float | None = None, stop: threading.Event | None = None
            ) -> dict[str, Any]:
        """Tick until ``end_t`` (simulated s) or ``stop``; return :meth:`summary`."""
        stop = stop or threading.Event()
        with ExitStack() as stack:
            session = stack.enter_context(open_session(conf))
            self.declare(session, stack)
            clock = self.clock = self.start_clock(session, epoch, speed, stop)
            self.sched = self.schedule(session, clock)
            self.sched.run(end_t, self.tick, stop)
        return self.summary(end_t)


def summary_line(role: str, ident: int | str | None, data: dict[str, Any]) -> str:
    """The final stdout line of a process: ``SUMMARY {"role":..,"id":..,...}``."""
    return SUMMARY_PREFIX + json.dumps({"role": role, "id": ident, **data}, sort_keys=True)


def parse_summary_line(line: str) -> dict[str, Any] | None:
    """Inverse of :func:`summary_line`; None for any other line."""
    if not line.startswith(SUMMARY_PREFIX):
        return None
    try:
        data = json.loads(line[len(SUMMARY_PREFIX):])
    except json.JSONDecodeError:
        return None
    return data if isinstance(data, dict) else None
