"""Re-attachment through the composed desired link while a parent is gone (issue 6).

A chain three links deep below the leader, with non-zero elevations β on every link,
so that each term of the composition (azimuths and elevations accumulated along the
path, root side first) changes the answer. The expected positions are computed here
from the definition of the linkage, independently of swarm/control/linkage.py:
``e = d (cos B cos A, cos B sin A, sin B)`` with ``A``, ``B`` the sums of the links'
α, β from the root (docs/MATH.md §2).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from swarm.config.scenario import load_scenario, parse_scenario, scenario_dir
from swarm.control.controller import NeighbourState

# leader 9 -> 1 -> 2 -> 3: (alpha, beta, d) of each link, root side first
CHAIN = [(9, 1, 5 * math.pi / 4, 0.3, 1.0), (1, 2, 3 * math.pi / 2, math.pi / 4, 1.2),
         (2, 3, math.pi / 3, -0.5, 0.8)]


def chain_scenario():
    data = yaml.safe_load((scenario_dir() / "paper_sim.yaml").read_text())
    data = copy.deepcopy(data)
    data["name"] = "chain3"
    data["leader"]["id"] = 9
    data["robots"] = [{"id": i, "initial": [0.0, float(i), 0.0]} for i in (1, 2, 3)]
    data["links"] = [{"parent": p, "child": c, "alpha": a, "beta": b, "d": d}
                     for p, c, a, b, d in CHAIN]
    data["obstacles"] = []
    return parse_scenario(data, "chain3")


def nominal_positions(leader_p: np.ndarray) -> dict[int, np.ndarray]:
    """Desired positions by the definition: edges from cumulative angles, summed."""
    pos = {9: leader_p}
    A = B = 0.0
    for parent, child, a, b, d in CHAIN:
        A, B = A + a, B + b
        pos[child] = pos[parent] + d * np.array(
            [math.cos(B) * math.cos(A), math.cos(B) * math.sin(A), math.sin(B)])
    return pos


@pytest.mark.parametrize("lost", [(2,), (2, 1)], ids=["parent", "parent+grandparent"])
def test_reattached_robot_keeps_its_place_three_deep(lost: tuple[int, ...]) -> None:
    """Robot 3 loses its parent 2 (it follows 1 through link 1→2, then its own) or 2
    and 1 (it follows the leader through 9→1, 1→2, then its own).

    Kills: dropping ``B0 += link.beta`` or ``A0 += link.alpha`` in the composition, the
    via links taken leaf side first, the robot's own link added before the via links'
    angles, the error measured against the parent's broadcast position instead of its
    extrapolation, and broadcast angles that differ from the nominal tree's.

    The current observer is off (``without_safety``): the jump to ``off`` below would
    otherwise read as a current and shift the parent's extrapolation (docs/SAFETY.md)."""
    sc = chain_scenario().without_safety()
    leader_p = np.array([0.4, -0.2, 0.1])
    leader_u = np.array([0.1, 0.05, 0.0])
    want = nominal_positions(leader_p)
    followed = 9 if lost == (2, 1) else 1
    via = [sc.link_of(r) for r in sorted(lost)]      # the lost links, root side first
    ctrl = sc.controller(3)
    assert ctrl.nominal_parent_id == 2
    ctrl.reattach(followed, via)
    assert ctrl.parent_id == followed
    # the followed robot's broadcast: its nominal place and cumulative angles, at t = 1
    if followed == 9:
        A_f, B_f = 0.0, 0.0
    else:
        A_f, B_f = CHAIN[0][2], CHAIN[0][3]
    t_k, t = 1.0, 1.5                                # broadcast at 1.0, used at 1.5
    p_f = want[followed] - leader_u * (t - t_k)      # so that it is at its place at t
    parent = NeighbourState(followed, t_k, p_f, leader_u, A_f, B_f)
    d = ctrl.step(t, want[3], parent, {})
    assert np.allclose(d.p_des, want[3], atol=1e-12), (d.p_des, want[3])
    assert np.allclose(d.delta_e, 0.0, atol=1e-12)
    # the angles it broadcasts to its own children are those of the nominal tree
    assert d.A == pytest.approx(sum(a for _p, _c, a, _b, _d in CHAIN), abs=1e-12)
    assert d.B == pytest.approx(sum(b for _p, _c, _a, b, _d in CHAIN), abs=1e-12)
    # off its place: the error while re-attached is exactly the offset
    off = np.array([0.25, -0.1, 0.05])
    d = ctrl.step(t + 0.01, want[3] + leader_u * 0.01 + off, parent, {})
    assert np.allclose(d.delta_e, off, atol=1e-12), d.delta_e
    ctrl.restore()
    assert ctrl.parent_id == 2 and ctrl.via == ()


def test_paper_sim_reattachment_to_the_leader() -> None:
    """The paper's tree (4 → 1 → {2, 3}, β = π/4 on 1→2): robot 2 follows the leader
    through link 4→1 when robot 1 is gone. Kills: ``via`` ignored (robot 2 would take
    the leader for robot 1)."""
    sc = load_scenario("paper_sim")
    offsets = sc.desired_offsets()
    ctrl = sc.controller(2)
    leader = NeighbourState(4, 0.0, np.zeros(3), np.zeros(3))
    ctrl.reattach(4, [sc.link_of(1)])
    d = ctrl.step(0.0, offsets[2], leader, {})
    assert np.allclose(d.delta_e, 0.0, atol=1e-12)
    assert abs(d.A - (sc.link_of(1).alpha + sc.link_of(2).alpha)) < 1e-12
    assert abs(d.B - (sc.link_of(1).beta + sc.link_of(2).beta)) < 1e-12
    ctrl.reattach(4, [])
    d = ctrl.step(0.01, offsets[2], leader, {})
    assert not np.allclose(d.delta_e, 0.0, atol=1e-3)
