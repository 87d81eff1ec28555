"""Tests of the camera configuration (swarm/config/camera.py) and model (simulator/camera.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from simulator.camera import (
    CalibrationError,
    CameraModel,
    Fix,
    dictionary_for,
    within,
)
from swarm.config.camera import CameraSpec
from swarm.errors import ScenarioError

WHERE = "pool.yaml: camera"


def spread(rng: np.random.Generator, n: int, center=(0.0, 0.0), half=(1.8, 1.4),
           gap: float = 0.5) -> list[np.ndarray]:
    """`n` random xy points in a box, at least `gap` apart (markers do not overlap)."""
    points: list[np.ndarray] = []
    while len(points) < n:
        p = np.asarray(center) + rng.uniform(-1.0, 1.0, 2) * np.asarray(half)
        if all(np.linalg.norm(p - q) > gap for q in points):
            points.append(p)
    return points


def rms_xy(fixes: dict[int, Fix], truth: dict[int, np.ndarray]) -> float:
    err = np.array([fixes[i].p[:2] - truth[i][:2] for i in fixes])
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


# ---------------------------------------------------------------- CameraSpec
def test_spec_defaults_and_mapping_round_trip():
    spec = CameraSpec()
    assert spec.image_size == (528, 432)
    assert spec.period_s == pytest.approx(0.1)
    assert CameraSpec.from_mapping({}, WHERE) == spec
    parsed = CameraSpec.from_mapping(
        {"rate_hz": 5, "view_m": [4, 3], "follow": True, "center": [1, -2]}, WHERE
    )
    assert parsed == CameraSpec(rate_hz=5.0, view_m=(4.0, 3.0), follow=True, center=(1.0, -2.0))
    assert isinstance(parsed.view_m, tuple) and isinstance(parsed.rate_hz, float)
    hash(parsed)


def test_noiseless_keeps_geometry():
    spec = CameraSpec(tilt=0.05, pixel_noise=9.0)
    ideal = spec.noiseless()
    assert (ideal.pixel_noise, ideal.blur_px, ideal.miss_prob, ideal.depth_std_m) == (0, 0, 0, 0)
    assert ideal.tilt == 0.05 and ideal.px_per_m == spec.px_per_m
    assert ideal.fix_std_m == spec.fix_std_m


@pytest.mark.parametrize(
    ("data", "field", "words"),
    [
        ({"rate": 10}, "rate", "unknown key"),
        ({"rate_hz": 0}, "rate_hz", "> 0"),
        ({"rate_hz": -3}, "rate_hz", "> 0"),
        ({"rate_hz": "10"}, "rate_hz", "expected a number"),
        ({"px_per_m": True}, "px_per_m", "expected a number"),
        ({"px_per_m": float("inf")}, "px_per_m", "finite"),
        ({"view_m": 4.4}, "view_m", "list of 2"),
        ({"view_m": [4.4, 3.6, 1.0]}, "view_m", "3 items"),
        ({"view_m": [4.4, 0]}, "view_m[1]", "> 0"),
        ({"follow": "yes"}, "follow", "true or false"),
        ({"follow": 1}, "follow", "true or false"),
        ({"center": [0, None]}, "center[1]", "expected a number"),
        ({"recenter_m": -0.1}, "recenter_m", ">= 0"),
        ({"marker_m": 0}, "marker_m", "> 0"),
        ({"marker_m": 0.05}, "marker_m", "px"),
        ({"marker_m": 3.0}, "marker_m", "fit in the view"),
        ({"tilt": -0.01}, "tilt", "[0, 0.2]"),
        ({"tilt": 0.5}, "tilt", "[0, 0.2]"),
        ({"pixel_noise": -1}, "pixel_noise", ">= 0"),
        ({"blur_px": -0.5}, "blur_px", ">= 0"),
        ({"miss_prob": 1.5}, "miss_prob", "[0, 1]"),
        ({"miss_prob": -0.1}, "miss_prob", "[0, 1]"),
        ({"depth_std_m": -0.01}, "depth_std_m", ">= 0"),
        ({"fix_std_m": 0}, "fix_std_m", "> 0"),
    ],
)
def test_spec_rejects_bad_values_naming_the_field(data, field, words):
    with pytest.raises(ScenarioError) as info:
        CameraSpec.from_mapping(data, WHERE)
    assert info.value.where == f"{WHERE}.{field}"
    assert words in info.value.problem
    assert "got" in info.value.problem


def test_spec_rejects_a_non_mapping_and_bad_direct_construction():
    with pytest.raises(ScenarioError) as info:
        CameraSpec.from_mapping([1, 2], WHERE)  # type: ignore[arg-type]
    assert info.value.where == WHERE
    with pytest.raises(ScenarioError, match=r"CameraSpec\.miss_prob"):
        CameraSpec(miss_prob=2.0)


# ------------------------------------------------------------- dictionaries
@pytest.mark.parametrize(
    ("max_id", "name"),
    [(0, "DICT_4X4_50"), (49, "DICT_4X4_50"), (50, "DICT_4X4_100"), (120, "DICT_4X4_250"),
     (250, "DICT_4X4_1000"), (999, "DICT_4X4_1000")],
)
def test_dictionary_is_the_smallest_that_holds_the_ids(max_id, name):
    assert dictionary_for(max_id)[0] == name


@pytest.mark.parametrize("bad", [-1, 1000, 2.5, True])
def test_dictionary_rejects_impossible_ids(bad):
    with pytest.raises(ValueError, match="max_marker_id"):
        dictionary_for(bad)


def test_id_120_is_observed():
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=120, seed=0)
    assert cam.dictionary_name == "DICT_4X4_250"
    truth = {120: np.array([0.7, -0.4, -0.2]), 7: np.array([-1.0, 0.9, -0.5])}
    fixes = cam.observe(truth)
    assert sorted(fixes) == [7, 120]
    assert rms_xy(fixes, truth) < 0.01


def test_ids_outside_the_dictionary_or_bad_positions_are_rejected():
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=10, seed=0)
    with pytest.raises(ValueError, match="marker id"):
        cam.observe({11: np.zeros(3)})
    with pytest.raises(ValueError, match="marker id"):
        cam.observe({-1: np.zeros(3)})
    with pytest.raises(ValueError, match="finite"):
        cam.observe({1: np.array([0.0, np.nan, 0.0])})
    with pytest.raises(ValueError, match="shape"):
        cam.observe({1: np.zeros(2)})


# ---------------------------------------------------------- geometry, images
def test_true_camera_is_a_perspective_map_and_calibration_recovers_it():
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=0)
    assert np.all(np.abs(cam.H_true[2, :2]) > 1e-4), "tilt must make H_true non-affine"
    H = cam.calibrate()
    assert cam.H is H
    assert cam.calibration_rms_px < 0.5
    # the calibrated and true maps agree over the view (to a small fraction of a pixel)
    hx, hy = np.array(cam.spec.view_m) / 2.0
    grid = np.array([[x, y] for x in np.linspace(-hx, hx, 9) for y in np.linspace(-hy, hy, 7)])
    h_true = np.c_[grid, np.ones(len(grid))] @ cam.H_true.T
    h_cal = np.c_[grid, np.ones(len(grid))] @ H.T
    gap = h_true[:, :2] / h_true[:, 2:] - h_cal[:, :2] / h_cal[:, 2:]
    assert np.max(np.linalg.norm(gap, axis=1)) < 0.5  # px


def test_calibration_fails_clearly_when_markers_are_unreadable():
    cam = CameraModel(CameraSpec(blur_px=6.0), max_marker_id=5, seed=0)
    with pytest.raises(CalibrationError, match="at least 4"):
        cam.calibrate()


def test_render_degrade_detect_shapes_and_centres():
    spec = CameraSpec()
    cam = CameraModel(spec.noiseless(), max_marker_id=20, seed=1)
    truth = {3: np.array([0.5, 0.5]), 12: np.array([-1.2, -0.8])}
    image = cam.render(truth, (0.0, 0.0))
    assert image.dtype == np.uint8 and image.shape == (432, 528)
    centres = cam.detect(image)
    assert sorted(centres) == [3, 12]
    for i, uv in centres.items():
        h = cam.H_true @ np.r_[truth[i], 1.0]
        assert np.linalg.norm(uv - h[:2] / h[2]) < 0.3  # px: diagonals meet at the centre
    noisy_cam = CameraModel(spec, max_marker_id=20, seed=1)
    before = image.copy()
    noisy = noisy_cam.degrade(image, np.random.default_rng(0))
    assert noisy.dtype == np.uint8 and noisy.shape == image.shape
    assert np.array_equal(image, before), "degrade must not modify its input"
    assert 4.0 < float(np.std(noisy.astype(float) - cv2_blur(image, spec.blur_px))) < 8.0


def cv2_blur(image: np.ndarray, sigma: float) -> np.ndarray:
    import cv2

    return cv2.GaussianBlur(image, (0, 0), sigmaX=sigma).astype(float)


def test_markers_outside_the_view_are_skipped():
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=0)
    empty = cam.render({}, (0.0, 0.0))
    assert np.array_equal(cam.render({1: np.array([9.0, 9.0])}, (0.0, 0.0)), empty)
    fixes = cam.observe({1: np.array([9.0, 9.0, 0.0]), 2: np.array([0.0, 0.0, -0.3])})
    assert sorted(fixes) == [2]


# --------------------------------------------------------------- the pipeline
def test_noiseless_fixed_view_recovers_positions_within_1cm():
    spec = CameraSpec(center=(0.5, -0.3)).noiseless()
    cam = CameraModel(spec, max_marker_id=10, seed=2)
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(5):
        xy = spread(rng, 4, center=spec.center)
        truth = {i: np.r_[p, rng.uniform(-0.8, 0.0)] for i, p in zip((1, 4, 6, 9), xy)}
        fixes = cam.observe(truth)
        assert sorted(fixes) == sorted(truth)
        errors.append(rms_xy(fixes, truth))
        for i, fix in fixes.items():
            assert fix.p[2] == truth[i][2]  # depth_std_m = 0
            np.testing.assert_array_equal(fix.std, [spec.fix_std_m, spec.fix_std_m, 0.0])
        np.testing.assert_array_equal(cam.view_center, spec.center)
    assert float(np.sqrt(np.mean(np.square(errors)))) < 0.01


def test_noiseless_following_view_recovers_positions_and_recentres():
    spec = CameraSpec(follow=True, recenter_m=1.0).noiseless()
    cam = CameraModel(spec, max_marker_id=10, seed=3)
    rng = np.random.default_rng(8)
    swarm = np.array([6.0, -4.0])  # far outside the configured centre (0, 0)
    offsets = spread(rng, 4, half=(1.3, 1.0))
    ids = (0, 2, 5, 10)

    def frame(center: np.ndarray) -> tuple[dict[int, Fix], dict[int, np.ndarray]]:
        truth = {i: np.r_[center + d, -0.2] for i, d in zip(ids, offsets)}
        return cam.observe(truth), truth

    fixes, truth = frame(swarm)  # the first frame centres on the swarm
    centroid = np.mean([p[:2] for p in truth.values()], axis=0)
    np.testing.assert_allclose(cam.view_center, centroid)
    assert sorted(fixes) == sorted(ids) and rms_xy(fixes, truth) < 0.01

    fixes, truth = frame(swarm + np.array([0.5, 0.4]))  # drift 0.64 m < recenter_m: view stays
    np.testing.assert_allclose(cam.view_center, centroid)
    assert sorted(fixes) == sorted(ids) and rms_xy(fixes, truth) < 0.01

    fixes, truth = frame(swarm + np.array([1.2, -0.3]))  # drift 1.24 m > recenter_m: re-centre
    np.testing.assert_allclose(cam.view_center, centroid + np.array([1.2, -0.3]))
    assert sorted(fixes) == sorted(ids) and rms_xy(fixes, truth) < 0.01


def test_default_noise_is_accurate_and_depth_is_noisy():
    spec = dataclasses.replace(CameraSpec(), miss_prob=0.0)
    cam = CameraModel(spec, max_marker_id=10, seed=4)
    rng = np.random.default_rng(9)
    xy_err, z_err = [], []
    for _ in range(10):
        truth = {i: np.r_[p, -0.4] for i, p in enumerate(spread(rng, 4))}
        fixes = cam.observe(truth)
        assert sorted(fixes) == sorted(truth)
        xy_err += [fixes[i].p[:2] - truth[i][:2] for i in fixes]
        z_err += [fixes[i].p[2] - truth[i][2] for i in fixes]
    assert float(np.sqrt(np.mean(np.sum(np.square(xy_err), axis=1)))) < 0.005
    assert 0.005 < float(np.std(z_err)) < 0.015  # depth_std_m = 0.01


def test_misses_happen_at_about_miss_prob():
    # high miss_prob on an ideal image: the drop itself
    cam = CameraModel(dataclasses.replace(CameraSpec().noiseless(), miss_prob=0.25), 10, seed=5)
    truth = {i: np.r_[p, 0.0] for i, p in enumerate(spread(np.random.default_rng(1), 4))}
    seen = sum(len(cam.observe(truth)) for _ in range(100))
    trials = 4 * 100  # binomial: mean 100 misses, std 8.7
    assert abs((trials - seen) - 0.25 * trials) < 35
    assert cam.dropped == trials - seen and cam.frames == 100
    # the defaults: the detector itself loses (almost) nothing beyond miss_prob = 0.03
    cam = CameraModel(CameraSpec(), max_marker_id=10, seed=6)
    truth = {i: np.r_[p, 0.0] for i, p in enumerate(spread(np.random.default_rng(2), 6))}
    seen = sum(len(cam.observe(truth)) for _ in range(80))
    trials = 6 * 80  # mean 14.4 misses, std 3.7
    assert 3 <= trials - seen <= 30
    assert trials - seen - cam.dropped <= 3


def test_a_run_is_reproducible_for_a_seed():
    truth = {1: np.array([0.3, 0.2, -0.1]), 2: np.array([-0.9, 0.4, -0.6])}

    def run(seed: int) -> list[np.ndarray]:
        cam = CameraModel(CameraSpec(), max_marker_id=5, seed=seed)
        return [fix.p for _ in range(5) for fix in cam.observe(truth).values()]

    a, b, c = run(11), run(11), run(12)
    assert len(a) == len(b) and all(np.array_equal(p, q) for p, q in zip(a, b))
    assert len(a) != len(c) or not all(np.array_equal(p, q) for p, q in zip(a, c))


# ------------------------------------------------------------------ tracking
def _tracked_run(cam: CameraModel, paths: dict[int, list[np.ndarray]], dt: float = 0.1,
                 must: set[int] | None = None) -> list[dict[int, Fix]]:
    """observe_tracked over frames k = 0, 1, ... of per-robot xyz paths."""
    frames = len(next(iter(paths.values())))
    return [cam.observe_tracked({i: p[k] for i, p in paths.items()}, k * dt, must=must)
            for k in range(frames)]


def _line(start, velocity, frames: int, dt: float = 0.1) -> list[np.ndarray]:
    return [np.asarray(start, float) + np.asarray(velocity, float) * k * dt
            for k in range(frames)]


def test_tracked_frames_detect_in_windows_as_accurately_as_the_whole_frame():
    """After the first frame (a full-tile search: no tracks yet) every robot is found in
    its predicted window, as accurately as the whole-frame pipeline finds it. Kills: a
    window's detection mapped back without the window's origin or its mosaic slot (fixes
    off by up to a frame), windows that never find their robot (one full search per
    frame), a first frame that does not search (no fixes at all)."""
    spec = CameraSpec(center=(0.5, -0.3)).noiseless()
    cam = CameraModel(spec, max_marker_id=10, seed=2)
    starts = spread(np.random.default_rng(7), 5, center=spec.center, half=(1.4, 1.0),
                    gap=0.7)
    paths = {i: _line(np.r_[p, -0.2], (0.2, -0.1, 0.0), 12)
             for i, p in zip((1, 3, 4, 6, 9), starts)}
    frames = _tracked_run(cam, paths)
    for k, fixes in enumerate(frames):
        assert sorted(fixes) == sorted(paths), k
        truth = {i: p[k] for i, p in paths.items()}
        assert rms_xy(fixes, truth) < 0.01, k
    assert cam.full_searches == 1 and cam.fallback_fixes == 5      # the first frame
    assert cam.window_fixes == 5 * 11 and cam.window_misses == 0
    assert cam.frames == 12 and cam.window_px is not None
    assert cam.window_px < min(cam.width, cam.height) / 3        # really a window


def test_a_fast_robot_is_kept_in_its_window_by_its_velocity():
    """A robot at 2 m/s moves 0.2 m a frame, more than the window's slack: the window is
    placed where its last two fixes extrapolate to. Kills: a prediction from the last
    fix alone (a window miss, then a full search, every frame)."""
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=1)
    frames = _tracked_run(cam, {2: _line((-1.5, 0.0, 0.0), (2.0, 0.5, 0.0), 14)})
    assert all(2 in f for f in frames)
    assert cam.window_misses == 1     # the second frame: no velocity yet
    assert cam.full_searches == 2     # that one and the first (no track)
    assert cam.window_fixes == 12


def test_a_robot_outside_its_predicted_window_is_found_by_a_full_tile_search():
    """A robot that jumps 1 m at frame 3 (far outside its window) is missed there that
    frame and the next (LOST_AFTER_MISSES = 2: a single miss is mostly the detector's),
    then found by the full-tile search, counted as such; the next frame takes the jump
    for its velocity and misses again, and as a robot last found by a search it is
    searched for at once; then its window follows it. Only frame 3 has no fix. Kills:
    no fallback (the robot never fixed again), a fallback that is not counted, a track
    not updated from the fallback's fix (a miss every frame after), a search after
    every single miss (4 searches), a search-found robot given the grace too (frame 5
    without a fix)."""
    from simulator.camera import LOST_AFTER_MISSES

    assert LOST_AFTER_MISSES == 2
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=3)
    path = _line((-1.0, 0.5, 0.0), (0.1, 0.0, 0.0), 3)
    path += [p + np.array([1.0, -0.8, 0.0]) for p in _line(path[-1], (0.1, 0.0, 0.0), 7)]
    other = _line((1.2, 1.0, 0.0), (0.0, -0.1, 0.0), 10)
    frames = _tracked_run(cam, {1: path, 4: other}, must={4})   # robot 1: no scan
    for k, fixes in enumerate(frames):
        assert sorted(fixes) == ([4] if k == 3 else [1, 4]), k
        if k != 3:
            assert np.linalg.norm(fixes[1].p[:2] - path[k][:2]) < 0.01, k
    assert cam.window_misses == 3                  # frames 3, 4 (the jump) and 5 (speed)
    assert cam.full_searches == 3                  # frame 0 (no tracks), 4 and 5
    assert cam.fallback_fixes == 2 + 2             # both robots at 0, robot 1 at 4 and 5
    assert cam.window_fixes == 2 * 10 - 2 - 3


def test_neighbours_in_each_others_window_give_one_fix_each():
    """Two robots 0.42 m apart with windows wide enough (0.4 m slack) that each marker
    lies wholly in the other's window too: each robot gets exactly one fix, its own,
    every frame. Kills: taking any id a window shows (a robot fixed at its neighbour's
    marker), slot arithmetic that hands a window's detection to the wrong robot."""
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=4)
    paths = {1: _line((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), 8),
             2: _line((0.42, 0.0, -0.3), (0.1, 0.0, 0.0), 8)}
    frames = len(paths[1])
    for k in range(frames):
        fixes = cam.observe_tracked({i: p[k] for i, p in paths.items()}, 0.1 * k,
                                    margin_m=0.4)
        assert sorted(fixes) == [1, 2], k
        for i in (1, 2):
            assert np.linalg.norm(fixes[i].p[:2] - paths[i][k][:2]) < 0.01, (k, i)
    assert cam.window_fixes == 2 * 7 and cam.full_searches == 1
    # each window really shows both markers
    assert cam.window_px is not None
    assert cam.window_px / 2 > (0.42 + cam.spec.marker_m * 8 / 6 / 2) * cam.spec.px_per_m


