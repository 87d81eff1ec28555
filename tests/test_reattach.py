"""Re-attachment through the composed desired link while a parent is gone (issue 6)."""

from __future__ import annotations

import numpy as np

from swarm.config.scenario import load_scenario
from swarm.control.controller import NeighbourState


def test_reattached_robot_keeps_its_place_in_the_formation() -> None:
    sc = load_scenario("paper_sim")
    offsets = sc.desired_offsets()              # leader (4) at the origin
    ctrl = sc.controller(2)                      # parent 1, grandparent 4
    leader = NeighbourState(4, 0.0, np.zeros(3), np.zeros(3))
    ctrl.reattach(4, [sc.link_of(1)])
    d = ctrl.step(0.0, offsets[2], leader, {})
    assert np.allclose(d.delta_e, 0.0, atol=1e-12)
    assert np.allclose(d.p_des, offsets[2], atol=1e-12)
    # The angles it broadcasts to its own children are those of the nominal tree.
    nominal_A = sc.link_of(1).alpha + sc.link_of(2).alpha
    assert abs(d.A - nominal_A) < 1e-12
    # Off its place by 0.3 m in x: the error says so, through the composed link.
    d = ctrl.step(0.01, offsets[2] + np.array([0.3, 0.0, 0.0]), leader, {})
    assert np.allclose(d.delta_e, [0.3, 0.0, 0.0], atol=1e-12)
    ctrl.restore()
    assert ctrl.parent_id == 1 and ctrl.via == ()
