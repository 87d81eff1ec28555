"""Receive-side bookkeeping: decode-or-drop, drop counters and per-publisher sequence guards.

A receiver never crashes on a bad message: :func:`decode_or_drop` validates it against
the schemas of :mod:`swarm.net.messages` and counts a failure in a :class:`DropCounter`;
:class:`SeqGuard` drops duplicates and samples overtaken by newer ones.
"""

from __future__ import annotations

import threading
from collections.abc import Hashable
from typing import Any

from swarm.errors import MessageError
from swarm.net.messages import DROP_INVALID, DROP_STALE, Message, decode  # noqa: F401 (doctest)

__all__ = ["DropCounter", "SeqGuard", "decode_or_drop"]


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
    """Per-publisher last sequence number: drop duplicate and reordered samples.

    ``accept(source, seq)`` is True for the first sequence number seen from ``source``
    and for every one greater than the last accepted; False for ``seq <= last`` (a
    duplicate or a sample overtaken by a newer one). A publisher that restarts (its
    liveliness token went away and came back) starts again from 0 or 1: call
    :meth:`reset` for it. Thread-safe.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._last: dict[Hashable, int] = {}

    def accept(self, source: Hashable, seq: int) -> bool:
        """Record ``seq`` for ``source`` if it is new; return whether it is."""
        with self._lock:
            last = self._last.get(source)
            if last is not None and seq <= last:
                return False
            self._last[source] = seq
            return True

    def last(self, source: Hashable) -> int | None:
        """Last accepted sequence number of ``source`` (None if none)."""
        with self._lock:
            return self._last.get(source)

    def reset(self, source: Hashable | None = None) -> None:
        """Forget ``source`` (a restarted publisher), or every source if None."""
        with self._lock:
            if source is None:
                self._last.clear()
            else:
                self._last.pop(source, None)

    def __len__(self) -> int:
        with self._lock:
            return len(self._last)
