"""Mutation-driven tests of swarm/control/estimator.py (docs/MUTATION.md, round 3 run F).

Each test names, in its docstring, the mutmut mutants of run F it kills (names are
``swarm.control.estimator.<function>__mutmut_<n>``; the changed lines are in
bench/results/mutation-round3-rest.json). Unit tests only: under 1 s together.
"""

from __future__ import annotations

import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from test_estimator import twin_filters

from swarm.control import estimator
from swarm.control.estimator import PositionKalman, kf_predict, measurement_cov

_I3 = np.eye(3)
_Z3 = np.zeros(3)


# -- every argument named with its unit, at every entry point -----------------------------

@pytest.mark.parametrize(("call", "message"), [
    # PositionKalman.__init__: q, x0 and P0 (scalar and matrix forms)
    (lambda: PositionKalman(_Z3, 0.01, -1.0),
     "q: expected a finite number >= 0 in m²/s, got -1.0"),
    (lambda: PositionKalman(np.zeros(2), 0.01, 1e-4),
     "x0: expected shape (3,) in m, got shape (2,)"),
    (lambda: PositionKalman(_Z3, -1.0, 1e-4),
     "P0: expected a finite number > 0 in m², got -1.0"),
    (lambda: PositionKalman(_Z3, np.eye(2), 1e-4),
     "P0: expected shape (3, 3) in m², got shape (2, 2)"),
    (lambda: PositionKalman(_Z3, np.diag([1.0, 1.0, 0.0]), 1e-4),
     "P0: expected a positive definite matrix, got "
     "[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]"),
    # PositionKalman.predict: u and dt
    (lambda: PositionKalman(_Z3, 0.01, 1e-4).predict(np.zeros(2), 0.1),
     "u: expected shape (3,) in m/s, got shape (2,)"),
    (lambda: PositionKalman(_Z3, 0.01, 1e-4).predict(_Z3, -0.1),
     "dt: expected a finite number >= 0 in s, got -0.1"),
    # PositionKalman.update: z and R
    (lambda: PositionKalman(_Z3, 0.01, 1e-4).update(np.zeros(4), 0.01 * np.ones(3)),
     "z: expected shape (3,) in m, got shape (4,)"),
    # measurement_cov: both forms of R
    (lambda: measurement_cov([math.nan, 0.1, 0.1]),
     "R: expected finite values in m (std), got [nan, 0.1, 0.1]"),
    (lambda: measurement_cov(np.diag([1.0, math.inf, 1.0])),
     "R: expected finite values in m², got [[1.0, 0.0, 0.0], [0.0, inf, 0.0], [0.0, 0.0, 1.0]]"),
])
def test_each_entry_point_names_its_argument_and_unit(call, message: str) -> None:
    """The full message names the argument, the bound and the unit. Kills (names replaced
    by None / "XX…XX" / another case, units likewise): ``PositionKalman.__init__`` 3, 4,
    10–13, 22, 23, 27–30; ``_initial_cov`` 6, 7, 13–16, 20, 21, 29–32, 37;
    ``_scalar`` 17 and 19 (the "> 0" of a positive argument); ``PositionKalman.predict``
    3, 4, 8–11, 14, 15, 21–24; ``PositionKalman.update`` 3, 4, 8–11; ``measurement_cov``
    9, 10, 14–17, 27, 28, 32–35."""
    with pytest.raises(ValueError) as info:
        call()
    assert str(info.value) == message


def test_zero_dt_is_a_valid_prediction() -> None:
    """``dt = 0`` is allowed (>= 0): the estimate and covariance are unchanged. Kills
    ``PositionKalman.predict`` 25 (``positive=True`` rejects dt = 0)."""
    kf = PositionKalman([1.0, 2.0, 3.0], 0.01, 1e-4)
    kf.predict([0.5, 0.0, 0.0], 0.0)
    assert np.array_equal(kf.x, [1.0, 2.0, 3.0]) and np.array_equal(kf.P, 0.01 * _I3)


def test_a_new_filter_reports_its_initial_state_everywhere() -> None:
    """Before any predict / update, the prior and posterior views are the initial state,
    the innovation is zero and the filter's ``F`` is the identity (class docstring:
    ``F = H = I``). Kills ``PositionKalman.__init__`` 33 (``kf.F = None``), 36, 37, 39
    (``x_prior`` / ``P_prior`` / ``P_post = None``, read back as NaN) and 40 (``y = None``)."""
    P0 = np.diag([0.01, 0.02, 0.03])
    kf = PositionKalman([1.0, 2.0, 3.0], P0, 1e-4)
    assert np.array_equal(kf.x_prior, [1.0, 2.0, 3.0])
    assert np.array_equal(kf.x_post, [1.0, 2.0, 3.0])
    assert np.array_equal(kf.P_prior, P0) and np.array_equal(kf.P_post, P0)
    assert np.array_equal(kf.y, _Z3)
    assert np.array_equal(np.asarray(kf.kf.F, dtype=float), _I3)


