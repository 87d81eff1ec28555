"""Generated formation trees (swarm.config.generate): valid scenarios the engine runs cleanly."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

from simulator.engine import Engine
from swarm.config.generate import generate_tree
from swarm.config.scenario import load_scenario
from swarm.control.graph import gamma_bound

PAPER_SIM = yaml.safe_load(
    (Path(__file__).resolve().parent.parent / "swarm" / "config" / "scenarios" / "paper_sim.yaml")
    .read_text(encoding="utf-8"))


def _min_pairwise(points: np.ndarray) -> float:
    d = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    return float((d + np.eye(len(points)) * 1e9).min())


@pytest.mark.parametrize("n", [10, 100])
def test_tree_is_a_valid_scenario(n: int) -> None:
    sc = generate_tree(n, seed=3)
    assert len(sc.robots) == n and sc.graph.n == n + 1 and sc.graph.m == n
    assert sc.graph.root == sc.leader.id
    assert sc.tick_hz == 20.0 and sc.settle_s == 10.0
    # branching: nobody (the leader included) has more than 3 children
    assert max(len(sc.graph.children(r)) for r in sc.graph.robot_ids) <= 3
    # sensible links, robots start >= 1 m apart and near their desired places
    assert all(1.0 <= link.d <= 2.0 for link in sc.links)
    initial = np.array([r.initial for r in sc.robots])
    assert _min_pairwise(np.vstack([initial, np.zeros((1, 3))])) >= 1.0
    offsets = sc.desired_offsets()
    desired = np.array([offsets[r.id] for r in sc.robots])
    assert np.linalg.norm(initial - desired, axis=1).max() <= 0.1 + 1e-12
    # seen from above, no robot's place is under another's (the overhead camera would
    # not see its marker): kills a placement check in 3-D only
    assert _min_pairwise(np.vstack([desired, np.zeros((1, 3))])[:, :2]) >= 0.7
    # straight leader path at 0.3 m/s, about 30 s long
    traj = sc.leader.trajectory()
    assert sc.leader.speed == pytest.approx(0.3)
    assert len(sc.leader.waypoints) == 2
    assert traj.end_time - sc.leader.start_s == pytest.approx(30.0)
    # two spheres, not touching any robot at the start
    assert [o.name for o in sc.obstacles] == ["sphere_a", "sphere_b"]
    for ob in sc.obstacles:
        assert min(ob.distance(p, 0.15)[0] for p in initial) > sc.apf.d_r
    # paper_sim's gains, gamma within the graph's bound
    for key in ("k", "omega", "feedforward"):
        assert getattr(sc.control, key) == PAPER_SIM["control"][key]
    for key in ("eta", "d0", "d_r", "d_sen", "f_max", "delta"):
        assert getattr(sc.apf, key) == PAPER_SIM["apf"][key]
    assert sc.trigger.sigma == PAPER_SIM["trigger"]["sigma"]
    assert sc.trigger.c0 == PAPER_SIM["trigger"]["c0"]
    assert 0 < sc.trigger.gamma <= gamma_bound(sc.graph.laplacian()) + 1e-12
    assert sc.trigger.gamma == min(PAPER_SIM["trigger"]["gamma"],
                                   gamma_bound(sc.graph.laplacian()))
    assert sc.pendulum.k_g == PAPER_SIM["pendulum"]["k_g"]


def test_seed_determines_the_tree() -> None:
    a, b, c = generate_tree(30, seed=1), generate_tree(30, seed=1), generate_tree(30, seed=2)
    assert a.raw == b.raw
    assert a.raw != c.raw


@pytest.mark.parametrize("branching", [1, 2, 5])
def test_branching_bound(branching: int) -> None:
    sc = generate_tree(12, seed=0, branching=branching)
    children = Counter(link.parent for link in sc.link_ends)
    assert max(children.values()) <= branching
    if branching == 1:
        assert max(sc.graph.depth(r) for r in sc.robot_ids) == 12     # a chain


def test_mapping_is_a_scenario_file(tmp_path: Path) -> None:
    sc = generate_tree(10, seed=5, tick_hz=50.0)
    path = tmp_path / "tree10.yaml"
    path.write_text(yaml.safe_dump(dict(sc.raw), sort_keys=False), encoding="utf-8")
    again = load_scenario(path)
    assert again.tick_hz == 50.0
    assert again.robots == sc.robots and again.links == sc.links
    assert again.obstacles == sc.obstacles


@pytest.mark.parametrize("kwargs", [{"n_robots": 0}, {"n_robots": 2.5}, {"n_robots": True},
                                    {"n_robots": 5, "branching": 0},
                                    {"n_robots": 5, "tick_hz": 0.0},
                                    {"n_robots": 5, "tick_hz": math.inf}])
def test_bad_arguments(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        generate_tree(**kwargs)


def test_engine_runs_a_100_robot_tree_without_collisions() -> None:
    sc = generate_tree(100, seed=0)
    engine = Engine(sc)
    engine.step()
    # robots start far enough apart: nobody is in avoidance mode at the first tick
    assert not any(c.mode.avoidance for c in engine.ctrl.values())
    summary = engine.run(4.0).summary
    assert summary["collisions"] == 0
    assert summary["min_clearance_m"] > 0.0
    assert len(summary["robots"]) == 100
    assert all(r["ticks"] == 81 for r in summary["robots"].values())


def test_engine_full_run_of_a_small_tree_meets_both_spheres() -> None:
    sc = generate_tree(10, seed=0)
    summary = Engine(sc).run().summary
    assert summary["collisions"] == 0
    assert summary["obstacles_triggering_avoidance"] == ["sphere_a", "sphere_b"]
    assert max(r["final_error_m"] for r in summary["robots"].values()) < 0.1


@pytest.mark.parametrize("trigger", ["event", "continuous", "periodic:0.5"])
def test_large_swarm_path_matches_small_swarm_path(trigger: str,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """The vectorized, cell-grid engine and physics give the very same run as the float path."""
    import simulator.engine as engine_mod
    import simulator.physics as physics_mod

    sc = generate_tree(24, seed=4)
    runs = []
    for threshold in (10**6, 2):
        monkeypatch.setattr(physics_mod, "VECTORIZE_FROM", threshold)
        monkeypatch.setattr(engine_mod, "VECTORIZE_FROM", threshold)
        result = Engine(sc, trigger, noise=True, trace=True).run(12.0)
        del result.summary["wall_s"]
        runs.append((result.summary, result.trace.arrays()))
    (a, ta), (b, tb) = runs
    assert a == b
    for key in ta:
        np.testing.assert_array_equal(ta[key], tb[key])


# -- swarm generate: formations other than trees, the command, the files it writes ------
@pytest.mark.parametrize("kind", ["chain", "wedge", "grid"])
def test_regular_formations_are_valid_and_spaced(kind: str) -> None:
    """Kills: links built from the wrong angle convention (the desired positions would
    not be where the generator put them), robots closer than the spacing."""
    from swarm.config.generate import MIN_SPACING, generate_formation

    sc = generate_formation(kind, 9, seed=2, obstacles=0)
    assert len(sc.robots) == 9 and sc.obstacles == () and sc.graph.root == 0
    offsets = sc.desired_offsets()
    pts = np.array([offsets[i] for i in [0, *sc.robot_ids]])
    assert _min_pairwise(pts) >= MIN_SPACING - 1e-9
    assert all(p[0] < 0 for p in pts[1:])          # every robot behind the leader
    if kind == "chain":
        assert [sc.graph.parent(i) for i in sc.robot_ids] == list(range(9))


def test_obstacle_count_is_exact_or_an_error() -> None:
    """--obstacles K gives K spheres, or says there is no room (never silently fewer)."""
    from swarm.config.generate import generate_formation

    assert len(generate_formation("tree", 12, seed=1, obstacles=4).obstacles) == 4
    with pytest.raises(ValueError, match="room for only"):
        generate_formation("chain", 2, seed=1, obstacles=40)


def test_generate_command_writes_a_file_simulate_and_compose_run(tmp_path: Path) -> None:
    """``swarm generate grid --robots 6 -o F``: the file loads to the same scenario, runs in
    ``swarm simulate`` with every robot converged (exit 0), and ``swarm compose`` lists a
    camera service per tile. Kills: a YAML dump that does not round-trip, a generated
    scenario that fails its own verdict."""
    import subprocess
    import sys

    out = tmp_path / "g.yaml"
    gen = subprocess.run([sys.executable, "-m", "swarm", "generate", "grid", "--robots", "6",
                          "--seed", "4", "-o", str(out)], capture_output=True, text=True,
                         timeout=60)
    assert gen.returncode == 0, gen.stderr
    sc = load_scenario(out)
    assert sc.name == "grid6" and len(sc.robots) == 6
    sim = subprocess.run([sys.executable, "-m", "swarm", "simulate", str(out), "--quiet"],
                         capture_output=True, text=True, timeout=120)
    assert sim.returncode == 0, sim.stdout + sim.stderr
    comp = subprocess.run([sys.executable, "-m", "swarm", "compose", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert comp.returncode == 0, comp.stderr
    services = yaml.safe_load(comp.stdout)["services"]
    cams = [name for name in services if name.startswith("camera")]
    assert len(cams) == len(sc.cameras)
    assert {f"robot{i}" for i in sc.robot_ids} <= set(services)


def test_top_view_spacing_zero_gives_the_recorded_benchmark_trees() -> None:
    """``top_view_spacing=0`` is the generator before its top-view rule (the engine
    benchmarks' trees, bench/_common.py RECORDED_TREES): for tree20 it admits a pair of
    places closer than 0.7 m seen from above, which the default refuses; bad values are
    named. Kills: the parameter ignored (both trees equal), the check inverted."""
    old = generate_tree(20, 0, top_view_spacing=0.0)
    new = generate_tree(20, 0)

    def top_gap(sc) -> float:
        ids = [r.id for r in sc.robots]
        off = sc.desired_offsets()
        return _min_pairwise(np.array([off[i] for i in ids])[:, :2])

    assert top_gap(old) < 0.7 <= top_gap(new)
    with pytest.raises(ValueError, match="top_view_spacing"):
        generate_tree(5, 0, top_view_spacing=-1.0)
