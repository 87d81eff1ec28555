"""The keep-alive rule shared by the robot processes and the leader
(``swarm/net/keepalive.py``). Each test names the mutation it kills."""

from __future__ import annotations

import math

import pytest

from swarm.net.keepalive import KeepAlive


def test_due_after_exactly_the_period_of_silence_and_counted_from_the_last_send() -> None:
    """Kills: ``>`` for ``>=`` (one tick late at a period that is a multiple of the
    tick), silence counted from the event instead of the last re-send, a keep-alive
    before anything was sent."""
    k = KeepAlive(1.0)
    assert not k.due(100.0)                       # nothing to repeat yet
    k.event(2.0, ("a",))
    assert not k.due(2.999) and k.due(3.0)
    k.resent(3.0)
    assert not k.due(3.5) and k.due(4.0)
    k.event(4.2, ("b",))                          # a new event restarts the silence
    assert not k.due(5.1) and k.due(5.2) and k.fields == ("b",)


def test_zero_period_never_resends_and_bad_periods_are_refused() -> None:
    """Kills: ``every_s > 0`` dropped (0 would re-send every tick), a negative or
    infinite period accepted."""
    k = KeepAlive(0.0)
    k.event(0.0, ("a",))
    assert not k.due(1e9)
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="keep-alive period"):
            KeepAlive(bad)
