"""Laws that hold for all inputs, checked by hypothesis on random ones (issue 16).

Each test states its law and the mutation it kills. The strategies keep to the valid
domain of each function (the validation of bad input is tested elsewhere).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from swarm.control.graph import FormationGraph, Link
from swarm.control.linkage import (
    LinkSpec,
    cumulative_angles,
    desired_edge,
    desired_positions,
    link_state,
    wrap,
)
from swarm.control.potential import APFParams, repulsion_magnitude
from swarm.control.trigger import CommTrigger, ModeTrigger, TriggerParams, comm_threshold
from swarm.net import messages as m

SETTINGS = settings(max_examples=60, deadline=None)
pos = st.floats(-10.0, 10.0, allow_nan=False)
small = st.floats(0.0, 1.0, allow_nan=False)


# -- the trigger (eqs. (8)-(11)) ----------------------------------------------------------

params = st.builds(TriggerParams, sigma=st.floats(1e-3, 5.0), gamma=st.floats(1e-3, 5.0),
                   c0=st.floats(0.0, 0.5), reset_on_cruise=st.booleans())


@SETTINGS
@given(p=params, t_s=st.floats(0.0, 100.0), dt1=st.floats(0.0, 50.0), dt2=st.floats(0.0, 50.0))
def test_threshold_decays_monotonically_to_its_floor(p: TriggerParams, t_s: float,
                                                     dt1: float, dt2: float) -> None:
    """Law: ``c0 + σ e^{−γ (t − t_s)}`` is non-increasing in t, equals c0 + σ at t_s and
    stays above c0. Kills: a growing exponent (sign of γ), the floor dropped, t and t_s
    swapped."""
    a, b = sorted((dt1, dt2))
    th_a, th_b = comm_threshold(t_s + a, t_s, p), comm_threshold(t_s + b, t_s, p)
    assert th_b <= th_a
    assert th_b >= p.c0
    assert math.isclose(comm_threshold(t_s, t_s, p), p.c0 + p.sigma)


vec = st.tuples(pos, pos, pos).map(np.array)


@SETTINGS
@given(p=params, held=vec, err=vec, scale=st.floats(1.0, 10.0), t=st.floats(0.01, 50.0),
       later=st.floats(0.0, 50.0), t_s=st.floats(0.0, 0.01))
def test_comm_trigger_is_monotone_in_the_error_and_in_time(
        p: TriggerParams, held: np.ndarray, err: np.ndarray, scale: float, t: float,
        later: float, t_s: float) -> None:
    """Law: if an event is due for the error gap ε = Δê − Δe at time t, it is due for any
    larger gap (same direction, ×scale ≥ 1) and at any later time with the same gap.
    Kills: ``>=`` turned into ``<=``, the gap measured against the current instead of the
    held error, the threshold's time reference taken from the event instead of t_s."""
    trig = CommTrigger(p)
    trig.fire(0.0, held)                           # Δê_l := held at t = 0
    if not trig.due(t, err, t_s, 0.01):
        return
    bigger = held - (held - err) * scale           # ε scaled by `scale`
    assert trig.due(t, bigger, t_s, 0.01)
    assert trig.due(t + later, err, t_s, 0.01)


@SETTINGS
@given(delta=small, f1=st.floats(0.0, 2.0), f2=st.floats(0.0, 2.0))
def test_mode_trigger_is_monotone_in_the_force(delta: float, f1: float, f2: float) -> None:
    """Law (8)-(9): avoidance iff ‖F‖ > δ, whatever the past; so a larger force is never
    cruise where a smaller one is avoidance. Kills: ``>`` → ``>=`` (δ = force), a mode
    that depends on the previous one (hysteresis the paper does not have)."""
    lo, hi = sorted((f1, f2))
    for past in (0.0, 3.0):                        # from cruise, from avoidance
        a, b = ModeTrigger(delta), ModeTrigger(delta)
        a.update(0.0, past)
        b.update(0.0, past)
        assert a.update(1.0, lo)[0] == (lo > delta)
        assert b.update(1.0, hi)[0] == (hi > delta)
        assert not (a.avoidance and not b.avoidance)


# -- the APF (eq. (7)) --------------------------------------------------------------------