def test_robots_without_a_track_cost_a_full_search_only_on_the_scan_schedule():
    """A robot the full-tile search cannot find (its marker outside the image, but in
    the positions handed in) is searched for again only every RESEARCH_AFTER_S, or
    RESEARCH_MUST_S if the camera must report it, while a tracked robot stays in its
    window. Kills: a full search every frame for an unfindable robot (the cost the
    windows save), a must-robot that waits as long as the others."""
    from simulator.camera import RESEARCH_AFTER_S, RESEARCH_MUST_S

    frames = 30
    seen = _line((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), frames)
    hidden = [np.array([9.0, 9.0, 0.0])] * frames
    for must, period in (({1}, RESEARCH_AFTER_S), ({1, 2}, RESEARCH_MUST_S)):
        cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=5)
        out = _tracked_run(cam, {1: seen, 2: hidden}, must=must)
        assert all(sorted(f) == [1] for f in out)
        assert cam.full_searches == pytest.approx(frames * 0.1 / period, abs=1.01)
        assert cam.window_misses == 0


def test_an_occluded_robot_goes_on_the_scan_schedule():
    """Robot 2 moves under robot 3 (same xy: the higher id is drawn on top) and stays
    there: lost after LOST_AFTER_MISSES window misses, one full-tile search finds
    nothing, and from then on it costs a search only every RESEARCH_MUST_S. Kills: a
    track kept after a failed search (a search every frame until the track ages out)."""
    from simulator.camera import RESEARCH_MUST_S

    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=7)
    frames = 25
    top = [np.array([0.5, 0.0, 0.0])] * frames
    under = [np.array([-1.0 if k < 4 else 0.5, 0.0, -0.5]) for k in range(frames)]
    out = _tracked_run(cam, {2: under, 3: top})
    assert all(3 in f for f in out)
    assert [k for k, f in enumerate(out) if 2 not in f] == list(range(4, frames))
    assert cam.window_misses == 2                   # frames 4 and 5: then lost
    # frame 0 (no tracks), frame 5 (lost), then the scans: every RESEARCH_MUST_S
    scans = (frames - 1 - 5) * 0.1 / RESEARCH_MUST_S
    assert 2 + scans - 1 <= cam.full_searches <= 2 + scans + 1


