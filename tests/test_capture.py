"""The real capture path: simulator/capture.py (video file, MJPEG stream) and the camera
process's use of it (CameraProcess.frame_from_source), without Zenoh: the publishers are
recorders, the clock is a SimClock.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from simulator.calibration import Calibration, CalibrationInputError, calibrate_intrinsics
from simulator.calibration import calibrate_pool as fit_pool
from simulator.camera_node import CameraProcess
from simulator.capture import Frame, FrameSource, source_kind
from simulator.emulated import LensCamera, reference_layout
from simulator.lens import Lens
from simulator.mjpeg import MjpegServer
from swarm.config.scenario import load_scenario
from swarm.net.clock import SimClock
from swarm.net.messages import CameraFix, decode

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("capture")


def _video(path, n: int, fps: float = 20.0) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (160, 120), False)
    for k in range(n):
        w.write(np.full((120, 160), 10 * k % 250, np.uint8))
    w.release()


def test_source_kinds():
    """Kills: a URL opened as a file, or /dev/video0 through FFMPEG instead of V4L2."""
    assert source_kind("http://127.0.0.1:8080/stream.mjpg") == "stream"
    assert source_kind("rtsp://cam/1") == "stream"
    assert source_kind("/dev/video0") == source_kind("2") == "device"
    assert source_kind("run.avi") == "file"


def test_a_video_file_is_paced_and_ends(tmp_path):
    """A 20 fps file of 12 frames: delivered at about its rate (not all at once), every
    frame once, then ``ended``. Kills: no pacing (a file read in a burst is one frame
    and 11 drops), an end not reported."""
    path = tmp_path / "v.avi"
    _video(path, 12)
    got = []
    with FrameSource(str(path)) as src:
        t0 = time.time()
        while not src.ended and time.time() - t0 < 10:
            f = src.take()
            if f is not None:
                got.append(f)
            time.sleep(0.005)
        while (f := src.take()) is not None:
            got.append(f)
    assert src.status() == "ended"
    assert [f.n for f in got] == list(range(1, 13))
    assert src.dropped == 0
    spacing = np.diff([f.wall for f in got])
    assert np.median(spacing) == pytest.approx(0.05, abs=0.02)


def test_a_slow_consumer_counts_dropped_frames(tmp_path):
    """Kills: frames replaced before use not counted, or a stale frame handed out twice."""
    path = tmp_path / "v.avi"
    _video(path, 20, fps=50.0)
    taken = []
    with FrameSource(str(path)) as src:
        while not src.ended:
            time.sleep(0.1)
            f = src.take()
            if f is not None:
                taken.append(f.n)
            assert src.take() is None           # the same frame never twice
    assert len(set(taken)) == len(taken)
    assert src.received == 20
    assert src.dropped >= 20 - len(taken) - 1 and src.dropped > 0


def test_a_missing_file_is_a_clear_error(tmp_path):
    """Kills: a missing video file reported as an OpenCV timeout (or not at all)."""
    from simulator.capture import CaptureError

    with pytest.raises(CaptureError, match="no such file"):
        FrameSource(str(tmp_path / "none.avi")).start()


def test_an_mjpeg_stream_that_stops_is_reported_stalled_then_recovers():
    """Kills: a stall never reported (the camera would look healthy on a frozen stream),
    or reported more than once per stall."""
    with MjpegServer() as srv:
        srv.publish(np.zeros((120, 160), np.uint8))
        with FrameSource(srv.url, stall_s=0.3) as src:
            for k in range(5):
                srv.publish(np.full((120, 160), k * 20, np.uint8))
                time.sleep(0.05)
            assert src.status() == "ok"
            time.sleep(0.6)
            assert src.status() == "stalled" and src.status() == "stalled"
            assert src.stalls == 1
            srv.publish(np.full((120, 160), 200, np.uint8))
            time.sleep(0.2)
            assert src.status() == "ok"
            assert src.size == (160, 120)


class _Recorder:
    def __init__(self) -> None:
        self.payloads: list[bytes] = []

    def put(self, payload: bytes) -> None:
        self.payloads.append(payload)


class _Source:
    """A FrameSource stand-in that hands out given frames (the capture is tested above)."""

    src, kind = "test", "stream"
    received = dropped = stalls = reopens = 0
    ended = False

    def __init__(self) -> None:
        self.queue: list[Frame] = []

    def status(self) -> str:
        return "ok"

    def take(self) -> Frame | None:
        return self.queue.pop(0) if self.queue else None


@pytest.fixture(scope="module")
def rig():
    scenario = load_scenario("paper_pool")
    spec = scenario.cameras[0].spec
    from simulator.calibration import BoardSpec
    from simulator.camera import CameraModel

    device = LensCamera(CameraModel(spec, max(scenario.robot_ids), 3), Lens.preset("wide"), 4)
    intr = calibrate_intrinsics(device.charuco_views(BoardSpec()), BoardSpec())
    refs = reference_layout(device.model)
    pool = fit_pool(device.reference_frame(refs), refs, device.model.dictionary_name, intr)
    return scenario, device, Calibration(device.size, intr, pool)


def _camera(rig, max_age: float = 0.25):
    scenario, device, cal = rig
    src = _Source()
    cam = CameraProcess(scenario, source=src, calibration=cal, max_frame_age_s=max_age)
    cam.pubs = {rid: _Recorder() for rid in scenario.robot_ids}
    cam.clock = SimClock(time.time() - 5.0, 1.0)
    return cam, src, device


def test_source_frames_become_fixes_within_1cm_and_old_frames_never(rig):
    """A fresh frame of the emulated device: one fix per robot, within 1 cm of where it
    was drawn, dated at its capture; the next tick without a new frame publishes
    nothing; a frame older than the age limit is counted late and publishes nothing.

    Kills: a fix re-published from the last frame when no new one came (robots would act
    on old fixes as new), the capture time not mapped to the swarm clock, late frames
    used, the calibration's undistortion skipped (off by cm near the edges)."""
    cam, src, device = _camera(rig)
    truth = {1: np.array([-1.7, 1.3]), 2: np.array([1.6, -1.2])}
    wall = time.time() - 0.02
    src.queue.append(Frame(1, wall, device.frame(truth, 5.0)))
    cam.frame()
    fixes = {rid: [decode(p, "camera") for p in rec.payloads] for rid, rec in cam.pubs.items()}
    for rid, xy in truth.items():
        (fix,) = fixes[rid]
        assert isinstance(fix, CameraFix)
        assert np.linalg.norm(np.array(fix.p[:2]) - xy) < 0.01
        assert fix.t == pytest.approx((wall - cam.clock.epoch), abs=1e-6)
        assert fix.p[2] == pytest.approx(0.0)          # no truth: the initial depth
    cam.frame()                                          # nothing new
    assert sum(len(r.payloads) for r in cam.pubs.values()) == 2
    assert cam.idle_ticks == 1
    src.queue.append(Frame(2, time.time() - 1.0, device.frame(truth, 6.0)))
    cam.frame()
    assert sum(len(r.payloads) for r in cam.pubs.values()) == 2
    assert cam.late == 1 and cam.frames == 1
    summary = cam.source_summary()
    assert summary["late"] == 1 and summary["frame_to_fix"]["n"] == 1