apf = st.builds(
    lambda eta, d0, gap, f_max: APFParams(eta, d0, d0 + gap, d0 + gap + 1.0, f_max, 0.1),
    eta=st.floats(1e-4, 0.1), d0=st.floats(0.0, 0.2), gap=st.floats(0.05, 1.0),
    f_max=st.floats(0.1, 5.0))


@SETTINGS
@given(p=apf, frac=st.floats(1e-9, 0.5))
def test_repulsion_is_continuous_at_the_protection_distance(p: APFParams, frac: float) -> None:
    """Law: the Khatib force vanishes continuously at d_r: 0 at and beyond it, and
    Lipschitz just inside: with ``X = d_r − d0`` and ``x = s − d0``, ``|F'(x)| =
    η (3/x − 2/X) / x³ ≤ 32 η / X⁴`` on [X/2, X], so ``|F(d_r − h)| ≤ 32 η h / X⁴`` for
    h ≤ X/2. Kills: the paper's discontinuous form (a jump of ``η / (d_r − d0)²`` at
    d_r), the force kept at its last value past d_r."""
    X = p.d_r - p.d0
    h = frac * X
    assert repulsion_magnitude(p.d_r, p) == 0.0
    assert repulsion_magnitude(p.d_r + h, p) == 0.0
    slope = 32.0 * p.eta / X**4                    # ≥ |F'| on [X/2, X]
    assert 0.0 <= repulsion_magnitude(p.d_r - h, p) <= slope * h * (1 + 1e-9) + 1e-15


@SETTINGS
@given(p=apf, u=st.floats(0.0, 1.0), v=st.floats(0.0, 1.0))
def test_repulsion_decreases_with_the_distance_and_is_capped(p: APFParams, u: float,
                                                            v: float) -> None:
    """Law: |F| is non-increasing in the clearance s, equals f_max at s ≤ d0 and never
    exceeds it. Kills: the cap removed or applied only beyond d0, the terms of (7)
    swapped (a force growing with s)."""
    s1, s2 = sorted((p.d0 * 0.5 + u * (p.d_r + 0.2), p.d0 * 0.5 + v * (p.d_r + 0.2)))
    f1, f2 = repulsion_magnitude(s1, p), repulsion_magnitude(s2, p)
    assert f2 <= f1 <= p.f_max
    assert repulsion_magnitude(p.d0, p) == p.f_max


def test_repulsion_a_hair_above_d0_is_the_cap() -> None:
    """Found by the law above: at ``s = d0 + 2e-221`` the square of the gap underflowed
    to 0 and (7) divided by it (ZeroDivisionError in the controller's tick)."""
    p = APFParams(0.0625, 0.0, 1.0, 2.0, 1.0, 0.1)
    assert repulsion_magnitude(2.2e-221, p) == p.f_max


# -- messages: round-trips ----------------------------------------------------------------

fin = st.floats(-1e3, 1e3, allow_nan=False)
p3 = st.tuples(fin, fin, fin)
u3 = st.tuples(*[st.floats(-m.VEL_MAX, m.VEL_MAX)] * 3)
ident = st.integers(0, m.MAX_ID)
count = st.integers(0, m.MAX_COUNT)
time_ = st.floats(-m.T_MAX, m.T_MAX)
std3 = st.tuples(*[st.floats(0.0, 10.0)] * 3)
link3 = st.tuples(fin, fin, st.floats(0.0, 10.0))     # (α, β, d): d >= 0

messages_ = st.one_of(
    st.builds(m.RobotState, ident, count, time_, p3, u3, fin, fin, st.integers(0, 1), count),
    st.builds(m.Command, ident, count, time_, u3),
    st.builds(m.CameraFix, ident, count, time_, p3, std3,
              st.lists(st.tuples(ident, fin, fin, fin), max_size=5).map(tuple),
              st.lists(st.text(min_size=1, max_size=20), max_size=3).map(tuple)),
    st.integers(0, 8).flatmap(lambda n: st.builds(
        m.Truth, count, time_, st.lists(ident, min_size=n, max_size=n, unique=True),
        st.lists(p3, min_size=n, max_size=n), st.lists(u3, min_size=n, max_size=n),
        count, st.floats(0.0, 100.0))),
    st.builds(m.Telemetry, ident, count, time_, st.integers(0, 1), count, count, count,
              count, count, count, st.floats(0.0, 1e3), link3, link3, p3, p3,
              st.floats(0.0, 10.0),
              st.dictionaries(st.text(min_size=1, max_size=20), st.integers(0, 10**6),
                              max_size=5),
              count, time_),
    st.builds(m.ClockInfo, st.floats(0.0, 1e10), st.floats(1e-3, 1e3)),
)


