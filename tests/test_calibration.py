"""Camera calibration (simulator/calibration.py) on rendered frames, and its bad inputs.

The frames are rendered with a known pinhole camera and lens (simulator/lens.py,
simulator/emulated.py); the calibration must recover what the renderer used.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from simulator import calibration as calib
from simulator.calibration import (
    BoardSpec,
    Calibration,
    CalibrationInputError,
    calibrate_intrinsics,
    calibrate_pool,
    check_layout,
)
from simulator.camera import CameraModel
from simulator.emulated import LensCamera, reference_layout
from simulator.lens import Lens, distort_pixels, render_plane, undistort_pixels
from swarm.config.camera import CameraSpec

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("calibration")

BOARD = BoardSpec()


def _views(K: np.ndarray, dist: np.ndarray, size: tuple[int, int], n: int = 12,
           seed: int = 5) -> list[np.ndarray]:
    """ChArUco views rendered with camera ``K``, ``dist`` in ``n`` poses over the frame."""
    rng = np.random.default_rng(seed)
    texel, margin = BOARD.square_m / 24.0, 20
    tex = BOARD.texture(texel, margin)
    w_m, h_m = BOARD.squares[0] * BOARD.square_m, BOARD.squares[1] * BOARD.square_m
    depth0 = K[0, 0] * w_m / (0.45 * size[0])
    out = []
    for k in range(n):
        a = 2 * math.pi * k / n
        rvec = np.array([0.45 * math.cos(a), 0.45 * math.sin(a), rng.normal(0, 0.1)])
        R, _ = cv2.Rodrigues(rvec)
        gu, gv = rng.uniform(0.27, 0.73), rng.uniform(0.3, 0.7)
        depth = depth0 * rng.uniform(0.95, 1.1)
        c = np.array([(gu * size[0] - K[0, 2]) / K[0, 0] * depth,
                      (gv * size[1] - K[1, 2]) / K[1, 1] * depth, depth])
        tvec = c - R @ np.array([w_m / 2, h_m / 2, 0.0])
        out.append(render_plane(tex, texel, (margin, margin), K, dist, rvec, tvec, size))
    return out


def test_intrinsics_recover_focal_length_and_principal_point_within_1_percent():
    """Rendered with f = 800 px and the principal point off-centre: the calibration gives
    both within 1 % (and the distortion's sign and size).

    Kills: object points in the wrong board frame (Y flipped), the image size passed as
    (h, w), corners not matched to their ids, the distortion ignored."""
    size = (640, 480)
    K = np.array([[800.0, 0.0, 331.0], [0.0, 800.0, 229.0], [0.0, 0.0, 1.0]])
    dist = np.array([-0.15, 0.05, 0.001, -0.0015, 0.0])
    intr = calibrate_intrinsics(_views(K, dist, size), BOARD)
    assert intr.views == 12 and intr.rms_px < 0.5
    for est, true in ((intr.K[0, 0], 800.0), (intr.K[1, 1], 800.0),
                      (intr.K[0, 2], 331.0), (intr.K[1, 2], 229.0)):
        assert est == pytest.approx(true, rel=0.01)
    assert intr.dist[0] == pytest.approx(-0.15, abs=0.03)


@pytest.fixture(scope="module")
def device() -> LensCamera:
    spec = CameraSpec(view_m=(4.4, 3.6), px_per_m=120.0, pixel_noise=6.0, blur_px=0.8)
    return LensCamera(CameraModel(spec, 3, seed=1), Lens.preset("wide"), seed=2)


@pytest.fixture(scope="module")
def device_cal(device: LensCamera) -> Calibration:
    intr = calibrate_intrinsics(device.charuco_views(BOARD), BOARD)
    refs = reference_layout(device.model)
    pool = calibrate_pool(device.reference_frame(refs), refs, device.model.dictionary_name, intr)
    return Calibration(device.size, intr, pool)


def test_emulated_device_calibration_maps_the_pool_plane_within_5mm(device, device_cal):
    """The emulated device (wide lens: distortion, tilted mount, motion blur, noise,
    exposure changes): after calibrating on its own frames, every point of a grid over
    the whole view maps back to the pool within 5 mm; its focal length and principal
    point are within 1 %.

    Kills: undistorting after the homography instead of before, a homography fitted to
    distorted pixels, the mount's tilt left out of the true map, marker centres taken as
    the corners' mean of distorted corners."""
    K = device_cal.intrinsics.K
    assert K[0, 0] == pytest.approx(device.K[0, 0], rel=0.01)
    assert K[0, 2] == pytest.approx(device.K[0, 2], rel=0.01)
    assert K[1, 2] == pytest.approx(device.K[1, 2], rel=0.01)
    xs, ys = np.meshgrid(np.linspace(-2.0, 2.0, 11), np.linspace(-1.6, 1.6, 9))
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    err = np.linalg.norm(device_cal.to_world(device.pixel_of(pts)) - pts, axis=1)
    assert err.max() < 0.005
    assert device_cal.pool.rms_m < 0.003
    assert len(device_cal.pool.residual_m) >= 5


def test_without_the_lens_the_same_map_is_off_by_centimetres(device, device_cal):
    """Control for the test above: the pool map without undistortion misses by more than
    1 cm near the corners, so that test can fail. Kills: a lens that does not distort."""
    bare = Calibration(device.size, None, device_cal.pool)
    corner = np.array([[-2.0, 1.6], [2.0, -1.6]])
    err = np.linalg.norm(bare.to_world(device.pixel_of(corner)) - corner, axis=1)
    assert err.max() > 0.01


def test_undistort_inverts_distort():
    """Kills: an undistortion stopped after OpenCV's default 5 iterations (off by tenths of
    a pixel in the corners of a wide lens)."""
    lens = Lens.preset("wide")
    K = np.array([[528.0, 0, 270.0], [0, 528.0, 211.0], [0, 0, 1]])
    uv = np.array([[0.0, 0.0], [527.0, 431.0], [264.0, 216.0], [10.0, 400.0]])
    back = undistort_pixels(distort_pixels(uv, K, lens.distortion), K, lens.distortion)
    assert np.abs(back - uv).max() < 1e-3


def test_a_calibration_file_round_trips_and_is_validated(device_cal, tmp_path):
    """Kills: a field lost or transposed on writing; a file of another version, a matrix of
    the wrong shape or a missing size accepted."""
    for name in ("cal.yaml", "cal.json"):
        path = tmp_path / name
        calib.save(device_cal, path)
        back = calib.load(path)
        assert back.image_size == device_cal.image_size
        np.testing.assert_allclose(back.intrinsics.K, device_cal.intrinsics.K)
        np.testing.assert_allclose(back.intrinsics.dist, device_cal.intrinsics.dist)
        np.testing.assert_allclose(back.pool.H, device_cal.pool.H)
        assert back.pool.residual_m == pytest.approx(device_cal.pool.residual_m)
    good = calib.to_dict(device_cal)
    bad_cases = [
        ({**good, "version": 2}, "version"),
        ({**good, "image_size": [528]}, "image_size"),
        ({**good, "pool": {**good["pool"], "homography": [[1, 0], [0, 1]]}}, "homography"),
        ({**good, "intrinsics": {**good["intrinsics"], "distortion": [0.1, 0.2]}},
         "distortion"),
        ({"version": 1, "image_size": [10, 10]}, "neither"),
        ({**good, "extra": 1}, "unknown"),
    ]
    for data, words in bad_cases:
        with pytest.raises(CalibrationInputError, match=words):
            calib.from_dict(data)
    with pytest.raises(CalibrationInputError, match="not found"):
        calib.load(tmp_path / "missing.yaml")


def test_a_calibration_for_another_resolution_is_refused(device_cal):
    """Kills: a camera that maps 640 x 480 frames through a 528 x 432 calibration."""
    device_cal.check_size(device_cal.image_size)
    with pytest.raises(CalibrationInputError, match=r"528 x 432 px images.*640 x 480"):
        device_cal.check_size((640, 480))


def test_too_few_reference_markers_are_refused(device):
    """Kills: a homography from 3 points (underdetermined), or from markers that were not
    found in the image (only 3 of the 6 drawn)."""
    refs = reference_layout(device.model)
    ids = sorted(refs)
    with pytest.raises(CalibrationInputError, match="at least 4"):
        calibrate_pool(device.reference_frame(refs), {i: refs[i] for i in ids[:3]},
                       device.model.dictionary_name)
    only3 = {i: refs[i] for i in ids[:3]}
    with pytest.raises(CalibrationInputError, match="found"):
        calibrate_pool(device.reference_frame(only3), refs, device.model.dictionary_name)


def test_degenerate_layouts_are_refused():
    """Kills: accepting markers along one line (the homography is not determined), or four
    with three on one line."""
    with pytest.raises(CalibrationInputError, match="one line"):
        check_layout({1: (0, 0), 2: (1, 0), 3: (2, 0.001), 4: (3, 0)})
    with pytest.raises(CalibrationInputError, match="three of the four"):
        check_layout({1: (0, 0), 2: (1, 0), 3: (2, 0), 4: (1, 1)})
    check_layout({1: (0, 0), 2: (1, 0), 3: (1, 1), 4: (0, 1)})


def test_too_few_board_views_and_mixed_sizes_are_refused(device):
    """Kills: calibrating on one view (the focal length is then undetermined), or on frames
    of two cameras."""
    views = device.charuco_views(BOARD, count=5)
    with pytest.raises(CalibrationInputError, match="at least 4 views"):
        calibrate_intrinsics(views[:2], BOARD)
    blank = np.full((432, 528), 118, np.uint8)
    with pytest.raises(CalibrationInputError, match="got 0 of 6"):
        calibrate_intrinsics([blank] * 6, BOARD)
    with pytest.raises(CalibrationInputError, match="frame 2"):
        calibrate_intrinsics([views[0], cv2.resize(views[1], (640, 480))], BOARD)


def test_markers_not_found_are_listed(device):
    """Kills: a pool calibration that silently ignores a listed marker it did not find."""
    refs = reference_layout(device.model)
    shown = {i: p for i, p in refs.items() if i != 44}   # 44 is listed, not in the pool
    pool = calibrate_pool(device.reference_frame(shown), refs, device.model.dictionary_name)
    first = 44
    assert first in pool.missing and first not in pool.residual_m
    assert calib.from_dict(calib.to_dict(Calibration(device.size, None, pool))).pool.missing \
        == pool.missing
