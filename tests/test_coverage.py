"""Camera set-up (swarm/config/coverage.py): derived tiles, one owner per robot, coverage check."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from simulator.camera import CameraModel
from swarm.config.camera import CameraSpec
from swarm.config.coverage import (
    CameraTile,
    fix_seq,
    marker_half_m,
    required_points,
    sample_path,
    split_frame,
    tile_grid,
)
from swarm.config.generate import generate_tree
from swarm.config.scenario import load_scenario, parse_scenario
from swarm.errors import ScenarioError
from swarm.net.receive import SeqGuard

POOL = yaml.safe_load((Path(__file__).resolve().parent.parent / "swarm" / "config"
                       / "scenarios" / "paper_pool.yaml").read_text(encoding="utf-8"))


def _two_tiles(margin: float = 0.9) -> tuple[CameraTile, ...]:
    base = CameraSpec(px_per_m=90.0, miss_prob=0.0, pixel_noise=0.0, blur_px=0.0)
    tiles = tile_grid((-4.0, -1.5), (4.0, 1.5), base, margin, max_px=540)   # 6 m views
    assert len(tiles) == 2
    return tiles


def test_every_point_has_exactly_one_owner_and_views_overlap() -> None:
    """Kills: cores that overlap (double fixes) or leave a gap (a robot nobody reports),
    outer cores that do not extend beyond the region, views not grown by the margin."""
    base = CameraSpec(px_per_m=90.0)
    tiles = tile_grid((-10.0, -7.0), (12.0, 8.0), base, 0.9, max_px=900)
    assert len(tiles) > 4
    rng = np.random.default_rng(1)
    for x, y in rng.uniform(-30.0, 30.0, size=(3000, 2)):
        assert sum(t.owns(x, y) for t in tiles) == 1, (x, y)
    for t in tiles:
        (cx, cy), (w, h) = t.spec.center, t.spec.view_m
        assert max(w, h) * base.px_per_m <= 900 + 1
        x0, y0, x1, y1 = t.core
        # a finite core edge lies `margin` inside the view
        for edge, bound in ((x0, cx - w / 2), (y0, cy - h / 2)):
            if edge > -1e8:
                assert edge - bound == pytest.approx(0.9, abs=1e-3)
        for edge, bound in ((x1, cx + w / 2), (y1, cy + h / 2)):
            if edge < 1e8:
                assert bound - edge == pytest.approx(0.9, abs=1e-3)


@pytest.mark.parametrize("tracking", [False, True])
def test_a_robot_crossing_tiles_keeps_one_fix_per_frame(tracking: bool) -> None:
    """A robot driven across the boundary of two tiles, each its own CameraModel: every
    frame exactly one camera reports it (in the overlap both detect it, only the owner
    reports), the fix is accurate, and the robot's receiver accepts it after the hand-
    over. Kills: reporting every detection (two fixes in the overlap), ownership by view
    instead of core (a gap or a double), a view not grown by the margin (no detection
    near the edge), a fix_seq that is not the frame instant's (the new camera's fixes
    dropped as stale after the hand-over; camera_node numbers its fixes with it). With
    tracking windows (what camera_node runs): the same, and the owner finds the robot in
    its window once it has a velocity. Kills, tracking: a fix from a neighbour tile's
    window counted by a camera that does not own it (two fixes), windows that lose a
    robot moving at 0.5 m/s (a window miss on the owner)."""
    tiles = _two_tiles()
    models = [CameraModel(t.spec, 5, seed=k) for k, t in enumerate(tiles)]
    guard = SeqGuard()      # the robot's receiver: drops a fix not newer than the last
    both_detected = 0
    for k, x in enumerate(np.linspace(-2.0, 2.0, 81)):     # the cores meet at x = 0;
        # 5 cm a frame: 0.5 m/s at 10 Hz
        truth = {3: np.array([x, 0.3, 0.0])}
        frame_wall = 1.8e9 + 0.1 * k
        reported = []
        detected = 0
        for tile, model in zip(tiles, models):
            in_view, owned = split_frame(tile, truth)
            if not in_view:
                continue
            positions = {i: np.asarray(p) for i, p in in_view.items()}
            misses = model.window_misses
            fixes = (model.observe_tracked(positions, 0.1 * k, must=owned) if tracking
                     else model.observe(positions))
            if owned and k >= 2:    # the owner keeps it in its window (misses happen
                # to a robot leaving the view)
                assert model.window_misses == misses, x
            detected += 3 in fixes
            reported += [fixes[i] for i in fixes if i in owned]
            # ... and the robot accepts each reported fix, whichever camera sent it
            assert all(guard.accept(("camera", 3), fix_seq(frame_wall))
                       for i in fixes if i in owned), x
        assert len(reported) == 1, x
        assert np.linalg.norm(reported[0].p[:2] - truth[3][:2]) < 0.02, x
        both_detected += detected == 2
    assert both_detected >= 10      # the overlap is really seen twice
    if tracking:
        for model in models:        # tracked in its windows, not searched frame by frame
            assert model.window_fixes >= 10
            assert model.full_searches <= model.window_misses + 3


def test_empty_tile_is_not_rendered() -> None:
    """split_frame leaves out robots far from a tile (and so an empty tile renders
    nothing); a robot just over the view's edge is still in view (marker margin)."""
    a, b = _two_tiles()
    far = {1: (3.5, 0.0, 0.0)}
    assert split_frame(a, far) == ({}, set())
    in_view, owned = split_frame(b, far)
    assert 1 in in_view and owned == {1}
    edge = a.spec.center[0] + a.spec.view_m[0] / 2 + 0.5 * marker_half_m(a.spec)
    assert 2 in split_frame(a, {2: (edge, 0.0, 0.0)})[0]


