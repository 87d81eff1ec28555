"""Scenario files: the shipped ones load, bad ones fail with the field path and the problem."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import swarm.config.scenario as scenario_mod
from swarm.config.scenario import available_scenarios, load_scenario, parse_scenario
from swarm.errors import ScenarioError

SCENARIO_DIR = Path(scenario_mod.__file__).resolve().parent / "scenarios"
SHIPPED = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def raw(name: str) -> dict[str, Any]:
    return yaml.safe_load((SCENARIO_DIR / f"{name}.yaml").read_text(encoding="utf-8"))


# -- the shipped scenarios ----------------------------------------------------------------
def test_available_scenarios_lists_the_files() -> None:
    assert available_scenarios() == SHIPPED
    assert "paper_sim" in SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_loads(name: str) -> None:
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.graph.root == sc.leader.id
    assert len(sc.links) == len(sc.robots) == sc.graph.m
    assert sc.tick_hz > 0 and sc.duration_s > 0
    # every robot is a child of exactly one link, and its desired offset is finite
    offsets = sc.desired_offsets()
    for r in sc.robots:
        assert sc.graph.parent(r.id) is not None
        assert np.all(np.isfinite(offsets[r.id]))
    # and the same file loads by path
    assert load_scenario(SCENARIO_DIR / f"{name}.yaml").name == name


def test_paper_sim_is_section_iv() -> None:
    sc = load_scenario("paper_sim")
    # rows in the paper's order 1, 2, 3, 4: the graph lists the leader first
    order = [sc.robot_ids.index(r) + 1 for r in (1, 2, 3)] + [0]
    lap = sc.graph.laplacian()[np.ix_(order, order)]
    np.testing.assert_array_equal(lap, [[1, 0, 0, -1], [-1, 1, 0, 0], [-1, 0, 1, 0],
                                        [0, 0, 0, 0]])
    assert sc.links[0].alpha == pytest.approx(5 * math.pi / 4)
    assert sc.links[1].alpha == pytest.approx(3 * math.pi / 2)
    assert sc.links[1].beta == pytest.approx(math.pi / 4)
    assert sc.links[1].d == pytest.approx(math.sqrt(2))
    assert (sc.apf.delta, sc.trigger.sigma, sc.trigger.gamma) == (0.1, 1.0, 0.2)
    spheres = {o.name: o for o in sc.obstacles}
    assert spheres["sphere_a"].center == (5, 9, 0) and spheres["sphere_a"].radius == 0.2
    assert spheres["sphere_b"].center == (11, 5, 0) and spheres["sphere_b"].radius == 0.2
    off = sc.desired_offsets()
    np.testing.assert_allclose(off[1], [-0.707, -0.707, 0.0], atol=1e-3)
    np.testing.assert_allclose(off[2], [-1.414, 0.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(off[3], [-2.121, 0.707, 0.0], atol=1e-3)


@pytest.mark.skipif("paper_pool" not in SHIPPED, reason="paper_pool not written yet")
def test_paper_pool_is_section_v() -> None:
    sc = load_scenario("paper_pool")
    assert len(sc.robots) == 2
    order = [sc.robot_ids.index(r) + 1 for r in (1, 2)] + [0]
    lap = sc.graph.laplacian()[np.ix_(order, order)]
    np.testing.assert_array_equal(lap, [[1, 0, -1], [-1, 1, 0], [0, 0, 0]])
    assert [(lk.alpha, lk.beta, lk.d) for lk in sc.links] == [(3.8, 0.0, 0.8), (2.48, 0.0, 0.8)]
    assert (sc.apf.delta, sc.trigger.sigma, sc.trigger.gamma) == (0.0, 1.0, 0.5)
    assert sc.tank is not None
    lo, hi = sc.tank
    assert tuple(h - l for l, h in zip(lo, hi)) == pytest.approx((4.0, 3.2, 1.0))
    assert all(r.radius == 0.15 and r.max_speed == 0.6 for r in sc.robots)


def test_angle_forms() -> None:
    data = raw("paper_sim")
    data["links"][0]["alpha"] = "225deg"
    data["links"][1]["alpha"] = "-pi/2"
    data["links"][2]["alpha"] = 4.71238898038469
    data["links"][1]["beta"] = "0.25pi"
    sc = parse_scenario(data, "angles.yaml")
    assert sc.links[0].alpha == pytest.approx(5 * math.pi / 4)
    assert sc.links[1].alpha == pytest.approx(-math.pi / 2)
    assert sc.links[2].alpha == pytest.approx(3 * math.pi / 2)
    assert sc.links[1].beta == pytest.approx(math.pi / 4)


def test_unmodified_mapping_parses() -> None:
    # the bad cases below differ from this only by the edit they make
    sc = parse_scenario(raw("paper_sim"), "bad.yaml")
    assert sc.source == "bad.yaml"


# -- bad mappings -------------------------------------------------------------------------
Edit = Callable[[dict[str, Any]], None]


def _set(path: str, value: Any) -> Edit:
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]

    def edit(d: dict[str, Any]) -> None:
        node: Any = d
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value

    return edit


def _del(path: str) -> Edit:
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]

    def edit(d: dict[str, Any]) -> None:
        node: Any = d
        for k in keys[:-1]:
            node = node[k]
        del node[keys[-1]]

    return edit


def _cycle(d: dict[str, Any]) -> None:
    d["links"][1].update(parent=3, child=2)
    d["links"][2].update(parent=2, child=3)


def _outside_tank(d: dict[str, Any]) -> None:
    d["tank"] = {"lo": [-3.0, -3.0, -1.0], "hi": [3.0, 3.0, 1.0]}
    d["robots"][0]["initial"] = [-2.9, 0.0, 0.0]        # 0.1 m from the wall, radius 0.15


def _both(*edits: Edit) -> Edit:
    def edit(d: dict[str, Any]) -> None:
        for e in edits:
            e(d)

    return edit


BAD: list[tuple[str, Edit, list[str]]] = [
    ("unknown-robot-in-link", _set("links.1.child", 9),
     ["bad.yaml.links[1].child", "unknown robot 9"]),
    ("unknown-parent-in-link", _set("links.2.parent", 42),
     ["bad.yaml.links[2].parent", "unknown robot 42"]),
    ("cycle", _cycle, ["bad.yaml.links", "cycle", "robot 2"]),
    ("two-parents", _set("links.2.child", 2), ["bad.yaml.links", "robot 2", "two parents"]),
    ("leader-as-child", _set("links.1.child", 4), ["bad.yaml.links[1].child", "leader"]),
    ("gamma-above-bound", _set("trigger.gamma", 0.6),
     ["bad.yaml.trigger.gamma", "expected <= 0.5", "0.6"]),
    ("gamma-zero", _set("trigger.gamma", 0.0), ["bad.yaml.trigger", "gamma", "> 0"]),
    ("negative-obstacle-radius", _set("obstacles.0.radius", -0.2),
     ["bad.yaml.obstacles[0].radius", "expected > 0", "-0.2"]),
    ("negative-robot-radius", _set("robots.1.radius", -0.15),
     ["bad.yaml.robots[1].radius", "expected > 0", "-0.15"]),
    ("negative-default-radius", _set("robot_defaults.radius", -0.15),
     ["bad.yaml.robot_defaults.radius", "expected > 0"]),
    ("negative-link-length", _set("links.0.d", -1.0), ["bad.yaml.links[0].d", "expected > 0"]),
    ("missing-leader-trajectory", _del("leader.waypoints"),
     ["bad.yaml.leader.waypoints", "missing"]),
    ("empty-leader-trajectory", _set("leader.waypoints", []),
     ["bad.yaml.leader.waypoints", "at least one waypoint"]),
    ("missing-leader", _del("leader"), ["bad.yaml.leader", "missing"]),
    ("bad-waypoint", _set("leader.waypoints.1", [1.0, 2.0]),
     ["bad.yaml.leader.waypoints[1]", "[x, y, z]"]),
    ("unknown-top-field", _set("tick_hzz", 50), ["bad.yaml.tick_hzz", "unknown field"]),
    ("unknown-nested-field", _set("apf.etta", 0.1), ["bad.yaml.apf.etta", "unknown field"]),
    ("unknown-link-field", _set("links.0.gamma", 0.1),
     ["bad.yaml.links[0].gamma", "unknown field"]),
    ("angle-string-malformed", _set("links.0.alpha", "5pi/"),
     ["bad.yaml.links[0].alpha", "angle", "'5pi/'"]),
    ("angle-string-words", _set("links.2.beta", "five degrees"),
     ["bad.yaml.links[2].beta", "angle", "'five degrees'"]),
    ("angle-unit-unknown", _set("links.1.alpha", "90grad"),
     ["bad.yaml.links[1].alpha", "angle"]),
    ("leader-faster-than-robots", _set("leader.speed", 0.7),
     ["bad.yaml.leader.speed", "max_speed", "0.6", "0.7"]),
    ("leader-faster-than-slowest", _set("robots.2.max_speed", 0.3),
     ["bad.yaml.leader.speed", "0.3"]),
    ("robot-outside-tank", _outside_tank, ["bad.yaml.robots", "robot 1", "outside the tank"]),
    ("tank-inverted", _set("tank", {"lo": [1.0, -3.0, -1.0], "hi": [-1.0, 3.0, 1.0]}),
     ["bad.yaml.tank", "hi > lo"]),
    ("not-a-number", _set("control.k", "fast"), ["bad.yaml.control.k", "number", "'fast'"]),
    ("bool-is-not-a-number", _set("tick_hz", True), ["bad.yaml.tick_hz", "number"]),
    ("nan-number", _set("apf.eta", float("nan")), ["bad.yaml.apf.eta", "finite"]),
    ("omega-out-of-range", _set("control.omega", 1.5), ["bad.yaml.control", "omega"]),
    ("d0-above-dr", _set("apf.d0", 0.6), ["bad.yaml.apf", "d0"]),
    ("duplicate-robot-id", _set("robots.1.id", 1), ["bad.yaml.robots", "1", "twice"]),
    ("leader-id-is-a-robot", _set("leader.id", 2), ["bad.yaml.leader.id", "2"]),
    ("robot-id-not-integer", _set("robots.0.id", 1.5), ["bad.yaml.robots[0].id", "integer"]),
    ("obstacle-type", _set("obstacles.1.type", "cube"),
     ["bad.yaml.obstacles[1].type", "'cube'"]),
    ("duplicate-obstacle", _set("obstacles.1.name", "sphere_a"),
     ["bad.yaml.obstacles", "'sphere_a'", "twice"]),
    ("robots-not-a-list", _set("robots", {"id": 1}), ["bad.yaml.robots", "list"]),
    ("valid-smaller-tree", _both(_del("links.2"), _del("robots.2")),  # sanity: still valid
     []),
]


@pytest.mark.parametrize(("edit", "expected"), [pytest.param(e, x, id=n) for n, e, x in BAD])
def test_bad_scenario_rejected(edit: Edit, expected: list[str]) -> None:
    data = copy.deepcopy(raw("paper_sim"))
    edit(data)
    if not expected:
        parse_scenario(data, "bad.yaml")
        return
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "bad.yaml")
    msg = str(info.value)
    for text in expected:
        assert text in msg, f"{text!r} not in {msg!r}"
    assert "\n" not in msg


def test_robot_missing_link_is_two_roots() -> None:
    data = raw("paper_sim")
    del data["links"][2]                             # robot 3 has no parent
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "bad.yaml")
    msg = str(info.value)
    assert "bad.yaml.links" in msg and "root" in msg and "3" in msg


def test_robot_on_tank_boundary_accepted() -> None:
    data = raw("paper_sim")
    data["tank"] = {"lo": [-3.0, -3.0, -1.0], "hi": [3.0, 3.0, 1.0]}
    data["robots"][0]["initial"] = [-2.75, 0.0, 0.0]   # touching the wall x = −3
    assert parse_scenario(data, "ok.yaml").tank is not None


@pytest.mark.parametrize("angle", ["pi/0", ".pi", "-.pi"])
def test_degenerate_angle_strings_are_scenario_errors(angle: str) -> None:
    data = raw("paper_sim")
    data["links"][0]["alpha"] = angle
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "bad.yaml")
    assert "bad.yaml.links[0].alpha" in str(info.value)


def test_robot_id_out_of_range() -> None:
    data = raw("paper_sim")
    data["robots"][0]["id"] = 70000
    data["links"][0]["child"] = 70000
    data["links"][1]["parent"] = 70000
    data["links"][2]["parent"] = 70000
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "bad.yaml")
    assert "bad.yaml.robots" in str(info.value) and "70000" in str(info.value)


@pytest.mark.parametrize("leader_id", [70000, -1])
def test_leader_id_out_of_range(leader_id: int) -> None:
    data = raw("paper_sim")
    data["leader"]["id"] = leader_id
    data["links"][0]["parent"] = leader_id
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "bad.yaml")
    assert "bad.yaml.leader.id" in str(info.value)


# -- files --------------------------------------------------------------------------------
def test_unknown_scenario_name() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("no_such_scenario")
    msg = str(info.value)
    assert "no_such_scenario" in msg and "no such scenario" in msg and "paper_sim" in msg


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "absent.yaml")
    assert "absent.yaml" in str(info.value) and "cannot read" in str(info.value)


def test_invalid_yaml(tmp_path: Path) -> None:
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\nrobots: [1, 2\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    assert "broken.yaml" in str(info.value) and "invalid YAML" in str(info.value)


def test_not_a_mapping(tmp_path: Path) -> None:
    f = tmp_path / "list.yaml"
    f.write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    assert "list.yaml" in str(info.value) and "mapping" in str(info.value)


def test_error_from_file_names_the_file(tmp_path: Path) -> None:
    data = raw("paper_sim")
    data["trigger"]["gamma"] = 0.9
    f = tmp_path / "too_fast.yaml"
    f.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    assert "too_fast.yaml.trigger.gamma" in str(info.value)
