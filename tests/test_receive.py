"""The receive side: DropCounter, SeqGuard and the Inbox's hostile-message rules.

The rules are in docs/ARCHITECTURE.md, "Hostile-but-valid messages"; each test names
the mutation of swarm/net/receive.py or swarm/net/node.py it kills.
"""

from __future__ import annotations

import sys
import threading
from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm.net import receive as r
from swarm.net.messages import (
    MAX_COUNT,
    POS_MAX,
    CameraFix,
    Command,
    RobotState,
    Telemetry,
    Truth,
)
from swarm.net.node import Inbox

TANK = ((-2.0, -1.6, -0.5), (2.0, 1.6, 0.5))


def state(rid: int = 1, seq: int = 1, t: float = 1.0, p=(0.0, 0.0, 0.0)) -> RobotState:
    return RobotState(rid, seq, t, p, (0.0, 0.0, 0.0), 0.0, 0.0, 0, 0)


def sample(key: str, msg) -> SimpleNamespace:
    """What a subscriber callback reads of a zenoh.Sample: its key and its payload."""
    return SimpleNamespace(key_expr=key, payload=msg.encode() if hasattr(msg, "encode")
                           else msg)


# -- DropCounter -------------------------------------------------------------------------

class _PyHashStr(str):
    """A str whose hash and equality run Python code, as a str subclass may: a thread
    switch can then fall between the dict read and the dict write of ``count``. (With
    plain str keys CPython runs that read-modify-write without a switch point, so no
    test on them can tell a lock from none; a free-threaded build has no such luck.)"""

    def __hash__(self) -> int:
        return str.__hash__(self)

    def __eq__(self, other: object) -> bool:
        return str.__eq__(self, other)


