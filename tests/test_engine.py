"""The in-process engine: closed-loop check of docs/MATH.md §7, determinism, the paper's
simulation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from scipy.linalg import expm

from simulator.engine import Engine, RunResult
from swarm.config.scenario import load_scenario, parse_scenario

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("engine")

H = math.sqrt(0.5)
# Desired edges of the section IV links, by hand (docs/MATH.md §2): 4→1, 1→2, 1→3.
E_D = np.array([[-H, -H, 0.0], [-H, H, 1.0], [-2 * H, 2 * H, 0.0]])
P_D = {1: np.array([-H, -H, 0.0]), 2: np.array([-2 * H, 0.0, 1.0]),
       3: np.array([-3 * H, H, 0.0])}
# Edge Laplacian of (17), typed in from docs/MATH.md §7.
L_E = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])
DT = 0.01


def closed_loop_mapping() -> dict[str, Any]:
    """Topology (17), no obstacles, no feedforward, k = 1, static leader, ideal actuators."""
    offset = {1: (0.2, -0.1, 0.05), 2: (-0.1, 0.15, -0.1), 3: (0.1, 0.1, 0.15)}
    return {
        "name": "closed_loop",
        "tick_hz": 100,
        "settle_s": 6.0,
        "robot_defaults": {"radius": 0.15, "max_speed": 2.0},
        "leader": {"id": 4, "speed": 0.1, "waypoints": [[0.0, 0.0, 0.0]]},
        "robots": [{"id": i, "initial": [float(v) for v in P_D[i] + np.array(offset[i])]}
                   for i in (1, 2, 3)],
        "links": [
            {"parent": 4, "child": 1, "alpha": "5pi/4", "beta": 0, "d": 1.0},
            {"parent": 1, "child": 2, "alpha": "3pi/2", "beta": "pi/4", "d": math.sqrt(2.0)},
            {"parent": 1, "child": 3, "alpha": "3pi/2", "beta": 0, "d": 2.0},
        ],
        "control": {"k": 1.0, "omega": 0.5, "feedforward": False},
        "apf": {"eta": 0.002, "d0": 0.05, "d_r": 0.5, "d_sen": 2.0, "f_max": 1.0,
                "delta": 0.1},
        "trigger": {"sigma": 1.0, "gamma": 0.2},
        "physics": {"actuator_tau": 0.0},
    }


def link_errors(trace_p: np.ndarray, ids: list[int]) -> np.ndarray:
    """Δe_l(t) = p_child − p_parent − e_l^d for the links 4→1, 1→2, 1→3; shape (T, 3, 3)."""
    col = {rid: k for k, rid in enumerate(ids)}
    p = {rid: trace_p[:, col[rid]] for rid in (1, 2, 3, 4)}
    return np.stack([p[1] - p[4] - E_D[0], p[2] - p[1] - E_D[1], p[3] - p[1] - E_D[2]], axis=1)


def test_closed_loop_matches_edge_laplacian_flow() -> None:
    sc = parse_scenario(closed_loop_mapping(), "closed_loop.yaml")
    result = Engine(sc, "continuous", trace=True).run(6.0)
    tr = result.trace
    assert tr is not None
    for r in result.summary["robots"].values():
        assert r["avoidance_ticks"] == 0 and r["reduction"] == 0.0
    t = np.array(tr.t)
    assert len(t) == 600
    np.testing.assert_allclose(t, np.arange(600) * DT, atol=1e-9)
    de = link_errors(np.array(tr.p), tr.ids)
    de0 = de[0]
    assert np.linalg.norm(de0) > 0.3                       # a non-trivial start
    expected = np.array([expm(-L_E * tk) @ de0 for tk in t])
    # Euler at dt = 0.01 departs from exp(−L_e t) by O(dt·t e^{−t}) ≈ 2e-3 of ‖Δe(0)‖
    tol = 0.01 * np.abs(de0).max()
    np.testing.assert_allclose(de, expected, atol=tol)
    # the discrete flow Δe_{k+1} = (I − dt L_e) Δe_k holds to rounding
    step = np.eye(3) - DT * L_E
    disc = [de0]
    for _ in range(len(t) - 1):
        disc.append(step @ disc[-1])
    np.testing.assert_allclose(de, np.array(disc), atol=1e-9)
    # the test discriminates: without the off-diagonal coupling the prediction is rejected
    decoupled = np.array([math.exp(-tk) * de0 for tk in t])
    assert np.abs(de - decoupled).max() > 10 * tol
    # and the formation converges
    assert np.linalg.norm(de[-1]) < 0.05 * np.linalg.norm(de0)


def test_closed_loop_trace_matches_summary_errors() -> None:
    sc = parse_scenario(closed_loop_mapping(), "closed_loop.yaml")
    result = Engine(sc, "continuous", trace=True).run(1.0)
    tr = result.trace
    de = link_errors(np.array(tr.p), tr.ids)
    err = np.array(tr.err)                                 # (T, N), leader first
    np.testing.assert_allclose(err[:, 1:], np.linalg.norm(de, axis=2), atol=1e-12)
    for rid, r in result.summary["robots"].items():
        assert r["final_error_m"] == pytest.approx(err[-1, tr.ids.index(int(rid))], abs=1e-12)


def _strip(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k != "wall_s"}


@pytest.mark.parametrize(("name", "duration"), [("paper_pool", None), ("paper_sim", 8.0)])
def test_determinism_same_seed_same_summary(name: str, duration: float | None) -> None:
    sc = load_scenario(name)
    a = Engine(sc, "event", seed=11, noise=True).run(duration).summary
    b = Engine(sc, "event", seed=11, noise=True).run(duration).summary
    assert _strip(a) == _strip(b)
    c = Engine(sc, "event", seed=12, noise=True).run(duration).summary
    assert _strip(a)["robots"] != _strip(c)["robots"]


@pytest.fixture(scope="module")
def paper_sim_event() -> RunResult:
    return Engine(load_scenario("paper_sim"), "event", trace=True).run()


@pytest.fixture(scope="module")
def paper_sim_continuous() -> RunResult:
    return Engine(load_scenario("paper_sim"), "continuous", trace=True).run()


def _check_counts(result: RunResult) -> None:
    """The summary's counts against the run's trace, which records each tick's decision
    (event, avoidance mode) apart from the controller's counters. Kills: an inflated or
    deflated event or avoidance count, updates other than the ticks with a broadcast."""
    summary, tr = result.summary, result.trace
    assert tr is not None
    n_ticks = round(summary["duration_s"] * summary["tick_hz"])
    event, mode = np.array(tr.event, dtype=bool), np.array(tr.mode, dtype=bool)
    assert event.shape[0] == n_ticks
    for rid, r in summary["robots"].items():
        col = tr.ids.index(int(rid))
        assert r["ticks"] == n_ticks
        assert r["events"] == int(event[:, col].sum())
        assert r["avoidance_ticks"] == int(mode[:, col].sum())
        assert r["updates"] == int((event[:, col] | mode[:, col]).sum())
        assert r["reduction"] == pytest.approx(1.0 - r["updates"] / n_ticks)


def test_paper_sim_event(paper_sim_event: RunResult) -> None:
    _check_counts(paper_sim_event)
    s = paper_sim_event.summary
    assert s["collisions"] == 0
    assert s["min_clearance_m"] > 0.0
    assert {"sphere_a", "sphere_b"} <= set(s["obstacles_triggering_avoidance"])
    assert set(s["robots"]) == {"1", "2", "3"}
    for rid, r in s["robots"].items():   # (the reduction itself is tuned elsewhere)
        assert r["rms_error_last10pct_m"] < 0.05, rid


def test_paper_sim_continuous_has_no_reduction(paper_sim_continuous: RunResult) -> None:
    _check_counts(paper_sim_continuous)
    s = paper_sim_continuous.summary
    for r in s["robots"].values():
        assert r["reduction"] == 0.0
        assert r["updates"] == r["ticks"]
    assert s["collisions"] == 0


@pytest.mark.parametrize("period", [0.25, 0.5])
def test_paper_sim_periodic_event_count(period: float) -> None:
    sc = load_scenario("paper_sim")
    duration = 15.0                                        # open water: no obstacle yet
    result = Engine(sc, f"periodic:{period}", trace=True).run(duration)
    _check_counts(result)
    s = result.summary
    assert s["trigger"] == "periodic"
    for r in s["robots"].values():
        assert r["avoidance_ticks"] == 0
        assert abs(r["events"] - r["ticks"] * sc.tick / period) <= 1.0
