"""The frontier's comparison rules and its byte counts (bench/frontier.py, bench/engine_wire.py).

Each test names the mutation (bug) it kills.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))

import frontier
from engine_wire import EngineWire

from simulator.engine import Engine
from swarm.config.scenario import load_scenario
from swarm.ops.wire import FRAME_BYTES, SESSION_BYTES


def _pt(family: str, cost: float, err: float, ok: bool = True, **kw: float) -> dict:
    return {"family": family, "msgs_per_robot": cost, "link_bytes_per_robot": cost * 100,
            "err_run_mean_m": err, "err_last10_m": err, "passed": ok, **kw}


SCHEDULE = [_pt("periodic", 400, 0.010, period=0.1), _pt("periodic", 100, 0.020, period=1.0),
            _pt("periodic", 25, 0.040, period=4.0)]


def test_not_reached_gets_no_number_and_beyond_only_a_bound() -> None:
    """Kills: a ratio built on the schedule's single most accurate period for an error it
    never reaches (the old "≥ N×"), extrapolation beyond the sweep, and a median or
    minimum that counts those points."""
    pts = [*SCHEDULE, _pt("event", 500, 0.005),     # below what periodic reaches
                      _pt("event", 50, 0.020),      # compared: 100 / 50
                      _pt("event", 5, 0.080)]       # periodic's longest period is better
    v = frontier.versus(pts, "event", "periodic", "err_run_mean_m", "msgs_per_robot")
    by_err = {r["err"]: r for r in v["front"]}
    assert by_err[0.005]["status"] == "not reached" and by_err[0.005]["ratio"] is None
    assert by_err[0.020]["status"] == "compared"
    assert by_err[0.020]["ratio"] == pytest.approx(2.0)
    assert by_err[0.080]["status"] == "beyond the sweep" and by_err[0.080]["ratio"] is None
    assert by_err[0.080]["ratio_at_most"] == pytest.approx(25 / 5)
    assert (v["n_compared"], v["n_not_reached"], v["n_beyond"]) == (1, 1, 1)
    assert v["ratio_median"] == pytest.approx(2.0) and v["ratio_min"] == pytest.approx(2.0)


def test_median_and_minimum_over_the_front_in_bytes() -> None:
    """Kills: a minimum that is the median (or max), and a byte comparison that reads the
    message counts."""
    pts = [*SCHEDULE, _pt("event", 50, 0.020), _pt("event", 150, 0.0125),
                      _pt("event", 300, 0.0101)]
    pts[-1]["link_bytes_per_robot"] = 300 * 100 * 4       # bytes tell another story
    msgs = frontier.versus(pts, "event", "periodic", "err_last10_m", "msgs_per_robot")
    byts = frontier.versus(pts, "event", "periodic", "err_last10_m", "link_bytes_per_robot")
    assert msgs["n_compared"] == 3 and byts["n_compared"] == 3
    assert msgs["ratio_min"] < msgs["ratio_median"] < msgs["ratio_max"]
    assert byts["ratio_min"] < msgs["ratio_min"]          # the heavy point's bytes count


def test_failing_runs_are_on_no_front() -> None:
    """Kills: the verdict ignored (a run that did not converge, or whose messages could
    not be encoded, dominating the front)."""
    pts = [*SCHEDULE, _pt("event", 50, 0.020), _pt("event", 1, 0.011, ok=False)]
    v = frontier.versus(pts, "event", "periodic", "err_run_mean_m", "msgs_per_robot")
    assert v["n_front"] == 1 and v["n_failed"] == 1
    assert v["front"][0]["cost"] == 50


def test_schedules_are_a_parameter(monkeypatch: pytest.MonkeyPatch) -> None:
    """Kills: a hard-coded periodic family (adding a schedule must be one line of
    :data:`frontier.SCHEDULES`), and a schedule the tree does not know being run."""
    monkeypatch.setitem(frontier.SCHEDULES, "slow", "periodic:{period:g}")
    monkeypatch.setitem(frontier.SCHEDULES, "nonexistent", "nonexistent:{period:g}")
    assert "slow" in frontier.available_schedules()
    assert "nonexistent" not in frontier.available_schedules()
    raw, _ = frontier.frontier_scenario("paper_sim")
    tasks = frontier.tasks_for("paper_sim", raw, frontier.QUICK, False, 0,
                               ("slow", "nonexistent"))
    assert [t["trigger"] for t in tasks] == [f"periodic:{p:g}" for p in frontier.QUICK["periods"]]
    assert {t["family"] for t in tasks} == {"slow"}


def test_the_scenario_s_own_event_parameters_are_always_run() -> None:
    """Kills: a grid without the scenario's own σ, γ, c0 (the "default" row empty)."""
    raw, _ = frontier.frontier_scenario("lake_gusts")
    tasks = frontier.tasks_for("lake_gusts", raw, frontier.QUICK, False, 0, ("event",))
    own = {k: float(raw["trigger"][k]) for k in ("sigma", "gamma", "c0")}
    assert any(frontier.is_default(t["params"], own) for t in tasks)