@settings(max_examples=300, deadline=None)
@given(msg=messages_)
def test_every_valid_message_round_trips(msg) -> None:
    """Law: ``decode(encode(x)) == x`` for every valid message of every kind, as its own
    kind and as any kind. Kills: a field left out of the wire map, a wire name mixed up
    (Truth's ``vel``), a float narrowed to float32, a checker that rejects valid values."""
    data = msg.encode()
    assert len(data) <= m.MAX_PAYLOAD
    assert m.decode(data) == msg
    assert m.decode(data, msg.KIND) == msg
    assert m.decode(memoryview(data)) == msg


# -- linkage kinematics on random trees (docs/MATH.md §2) ---------------------------------

@st.composite
def random_tree(draw):
    """A random rooted tree (each robot's parent among the earlier ones, ids shuffled)
    with random desired links."""
    n = draw(st.integers(2, 12))
    ids = draw(st.permutations(list(range(1, n + 1))))
    links = [Link(ids[draw(st.integers(0, k - 1))], ids[k]) for k in range(1, n)]
    order = draw(st.permutations(range(n - 1)))    # links listed in any order
    links = [links[i] for i in order]
    specs = [LinkSpec(draw(st.floats(-math.pi, math.pi)), draw(st.floats(-1.4, 1.4)),
                      draw(st.floats(0.1, 3.0))) for _ in links]
    robots = draw(st.permutations(ids))
    return FormationGraph(robots, links), specs, ids[0]


@SETTINGS
@given(tree=random_tree(), root=st.tuples(pos, pos, pos))
def test_desired_positions_follow_the_linkage_on_any_tree(tree, root) -> None:
    """Law: every link's desired edge has its length d and the sums of α, β from the
    root as its azimuth and elevation (recovered by ``link_state``); positions are the
    root plus the edges along the path. Kills: angles summed by link index instead of
    along the path (wrong on a tree whose links are listed out of order), β not
    accumulated, an edge of the wrong length."""
    graph, specs, root_id = tree
    assert graph.root == root_id
    pos_ = desired_positions(graph, specs, root)
    angles = cumulative_angles(graph, specs)
    assert np.allclose(pos_[root_id], root)
    for l, link in enumerate(graph.links):
        path = graph.path_from_root(link.child)    # link indices, root side first
        assert path[-1] == l
        A = sum(specs[k].alpha for k in path)
        B = sum(specs[k].beta for k in path)
        assert math.isclose(angles[link.child][0], A, abs_tol=1e-9)
        assert math.isclose(angles[link.child][1], B, abs_tol=1e-9)
        e = pos_[link.child] - pos_[link.parent]
        a, b, d = link_state(e)
        assert math.isclose(d, specs[l].d, rel_tol=1e-9)
        assume(abs(math.cos(B)) > 1e-6)            # azimuth undefined straight up/down
        assert math.isclose(math.sin(b), math.sin(B), abs_tol=1e-9)
        if math.cos(B) > 0:
            assert abs(wrap(a - A)) < 1e-6
        else:                                      # |B| > π/2: the edge points back
            assert abs(wrap(a - A - math.pi)) < 1e-6
        assert np.allclose(e, desired_edge(A, B, specs[l].d))


@SETTINGS
@given(tree=random_tree())
def test_topological_order_puts_parents_first(tree) -> None:
    """Law: in ``topological_order`` every robot comes after its parent, and each robot
    appears once. Kills: an order by id or by link index."""
    graph, _specs, _root = tree
    order = graph.topological_order()
    assert sorted(order) == sorted(graph.robot_ids)
    seen = set()
    for r in order:
        par = graph.parent(r)
        assert par is None or par in seen
        seen.add(r)


@SETTINGS
@given(a=st.floats(-1e4, 1e4))
def test_wrap_lands_in_the_half_open_interval_and_keeps_the_angle(a: float) -> None:
    """Law: ``wrap(a)`` is in (−π, π] and differs from a by a multiple of 2π. Kills:
    the closed interval [−π, π] (−π and π both produced), fmod's sign not handled."""
    w = wrap(a)
    assert -math.pi < w <= math.pi
    k = (a - w) / (2 * math.pi)
    assert abs(k - round(k)) < 1e-6