def test_a_robot_handed_over_is_searched_for_at_once():
    """A robot that this camera must report from one frame to the next (a hand-over
    from the neighbouring tile: no track here yet) is found by a full-tile search in
    that very frame, not at the next scan; one that merely came into view waits for
    the scan. Kills: a new owner that waits for its scan schedule (the robot without
    a fix for up to RESEARCH_MUST_S after every hand-over)."""
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=6)
    a, b = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.5, 0.0])
    assert sorted(cam.observe_tracked({1: a}, 0.0, must={1})) == [1]
    assert sorted(cam.observe_tracked({1: a, 2: b}, 0.1, must={1})) == [1]   # seen only
    assert cam.full_searches == 1
    assert sorted(cam.observe_tracked({1: a, 2: b}, 0.2, must={1, 2})) == [1, 2]
    assert cam.full_searches == 2 and cam.fallback_fixes == 2


def test_tracked_frames_reject_a_bad_margin():
    cam = CameraModel(CameraSpec().noiseless(), max_marker_id=5, seed=0)
    for bad in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="margin_m"):
            cam.observe_tracked({1: np.zeros(3)}, 0.0, margin_m=bad)


# -------------------------------------------------------------------- within
def test_within_emulates_onboard_perception():
    std = np.full(3, 0.01)
    fixes = {
        0: Fix(np.array([0.0, 0.0, 0.0]), std),
        1: Fix(np.array([0.6, 0.0, 0.0]), std),
        2: Fix(np.array([0.0, 0.3, 0.4]), std),  # 0.5 m away in 3-D
        3: Fix(np.array([2.0, 2.0, 0.0]), std),
    }
    near = within(0, fixes, 0.5)
    assert list(near) == [2]  # inclusive radius, self excluded
    np.testing.assert_array_equal(near[2], [0.0, 0.3, 0.4])
    assert list(CameraModel.within(0, fixes, 1.0)) == [1, 2]
    assert within(7, fixes, 10.0) == {}  # robot 7 has no fix this frame
    with pytest.raises(ValueError, match="radius"):
        within(0, fixes, -1.0)


def test_fix_is_immutable_and_validated():
    fix = Fix([1, 2, 3], [0.1, 0.1, 0.2])
    assert fix.p.dtype == float
    with pytest.raises(ValueError):
        fix.p[0] = 5.0
    with pytest.raises(ValueError, match=r"Fix\.p"):
        Fix([1.0, np.inf, 0.0], [0.1, 0.1, 0.1])