@pytest.mark.parametrize("trigger", ["event", "predictive", "periodic:1"])
def test_engine_wire_counts_what_the_processes_publish(trigger: str) -> None:
    """Kills: states or commands counted from the wrong decisions (the engine's own
    counters disagree), plans left out of the encoded states (a predictive state must be
    larger than a plain one), a link estimate without framing or session, and avoidance
    messages not told apart from cruise events."""
    sc = load_scenario("paper_sim")
    eng = Engine(sc, trigger)
    wire = EngineWire(eng)
    s = eng.run(30.0).summary
    out = wire.summary()
    assert not wire.errors
    for rid, r in s["robots"].items():
        row = out["robots"][rid]
        assert row["msgs"]["state"] == r["publishes"]
        assert row["msgs"]["cmd"] == r["commands"]
        assert row["msgs"]["telemetry"] >= 30.0 / 5.0 - 1     # the 5 s heartbeat at least
        assert row["link_bytes"] == (row["payload_bytes"] + FRAME_BYTES * row["total_msgs"]
                                     + SESSION_BYTES)
        assert row["avoidance_msgs"] <= row["msgs"]["state"] + row["msgs"]["cmd"]
    assert out["avoidance_msgs_per_robot"] > 0       # paper_sim's robots pass obstacles
    per_state = (out["bytes_by_kind_per_robot"]["state"]
                 / out["msgs_by_kind_per_robot"]["state"])
    if trigger == "predictive":
        assert per_state > 140          # version 2, with a plan
    else:
        assert 80 < per_state < 140     # version 1
    assert out["leader"]["msgs"]["state"] == s["leader"]["events"]
    assert out["leader"]["msgs"]["liveliness"] == 2 == out["robots"]["1"]["msgs"]["liveliness"]


def test_engine_wire_reports_a_message_the_encoder_refuses() -> None:
    """Kills: a refused message silently dropped from the bytes (the run would look cheap
    and successful while a robot process would fail on it)."""
    sc = load_scenario("paper_sim")
    eng = Engine(sc, "event")
    ctrl = eng.ctrl[sc.robot_ids[0]]
    inner = ctrl.step

    def bad(*a: object) -> object:
        d = inner(*a)
        if d.publish:
            object.__setattr__(d, "plan", ((0.0, 0.0, 0.0, 0.0),))   # before the state's t
        return d

    ctrl.step = bad               # what the controller decided, under the meter's wrapper
    wire = EngineWire(eng)
    eng.run(5.0)
    assert wire.errors and wire.errors[0]["kind"] == "state"
    assert wire.summary()["encode_errors"] == len(wire.errors)


