"""Mutation-driven tests of swarm/control/pendulum.py (docs/MUTATION.md, round 3 run F).

Each test names, in its docstring, the mutmut mutants of run F it kills (names are
``swarm.control.pendulum.<function>__mutmut_<n>``; the changed lines are in
bench/results/mutation-round3-rest.json). Unit tests only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.control.pendulum import PendulumLink, PendulumParams
from swarm.errors import ConfigError

DT = 0.01
OMEGA = 0.5


def _link(**kw: float) -> PendulumLink:
    """A link at nominal increments (0, 0) under a parent at (0, 0): t̂ = ŷ, ẑ_l = ẑ."""
    return PendulumLink(0.0, 0.0, 1.0, PendulumParams(**kw))


def test_default_link_is_not_planar() -> None:
    """Without ``planar=``, an out-of-plane force swings β. Kills ``PendulumLink.__init__``
    1 (default ``planar=True``)."""
    link = _link()
    link.step(DT, (0.0, 0.0, 0.4), 0.0, 0.0, OMEGA)
    assert link.deflection[1] == pytest.approx(0.5 * 0.4 * DT, rel=1e-12)


def test_force_along_one_axis_is_a_push() -> None:
    """A force with one non-zero component (here ``(0, f, 0)``, the link's t̂) is a push:
    a link at rest deflects. Kills ``PendulumLink.step`` 5 (``fx or fy and fz``) and 6
    (``fx and fy or fz``), for which that force counts as none and the resting link returns
    early."""
    link = _link()
    link.step(DT, (0.0, 0.4, 0.0), 0.0, 0.0, OMEGA)
    assert link.deflection[0] == pytest.approx(0.5 * 0.4 * DT, rel=1e-12)


@pytest.mark.parametrize(("alpha", "beta"), [(1.0, 0.0), (0.0, 1.0), (0.0, 0.3)])
def test_a_deflected_link_returns_even_when_one_deflection_is_zero(alpha, beta) -> None:
    """Without force, a link deflected in only one angle (or by exactly 1 rad) still
    relaxes: the early return is for a link at rest only. Kills ``PendulumLink.step`` 13
    (``da == 1.0 and db == 0`` returns at α-deflection 1), 15 (``db == 1.0``: returns at
    β-deflection 1) and 14 (``db != 0``: returns whenever β is deflected and α is not)."""
    link = _link(max_deflection=math.pi, k_g=0.5)
    link.alpha_d, link.beta_d = alpha, beta
    link.step(DT, (0.0, 0.0, 0.0), 0.0, 0.0, OMEGA)
    da, db = link.deflection
    assert da == pytest.approx(alpha * (1 - 0.5 * DT), rel=1e-12)
    assert db == pytest.approx(beta * (1 - 0.5 * DT), rel=1e-12)


def test_snap_to_nominal_only_without_force_and_only_below_1e_6() -> None:
    """The last micro-radians of the return are snapped to nominal, only when no force
    acts, and only strictly below 1e-6 rad. Pushed: a deflection of 5e-8 rad is kept
    (kills ``PendulumLink.step`` 64: ``if pushed`` snaps under force). Unpushed: 5e-7 is
    snapped to exactly 0 in α and in β (kills 66 and 73: the snap disabled, and 64 again);
    exactly 1e-6 (``dt = 0``: no change) is kept (kills 70 and 77: ``<= 1e-6``)."""
    link = _link()
    link.step(DT, (0.0, 1e-5, 0.0), 0.0, 0.0, OMEGA)       # pushed: da = 0.5·1e-5·0.01
    assert link.deflection[0] == pytest.approx(5e-8, rel=1e-9)
    link = _link()
    link.alpha_d, link.beta_d = 5e-7, -5e-7
    link.step(DT, (0.0, 0.0, 0.0), 0.0, 0.0, OMEGA)
    assert link.deflection == (0.0, 0.0)
    for alpha, beta in ((1e-6, 0.0), (0.0, 1e-6)):
        link = _link()
        link.alpha_d, link.beta_d = alpha, beta
        link.step(0.0, (0.0, 0.0, 0.0), 0.0, 0.0, OMEGA)
        assert link.deflection == (alpha, beta)


def test_max_deflection_is_the_largest_of_both_angles_so_far() -> None:
    """``max_deflection`` starts at 0 and is the largest |α| or |β| deflection seen, kept
    while the link returns. Kills ``PendulumLink.__init__`` 10 (starts at 1.0) and
    ``PendulumLink.step`` 83 (``= None``), 87 (the running maximum forgotten), 88 (α left
    out) and 89 (β left out)."""
    link = _link()
    assert link.max_deflection == 0.0
    link.step(DT, (0.0, 0.4, 0.0), 0.0, 0.0, OMEGA)        # α only
    assert link.max_deflection == pytest.approx(0.002, rel=1e-12)
    link = _link()
    link.step(DT, (0.0, 0.0, -0.6), 0.0, 0.0, OMEGA)       # β only
    assert link.max_deflection == pytest.approx(0.003, rel=1e-12)
    peak = link.max_deflection
    link.step(DT, (0.0, 0.0, 0.0), 0.0, 0.0, OMEGA)        # returning: smaller now
    assert abs(link.deflection[1]) < peak and link.max_deflection == peak


def test_max_deflection_may_be_pi() -> None:
    """``max_deflection`` is in (0, π], π included. Kills ``PendulumParams.__post_init__``
    12 (``< π``)."""
    assert PendulumParams(max_deflection=np.pi).max_deflection == np.pi


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"m": 0.0}, "pendulum.m: expected > 0, got 0.0"),
    ({"k_g": -1.0}, "pendulum.k_g: expected > 0, got -1.0"),
    ({"max_deflection": 4.0}, "pendulum.max_deflection: expected in (0, π], got 4.0"),
])
def test_params_errors_name_the_key(kwargs, message: str) -> None:
    """Kills ``PendulumParams.__post_init__`` 4, 8 and 13 (messages replaced by None)."""
    with pytest.raises(ConfigError) as info:
        PendulumParams(**kwargs)
    assert str(info.value) == message
