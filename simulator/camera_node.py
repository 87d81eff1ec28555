"""The overhead-camera process: ``swarm camera SCENARIO``.

Each frame (at the camera's rate of simulated time) it takes the latest ground truth
from physics, renders the top-down view of the pool with OpenCV, degrades it (noise,
blur), detects each robot's ArUco marker, maps the pixels to pool coordinates through
the calibrated homography, adds the pressure sensor's depth, and publishes one
:class:`~swarm.net.messages.CameraFix` per detected robot. Like a tracking camera it
degrades and detects only a window around each robot's position predicted from its
last fixes, and searches the whole tile for a robot it lost or has just taken over
(:meth:`simulator.camera.CameraModel.observe_tracked`; the summary counts both).

Like the paper (section II-B) it also emulates each robot's onboard perception from the
global view: the fix carries the robots and obstacles within the robot's sensing radius.
"""

from __future__ import annotations

import argparse
import threading
from contextlib import ExitStack
from typing import Any

import numpy as np
import zenoh

from simulator.camera import CameraModel, within
from swarm.config.coverage import fix_seq, split_frame
from swarm.config.scenario import Scenario, load_scenario
from swarm.errors import SwarmError
from swarm.net import keys
from swarm.net.clock import SimClock, TickSchedule
from swarm.net.messages import CameraFix, Truth
from swarm.net.node import Inbox, ProcessShell, session_config, summary_line
from swarm.net.priority import use_realtime
from swarm.ops.router import handle_stop_signals

__all__ = ["CameraProcess", "main", "run"]


class CameraProcess(ProcessShell):
    """The camera's process: :meth:`declare`, :meth:`frame` (one tick), :meth:`summary`.

    Parameters
    ----------
    noise : bool
        False for an ideal camera (no noise, blur or misses).
    rate : float, optional
        Frames per simulated second (default: the scenario camera's rate).
    tile : int
        Which camera of the scenario's set-up (swarm/config/coverage.py): it reports only
        the robots its tile owns, and renders nothing while no robot is in its view.
    tracking : bool
        Detect in windows around the predicted robots (default), or in the whole frame
        every time (:meth:`~simulator.camera.CameraModel.observe`).
    """

    def __init__(self, scenario: Scenario, *, ns: str = "default", seed: int = 0,
                 noise: bool = True, rate: float | None = None, tile: int = 0,
                 tracking: bool = True) -> None:
        self.scenario = scenario
        self.tracking = tracking
        self.ns = ns
        self.tile = tile
        self.cam = scenario.cameras[tile]
        self.spec = self.cam.spec if noise else self.cam.spec.noiseless()
        self.model = CameraModel(self.spec, max(scenario.robot_ids), seed)
        self.model.calibrate()
        self.d_sen = scenario.apf.d_sen
        self.dt = 1.0 / (rate if rate is not None else self.spec.rate_hz)
        self.inbox = Inbox(arena=scenario.tank)   # drops what the tank cannot hold
        # Fix sequence numbers from the frame instant (fix_seq), the same in every camera
        # process: a robot handed over between tiles keeps its fixes.
        self.clock: SimClock | None = None
        self.pubs: dict[int, zenoh.Publisher] = {}
        self.published = 0
        self.frames = 0
        self.empty = 0
        self.sched: TickSchedule | None = None

    def declare(self, session: zenoh.Session, stack: ExitStack) -> None:
        """Declare the truth subscriber, one publisher per robot and the token into ``stack``."""
        ns = self.ns
        stack.enter_context(session.declare_subscriber(keys.truth_key(ns),
                                                       self.inbox.handler("truth")))
        self.pubs = {rid: stack.enter_context(session.declare_publisher(keys.camera_key(ns, rid)))
                     for rid in self.scenario.robot_ids}
        stack.enter_context(session.liveliness().declare_token(
            keys.alive_key(ns, "camera", self.tile)))

    def frame(self) -> None:
        """Render and detect the latest truth; publish one fix per detected robot."""
        truth = self.inbox.get("truth")
        if not isinstance(truth, Truth):
            return
        in_view, owned = split_frame(self.cam, dict(zip(truth.ids, truth.p)))
        if not in_view:
            self.empty += 1             # nobody in this tile: nothing to render
            return
        positions = {i: np.array(p) for i, p in in_view.items()}
        fixes = (self.model.observe_tracked(positions, truth.t, must=owned) if self.tracking
                 else self.model.observe(positions))
        self.frames += 1
        d_sen = self.d_sen
        seq = fix_seq(self.clock.wall_of(truth.t) if self.clock is not None else truth.t)
        for rid, fix in fixes.items():
            if rid not in owned:
                continue                # another tile's robot: that camera reports it
            near = [(j, *map(float, p)) for j, p in within(rid, fixes, d_sen).items()]
            seen = [o.name for o in self.scenario.obstacles
                    if o.distance(fix.p, 0.0)[0] < d_sen]
            self.pubs[rid].put(CameraFix(rid, seq, truth.t, tuple(fix.p),
                                         tuple(fix.std), near, seen).encode())
            self.published += 1

    def start_clock(self, session: zenoh.Session, epoch: float | None, speed: float | None,
                    stop: threading.Event) -> SimClock:
        """The shared clock; from then on, truths dated in the future are dropped."""
        clock = super().start_clock(session, epoch, speed, stop)
        self.inbox.now = clock.now
        return clock

    def tick(self, t: float) -> None:
        """One tick: a :meth:`frame` (of the latest truth)."""
        self.frame()

    def summary(self, end_t: float) -> dict[str, Any]:
        """The camera's summary (the ``SUMMARY`` line's fields)."""
        return {"tile": self.tile, "frames": self.frames, "empty_frames": self.empty,
                "fixes": self.published, "missed_ticks": self.missed_ticks,
                "dropped_on_purpose": self.model.dropped,
                "window_fixes": self.model.window_fixes,
                "window_misses": self.model.window_misses,
                "full_searches": self.model.full_searches,
                "fallback_fixes": self.model.fallback_fixes,
                "calibration_rms_px": self.model.calibration_rms_px,
                "dropped": self.inbox.drops.as_dict(),
                "seq_resyncs": self.inbox.resync_counts()}


