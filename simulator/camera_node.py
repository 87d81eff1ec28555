"""The overhead-camera process: ``swarm camera SCENARIO``.

Each frame (at the camera's rate of simulated time) it takes the latest ground truth
from physics, renders the top-down view of the pool with OpenCV, degrades it (noise,
blur), detects each robot's ArUco marker, maps the pixels to pool coordinates through
the calibrated homography, adds the pressure sensor's depth, and publishes one
:class:`~swarm.net.messages.CameraFix` per detected robot. Like the paper (section II-B) it
also emulates each robot's onboard perception from the global view: the fix carries the
robots and obstacles within the robot's sensing radius.
"""

from __future__ import annotations

import argparse
import math
import threading
from typing import Any

import numpy as np
import zenoh

from simulator.camera import CameraModel, within
from swarm.config.scenario import Scenario, load_scenario
from swarm.net import keys
from swarm.net.clock import TickSchedule
from swarm.net.messages import CameraFix, Truth
from swarm.net.node import Inbox, SeqCounter, resolve_clock, session_config, summary_line
from swarm.net.transport import open_session
from swarm.ops.router import handle_stop_signals

__all__ = ["main", "run"]


def main(conf: zenoh.Config, scenario: Scenario, *, ns: str = "default",
         epoch: float | None = None, speed: float | None = None, seed: int = 0,
         noise: bool = True, rate: float | None = None, duration: float | None = None,
         stop: threading.Event | None = None) -> dict[str, Any]:
    """Run the camera until ``duration`` (simulated s) or ``stop``; return its summary."""
    stop = stop or threading.Event()
    spec = scenario.camera if noise else scenario.camera.noiseless()
    model = CameraModel(spec, max(scenario.robot_ids), seed)
    model.calibrate()
    d_sen = scenario.apf.d_sen
    end_t = scenario.duration_s if duration is None else duration
    inbox = Inbox(arena=scenario.tank)
    seqs = {rid: SeqCounter() for rid in scenario.robot_ids}   # one per key
    published = 0
    frames = 0
    with open_session(conf) as session:
        sub = session.declare_subscriber(keys.truth_key(ns), inbox.handler("truth"))
        pubs = {rid: session.declare_publisher(keys.camera_key(ns, rid))
                for rid in scenario.robot_ids}
        token = session.liveliness().declare_token(keys.alive_key(ns, "camera", 0))
        clock = resolve_clock(session, ns, epoch, speed, stop=stop)
        inbox.now = clock.now           # from now on, truths dated in the future are dropped
        dt = 1.0 / (rate if rate is not None else spec.rate_hz)
        sched = TickSchedule(clock, dt, start_tick=max(0, math.ceil(clock.now() / dt)))
        while True:
            t = sched.next(stop)
            if t is None or t >= end_t:
                break
            truth = inbox.get("truth")
            if not isinstance(truth, Truth):
                continue
            positions = {i: np.array(p) for i, p in zip(truth.ids, truth.p)}
            fixes = model.observe(positions)
            frames += 1
            for rid, fix in fixes.items():
                near = [(j, *map(float, p)) for j, p in within(rid, fixes, d_sen).items()]
                seen = [o.name for o in scenario.obstacles
                        if o.distance(fix.p, 0.0)[0] < d_sen]
                pubs[rid].put(CameraFix(rid, seqs[rid](), truth.t, tuple(fix.p), tuple(fix.std),
                                        near, seen).encode())
                published += 1
        token.undeclare()
        sub.undeclare()
    return {"frames": frames, "fixes": published, "missed_ticks": sched.missed,
            "dropped_on_purpose": model.dropped, "calibration_rms_px": model.calibration_rms_px,
            "dropped": inbox.drops.as_dict(), "seq_resyncs": inbox.resync_counts()}


def run(args: argparse.Namespace) -> int:
    """``swarm camera SCENARIO``."""
    scenario = load_scenario(args.scenario)
    stop = threading.Event()
    with handle_stop_signals(stop):
        summary = main(session_config(args), scenario, ns=args.ns, epoch=args.epoch,
                       speed=args.speed, seed=args.seed, noise=not args.no_noise,
                       rate=args.rate, duration=args.duration, stop=stop)
    print(summary_line("camera", None, summary), flush=True)
    return 0
