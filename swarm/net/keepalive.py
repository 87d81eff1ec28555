"""When a silent publisher re-sends its last state: the keep-alive rule, pure.

An event-triggered robot (or the virtual leader) may stay silent for a long time; if a
receiver lost its last state, it extrapolates an old one until the next event. With a
keep-alive period ``S`` (``--keepalive S``, docs/RELIABILITY.md) the publisher re-sends
its last event's state *as it was* (same ``t``, ``p``, ``u``, plan: the receivers'
extrapolation does not change) under a new sequence number after ``S`` simulated
seconds with nothing sent. The robot processes and the leader's share this rule.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["KeepAlive"]


class KeepAlive:
    """The last event's state fields, and when to send them again.

    Parameters
    ----------
    every_s : float
        Longest silence, simulated s (0: never re-send).

    Examples
    --------
    >>> k = KeepAlive(2.0)
    >>> k.due(5.0)                  # nothing sent yet: nothing to repeat
    False
    >>> k.event(1.0, ("state", 1))
    >>> k.due(2.9), k.due(3.0)
    (False, True)
    >>> k.resent(3.0); k.due(4.9)
    False
    """

    def __init__(self, every_s: float) -> None:
        if not (every_s >= 0 and math.isfinite(every_s)):
            raise ValueError(f"keep-alive period: expected a finite value >= 0, got {every_s}")
        self.every_s = every_s
        self.fields: tuple[Any, ...] | None = None
        self.last_sent_t = -math.inf

    def event(self, t: float, fields: tuple[Any, ...]) -> None:
        """A state was sent at an event at ``t``: remember its fields."""
        self.fields = fields
        self.last_sent_t = t

    def due(self, t: float) -> bool:
        """Re-send now: keep-alives on, a state to repeat, ``every_s`` of silence."""
        return (self.every_s > 0 and self.fields is not None
                and t - self.last_sent_t >= self.every_s)

    def resent(self, t: float) -> None:
        """The last state was sent again at ``t``."""
        self.last_sent_t = t