def test_source_of_another_resolution_is_refused_at_its_first_frame(rig):
    """Kills: a camera that maps frames of another size through the calibration."""
    cam, src, _device = _camera(rig)
    src.queue.append(Frame(1, time.time(), np.zeros((480, 640), np.uint8)))
    with pytest.raises(CalibrationInputError, match="640 x 480"):
        cam.frame()


def test_a_source_without_a_pool_map_is_refused(rig):
    """Kills: a source camera that maps pixels without a pool map (lens only)."""
    scenario, _device, cal = rig
    with pytest.raises(CalibrationInputError, match="pool map"):
        CameraProcess(scenario, source=_Source(), calibration=Calibration(cal.image_size,
                                                                          cal.intrinsics))


def test_frames_of_another_size_than_the_scenario_camera_are_refused(rig):
    """A calibration of the frames' size, but the scenario's camera (view_m x px_per_m)
    is smaller: refused at the first frame, since the detector is tuned to the markers'
    apparent size in that image. Kills: a camera that silently detects with wrong
    parameters."""
    scenario, _device, cal = rig
    big = Calibration((640, 480), cal.intrinsics, cal.pool)
    src = _Source()
    cam = CameraProcess(scenario, source=src, calibration=big)
    cam.pubs = {rid: _Recorder() for rid in scenario.robot_ids}
    cam.clock = SimClock(time.time() - 5.0, 1.0)
    src.queue.append(Frame(1, time.time(), np.zeros((480, 640), np.uint8)))
    with pytest.raises(CalibrationInputError, match="scenario's camera"):
        cam.frame()


def test_the_scenario_camera_block_names_the_calibration_file(rig, tmp_path):
    """``camera.calibration`` in a scenario file is resolved next to that file. Kills: a
    path resolved against the working directory, or the key ignored."""
    import yaml

    from simulator import calibration as calib
    from simulator.camera_node import calibration_for
    from swarm.config.scenario import scenario_dir

    _scenario, _device, cal = rig
    (tmp_path / "cams").mkdir()
    calib.save(cal, tmp_path / "cams" / "ceiling.yaml")
    raw = yaml.safe_load((scenario_dir() / "paper_pool.yaml").read_text())
    raw["camera"]["calibration"] = "cams/ceiling.yaml"
    path = tmp_path / "lab.yaml"
    path.write_text(yaml.safe_dump(raw))
    scenario = load_scenario(str(path))
    got = calibration_for(scenario, str(path), None)
    np.testing.assert_allclose(got.pool.H, cal.pool.H)
    assert calibration_for(load_scenario("paper_pool"), "paper_pool", None) is None


