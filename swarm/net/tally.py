"""Counting what goes on the wire: messages and bytes per key class, and their rates.

Pure bookkeeping (no Zenoh, no clock, no I/O), shared by every tool that counts traffic:
the wire monitor (:mod:`swarm.ops.wire`), the recorder and the replayer
(:mod:`swarm.ops.recording`) and the live dashboard (:mod:`dashboards.model`).

* :class:`Tally` -- messages and payload bytes per key class (the classes of
  :func:`swarm.net.keys.parse`), summed since it was made.
* :class:`RateWindow` -- the same counts over a sliding window of ``window`` seconds,
  kept in ``bucket``-second slots; :meth:`RateWindow.rates` divides them by the time
  they span.

Examples
--------
>>> t = Tally()
>>> t.add("cmd", 20); t.add("state", 100); t.add("state", 96)
>>> t.get("state"), t.total()
((2, 196), (3, 216))
>>> t.as_dict(zeros=("state", "telemetry"))
{'state': {'msgs': 2, 'bytes': 196}, 'cmd': {'msgs': 1, 'bytes': 20}, \
'telemetry': {'msgs': 0, 'bytes': 0}}
>>> w = RateWindow(window=1.0, bucket=0.5)
>>> for k in range(4):
...     w.add("truth", 10, 10.0 + 0.25 * k)
>>> w.rates(11.0)     # the two messages of [10.5, 11.0) left; 1 s elapsed
{'truth': (2.0, 20.0)}
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator

from swarm.net import keys

__all__ = ["RATE_BUCKET_S", "RATE_WINDOW_S", "RateWindow", "Tally"]

RATE_WINDOW_S = 2.0   # s, default width of the sliding window of :class:`RateWindow`
RATE_BUCKET_S = 0.1   # s, its default resolution

_ORDER = {k: i for i, k in enumerate(keys.CLASSES)}


class Tally:
    """Messages and payload bytes per key class.

    Classes are any strings (normally :data:`swarm.net.keys.CLASSES`); a class appears
    once a message of it was counted. :meth:`as_dict` lists them in the display order of
    :data:`swarm.net.keys.CLASSES`, then any other class in the order first seen.
    """

    __slots__ = ("_counts",)

    def __init__(self) -> None:
        self._counts: dict[str, list[int]] = {}   # class -> [msgs, bytes]

    def add(self, klass: str, nbytes: int, msgs: int = 1) -> None:
        """Count ``msgs`` messages (default one) of ``nbytes`` bytes in all, of ``klass``."""
        c = self._counts.get(klass)
        if c is None:
            c = self._counts[klass] = [0, 0]
        c[0] += msgs
        c[1] += nbytes

    def update(self, other: Tally) -> None:
        """Add every count of ``other`` to this one."""
        for klass, (m, b) in other._counts.items():
            self.add(klass, b, m)

    def clear(self) -> None:
        """Forget every count."""
        self._counts.clear()

    def get(self, klass: str) -> tuple[int, int]:
        """``(msgs, bytes)`` of one class (zeros for a class never seen)."""
        m, b = self._counts.get(klass, (0, 0))
        return m, b

    def msgs(self, klass: str) -> int:
        """Messages of one class."""
        return self.get(klass)[0]

    def total(self, classes: Iterable[str] | None = None) -> tuple[int, int]:
        """``(msgs, bytes)`` of every class together, or of the given ``classes``."""
        counts = (self._counts.values() if classes is None
                  else [self._counts[k] for k in classes if k in self._counts])
        return sum(c[0] for c in counts), sum(c[1] for c in counts)

    def __contains__(self, klass: object) -> bool:
        return klass in self._counts

    def __iter__(self) -> Iterator[str]:
        """The classes seen, in the order first seen."""
        return iter(self._counts)

    def __len__(self) -> int:
        return len(self._counts)

    def __repr__(self) -> str:
        return f"Tally({self.as_dict()!r})"

    def as_dict(self, zeros: Iterable[str] = ()) -> dict[str, dict[str, int]]:
        """``{class: {"msgs": n, "bytes": n}}``, in display order (see the class).

        Parameters
        ----------
        zeros : iterable of str
            Classes listed even when nothing of them was counted (with zeros).
        """
        names = dict.fromkeys(self._counts)
        names.update(dict.fromkeys(zeros))
        out: dict[str, dict[str, int]] = {}
        for k in sorted(names, key=lambda k: _ORDER.get(k, len(_ORDER))):  # stable sort
            m, b = self.get(k)
            out[k] = {"msgs": m, "bytes": b}
        return out


class RateWindow:
    """Messages and bytes per class over the last ``window`` s, in ``bucket`` s slots.

    Feed it with :meth:`add` in non-decreasing ``now``; ask :meth:`rates`. Times are the
    caller's clock (seconds, e.g. ``time.monotonic()``): the window has none of its own.

    Parameters
    ----------
    window, bucket : float
        Width and resolution (s) of the window, ``0 < bucket <= window``.
    start : float, optional
        When counting started (for the rates at the start, see :meth:`rates`); default
        the time of the first message.

    Raises
    ------
    ValueError
        Unless ``0 < bucket <= window``.
    """

    def __init__(self, window: float = RATE_WINDOW_S, bucket: float = RATE_BUCKET_S, *,
                 start: float | None = None) -> None:
        if not (0 < bucket <= window):
            raise ValueError(f"expected 0 < bucket <= window, got bucket={bucket}, "
                             f"window={window}")
        self.window = window
        self.bucket = bucket
        self.start = start
        self._slots: deque[tuple[int, Tally]] = deque()

    def restart(self, start: float | None = None) -> None:
        """Forget every slot; counting starts (again) at ``start``, default the next
        message."""
        self.start = start
        self._slots.clear()

    def add(self, klass: str, nbytes: int, now: float) -> None:
        """Count one message of ``nbytes`` bytes of class ``klass`` at ``now``."""
        if self.start is None:
            self.start = now
        idx = int(now // self.bucket)
        if not self._slots or self._slots[-1][0] != idx:
            self._slots.append((idx, Tally()))
            self._prune(idx)
        self._slots[-1][1].add(klass, nbytes)

    def _prune(self, idx: int) -> None:
        oldest = idx - int(round(self.window / self.bucket)) + 1
        while self._slots and self._slots[0][0] < oldest:
            self._slots.popleft()

    def rates(self, now: float) -> dict[str, tuple[float, float]]:
        """``{class: (msgs/s, bytes/s)}`` over the window ending at ``now``.

        The counts of the slots still in the window are divided by the window's width;
        until a whole window has passed since :attr:`start`, by the time elapsed (at
        least one bucket) instead, so that the rates are not underestimated. Empty
        before the first message and once every slot has slid out.
        """
        if self.start is None:
            return {}
        self._prune(int(now // self.bucket))
        span = max(self.bucket, min(self.window, now - self.start))
        sums = Tally()
        for _idx, slot in self._slots:
            sums.update(slot)
        out: dict[str, tuple[float, float]] = {}
        for k in sums:
            m, b = sums.get(k)
            out[k] = (m / span, b / span)
        return out