def test_drop_counter_is_thread_safe() -> None:
    """Kills: ``count`` without its lock. Four threads count 2,000 drops each under one
    key whose hash runs Python code, with a 10 µs switch interval; without the lock
    updates are lost in ~9 of 10 trials (measured), so 10 trials in a row all exact
    would pass by chance with probability ~1e-10."""
    key = _PyHashStr("state")
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    try:
        for _trial in range(10):
            drops = r.DropCounter()

            def work(drops: r.DropCounter = drops) -> None:
                for _ in range(2000):
                    drops.count(key, r.DROP_STALE)

            threads = [threading.Thread(target=work) for _ in range(4)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            assert drops.get("state", r.DROP_STALE) == 8000
            assert drops.total == 8000
    finally:
        sys.setswitchinterval(old)


def test_drop_counter_views() -> None:
    """Kills: ``by_class``/``by_reason`` summing the wrong part of the key, ``count``
    ignoring ``n``, ``as_dict`` unsorted or joined with another separator."""
    drops = r.DropCounter()
    drops.count("state", "stale", 2)
    drops.count("state", "invalid")
    drops.count("cmd", "invalid", 5)
    assert drops.total == 8
    assert drops.by_class() == {"state": 3, "cmd": 5}
    assert drops.by_reason() == {"stale": 2, "invalid": 6}
    assert list(drops.as_dict().items()) == [("cmd.invalid", 5), ("state.invalid", 1),
                                             ("state.stale", 2)]
    assert drops.get("cmd", "stale") == 0
    assert "state.stale" in repr(drops)


# -- SeqGuard ----------------------------------------------------------------------------

def test_seq_guard_rules() -> None:
    """Kills: accepting a duplicate, accepting one overtaken sample, refusing a forward
    jump (a restart), counting a resync that did not happen."""
    g = r.SeqGuard()
    assert g.accept("a", 100) and g.last("a") == 100
    assert not g.accept("a", 100)                    # duplicate
    assert g.accept("a", 105)                        # a gap: lost samples
    assert not g.accept("a", 103)                    # overtaken
    assert g.accept("a", 10**15)                     # a restarted publisher jumps forward
    assert g.accept("b", 1) and len(g) == 2          # sources are independent
    assert g.resyncs == {}
    g.reset("a")
    assert g.last("a") is None and g.accept("a", 1)
    g.reset()
    assert len(g) == 0


def test_seq_guard_resyncs_after_a_run_of_refused_samples() -> None:
    """Kills: a resync after fewer or more than ``resync_after`` samples, a run broken by
    a large step (camera fixes step by 50 000) or going on across a decrease, a resync
    that leaves ``last`` where it was."""
    g = r.SeqGuard(window=10, resync_after=3)
    assert g.accept("a", 50) and g.accept("a", 10**18)   # the forged jump
    assert [g.accept("a", s) for s in (51, 52)] == [False, False]
    assert g.accept("a", 53) and g.last("a") == 53       # the third: resync
    assert g.resyncs == {"a": 1}
    assert g.accept("a", 54)                             # and the stream goes on
    # forgotten at the resync: replayed, it is accepted once more, like any forged one
    assert g.accept("a", 10**18)
    # a run may take large steps (camera fixes are numbered in µs of their frame)
    g2 = r.SeqGuard(window=10, resync_after=3)
    assert g2.accept("a", 10**9)
    assert [g2.accept("a", s) for s in (50_000, 100_000)] == [False, False]
    assert g2.accept("a", 150_000)
    # and is broken by a decrease
    g3 = r.SeqGuard(window=10, resync_after=3)
    assert g3.accept("a", 1000)
    assert [g3.accept("a", s) for s in (5, 6, 4, 5)] == [False, False, False, False]
    assert g3.accept("a", 6)                             # 4, 5, 6 (6 was never accepted)
    assert g3.resyncs == {"a": 1}


def test_seq_guard_resyncs_at_once_on_a_newer_time() -> None:
    """Kills: rule 2a missing (a real sample newer than the forged one refused), or
    applied to a sample that is not newer (equal ``t``: a keep-alive, an overtaken one)."""
    g = r.SeqGuard()
    assert g.accept("a", 10, 1.0) and g.accept("a", 9 * 10**18, 1.0)
    assert not g.accept("a", 11, 1.0)                # same t: no evidence, refused
    assert g.accept("a", 12, 1.5) and g.last("a") == 12
    assert g.resyncs == {"a": 1}
    assert not g.accept("a", 11, 1.2)                # older than 12's t: overtaken
    # without times only the run can resync
    g2 = r.SeqGuard()
    assert g2.accept("a", 10) and g2.accept("a", 9 * 10**18)
    assert not g2.accept("a", 11)


def test_seq_guard_forgets_what_it_accepted_above_a_resync() -> None:
    """Kills: a resync that keeps the forged numbers (the real stream is then refused as
    a duplicate when it reaches one), a duplicate that cannot extend a run, a duplicate
    that starts one (a late copy of old samples would resync backwards)."""
    g = r.SeqGuard(resync_after=3)
    assert g.accept("a", 10) and g.accept("a", 13)          # forged: 13, just ahead
    assert [g.accept("a", s) for s in (11, 12)] == [False, False]
    assert g.accept("a", 13)                                # the real 13 extends the run
    assert g.accept("a", 14) and g.resyncs == {"a": 1}
    g = r.SeqGuard(resync_after=3)
    assert g.accept("a", 10) and g.accept("a", 20)          # forged: 20
    assert [g.accept("a", s) for s in (11, 12, 13)] == [False, False, True]
    assert all(g.accept("a", s) for s in range(14, 25))     # 20 again: real this time
    g = r.SeqGuard(resync_after=3)
    for s in range(1, 6):
        assert g.accept("a", s)
    assert [g.accept("a", s) for s in (3, 4, 5)] == [False, False, False]   # late copies
    assert g.last("a") == 5 and g.resyncs == {}
    g = r.SeqGuard()                                        # a copy newer in t: the real one
    assert g.accept("a", 10, 1.0) and g.accept("a", 11, 1.0)
    assert g.accept("a", 11, 1.5) and g.resyncs == {"a": 1}


def test_seq_guard_window_bounds_the_duplicates_remembered() -> None:
    """Kills: ``seen`` not pruned with the window (memory grows without bound), or
    pruned of the wrong end."""
    g = r.SeqGuard(window=4, resync_after=1)
    for s in range(1, 11):
        assert g.accept("a", s)
    st_ = g._streams["a"]
    assert sorted(st_.seen) == [7, 8, 9, 10] and len(st_.order) == 4
    assert not g.accept("a", 10)                     # remembered: a duplicate
    assert g.accept("a", 6)                          # forgotten; resync_after=1 takes it


def test_seq_guard_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError, match="window"):
        r.SeqGuard(window=0)
    with pytest.raises(ValueError, match="resync_after"):
        r.SeqGuard(resync_after=0)


@settings(max_examples=200, deadline=None)
@given(start=st.integers(0, 2**62), n_before=st.integers(1, 20),
       forged=st.integers(0, MAX_COUNT), n_after=st.integers(1, 40),
       with_t=st.booleans())
def test_one_forged_seq_costs_at_most_resync_after_minus_one(
        start: int, n_before: int, forged: int, n_after: int, with_t: bool) -> None:
    """Property: whatever the forged sequence number and wherever it falls in a real
    stream (seq start, start+1, ..., t increasing), the real samples after it are all
    accepted but at most ``RESYNC_AFTER - 1`` of them, and none if their times are
    given. Kills the old rule (a forged ``last`` refused the stream for ever)."""
    g = r.SeqGuard()
    seqs = [start + k for k in range(n_before + n_after)]
    times = [0.1 * k for k in range(len(seqs))]
    tt = (lambda k: times[k]) if with_t else (lambda k: None)
    for k in range(n_before):
        assert g.accept("a", seqs[k], tt(k))
    g.accept("a", forged, tt(n_before - 1))          # a copy of the last, with a new seq
    refused = [s for k, s in enumerate(seqs[n_before:], n_before)
               if not g.accept("a", s, tt(k))]
    assert len(refused) <= (0 if with_t else r.RESYNC_AFTER - 1)
    if refused:
        assert refused == seqs[n_before:n_before + len(refused)]   # only the first ones


