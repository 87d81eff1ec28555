"""``swarm report``: the paper's figures from an engine recording of paper_sim."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from dashboards.report import FIGURES, figure_comparison, load, write_report, write_video
from simulator.engine import Engine
from simulator.recording import write_engine_recording
from swarm.cli import main
from swarm.config.scenario import load_scenario
from swarm.errors import SwarmError

MIN_STD = 15.0          # grey levels: a white page with a frame only is ~20 and has no colour
MIN_COLOURS = 300       # distinct RGB values
MIN_COLOURFUL_PX = 2000  # pixels whose channels differ by > 30 (the data lines)


@pytest.fixture(scope="module")
def sim_bags(tmp_path_factory) -> tuple[Path, Path]:
    """paper_sim, event-triggered (first 46 s: both obstacles passed) and continuous
    (first 10 s)."""
    out = tmp_path_factory.mktemp("bags")
    sc = load_scenario("paper_sim")
    event, continuous = out / "event.mcap", out / "continuous.mcap"
    write_engine_recording(event, sc, Engine(sc, trace=True).run(46.0).trace)
    write_engine_recording(continuous, sc, Engine(sc, "continuous", trace=True).run(10.0).trace,
                           trigger="continuous")
    return event, continuous


@pytest.fixture(scope="module")
def event_data(sim_bags):
    return load(sim_bags[0])


def _check_png(path: Path) -> None:
    image = cv2.imread(str(path))
    assert image is not None, f"{path} is not a readable image"
    assert image.shape[0] >= 300 and image.shape[1] >= 500
    flat = image.reshape(-1, 3).astype(int)
    assert float(image.std()) > MIN_STD, path
    assert len(np.unique(flat, axis=0)) > MIN_COLOURS, path
    assert int((np.ptp(flat, axis=1) > 30).sum()) > MIN_COLOURFUL_PX, path
    assert path.stat().st_size < 300_000


def test_report_writes_the_four_figures(sim_bags, tmp_path: Path) -> None:
    event, _ = sim_bags
    assert main(["report", str(event), "--out", str(tmp_path / "fig")]) == 0
    for name in FIGURES:
        _check_png(tmp_path / "fig" / name)
    assert not (tmp_path / "fig" / "comparison.png").exists()


def test_report_comparison(sim_bags, event_data, tmp_path: Path) -> None:
    fig = figure_comparison(event_data, load(sim_bags[1]))
    fig.savefig(tmp_path / "comparison.png")
    _check_png(tmp_path / "comparison.png")


def test_report_rejects_three_files(sim_bags, tmp_path: Path) -> None:
    with pytest.raises(SwarmError, match="one or two recordings"):
        write_report([sim_bags[0]] * 3, tmp_path)


def test_loaded_data_matches_the_run(sim_bags, event_data) -> None:
    data = event_data
    assert data.scenario is not None and data.scenario.name == "paper_sim"
    assert data.truth_ids == [1, 2, 3] and data.leader_id == 4
    assert data.invalid == 0 and data.truncated_at is None
    # Each obstacle put one robot into avoidance mode (the scenario's design).
    in_avoidance = {rid for rid in data.robot_ids
                    if (data.mode_at(rid, data.truth_t) == 1).any()}
    assert in_avoidance == {1, 3}
    # The leader's path rebuilt from its broadcasts starts at the origin.
    lead = data.leader_path(data.truth_t)
    assert np.allclose(lead[0], 0.0, atol=1e-9)
    # Continuous control: a state message every tick.
    cont = load(sim_bags[1])
    ticks = len(cont.truth_t)
    assert all(len(cont.states[rid]["t"]) >= ticks - 1 for rid in cont.robot_ids)


def test_truncated_recording_is_reported_not_fatal(sim_bags, tmp_path: Path) -> None:
    event, _ = sim_bags
    cut = tmp_path / "cut.mcap"
    data = event.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])        # a recorder killed mid-run
    cut_data = load(cut)
    assert cut_data.truncated_at is not None and 1000 < len(cut_data.truth_t) < 4600


def test_video(event_data, tmp_path: Path) -> None:
    path = write_video(event_data, tmp_path / "camera.mp4", max_frames=8)
    cap = cv2.VideoCapture(str(path))
    try:
        ok, frame = cap.read()
        assert ok and frame.shape[:2] == (576, 720)
        assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 8
    finally:
        cap.release()