def test_stress_counts_runs_that_pass_their_verdict_per_condition() -> None:
    """Kills: a contact-free run counted as a success although a robot did not converge
    (the verdict ignored), and conditions (noise, current) merged into one row."""
    import stress

    def run(cond: str, ok: bool, contacts: int) -> dict:
        return {"robots": 6, "trigger": "event", "safety": True, "condition": cond,
                "passed": ok, "failures": [] if ok else ["robot 1 did not converge"],
                "contacts": contacts, "robot_robot_contacts": 0, "min_clearance_m": 0.05,
                "updates": 60, "commands": 60, "ticks": 600, "rms_mean_m": 0.01,
                "rms_max_m": 0.02, "interventions": 0, "infeasible": 0, "wall_s": 1.0}

    runs = [run("plain", True, 0), run("plain", False, 0), run("noise", True, 1),
            run("current", False, 0)]
    rows = {r["condition"]: r for r in stress.aggregate(runs)}
    assert set(rows) == {"plain", "noise", "current"}
    assert (rows["plain"]["runs_passing"], rows["plain"]["runs_with_contact"],
            rows["plain"]["runs_passing_without_contact"]) == (1, 0, 1)
    assert rows["noise"]["runs_passing_without_contact"] == 0
    assert rows["current"]["runs_passing"] == 0
    text = stress.report(list(rows.values()))
    assert "1/2 pass, 0 with a contact, 1 both" in text and "current: verdict passed" in text


def test_grid_override_replaces_only_the_keys_given_and_refuses_unknown_ones() -> None:
    """Kills: an override merged into the wrong grid or replacing it whole (the other keys
    lost), a misspelt key silently ignored (a sweep run on the defaults), a scalar
    accepted where a list of values is meant."""
    g = frontier.override_grid(frontier.QUICK, '{"periods": [0.5, 2.0], "rho": [1.0]}')
    assert g["periods"] == [0.5, 2.0] and g["rho"] == [1.0]
    assert {k: v for k, v in g.items() if k not in ("periods", "rho")} == {
        k: v for k, v in frontier.QUICK.items() if k not in ("periods", "rho")}
    assert frontier.QUICK["periods"] == [0.2, 1.0, 3.0]          # the base is not changed
    for bad in ('{"period": [1.0]}', '{"periods": 1.0}', '{"periods": []}', "[1, 2]", "{"):
        with pytest.raises(ValueError):
            frontier.override_grid(frontier.QUICK, bad)


def test_targets_table_names_a_shortfall_and_a_cell_with_nothing_compared() -> None:
    """Kills: a target called met from the median alone on a disturbed scenario (its
    minimum under 1.5×), the benign target applied to a disturbed scenario, and a cell
    with no compared point shown as met."""
    sch = [_pt("periodic-plans", c, e, period=t)
           for c, e, t in ((400, 0.010, 0.1), (100, 0.020, 1.0), (25, 0.040, 4.0))]
    # trigger front: 2.5× and 1.2× cheaper than the schedule at its errors
    trig = [_pt("predictive", 100 / 2.5, 0.020), _pt("predictive", 400 / 1.2 * 0.999, 0.0101),
            _pt("predictive", 25 / 3.0, 0.039)]
    sd = {"default_event": {}, "default_predictive": {}, "points": sch + trig}
    data = {"scenarios": {"lake_gusts": sd, "tree20": {**sd}}}
    text = frontier.targets_table(data)
    gusts = next(line for line in text.splitlines() if line.startswith("| lake_gusts"))
    tree = next(line for line in text.splitlines() if line.startswith("| tree20"))
    assert "**not met**" in gusts and "disturbed" in gusts      # min 1.2× < 1.5×
    assert "**not met**" not in tree and "benign" in tree        # median ≥ 1×
    empty = {"scenarios": {"lake_waves": {**sd, "points": trig}}}
    assert "no compared point: **not met**" in frontier.targets_table(empty)


def test_grid_keys_of_the_rest_and_bias_rules_reach_the_predictive_runs() -> None:
    """A grid with ``rest_s`` and ``bias_budget`` runs the predictive trigger with them
    (its scenario mapping carries them); a grid without them (a recorded command from
    before they existed) runs them off, and the default point is always among the runs.

    Kills a grid key that never reaches ``trigger.predictive`` (a sweep silently run at
    the defaults), and an old grid refused or run with the rules on.
    """
    raw, _ = frontier.frontier_scenario("paper_sim")
    grid = frontier.override_grid(frontier.QUICK, '{"rest_s": [1.0], "bias_budget": [0.002]}')
    tasks = frontier.tasks_for("paper_sim", raw, grid, False, 0, ("predictive",))
    pred = [t["raw"]["trigger"]["predictive"] for t in tasks]
    assert any(p["rest_s"] == 1.0 and p["bias_budget"] == 0.002 for p in pred)
    assert any(p["rest_s"] is None and p["bias_budget"] is None for p in pred)   # default
    for t in tasks:
        sc = frontier.build(t["raw"])
        assert sc.trigger.predictive.rest_s == t["params"]["rest_s"]
    old = {k: v for k, v in frontier.QUICK.items() if k not in ("rest_s", "bias_budget")}
    tasks = frontier.tasks_for("paper_sim", raw, {**frontier.FULL, **old}, False, 0,
                               ("predictive",))
    assert {t["raw"]["trigger"]["predictive"]["rest_s"] for t in tasks} == {None}