def main(conf: zenoh.Config, scenario: Scenario, *, ns: str = "default",
         epoch: float | None = None, speed: float | None = None, seed: int = 0,
         noise: bool = True, rate: float | None = None, duration: float | None = None,
         stop: threading.Event | None = None, tile: int = 0) -> dict[str, Any]:
    """Run camera ``tile`` until ``duration`` (simulated s) or ``stop``; return its summary."""
    end_t = scenario.duration_s if duration is None else duration
    camera = CameraProcess(scenario, ns=ns, seed=seed, noise=noise, rate=rate, tile=tile)
    return camera.run(conf, end_t, epoch=epoch, speed=speed, stop=stop)


def run(args: argparse.Namespace) -> int:
    """``swarm camera SCENARIO``."""
    scenario = load_scenario(args.scenario)
    if not 0 <= args.tile < len(scenario.cameras):
        raise SwarmError(f"--tile {args.tile}: the scenario has {len(scenario.cameras)} "
                         f"camera(s), 0..{len(scenario.cameras) - 1}")
    scheduling = use_realtime(args.rt_priority, f"camera{args.tile}")   # before the session
    stop = threading.Event()
    with handle_stop_signals(stop):
        summary = main(session_config(args), scenario, ns=args.ns, epoch=args.epoch,
                       speed=args.speed, seed=args.seed, noise=not args.no_noise,
                       rate=args.rate, duration=args.duration, stop=stop, tile=args.tile)
    summary["scheduling"] = scheduling
    print(summary_line("camera", args.tile, summary), flush=True)
    return 0
