"""The robot process hands its position estimate's σ to the controller (docs/PREDICTIVE.md
§15, the area rules' uncertainty dead band), on a real router on loopback.

A ``RobotProcess`` of paper_pool's robot 1 is declared on a client session; another
session publishes a camera fix of robot 1 and a state of its parent (the leader) through
the router; one tick of the process's own :meth:`~agents.robot.RobotProcess.tick` then
localizes (its ``Localizer``'s Kalman filter) and steps the controller.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import ExitStack

import pytest
import zenoh
from conftest import wait_matching, wait_until

from agents.robot import RobotProcess
from swarm.config.scenario import load_scenario
from swarm.net import keys
from swarm.net.clock import SimClock
from swarm.net.messages import CameraFix, RobotState

pytestmark = [pytest.mark.zenoh]


def _client(endpoint: str) -> zenoh.Config:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def test_robot_tick_passes_its_filters_sigma_to_the_trigger(zenoh_router) -> None:
    """After a fix, the σ ``RobotController.step`` gets from the robot's tick, and the σ
    its schedule sees in the tick view, are the Localizer's ``uncertainty`` (> 0, the
    filter's ``sqrt(trace P)`` after the fix's update).

    Kills: the robot shell not passing σ (None: the uncertainty dead band silently off
    on every robot process while on in the engine), passing another number (the fix's
    std, 0), or the controller dropping it before the schedule.
    """
    sc = load_scenario("paper_pool")
    rid = 1
    parent = sc.controller(rid, "predictive").parent_id
    ns = f"sigma{os.getpid()}"
    proc = RobotProcess(sc, rid, ns=ns, trigger="predictive")
    stepped: list[float | None] = []
    viewed: list[float | None] = []
    step, due = proc.ctrl.step, proc.ctrl.schedule.cruise_due

    def spy_step(t, p, par, children, near=(), sigma=None):  # type: ignore[no-untyped-def]
        stepped.append(sigma)
        return step(t, p, par, children, near, sigma)

    def spy_due(view):  # type: ignore[no-untyped-def]
        viewed.append(view.sigma)
        return due(view)

    proc.ctrl.step = spy_step                           # type: ignore[method-assign]
    proc.ctrl.schedule.cruise_due = spy_due             # type: ignore[method-assign]
    conf = _client(zenoh_router.endpoint)
    with zenoh.open(conf) as session, zenoh.open(conf) as feeder, ExitStack() as stack:
        proc.declare(session, stack)
        proc.clock = SimClock(time.time())
        proc.sched = proc.schedule(session, proc.clock)
        cam = stack.enter_context(feeder.declare_publisher(keys.camera_key(ns, rid)))
        st = stack.enter_context(feeder.declare_publisher(keys.state_key(ns, parent)))
        wait_matching(cam, 30.0, what="the robot's camera subscriber")
        wait_matching(st, 30.0, what="the robot's parent-state subscriber")
        p0 = tuple(float(x) for x in sc.robot(rid).initial)
        lead = tuple(float(x) for x in sc.leader.waypoints[0])
        st.put(RobotState(parent, 1, 0.0, lead, (0.0, 0.0, 0.0), 0.0, 0.0, 0, 1).encode())
        cam.put(CameraFix(rid, 1, 0.0, p0, (0.01, 0.01, 0.01), ()).encode())
        wait_until(lambda: proc.inbox.get("camera", rid) is not None
                   and proc.inbox.get("state", parent) is not None, 30.0,
                   what="the fix and the parent's state through the router")
        proc.tick(sc.tick)
        sigma = proc.loc.uncertainty
    assert proc.loc.kf is not None and sigma > 0.0
    assert stepped == [pytest.approx(sigma, rel=1e-12)]
    assert viewed == [pytest.approx(sigma, rel=1e-12)]
