"""The shipped scenarios in the in-process engine: the issue's "must show" (issue 2)."""

from __future__ import annotations

import numpy as np
import pytest

from simulator.engine import Engine
from swarm.config.scenario import load_scenario

# its module fixtures are built once: every test of the file on one xdist worker
pytestmark = pytest.mark.xdist_group("scenarios_engine")


@pytest.fixture(scope="module")
def paper_sim_event() -> dict:
    return Engine(load_scenario("paper_sim"), "event").run().summary


def test_paper_sim_event_trigger_reduces_driving_frequency(paper_sim_event: dict) -> None:
    s = paper_sim_event
    assert s["collisions"] == 0
    assert {"sphere_a", "sphere_b"} <= set(s["obstacles_triggering_avoidance"])
    for rid, r in s["robots"].items():
        assert r["reduction"] >= 0.98, (rid, r)        # paper: 98.1 %, 98.0 %, 97.8 %
        assert r["rms_error_last10pct_m"] < 0.05, (rid, r)
        assert r["updates"] == r["events"] + r["avoidance_ticks"]
        assert r["avoidance_ticks"] > 0 or rid == "2"   # robot 2 swims 1 m above


def test_periodic_with_the_same_budget_is_worse(paper_sim_event: dict) -> None:
    """Periodic sampling spending about the event trigger's updates keeps a worse formation."""
    event = paper_sim_event
    events = sum(r["events"] for r in event["robots"].values())
    period = 3 * event["duration_s"] / events          # the same number of cruise updates
    periodic = Engine(load_scenario("paper_sim"), f"periodic:{period:.3f}").run().summary
    spent = sum(r["events"] for r in periodic["robots"].values())
    assert abs(spent - events) <= 0.15 * events
    worst_event = max(r["rms_error_last10pct_m"] for r in event["robots"].values())
    worst_periodic = max(r["rms_error_last10pct_m"] for r in periodic["robots"].values())
    assert worst_periodic > 3 * worst_event


def test_paper_pool_converges_without_contact() -> None:
    s = Engine(load_scenario("paper_pool"), "event").run().summary
    assert s["collisions"] == 0
    assert s["obstacles_triggering_avoidance"] == ["virtual_sphere"]
    for rid, r in s["robots"].items():
        assert r["final_error_m"] < 0.05, (rid, r)
        assert 0.5 < r["reduction"] < 1.0


def test_narrow_passage_deforms_passes_and_recovers() -> None:
    sc = load_scenario("narrow_passage")
    result = Engine(sc, "event", trace=True).run()
    s = result.summary
    tr = result.trace.arrays()
    assert s["collisions"] == 0
    channel_end = max(o.hi[0] for o in sc.obstacles if o.name.startswith("wall_"))
    final = tr["p"][-1, 1:, 0]
    assert (final > channel_end).all(), final
    # The flanking links deflect visibly (> 0.2 rad) inside the channel and return.
    ids = list(tr["ids"])
    for rid in (1, 2):
        col = ids.index(rid)
        alpha_d = tr["link_d"][:, col, 0]
        nominal = sc.link_of(rid).alpha
        assert np.max(np.abs(alpha_d - nominal)) > 0.2, rid
        assert abs(alpha_d[-1] - nominal) < 0.02, rid
        assert s["robots"][str(rid)]["final_error_m"] < 0.05