# -- Inbox -------------------------------------------------------------------------------

def test_inbox_drops_a_spoofed_id() -> None:
    """Kills: the key/body id check removed (robot 3's state stored from robot 1's key),
    or compared with the wrong id."""
    inbox = Inbox()
    cb = inbox.handler("state")
    cb(sample("swarm/n/robot/1/state", state(rid=3)))
    assert inbox.get("state", 3) is None
    assert inbox.drops.as_dict() == {"state.spoofed": 1}
    cb(sample("swarm/n/robot/1/state", state(rid=1)))
    assert inbox.get("state", 1) == state(rid=1)
    # a message without an id (truth) on its id-less key is fine; one with an id on an
    # id-less key is not
    tcb = inbox.handler("truth")
    tcb(sample("swarm/n/sim/truth", Truth(1, 1.0, (1,), ((0.0, 0.0, 0.0),),
                                          ((0.0, 0.0, 0.0),), 0, 1.0)))
    assert inbox.get("truth") is not None
    ccb = inbox.handler("cmd")
    ccb(sample("swarm/n/sim/truth", Command(1, 1, 1.0, (0.0, 0.0, 0.0))))
    assert inbox.drops.get("cmd", r.DROP_SPOOFED) == 1


def test_inbox_drops_the_future_only_with_a_clock() -> None:
    """Kills: the future check removed, ``>`` → ``>=`` on the tolerance, the tolerance
    ignored, the check made without a clock."""
    inbox = Inbox(future_s=1.0)
    cb = inbox.handler("state")
    cb(sample("swarm/n/robot/1/state", state(seq=1, t=1e6)))    # no clock yet: accepted
    assert inbox.get("state", 1).t == 1e6
    inbox.now = lambda: 10.0
    cb(sample("swarm/n/robot/1/state", state(seq=2, t=11.5)))
    assert inbox.drops.as_dict() == {"state.future": 1}
    cb(sample("swarm/n/robot/1/state", state(seq=3, t=11.0)))   # exactly the tolerance
    assert inbox.get("state", 1).seq == 3


def test_inbox_drops_positions_outside_the_tank() -> None:
    """Kills: the arena check removed, its margin ignored, one axis or one position of
    a message not checked (camera neighbours, truth robots, telemetry p_hat)."""
    inbox = Inbox(arena=TANK)
    cb = inbox.handler("state")
    cb(sample("swarm/n/robot/1/state", state(seq=1, p=(POS_MAX, 0.0, 0.0))))
    cb(sample("swarm/n/robot/1/state", state(seq=2, p=(0.0, 0.0, -1.6))))   # z beyond 1 m
    cb(sample("swarm/n/robot/1/state", state(seq=3, p=(2.9, -2.5, 1.4))))   # within margin
    assert inbox.drops.as_dict() == {"state.outside": 2}
    assert inbox.get("state", 1).seq == 3
    fix = CameraFix(1, 1, 1.0, (0.0, 0.0, 0.0), (0.01,) * 3, near=((2, 0.0, 9.0, 0.0),))
    inbox.handler("camera")(sample("swarm/n/camera/1", fix))
    truth = Truth(1, 1.0, (1, 2), ((0.0, 0.0, 0.0), (0.0, 0.0, 5.0)),
                  ((0.0, 0.0, 0.0),) * 2, 0, 1.0)
    inbox.handler("truth")(sample("swarm/n/sim/truth", truth))
    assert inbox.drops.get("camera", r.DROP_OUTSIDE) == 1
    assert inbox.drops.get("truth", r.DROP_OUTSIDE) == 1
    assert r.positions_of(Command(1, 1, 0.0, (0.0, 0.0, 0.0))) == []