# -- validation thresholds ----------------------------------------------------------------

def test_vectors_and_covariances_come_back_as_floats() -> None:
    """``_vector`` and ``_covariance`` return float copies of integer input (their
    docstrings: "a finite float vector", "a (3, 3) matrix (a copy)"). Kills ``_vector`` 3
    and 5 and ``_covariance`` 3 and 5 (``dtype=None`` / no dtype keeps the integers)."""
    v = estimator._vector([1, 2, 3], "x", "m")
    c = estimator._covariance(np.eye(3, dtype=int), "P", "m²")
    assert v.dtype == np.float64 and c.dtype == np.float64


def test_symmetry_tolerance_is_absolute_and_relative_to_the_largest_entry() -> None:
    """The symmetry check is ``|P − P'| <= 1e-9 · max|P|`` with no relative term.
    Rejected: an asymmetry of 5e-9 at scale 1 (kills ``_covariance`` 28: numpy's default
    atol 1e-8) and one of 1e-6 between entries of 0.5 (kills 27: numpy's default rtol 1e-5;
    29: ``rtol=1.0``) and an asymmetry of 1e-13 in a
    matrix whose largest entry is 1e-12 (kills 19: ``scale`` floored at 1.0 instead of
    1e-300). Accepted: an asymmetry of 1e-8 at scale 100 (kills 30: ``1e-9 / scale``)."""
    P = _I3.copy()
    P[0, 1] = 5e-9
    with pytest.raises(ValueError, match=r"^P: expected a symmetric matrix"):
        kf_predict(_Z3, P, _Z3, 0.1, 0.0)
    P = _I3.copy()
    P[0, 1], P[1, 0] = 0.5, 0.5 + 1e-6     # both non-zero, so a relative term would pass it
    with pytest.raises(ValueError, match=r"^P: expected a symmetric matrix"):
        kf_predict(_Z3, P, _Z3, 0.1, 0.0)
    tiny = 1e-12 * _I3
    tiny[0, 1] = 1e-13
    with pytest.raises(ValueError, match=r"^P: expected a symmetric matrix"):
        kf_predict(_Z3, tiny, _Z3, 0.1, 0.0)
    big = 100.0 * _I3
    big[0, 1] = 1e-8
    _, P_out = kf_predict(_Z3, big, _Z3, 0.1, 0.0)
    assert P_out[0, 1] == 1e-8


def test_semi_definiteness_tolerance_is_relative_to_the_largest_entry() -> None:
    """Eigenvalues down to ``−1e-9 · max|P|`` (included) pass as rounding. Accepted: an
    eigenvalue of exactly −1e-9 at scale 1 (kills ``_covariance`` 35: ``<=``) and one of
    −1e-8 at scale 100 (kills 36: ``−1e-9 / scale``). Rejected: −1e-12 · I, whose scale is
    1e-12 (also kills 19: scale floored at 1.0 accepts it)."""
    kf_predict(_Z3, np.diag([1.0, 1.0, -1e-9]), _Z3, 0.1, 0.0)
    kf_predict(_Z3, np.diag([100.0, 1.0, -1e-8]), _Z3, 0.1, 0.0)
    with pytest.raises(ValueError, match=r"^P: expected a positive semi-definite matrix"):
        kf_predict(_Z3, -1e-12 * _I3, _Z3, 0.1, 0.0)


def test_singular_innovation_threshold_is_a_condition_number_above_1e12() -> None:
    """``S`` is inverted up to a condition number of exactly 1e12 and refused above it.
    ``cond(diag(1, 1, 1e-12))`` is exactly 1e12 (kills ``_innovation_inverse`` 2: ``>=``);
    the next float below 1e-12 gives 1e12 + 2e-4 (kills 3: ``> 1e12 + 1``)."""
    S = np.diag([1.0, 1.0, 1e-12])
    assert np.linalg.cond(S) == 1e12
    assert np.allclose(estimator._innovation_inverse(S), np.diag([1.0, 1.0, 1e12]))
    S2 = np.diag([1.0, 1.0, np.nextafter(1e-12, 0.0)])
    assert 1e12 < np.linalg.cond(S2) <= 1e12 + 1
    with pytest.raises(ValueError, match=r"^S = H P H' \+ R is singular"):
        estimator._innovation_inverse(S2)


# -- the light filterpy import (the 83 "no tests" of run F) -------------------------------

def _light_import(monkeypatch: pytest.MonkeyPatch) -> type:
    """Run ``_kalman_filter_class`` as on a first import (no ``filterpy.kalman`` loaded)."""
    monkeypatch.delitem(sys.modules, "filterpy.kalman", raising=False)
    return estimator._kalman_filter_class()


