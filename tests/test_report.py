"""``swarm report``: the paper's figures from an engine recording of paper_sim."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from dashboards.report import (
    FIGURES,
    figure_comparison,
    figure_formation_error,
    figure_trajectories,
    figure_trigger_intervals,
    load,
    write_report,
    write_video,
)
from simulator.engine import Engine
from simulator.recording import write_engine_recording
from swarm.cli import main
from swarm.config.scenario import load_scenario
from swarm.errors import SwarmError

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("report")

MIN_STD = 15.0          # grey levels: a white page with a frame only is ~20 and has no colour
MIN_COLOURS = 300       # distinct RGB values
MIN_COLOURFUL_PX = 2000  # pixels whose channels differ by > 30 (the data lines)


@pytest.fixture(scope="module")
def event_trace():
    """paper_sim, event-triggered, first 46 s (both obstacles passed): the engine's trace."""
    return Engine(load_scenario("paper_sim"), trace=True).run(46.0).trace


@pytest.fixture(scope="module")
def sim_bags(tmp_path_factory, event_trace) -> tuple[Path, Path]:
    """The recordings of that run and of a continuous one (first 10 s)."""
    out = tmp_path_factory.mktemp("bags")
    sc = load_scenario("paper_sim")
    event, continuous = out / "event.mcap", out / "continuous.mcap"
    write_engine_recording(event, sc, event_trace)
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


def _line(ax, label_start: str):
    lines = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith(label_start)]
    assert len(lines) == 1, (label_start, [ln.get_label() for ln in ax.get_lines()])
    return np.asarray(lines[0].get_xdata(), float), np.asarray(lines[0].get_ydata(), float)


def test_figures_plot_the_run_they_were_recorded_from(event_data, event_trace) -> None:
    """The data drawn in Figs. 10-12, read back from the matplotlib artists, against the
    engine trace that was recorded (not against the recording: a loader or figure bug
    that shifts, drops or swaps data would agree with itself). Kills: robots' columns
    swapped, x/y swapped, the error of one robot drawn for another, telemetry's times
    shifted by a tick, a state message lost or counted twice in the intervals, the
    avoidance ticks drawn as cruise events."""
    tr = event_trace.arrays()
    ids = [int(i) for i in tr["ids"]]                 # leader first
    t, p, err = tr["t"], tr["p"], tr["err"]
    event, mode = tr["event"].astype(bool), tr["mode"].astype(bool)
    # Fig. 10: each robot's path is its true position, every tick
    fig = figure_trajectories(event_data)
    ax = fig.axes[-1]                                 # the top view
    for rid in (1, 2, 3):
        x, y = _line(ax, f"robot {rid}")
        assert np.allclose(x, p[:, ids.index(rid), 0]) and np.allclose(y, p[:, ids.index(rid), 1])
    # Fig. 11: the formation error, at the telemetry instants (every 20th tick at 100 Hz)
    fig = figure_formation_error(event_data)
    for rid in (1, 2, 3):
        x, y = _line(fig.axes[0], f"robot {rid} ")
        k = np.searchsorted(t, x)
        assert len(x) > 100 and np.allclose(t[k], x, atol=1e-9)
        assert np.allclose(y, err[k, ids.index(rid)], atol=1e-12)
    # Fig. 12: one point per state message after the first: cruise points at the
    # robot's cruise events, avoidance marks at its avoidance ticks
    fig = figure_trigger_intervals(event_data)
    for ax, rid in zip(fig.axes, (1, 2, 3)):
        c = ids.index(rid)
        sent = t[event[:, c] | mode[:, c]]
        pts = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
        marks = [ln for ln in ax.get_lines() if ln.get_marker() == "|"]
        assert len(pts) == 1 and len(marks) == 1, ax.get_lines()
        cruise_t = np.asarray(pts[0].get_xdata(), float)
        cruise_dt = np.asarray(pts[0].get_ydata(), float)
        avoid_t = np.asarray(marks[0].get_xdata(), float)
        want_cruise = t[event[:, c] & ~mode[:, c]]
        want_cruise = want_cruise[want_cruise > sent[0]]
        assert np.allclose(cruise_t, want_cruise)
        prev = sent[np.searchsorted(sent, cruise_t) - 1]
        assert np.allclose(cruise_dt, cruise_t - prev)
        want_avoid = t[mode[:, c]]
        assert np.allclose(avoid_t, want_avoid[want_avoid > sent[0]])
        assert len(avoid_t) > 0 if rid in (1, 3) else len(avoid_t) == 0
        assert f"{len(sent)} state messages" in ax.get_title(loc="left")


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
