"""``swarm calibrate`` end to end on files: the emulated device's frames written out, then
the lab's commands run on them (intrinsics from images and from a video, pool, check)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import yaml

from simulator import calibration as calib
from swarm.cli import main

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("calibrate_cli")


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    d = tmp_path_factory.mktemp("frames")
    assert main(["calibrate", "emulated", "paper_pool", "--write-frames", str(d / "f"),
                 "-o", str(d / "emulated.yaml")]) == 0
    return d


def test_the_lab_commands_on_written_frames_give_the_emulated_calibration(frames, capsys):
    """intrinsics (--frames), then pool (--intrinsics from the first file), give the same
    camera as the in-memory calibration of the same frames, and a calibration file that
    the camera loads.

    Kills: a CLI that reads the images in colour with another size, a pool step that
    ignores the intrinsics it was given, a file the loader refuses."""
    f = frames / "f"
    out = frames / "lab.yaml"
    assert main(["calibrate", "intrinsics", "--frames", *map(str, sorted(f.glob("charuco_*.png"))),
                 "-o", str(out)]) == 0
    assert main(["calibrate", "pool", "--frame", str(f / "pool.png"), "--markers",
                 str(f / "markers.yaml"), "--intrinsics", str(out), "-o", str(out)]) == 0
    assert '"residual_mm"' in capsys.readouterr().out
    lab, emu = calib.load(out), calib.load(frames / "emulated.yaml")
    assert lab.image_size == emu.image_size == (528, 432)
    np.testing.assert_allclose(lab.intrinsics.K, emu.intrinsics.K, rtol=2e-3)
    np.testing.assert_allclose(lab.pool.H, emu.pool.H, rtol=0.02, atol=1e-5)
    xy = np.array([[1.5, 1.0], [-1.8, -1.4]])
    assert np.abs(lab.to_world(emu.to_pixels(xy)) - xy).max() < 0.003


def test_intrinsics_from_a_video(frames, tmp_path):
    """Kills: --video frames not read, or --every skipping them all."""
    f = frames / "f"
    video = tmp_path / "board.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (528, 432), False)
    for p in sorted(f.glob("charuco_*.png")):
        for _ in range(2):
            w.write(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE))
    w.release()
    out = tmp_path / "v.yaml"
    assert main(["calibrate", "intrinsics", "--video", str(video), "--every", "2",
                 "-o", str(out)]) == 0
    cal = calib.load(out)
    assert cal.intrinsics.views == 16
    assert cal.intrinsics.K[0, 0] == pytest.approx(528.0, rel=0.01)


def test_pool_errors_exit_2_with_the_reason(frames, tmp_path, capsys):
    """Kills: a bad markers file or a collinear layout giving a traceback or exit 0."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"markers": {1: [0, 0], 2: [1, 0], 3: [2, 0], 4: [3, 0]}}))
    assert main(["calibrate", "pool", "--frame", str(frames / "f" / "pool.png"),
                 "--markers", str(bad), "-o", str(tmp_path / "x.yaml")]) == 2
    assert "degenerate layout" in capsys.readouterr().err
    bad.write_text("markers: [1, 2]")
    assert main(["calibrate", "pool", "--frame", str(frames / "f" / "pool.png"),
                 "--markers", str(bad), "-o", str(tmp_path / "x.yaml")]) == 2
    assert "expected {dictionary" in capsys.readouterr().err


def test_check_finds_places_outside_the_image(frames, tmp_path, capsys):
    """The emulated camera covers paper_pool; the same calibration with the pool map
    shifted 1.5 m does not, and check says so (exit 1).

    Kills: a check that maps the points the wrong way (pixels as metres), or that always
    passes."""
    assert main(["calibrate", "check", "paper_pool", "--calibration",
                 str(frames / "emulated.yaml")]) == 0
    data = calib.to_dict(calib.load(frames / "emulated.yaml"))
    H = np.array(data["pool"]["homography"])
    H = np.array([[1, 0, 1.5], [0, 1, 0], [0, 0, 1]]) @ H
    data["pool"]["homography"] = H.tolist()
    shifted = tmp_path / "shifted.json"
    shifted.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["calibrate", "check", "paper_pool", "--calibration", str(shifted)]) == 1
    assert json.loads(capsys.readouterr().out)["outside"] > 0


def test_board_image(tmp_path):
    """The printable board has the size asked for and every inner corner is detected.
    Kills: a board image of other squares or scale than the one the calibration assumes."""
    out = tmp_path / "board.png"
    assert main(["calibrate", "board", "--px-per-m", "2000", "-o", str(out)]) == 0
    img = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert img.shape == (round(7 * 0.04 * 2000) + 80, round(9 * 0.04 * 2000) + 80)
    det = cv2.aruco.CharucoDetector(calib.BoardSpec().board())
    _c, ids, _mc, _mi = det.detectBoard(img)
    assert ids is not None and len(ids) == 8 * 6      # every inner corner