def test_light_import_loads_filterpys_file_with_the_stand_ins(monkeypatch) -> None:
    """The class comes from filterpy's own ``kalman/kalman_filter.py``, executed as module
    ``_filterpy_kalman_filter`` (not left in ``sys.modules``), with ``pretty_str`` /
    ``reshape_z`` from filterpy's ``common/helpers.py`` (module
    ``_filterpy_common_helpers``) and the lazy ``logpdf`` of estimator.py instead of
    ``filterpy.stats``'s. Kills the mutants of ``_kalman_filter_class`` that break the
    spec look-up, the paths ("common", "helpers.py", "kalman", "kalman_filter.py"), the
    module names, the stand-in modules' names and attributes and the
    ``sys.modules.update(stand_ins)``, and those of ``_load_module`` that break the spec,
    the module or its execution (run F: 69 + 11 "no tests")."""
    import filterpy

    light = _light_import(monkeypatch)
    root = Path(filterpy.__file__).parent
    g = light.update.__globals__
    assert light.__name__ == "KalmanFilter"
    assert Path(light.update.__code__.co_filename).resolve() == \
        (root / "kalman" / "kalman_filter.py").resolve()
    assert g["__name__"] == "_filterpy_kalman_filter"
    assert "_filterpy_kalman_filter" not in sys.modules
    assert "_filterpy_common_helpers" not in sys.modules
    for helper in ("pretty_str", "reshape_z"):
        assert g[helper].__module__ == "_filterpy_common_helpers"
        assert Path(g[helper].__code__.co_filename).resolve() == \
            (root / "common" / "helpers.py").resolve()
    assert g["logpdf"].__module__ == "swarm.control.estimator"
    assert g["logpdf"].__qualname__.endswith(".<locals>.logpdf")


def test_light_class_computes_what_filterpys_does_likelihood_included(monkeypatch) -> None:
    """A filter of the light class gives the same state, covariance, repr text and
    log-likelihood as ``filterpy.kalman.KalmanFilter`` imported the ordinary way: the lazy
    ``logpdf`` forwards its arguments to ``filterpy.stats.logpdf``, ``reshape_z`` and
    ``pretty_str`` are filterpy's. Kills ``_kalman_filter_class`` mutants of the
    ``logpdf`` forwarder (positional or keyword arguments dropped, e.g. 31, or None;
    filterpy calls it both ways) and of the helpers' assignment."""
    a, b = twin_filters(_light_import(monkeypatch))
    for z in (0.1, 0.25, 0.31):
        a.predict()
        b.predict()
        a.update(0.0 + z)   # a scalar: goes through reshape_z
        b.update(0.0 + z)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)
    assert math.isfinite(b.log_likelihood)
    assert a.log_likelihood == b.log_likelihood
    assert a.log_likelihood_of(0.4) == b.log_likelihood_of(0.4)   # positional call of logpdf
    assert repr(a).split("\n", 1)[1] == repr(b).split("\n", 1)[1]


def test_light_import_restores_sys_modules(monkeypatch) -> None:
    """The stand-ins are in ``sys.modules`` only while the file runs: a name absent before
    is absent after, a module present before is the same object after. Kills the
    mutants of the ``finally`` (``saved`` from other names, ``before is not None``,
    ``pop`` without default / with another name, the old module not put back)."""
    sentinel = types.ModuleType("filterpy.common")
    monkeypatch.delitem(sys.modules, "filterpy.stats", raising=False)
    monkeypatch.setitem(sys.modules, "filterpy.common", sentinel)
    _light_import(monkeypatch)
    assert "filterpy.stats" not in sys.modules
    assert sys.modules["filterpy.common"] is sentinel


def test_light_import_uses_an_already_imported_filterpy_kalman(monkeypatch) -> None:
    """If ``filterpy.kalman`` is imported, its class is returned as is. Kills the
    mutants of the fast path (another key, ``is None`` inverted, another attribute)."""
    fake = types.ModuleType("filterpy.kalman")
    fake.KalmanFilter = object()  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "filterpy.kalman", fake)
    assert estimator._kalman_filter_class() is fake.KalmanFilter


def test_light_import_without_filterpy_is_a_clear_error(monkeypatch) -> None:
    """No filterpy: an ImportError that says how to install it. Kills the mutants of
    that check (``or`` → ``and``, the message replaced)."""
    import importlib.util

    monkeypatch.delitem(sys.modules, "filterpy.kalman", raising=False)
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ImportError) as info:
        estimator._kalman_filter_class()
    assert str(info.value) == "filterpy is not installed (pip install filterpy)"


def test_repr_shows_position_uncertainty_and_q() -> None:
    """Kills the mutants of ``PositionKalman.__repr__`` (formats and text)."""
    kf = PositionKalman([1.0, -2.0, 0.5], 0.01, 1e-4)
    assert repr(kf) == "PositionKalman(x=[1.000, -2.000, 0.500] m, uncertainty=0.1732 m, q=0.0001)"
