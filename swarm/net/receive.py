"""Receive-side bookkeeping: decode-or-drop, drop counters and per-publisher sequence guards.

A receiver never crashes on a bad message: :func:`decode_or_drop` validates it against
the schemas of :mod:`swarm.net.messages` and counts a failure in a :class:`DropCounter`;
:class:`SeqGuard` drops duplicates and samples overtaken by newer ones, without letting a
single forged sequence number silence a publisher. What a receiver does with messages
that are valid but hostile (spoofed ids, sequence jumps, times in the future, positions
at the range limits) is in docs/ARCHITECTURE.md, "Hostile-but-valid messages".
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Hashable
from typing import Any

from swarm.errors import MessageError
from swarm.net.messages import DROP_INVALID, DROP_STALE, Message, decode  # noqa: F401 (doctest)

__all__ = [
    "ARENA_MARGIN_M",
    "DROP_FUTURE",
    "DROP_OUTSIDE",
    "DROP_SPOOFED",
    "FUTURE_TOLERANCE_S",
    "RESYNC_AFTER",
    "SEQ_WINDOW",
    "DropCounter",
    "SeqGuard",
    "decode_or_drop",
    "outside",
    "positions_of",
]

DROP_SPOOFED = "spoofed"
"""DropCounter reason: the id in the body is not the robot id of the key it came on."""
DROP_FUTURE = "future"
"""DropCounter reason: the message's ``t`` is ahead of the receiver's clock by more than
:data:`FUTURE_TOLERANCE_S`."""
DROP_OUTSIDE = "outside"
"""DropCounter reason: a position of the message is outside the arena (the scenario's
tank grown by :data:`ARENA_MARGIN_M`): valid for the schema, impossible in the pool."""
ARENA_MARGIN_M = 1.0
"""m a position may lie outside the tank (estimation noise is centimetres)."""
FUTURE_TOLERANCE_S = 1.0
"""Simulated s a message's ``t`` may be ahead of the receiver's clock (a physics step,
scheduling and clock skew between hosts are far less)."""
SEQ_WINDOW = 1024
"""Default :class:`SeqGuard` window: accepted sequence numbers remembered per source."""
RESYNC_AFTER = 3
"""Default run of refused, increasing samples after which a :class:`SeqGuard` follows them."""


def decode_or_drop(
    payload: Any,
    expected_kind: str | None,
    drops: DropCounter,
    *,
    klass: str | None = None,
) -> Message | None:
    """:func:`decode`, or count the payload as dropped and return None.

    Parameters
    ----------
    payload, expected_kind
        As for :func:`decode`.
    drops : DropCounter
        Counts a failure as ``(klass, DROP_INVALID)``.
    klass : str, optional
        Class to count under (default: ``expected_kind``, else ``"unknown"``).
    """
    try:
        return decode(payload, expected_kind)
    except MessageError:
        drops.count(klass or expected_kind or "unknown", DROP_INVALID)
        return None


def positions_of(msg: Message) -> list[tuple[float, float, float]]:
    """The positions a message claims: a state's ``p``, a camera fix's ``p`` and its
    neighbours', every robot of a truth, a telemetry's ``p_hat`` (a command has none).

    Examples
    --------
    >>> from swarm.net.messages import Command
    >>> positions_of(Command(1, 1, 0.0, (0.0, 0.0, 0.0)))
    []
    """
    kind = msg.KIND  # type: ignore[attr-defined]
    if kind == "state" or kind == "camera":
        out = [msg.p]  # type: ignore[attr-defined]
        if kind == "camera":
            out += [(x, y, z) for _i, x, y, z in msg.near]  # type: ignore[attr-defined]
        return out
    if kind == "truth":
        return list(msg.p)  # type: ignore[attr-defined]
    if kind == "telemetry":
        return [msg.p_hat]  # type: ignore[attr-defined]
    return []


def outside(msg: Message, arena: tuple[tuple[float, ...], tuple[float, ...]],
            margin: float = ARENA_MARGIN_M) -> bool:
    """Whether any position of ``msg`` (:func:`positions_of`) lies outside the box
    ``arena = (lo, hi)`` grown by ``margin`` on every side.

    Examples
    --------
    >>> from swarm.net.messages import RobotState
    >>> box = ((-2.0, -1.6, -0.5), (2.0, 1.6, 0.5))
    >>> state = RobotState(1, 1, 0.0, (2.9, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0, 0)
    >>> outside(state, box), outside(state, box, margin=0.5)
    (False, True)
    """
    lo, hi = arena
    for p in positions_of(msg):
        for k in range(3):
            if not lo[k] - margin <= p[k] <= hi[k] + margin:
                return True
    return False


class DropCounter:
    """Counts dropped messages per class and per reason. Thread-safe.

    Examples
    --------
    >>> drops = DropCounter()
    >>> drops.count("state", DROP_STALE)
    >>> drops.as_dict()
    {'state.stale': 1}
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[tuple[str, str], int] = {}

    def count(self, klass: str, reason: str, n: int = 1) -> None:
        """Add ``n`` drops of class ``klass`` (``"state"``...) for ``reason``."""
        key = (klass, reason)
        with self._lock:
            self._counts[key] = self._counts.get(key, 0) + n

    @property
    def total(self) -> int:
        """All drops."""
        with self._lock:
            return sum(self._counts.values())

    def get(self, klass: str, reason: str) -> int:
        """Drops of one class for one reason."""
        with self._lock:
            return self._counts.get((klass, reason), 0)

    def by_class(self) -> dict[str, int]:
        """Drops per class, all reasons summed."""
        out: dict[str, int] = {}
        with self._lock:
            for (klass, _reason), n in self._counts.items():
                out[klass] = out.get(klass, 0) + n
        return out

    def by_reason(self) -> dict[str, int]:
        """Drops per reason, all classes summed."""
        out: dict[str, int] = {}
        with self._lock:
            for (_klass, reason), n in self._counts.items():
                out[reason] = out.get(reason, 0) + n
        return out

    def as_dict(self) -> dict[str, int]:
        """``{"<class>.<reason>": n}``, sorted; the form of :attr:`Telemetry.dropped`."""
        with self._lock:
            items = sorted(self._counts.items())
        return {f"{k}.{r}": n for (k, r), n in items}

    def __repr__(self) -> str:
        return f"DropCounter({self.as_dict()})"


class SeqGuard:
    """Per-publisher sequence numbers: drop duplicates and overtaken samples, and never let
    one message silence a publisher.

    A publisher numbers its messages 1 by 1 from the wall clock in µs
    (:class:`swarm.net.node.SeqCounter`), so a restarted publisher jumps forward. The
    rule, per ``source`` (docs/ARCHITECTURE.md, "Hostile-but-valid messages"):

    1. the first ``seq`` of a source, and any ``seq`` greater than the last accepted one,
       is accepted, however far it jumps (a restart jumps by millions);
    2. anything else is dropped: a ``seq`` among the last ``window`` accepted ones (a
       duplicate), any other ``seq <= last`` (a sample overtaken by a newer one, or the
       publisher's real stream below a forged ``last``), unless

       a. its time ``t`` is given and later than that of the last accepted sample (an
          overtaken sample or a copy is never newer: this is the real stream going on),
          or
       b. it extends a run of refused samples, each greater than the previous one (a
          duplicate may extend a run, never start one), to ``resync_after`` samples (the
          steps may be large: camera fixes are numbered by their frame's wall time in µs);

       then the guard resynchronises on it: ``last = seq``, it is accepted, what was
       accepted above it is forgotten (so the real stream is not refused as a duplicate
       when it reaches a forged number), and it is counted in :attr:`resyncs`.

    So a single forged message (say ``seq = 9·10^18``, valid in the schema) costs the
    real publisher at most ``resync_after - 1`` messages, and none once the real stream's
    ``t`` passes the forged one's; each further forged message at most as many again: a
    stream can only be silenced by forging continuously, which access control
    (``swarm launch --secure``) must prevent. Pass ``t`` only once it is known not to be
    in the future (:class:`swarm.net.node.Inbox` checks it against its clock first):
    else one forged ``t`` would hold rule 2a off. Thread-safe.

    Parameters
    ----------
    window : int
        Accepted sequence numbers remembered per source (duplicates detected).
    resync_after : int
        Length of the run of overtaken samples that resynchronises (>= 1; 1 would accept
        every overtaken sample).

    Examples
    --------
    Without times: rule 2b.

    >>> guard = SeqGuard(resync_after=3)
    >>> [guard.accept("r1", s) for s in (10, 11, 9 * 10**18, 12, 13, 14, 15)]
    [True, True, True, False, False, True, True]
    >>> guard.resyncs
    {'r1': 1}

    With times: a forged copy of the state of t = 1.0 costs nothing (rule 2a).

    >>> guard = SeqGuard()
    >>> [guard.accept("r1", s, t) for s, t in ((10, 1.0), (9 * 10**18, 1.0), (11, 1.5))]
    [True, True, True]
    """

    def __init__(self, window: int = SEQ_WINDOW, resync_after: int = RESYNC_AFTER) -> None:
        if window < 1 or resync_after < 1:
            raise ValueError(f"SeqGuard: window and resync_after must be >= 1, "
                             f"got {window} and {resync_after}")
        self.window = window
        self.resync_after = resync_after
        self._lock = threading.Lock()
        self._streams: dict[Hashable, _Stream] = {}
        self.resyncs: dict[Hashable, int] = {}
        """Resynchronisations per source (rule 2a or 2b)."""

    def accept(self, source: Hashable, seq: int, t: float | None = None) -> bool:
        """Record ``seq`` (of time ``t``, if given) for ``source`` if it is new (rule
        above); return whether it is."""
        with self._lock:
            st = self._streams.get(source)
            if st is None:
                self._streams[source] = _Stream(seq, t, self.window)
                return True
            dup = seq in st.seen
            if seq > st.last and not dup:
                st.take(seq, t)
                return True
            # a duplicate, an overtaken sample, or the real stream under a forged `last`
            extends = st.run_len > 0 and st.run_last < seq
            if extends:
                st.run_len += 1
                st.run_last = seq
            elif not dup:                             # a duplicate never starts a run
                st.run_len = 1
                st.run_last = seq
            newer = t is not None and st.last_t is not None and t > st.last_t
            if not newer and not ((extends or not dup) and st.run_len >= self.resync_after):
                return False
            st.resync(seq, t)
            self.resyncs[source] = self.resyncs.get(source, 0) + 1
            return True

    def last(self, source: Hashable) -> int | None:
        """Last accepted sequence number of ``source`` (None if none)."""
        with self._lock:
            st = self._streams.get(source)
            return None if st is None else st.last

    def reset(self, source: Hashable | None = None) -> None:
        """Forget ``source`` (a restarted publisher), or every source if None."""
        with self._lock:
            if source is None:
                self._streams.clear()
            else:
                self._streams.pop(source, None)

    def __len__(self) -> int:
        with self._lock:
            return len(self._streams)


class _Stream:
    """One source's state in a :class:`SeqGuard`."""

    __slots__ = ("last", "last_t", "order", "run_last", "run_len", "seen")

    def __init__(self, seq: int, t: float | None, window: int) -> None:
        self.order: deque[int] = deque(maxlen=window)
        self.seen: set[int] = set()
        self.run_last = 0
        self.run_len = 0
        self.last = seq
        self.last_t = t
        self._remember(seq)

    def take(self, seq: int, t: float | None) -> None:
        """Accept ``seq``: it is the last, and the run of refused samples ends."""
        self.last = seq
        self.last_t = t
        self.run_len = 0
        self._remember(seq)

    def resync(self, seq: int, t: float | None) -> None:
        """Accept ``seq`` below or at ``last``: what was accepted above it is forgotten
        (it was forged), so the real stream is not refused when it gets there."""
        kept = [s for s in self.order if s < seq]
        self.order = deque(kept, maxlen=self.order.maxlen)
        self.seen = set(kept)
        self.take(seq, t)

    def _remember(self, seq: int) -> None:
        if len(self.order) == self.order.maxlen:
            self.seen.discard(self.order[0])
        self.order.append(seq)
        self.seen.add(seq)
