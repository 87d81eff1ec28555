"""Fault injection for reliability tests and what-if runs (issue 6).

:class:`LossInjector` drops incoming samples of chosen classes at random before they are
decoded, as a lossy link would: the receive-side injector used where network namespaces
with ``tc netem`` are not available. It is seeded, so a run is reproducible, and it
counts what it dropped so a test can tell injected loss from the runtime's own drops.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable

import numpy as np

from swarm.errors import ConfigError

__all__ = ["LossInjector"]


class LossInjector:
    """Drop a fraction ``p`` of the samples of the given classes.

    Parameters
    ----------
    p : float
        Loss probability in [0, 1).
    classes : iterable of str
        Message kinds affected (e.g. ``{"state"}``).
    seed : int
    """

    def __init__(self, p: float, classes: Iterable[str] = ("state",), seed: int = 0) -> None:
        if not 0.0 <= p < 1.0:
            raise ConfigError(f"loss probability: expected 0 <= p < 1, got {p}")
        self.p = p
        self.classes = frozenset(classes)
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()
        self.dropped = 0
        self.passed = 0

    def drop(self, klass: str) -> bool:
        """Whether to drop the next sample of class ``klass`` (and count it)."""
        if self.p == 0.0 or klass not in self.classes:
            return False
        with self._lock:
            if self._rng.random() < self.p:
                self.dropped += 1
                return True
            self.passed += 1
            return False