def test_positions_of_every_kind() -> None:
    """Kills: a kind whose positions are not all returned."""
    tel = Telemetry(1, 1, 1.0, 0, 1, 1, 0, 1, 1, 1, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                    (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.0, {}, 0, 0.0)
    assert r.positions_of(tel) == [(1.0, 2.0, 3.0)]
    assert r.positions_of(state(p=(1.0, 0.0, 0.0))) == [(1.0, 0.0, 0.0)]
    assert r.outside(tel, TANK) and not r.outside(tel, TANK, margin=3.0)


def test_inbox_seq_guard_uses_time_only_with_a_clock() -> None:
    """Kills: the Inbox passing ``t`` to the guard without a clock (a forged far-future
    ``t`` would then hold rule 2a off), or never passing it (a forged jump would cost
    real states although the clock vouches for their times)."""
    with_clock = Inbox(now=lambda: 100.0)
    cb = with_clock.handler("state")
    key = "swarm/n/robot/1/state"
    cb(sample(key, state(seq=10, t=5.0)))
    cb(sample(key, state(seq=9 * 10**18, t=5.0)))                 # forged copy
    cb(sample(key, state(seq=11, t=5.5)))                         # the real next one
    assert with_clock.get("state", 1).seq == 11
    assert with_clock.resync_counts() == {"state.1": 1}
    assert with_clock.drops.total == 0
    no_clock = Inbox()
    cb = no_clock.handler("state")
    for s, t in ((10, 5.0), (9 * 10**18, 1e6), (11, 5.5), (12, 6.0), (13, 6.5)):
        cb(sample(key, state(seq=s, t=t)))
    assert no_clock.get("state", 1).seq == 13                     # rule 2b
    assert no_clock.drops.as_dict() == {"state.stale": r.RESYNC_AFTER - 1}


def test_inbox_counts_stale_and_forget_resets() -> None:
    """Kills: a stale sample stored, ``forget`` keeping the guard's state (a restarted
    publisher refused), queued messages not drained in order."""
    inbox = Inbox()
    cb = inbox.handler("camera", queue=4)
    key = "swarm/n/camera/1"
    fixes = [CameraFix(1, s, 0.1 * s, (0.0, 0.0, 0.0), (0.01,) * 3) for s in (5, 6, 7)]
    for f in fixes:
        cb(sample(key, f))
    cb(sample(key, fixes[0]))
    assert inbox.drops.as_dict() == {"camera.stale": 1}
    assert inbox.drain("camera", 1) == fixes and inbox.drain("camera", 1) == []
    assert inbox.received == 3
    inbox.forget("camera", 1)
    assert inbox.get("camera", 1) is None
    cb(sample(key, fixes[0]))                                     # accepted again
    assert inbox.get("camera", 1) == fixes[0]


def test_seq_guard_edges_found_by_mutation() -> None:
    """Each assertion kills a mutant the mutation run left (docs/MUTATION.md): a window of
    1 refused, a run step of exactly ``window`` not extending the run, a repeated
    refused sample extending its own run, the first sample's time not kept (rule 2a off
    until a second sample), the resync's time not kept, resyncs counted once per
    source at most, ``reset`` of an unknown source raising, the duplicate memory lost
    or unbounded after a resync."""
    r.SeqGuard(window=1)                                    # the smallest window is valid
    g = r.SeqGuard(window=10, resync_after=3)
    assert g.accept("a", 1000)
    assert [g.accept("a", s) for s in (1, 11)] == [False, False]
    assert g.accept("a", 21)                                # steps of exactly `window`
    g = r.SeqGuard(resync_after=3)
    assert g.accept("a", 1000)
    assert [g.accept("a", 5) for _ in range(5)] == [False] * 5   # one refused, repeated
    g = r.SeqGuard()
    assert g.accept("a", 10, 1.0)
    assert g.accept("a", 5, 2.0)                            # newer than the first: 2a
    assert g.accept("a", 3, 3.0)                            # newer than the resync's: 2a
    assert g.resyncs == {"a": 2}
    g.reset("never-seen")                                   # no error
    g = r.SeqGuard(window=8, resync_after=3)
    for s in range(10, 14):
        assert g.accept("a", s)
    assert g.accept("a", 10**9)                             # forged
    assert [g.accept("a", s) for s in (14, 15, 16)] == [False, False, True]
    st_ = g._streams["a"]
    assert {10, 11, 12, 13, 16} <= st_.seen and 10**9 not in st_.seen
    for s in range(17, 60):
        assert g.accept("a", s)
    assert len(st_.order) == 8 and len(st_.seen) == 8       # still bounded by the window


def test_arena_edges_and_camera_neighbours() -> None:
    """Kills: the arena's grown boundary itself counted outside (``<=`` → ``<``), a
    camera fix's own position dropped from its positions."""
    lo, hi = TANK
    on_edge = state(p=(lo[0] - 1.0, hi[1] + 1.0, lo[2] - 1.0))
    assert not r.outside(on_edge, TANK, margin=1.0)
    assert not r.outside(state(p=(hi[0] + 1.0, lo[1] - 1.0, hi[2] + 1.0)), TANK, margin=1.0)
    fix = CameraFix(1, 1, 1.0, (1.0, 2.0, 3.0), (0.01,) * 3,
                    near=((2, 4.0, 5.0, 6.0), (3, 7.0, 8.0, 9.0)))
    assert r.positions_of(fix) == [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0)]