def test_the_device_writes_its_frames_to_a_video_the_camera_can_replay(rig, tmp_path):
    """The emulated device's video file, read back through the capture path as a file
    source, gives the same robots where they were drawn (within 1 cm after the device's
    calibration). Kills: a writer of another size or colour layout than the frames, a
    file the capture cannot read, frames written without the lens."""
    from simulator.device_node import DeviceProcess
    from swarm.net.messages import Truth

    scenario, device, cal = rig
    video = tmp_path / "device.avi"
    with MjpegServer() as server:
        dev = DeviceProcess(scenario, server=server, video=str(video), seed=3)
        dev.device = device                     # the calibrated device of the rig
        writer = dev.open_video()
        for k in range(6):
            xy = (-1.5 + 0.5 * k, 1.0)
            dev.inbox.latest[("truth", None)] = Truth(
                k, 0.1 * k, (1, 2), ((xy[0], xy[1], 0.0), (1.2, -1.0, 0.0)),
                ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 0, 10.0)
            dev.tick(0.1 * k)
        writer.release()
    assert dev.frames == 6 and server.sent == 0
    cam, _src, _ = _camera(rig)
    cam.source = FrameSource(str(video), pace=False)
    with cam.source:
        while not cam.source.ended:
            time.sleep(0.01)
        frame = cam.source.take()       # the last one: robot 1 at (1.0, 1.0)
    assert frame is not None and frame.n == 6
    quads = cam.model.detect_quads(frame.image)
    assert np.linalg.norm(cal.quad_to_world(quads[1]) - [1.0, 1.0]) < 0.01
    assert np.linalg.norm(cal.quad_to_world(quads[2]) - [1.2, -1.0]) < 0.01


@pytest.mark.parametrize(("argv", "words"), [
    (["--source", "x.avi", "--emulated-device", "mjpeg"], "not both"),
    (["--source", "x.avi", "--calibration", "/nonexistent.yaml"], "not found"),
    (["--emulated-device", "mjpeg", "--speed", "2"], "real time"),
    (["--source", "x.avi"], "needs a calibration"),
])
def test_camera_source_arguments_fail_clearly(argv, words, capsys):
    """Kills: a source without a calibration run on nothing, a live camera at another
    speed, a missing calibration file as a traceback."""
    from swarm.cli import main

    assert main(["camera", "paper_pool", "--epoch", "1e9", *argv]) == 2
    assert words in capsys.readouterr().err


def test_a_stalled_stream_publishes_nothing_and_is_in_the_summary(rig, capsys):
    """The camera on a real MJPEG stream of the emulated device: while frames come, fixes
    go out; when the stream stops, ticks publish nothing (the robots get no fix from the
    last frame again), the stall is printed on stderr and counted; frames again, fixes
    again. Kills: re-publishing the last frame's fixes while the stream is frozen, a stall
    not reported."""
    scenario, device, cal = rig
    truth = {1: np.array([-1.0, 0.5]), 2: np.array([1.0, -0.5])}
    with MjpegServer() as server:
        server.publish(device.frame(truth, 0.0))
        with FrameSource(server.url, stall_s=0.3) as src:
            cam = CameraProcess(scenario, source=src, calibration=cal)
            cam.pubs = {rid: _Recorder() for rid in scenario.robot_ids}
            cam.clock = SimClock(time.time() - 5.0, 1.0)

            def published() -> int:
                return sum(len(r.payloads) for r in cam.pubs.values())

            for k in range(5):
                server.publish(device.frame(truth, 0.1 * k))
                time.sleep(0.1)
                cam.frame()
            during = published()
            for _ in range(8):                  # 0.8 s without a frame
                time.sleep(0.1)
                cam.frame()
            frozen = published()
            server.publish(device.frame(truth, 2.0))
            time.sleep(0.15)
            cam.frame()
            summary = cam.source_summary()
    assert during >= 2 * 3
    assert frozen == during
    assert published() == frozen + 2
    assert summary["stalls"] == 1 and summary["state"] == "ok"
    err = capsys.readouterr().err
    assert "stalled at t" in err and " ok at t" in err.split("stalled at t")[-1]


def test_a_live_stream_that_goes_away_is_reopened():
    """The MJPEG server stops and a new one starts on the same port: the source reports the
    failed read, reopens and delivers the new server's frames (never an old one again).
    Kills: a live source that gives up at its first failed read, or that re-delivers the
    last frame after reopening."""
    img = np.full((120, 160), 60, np.uint8)
    first = MjpegServer()
    port = first.port
    with first:
        first.publish(img)
        src = FrameSource(first.url, stall_s=5.0, reopen_s=0.3)
        src.start()
        for _ in range(3):
            first.publish(img)
            time.sleep(0.05)
    try:
        while src.take() is not None:
            pass
        before = src.received
        with MjpegServer(port) as second:
            second.publish(np.full((120, 160), 200, np.uint8))
            deadline = time.time() + 15
            got = None
            while got is None and time.time() < deadline:
                second.publish(np.full((120, 160), 200, np.uint8))
                time.sleep(0.1)
                got = src.take()
            assert got is not None, src.events
            assert got.image.mean() > 150          # the new server's frame
            assert src.reopens >= 1 and src.received > before
            assert any(what == "read failed" for _w, what in src.events)
    finally:
        src.close()
