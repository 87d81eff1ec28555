"""swarm.net.tally: the one messages/bytes tally and the one sliding-window rate of the
wire monitor, the recorder, the replayer and the dashboard."""

from __future__ import annotations

import pytest

from swarm.net import keys
from swarm.net.tally import RateWindow, Tally


def test_tally_counts_and_orders_classes_for_display():
    """Kills: counting bytes as messages (or the reverse), a total that drops a class,
    and an ``as_dict`` in first-seen order instead of ``keys.CLASSES`` order."""
    t = Tally()
    t.add("other", 7)
    t.add("truth", 400)
    t.add("state", 100)
    t.add("state", 96)
    t.add("custom", 1)
    assert t.get("state") == (2, 196)
    assert t.msgs("truth") == 1
    assert t.get("cmd") == (0, 0) and "cmd" not in t
    assert t.total() == (5, 604)
    assert list(t.as_dict()) == ["state", "truth", "other", "custom"]
    assert t.as_dict()["state"] == {"msgs": 2, "bytes": 196}


def test_tally_zeros_update_and_clear():
    """Kills: ``zeros`` that overwrite counted classes, an ``update`` that adds one message
    per class instead of the other tally's count, a ``clear`` that keeps counts."""
    a, b = Tally(), Tally()
    a.add("cmd", 20)
    b.add("cmd", 30, msgs=3)
    b.add("camera", 50)
    a.update(b)
    assert a.as_dict(zeros=keys.DATA_CLASSES) == {
        "state": {"msgs": 0, "bytes": 0},
        "cmd": {"msgs": 4, "bytes": 50},
        "telemetry": {"msgs": 0, "bytes": 0},
        "camera": {"msgs": 1, "bytes": 50},
        "truth": {"msgs": 0, "bytes": 0},
    }
    a.clear()
    assert len(a) == 0 and a.total() == (0, 0)


def test_rate_window_start_given_counts_from_it():
    """Kills: a window that ignores ``start`` (rates over the time since the first
    message: 5 msgs in 0.1 s would read 50/s, not 5 msgs over 0.5 s = 10/s)."""
    w = RateWindow(window=10.0, bucket=0.1, start=100.0)
    assert w.rates(100.2) == {}
    for _ in range(5):
        w.add("state", 10, 100.5)
    assert w.rates(100.5) == {"state": pytest.approx((10.0, 100.0))}
    w.restart(200.0)
    assert w.rates(200.5) == {}
    assert w.start == 200.0


def test_rate_window_divides_by_the_window_once_full():
    """Kills: an off-by-one in pruning (a slot too many or too few in the window) and a
    span not capped at the window."""
    w = RateWindow(window=1.0, bucket=0.1)
    for k in range(30):                         # 10 Hz for 3 s, one per bucket
        w.add("cmd", 2, 10.0 + 0.1 * k + 0.01)
    assert w.rates(12.95)["cmd"] == pytest.approx((10.0, 20.0))
    with pytest.raises(ValueError, match="bucket"):
        RateWindow(window=1.0, bucket=0.0)


def test_classify_is_parse_remembered():
    """Kills: a cache that answers one key's class for another (keyed on the wrong
    thing), and a classify that parses differently from keys.parse."""
    seen = ["swarm/a/robot/1/state", "swarm/a/camera/2", "swarm/a/alive/robot/3",
            "swarm/a/robot/07/state", "elsewhere"]
    for key in seen * 2:
        assert keys.classify(key) == keys.parse(key)
    assert keys.classify("swarm/a/robot/1/cmd").klass == "cmd"
    assert keys.classify.cache_info().hits >= len(seen)