def test_tolerant_ratio_takes_the_cheapest_run_within_the_tolerance() -> None:
    """The plateau table's ratio: per trigger front point, the cheapest passing run of
    the schedule with at most 5 % more error, over the point's bytes. A schedule flat at
    1.00–1.02 m costs 100 B at 1.00 m and 50 B at 1.02 m: at exactly equal error the
    trigger (40 B at 1.00 m) saves 2.5×, within 5 % only 1.25×; a failing run at 5 B
    takes no part, and a trigger point no run comes within 5 % of is "none within".
    Kills: the tolerance ignored (2.5×), failed runs counted (0.125×), the comparison
    on the wrong error key, points off the trigger's front counted."""
    def pt(fam: str, cost: float, err: float, ok: bool = True) -> dict[str, Any]:
        return {"family": fam, "link_bytes_per_robot": cost, "msgs_per_robot": cost,
                "err_run_mean_m": err, "err_last10_m": 9.0, "passed": ok}
    pts = [pt("periodic-plans", 100, 1.00), pt("periodic-plans", 50, 1.02),
           pt("periodic-plans", 10, 1.5), pt("periodic-plans", 5, 1.0, ok=False),
           pt("predictive", 40, 1.00), pt("predictive", 45, 1.1),   # off the front
           pt("predictive", 80, 0.5)]
    t = frontier.tolerant(pts, "predictive", "periodic-plans", "err_run_mean_m", 0.05)
    assert t["n_front"] == 2 and t["n_compared"] == 1 and t["n_not_reached"] == 1
    assert t["ratio_median"] == pytest.approx(1.25) and t["ratio_min"] == pytest.approx(1.25)
    exact = frontier.tolerant(pts, "predictive", "periodic-plans", "err_run_mean_m", 0.0)
    assert exact["ratio_median"] == pytest.approx(2.5)


def test_the_error_floor_variants_take_out_exactly_their_disturbance() -> None:
    """Kills (bench/error_floor.py): a "no obstacles" variant that keeps the rocks drawn
    on the paths (only ``obstacles`` removed), a "no current" variant that keeps the
    gusts, a variant that changes something else, and a row run for a disturbance the
    scenario does not have (it would repeat "as shipped" under another name)."""
    import error_floor
    from _common import frontier_scenario

    raw, _ = frontier_scenario("lake_gusts")
    assert raw.get("obstacles_on_paths") and raw["physics"].get("current")
    rocks = error_floor.without(raw, "no obstacles")
    still = error_floor.without(raw, "no current")
    both = error_floor.without(raw, "neither")
    assert rocks is not None and still is not None and both is not None
    assert "obstacles_on_paths" not in rocks and "obstacles" not in rocks
    assert rocks["physics"]["current"] == raw["physics"]["current"]
    assert "current" not in still["physics"] and still["obstacles_on_paths"]
    assert "current" not in both["physics"] and "obstacles_on_paths" not in both
    for v in (rocks, still, both):
        assert {k: x for k, x in v.items() if k not in ("obstacles_on_paths", "physics")} \
            == {k: x for k, x in raw.items() if k not in ("obstacles_on_paths", "physics")}
    assert "obstacles_on_paths" in raw and "current" in raw["physics"]   # not mutated
    plain, _ = frontier_scenario("tree20")
    assert error_floor.without(plain, "no current") is None
    assert error_floor.without(plain, "neither") is None