def test_generated_trees_get_cameras_that_see_every_place() -> None:
    """No camera section: the derived tiles hold every robot's desired position along the
    whole path (with its marker). Kills: a region from the initial positions only, the
    old fixed 4.4 x 3.6 m default."""
    for n in (8, 24, 64):
        sc = generate_tree(n, seed=3)
        assert "camera" not in sc.raw
        offsets = sc.desired_offsets()
        pts = required_points(sample_path(sc.leader.trajectory()),
                              np.array([offsets[r.id] for r in sc.robots]))
        m = marker_half_m(sc.cameras[0].spec)
        for x, y in pts:
            owners = [t for t in sc.cameras if t.owns(x, y)]
            assert len(owners) == 1
            assert owners[0].sees(x, y, -m), (n, x, y)
        assert sc.camera == sc.cameras[0].spec
    assert len(generate_tree(64, seed=3).cameras) > 1


def test_tank_scenario_without_camera_section_is_covered() -> None:
    """A pool with a tank and no camera section: the cameras cover the tank."""
    raw = copy.deepcopy(POOL)
    del raw["camera"]
    sc = parse_scenario(raw, "pool.yaml")
    (x0, y0, _), (x1, y1, _) = sc.tank
    for x in np.linspace(x0, x1, 9):
        for y in np.linspace(y0, y1, 9):
            assert any(t.owns(x, y) and t.sees(x, y) for t in sc.cameras)


def test_a_camera_that_misses_the_path_is_rejected_naming_the_region() -> None:
    """Kills: accepting a fixed view that loses robots on the way (issue: 21 of 24 robots
    without a fix), and a message without the uncovered region."""
    raw = copy.deepcopy(POOL)
    raw["camera"]["view_m"] = [2.0, 2.0]
    with pytest.raises(ScenarioError, match=r"does not cover x ∈ \[.*\] m, y ∈ \[.*\] m"
                                            r".*robots \[1, 2\]"):
        parse_scenario(raw, "pool.yaml")
    raw = copy.deepcopy(load_scenario("paper_sim").raw)
    raw["camera"]["view_m"] = [2.0, 2.0]
    with pytest.raises(ScenarioError, match=r"following view.*cannot hold robots"):
        parse_scenario(raw, "sim.yaml")


def test_shipped_scenarios_keep_their_single_camera() -> None:
    """The shipped scenarios' camera sections pass the check, unchanged."""
    for name in ("paper_sim", "paper_pool", "narrow_passage"):
        sc = load_scenario(name)
        assert len(sc.cameras) == 1 and sc.cameras[0].core is None
        assert sc.cameras[0].name == "camera"
        assert dataclasses.asdict(sc.camera)["view_m"] == tuple(sc.raw["camera"]["view_m"])


def test_compose_and_acl_know_every_camera() -> None:
    """Every tile is a compose service with its --tile, a Zenoh user, and an ACL subject
    allowed to put fixes and its own token. Kills: one 'camera' service for a tiled
    set-up (the other tiles' robots would never be localized in a deployment)."""
    from swarm.ops.compose import access_control, services, users

    sc = generate_tree(64, seed=3)
    svc = {s.name: s for s in services("t.yaml", sc)}
    for cam in sc.cameras:
        s = svc[cam.name]
        assert s.role == "camera"
        assert s.args[s.args.index("--tile") + 1] == str(cam.index)
    assert {c.name for c in sc.cameras} <= set(users(sc))
    acl = access_control(sc)
    subjects = {s["id"] for s in acl["subjects"]}
    rules = {r["id"]: r for r in acl["rules"]}
    for cam in sc.cameras:
        assert cam.name in subjects
        assert rules[f"{cam.name}_put"]["key_exprs"] == [f"swarm/{sc.name}/camera/*"]
        assert rules[f"{cam.name}_alive"]["key_exprs"] == [
            f"swarm/{sc.name}/alive/camera/{cam.index}"]


def test_probe_rates_count_fixes_per_robot_not_instants_across_tiles() -> None:
    """bench/scale.py's probe table: two tiles fixing different robots at frame instants
    offset by one physics step must not read as a camera at twice its rate; per robot,
    the fixes per second are counted. Kills: counting distinct instants across tiles as
    one camera's frames (the overstated rate of the previous table)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
    from _common import world_rates

    rows = []
    for k in range(10):                       # 1 s at 10 Hz, epoch 100, speed 1
        rows.append([100.0 + 0.1 * k + 0.02, 0.1 * k, 1.0])           # tile A: robot 1
        rows.append([100.0 + 0.1 * k + 0.03, 0.1 * k + 0.01, 2.0])    # tile B: robot 2
    w = world_rates(rows, 100.0, 1.0, 0.0, 1.0)
    assert w["per_s"] == pytest.approx(20.0)      # instants across tiles: overstated
    assert w["robot_fixes_per_s_median"] == pytest.approx(10.0)
    assert w["robot_fixes_per_s_min"] == pytest.approx(10.0) and w["robots"] == 2
    assert w["lag_p50_ms"] == pytest.approx(20.0, abs=1e-6)
    truth = world_rates([r[:2] for r in rows], 100.0, 1.0, 0.0, 1.0)
    assert "robot_fixes_per_s_median" not in truth          # rows without a robot id
