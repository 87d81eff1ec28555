"""Savings frontier: formation error against bytes and messages, triggers vs fixed schedules.

For each scenario (``paper_sim``; ``tree20``, a generated tree of 20 robots
(``swarm.config.generate.generate_tree(20, 0)``, straight leader path); ``tree20turn``, the same
tree with a leader path of four 45° turns; ``chain10``, a generated chain of 10;
``tree20cross``, tree20 in a steady 3 cm/s current across its path), the in-process engine
runs the whole mission for

- the **event** trigger over a grid of ``σ``, ``γ`` (up to the graph's bound, eq. (10))
  and the floor ``c0``;
- the **predictive** trigger (docs/PREDICTIVE.md) over a grid of its ``ρ``, ``floor``,
  ``pred`` (fractions of the link length) and static / dynamic (``θ``);
- **periodic** sampling over a sweep of periods;
- **continuous** control (an update every tick).

and the three lake scenarios (``lake_gusts``, ``lake_waves``, ``lake_steered``: gusts,
waves, a steered leader, missed fixes, obstacles at random on the paths; docs/SCENARIOS.md).

Fixed schedules are a list of trigger spec templates, :data:`SCHEDULES` (``periodic:S``,
the paper's controller and content at a fixed period; ``periodic-plans:S``, the
predictive family's content at a fixed period, where this tree has it); a schedule the
tree's ``parse_policy`` does not accept is skipped, and said so. :data:`SAME_CONTENT`
names, per trigger family, the schedule that sends the same information.

Costs, the mean over the robots, each from one engine run:

- **messages** = updates per robot (cruise events + avoidance ticks, docs/MATH.md §9);
- **bytes** = what each robot's link to the router carries upwards, from the real
  encoders (``bench/engine_wire.py``: states with their plans, commands with theirs,
  telemetry, keep-alives, catch-up replies, plus framing and the session with its
  liveliness token, as ``swarm.ops.wire`` estimates a link).

Error = the mean over robots of the RMS formation error over the last 10 % of the run
(``rms_error_last10pct_m``) and, from the engine's per-tick errors, the mean error over
the whole run (transient included). This is an *average* metric: event triggers can beat
periodic sampling on average costs, not on worst-case gains.

Every run's verdict (``failures``: a robot that did not converge, or a message the
encoder refused) is recorded with its point; a failing run is on no front.

"A trigger beats a schedule at equal error": for each point of the trigger's Pareto
front (fewest bytes, or messages, for its error), the schedule's cost at the same error
is interpolated on the schedule's own front (log-log, between its periods, never
extrapolated): ``ratio = schedule cost / trigger cost``. A front point whose error is
below what the schedule reaches at any period is **not reached** (no number); one whose
error the schedule beats already at the cheapest point of its front (its longest period
that passes the verdict) is **beyond the sweep** (the ratio is at most the schedule's
cheapest cost over the point's). The median and the minimum
are over the compared points.

    .venv/bin/python bench/frontier.py            # full sweep, eight scenarios
    .venv/bin/python bench/frontier.py --medium   # 18 event points instead of 168
    .venv/bin/python bench/frontier.py --quick    # small sweep, paper_sim and lake_gusts (~2 min)
    .venv/bin/python bench/frontier.py --grid '{"periods": [0.5, 1, 2]}'   # keys of a grid replaced

Writes ``bench/results/frontier[_quick].json`` and ``frontier[_quick].png``, prints a
markdown table.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (
    RESULTS,
    build,
    engine_messages,
    frontier_scenario,
    machine_info,
    md_table,
    variant,
    write_results,
)
from engine_wire import EngineWire

from swarm.control.graph import gamma_bound
from swarm.control.trigger import PredictiveParams, parse_policy
from swarm.errors import ConfigError
from swarm.ops.summary import load_summary

SCHEDULES: dict[str, str] = {
    "periodic": "periodic:{period:g}",
    "periodic-plans": "periodic-plans:{period:g}",
}
"""Fixed schedules: name → trigger spec template (one line per schedule)."""
SAME_CONTENT: dict[str, str] = {"event": "periodic", "predictive": "periodic-plans"}
"""Per trigger family, the schedule that sends the same information at a fixed period."""
TRIGGER_FAMILIES = ("event", "predictive")
ERR_KEYS = ("err_run_mean_m", "err_last10_m")
COST_KEYS = ("link_bytes_per_robot", "msgs_per_robot")


def available_schedules() -> tuple[str, ...]:
    """The schedules of :data:`SCHEDULES` this tree's ``parse_policy`` accepts."""
    out = []
    for name, spec in SCHEDULES.items():
        try:
            parse_policy(spec.format(period=1.0))
        except ConfigError:
            continue
        out.append(name)
    return tuple(out)


FAMILIES = ("event", "predictive", *SCHEDULES, "continuous")
SCENARIOS = ["paper_sim", "tree20", "tree20turn", "chain10", "tree20cross",
             "lake_gusts", "lake_waves", "lake_steered"]
PRED_KEYS = ("rho", "floor", "pred", "theta", "drift_gain", "plans", "bias_budget",
             "bias_pred", "rest_s", "area_s", "area_deadband", "area_sigma_k",
             "heartbeat_backoff")
_PD = PredictiveParams()
DEFAULT_PREDICTIVE = {"rho": _PD.rho, "floor": _PD.floor, "pred": _PD.pred,
                      "theta": None if math.isinf(_PD.theta) else _PD.theta,
                      "drift_gain": _PD.drift_gain, "plans": _PD.plans,
                      "bias_budget": _PD.bias_budget, "bias_pred": _PD.bias_pred,
                      "rest_s": _PD.rest_s,
                      "area_s": _PD.area_s, "area_deadband": _PD.area_deadband,
                      "area_sigma_k": _PD.area_sigma_k,
                      "heartbeat_backoff": _PD.heartbeat_backoff}
"""The predictive trigger's documented defaults (``theta`` None = the static rule)."""

RULES_AT_DEFAULT = {k: [DEFAULT_PREDICTIVE[k]] for k in (
    "bias_budget", "bias_pred", "rest_s", "area_s", "area_deadband", "area_sigma_k",
    "heartbeat_backoff")}
"""The optional rules of the predictive trigger, each at its default, in every grid."""

FULL = {
    "sigma": [0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0],
    "gamma": [0.05, 0.1, 0.2, 0.5],
    "c0": [0.0, 0.005, 0.01, 0.02, 0.05, 0.1],
    "periods": [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0,
                2.5, 3.0, 4.0, 5.0],
    "rho": [0.5, 1.0],
    "floor": [0.002, 0.005, 0.01, 0.02, 0.04],
    "pred": [0.005, 0.01, 0.02],
    "theta": [None, 1.0],
    "drift_gain": [0.0, 0.5],
    "plans": [True, False],
    **RULES_AT_DEFAULT,
}
MEDIUM = {**FULL, "sigma": [0.05, 0.1, 1.0], "gamma": [0.1, 0.2], "c0": [0.0, 0.005, 0.02]}
"""FULL with a smaller event grid (18 points, the scenarios' own σ, γ, c0 among them)."""
QUICK = {
    "sigma": [0.1, 1.0],
    "gamma": [0.2],
    "c0": [0.005, 0.02],
    "periods": [0.2, 1.0, 3.0],
    "rho": [0.5],
    "floor": [0.005, 0.01],
    "pred": [0.01],
    "theta": [None],
    "drift_gain": [0.0],
    "plans": [True],
    **RULES_AT_DEFAULT,
}


def override_grid(grid: dict[str, list[Any]], text: str) -> dict[str, list[Any]]:
    """``grid`` with some of its keys replaced by those of the JSON mapping ``text``
    (each a non-empty list); a key the grids do not have, or a value not a list, is a
    ``ValueError`` (no sweep silently run on the defaults)."""
    try:
        over = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON: {exc}") from None
    if not isinstance(over, dict):
        raise ValueError("expected a JSON mapping")
    unknown = sorted(set(over) - set(FULL))
    if unknown:
        raise ValueError(f"unknown keys {unknown}; known: {sorted(FULL)}")
    bad = sorted(k for k, v in over.items() if not isinstance(v, list) or not v)
    if bad:
        raise ValueError(f"{bad} must be non-empty lists")
    return {**grid, **over}


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """One engine run (in a worker process): the point's messages and errors."""
    from simulator.engine import Engine

    sc = build(task["raw"])
    eng = Engine(sc, task["trigger"], seed=task["seed"], noise=task["noise"])
    meter = EngineWire(eng)
    t0 = time.perf_counter()
    res = eng.run(task.get("duration"))
    wall = time.perf_counter() - t0
    s = load_summary(res.summary)
    wire = meter.summary()
    failures = [f.reason for f in s.failures] + [
        f"robot {e['robot']}: its {e['kind']} at t={e['t']:.2f} s cannot be encoded "
        f"({e['error']})" for e in meter.errors[:3]]
    if len(meter.errors) > 3:
        failures.append(f"... and {len(meter.errors) - 3} more messages not encodable")
    robots = s.robots.values()
    errs = np.array(eng.err_hist)                      # (ticks, robots)
    updates = np.array([r.updates for r in robots], dtype=float)
    ticks = np.array([r.ticks for r in robots], dtype=float)
    sc_msgs = np.array([engine_messages(r) for r in robots], dtype=float)
    return {
        "scenario": task["scenario"], "family": task["family"], "trigger": task["trigger"],
        **task["params"],
        "msgs_per_robot": float(updates.mean()),
        "wire_msgs_per_robot": float(sc_msgs.mean()),       # state + command messages
        "all_msgs_per_robot": wire["wire_msgs_per_robot"],  # + telemetry, keep-alives...
        "link_bytes_per_robot": wire["link_bytes_per_robot"],
        "payload_bytes_per_robot": wire["payload_bytes_per_robot"],
        "control_bytes_per_robot": wire["control_bytes_per_robot"],
        "bytes_by_kind_per_robot": wire["bytes_by_kind_per_robot"],
        "avoidance_bytes_per_robot": wire["avoidance_bytes_per_robot"],
        "avoidance_msgs_per_robot": wire["avoidance_msgs_per_robot"],
        "msgs_by_kind_per_robot": wire["msgs_by_kind_per_robot"],
        "leader_link_bytes": wire["leader"]["link_bytes"],
        "cruise_events_per_robot": float(np.mean([r.events for r in robots])),
        "avoidance_ticks_per_robot": float(np.mean([r.avoidance_ticks for r in robots])),
        "failures": failures,
        "passed": not failures,
        "msgs_total": int(updates.sum()),
        "ticks_per_robot": float(ticks.mean()),
        "reduction": float(1.0 - updates.sum() / ticks.sum()),
        "err_last10_m": float(np.mean([r.rms_error_last10pct_m for r in robots])),
        "err_run_mean_m": float(errs.mean()),
        "err_run_rms_m": float(np.sqrt(np.mean(errs ** 2))),
        "err_max_m": float(errs.max()),
        "collisions": s.collisions,
        "wall_s": wall,
    }


def predictive_variant(raw: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
    """A copy of a scenario mapping with ``trigger.predictive`` set to ``params``."""
    out = variant(raw)
    out["trigger"]["predictive"] = {k: v for k, v in params.items()}
    return out


def tasks_for(name: str, raw: dict[str, Any], grid: dict[str, list[Any]], noise: bool,
              seed: int, families: tuple[str, ...] | None = None) -> list[dict[str, Any]]:
    """Every run of one scenario: event grid, predictive grid, periodic sweep, continuous."""
    sc = build(raw)
    families = families or FAMILIES
    bound = gamma_bound(sc.graph.laplacian())
    gammas = sorted({min(g, bound) for g in grid["gamma"]})
    base = {"scenario": name, "seed": seed, "noise": noise}
    out = []
    if "event" in families:
        combos = list(itertools.product(grid["sigma"], gammas, grid["c0"]))
        own = tuple(float(sc.raw["trigger"][k]) for k in ("sigma", "gamma", "c0"))
        if not any(all(abs(a - b) < 1e-12 for a, b in zip(c, own)) for c in combos):
            combos.append(own)       # the scenario's own parameters are always run
        for sigma, gamma, c0 in combos:
            out.append({**base, "family": "event", "trigger": "event",
                        "raw": variant(raw, sigma=sigma, gamma=gamma, c0=c0),
                        "params": {"sigma": sigma, "gamma": gamma, "c0": c0}})
    if "predictive" in families:
        combos = [dict(zip(PRED_KEYS, c)) for c in itertools.product(
            *(grid[k] for k in PRED_KEYS))]
        if DEFAULT_PREDICTIVE not in combos:
            combos.append(dict(DEFAULT_PREDICTIVE))
        for params in combos:
            out.append({**base, "family": "predictive", "trigger": "predictive",
                        "raw": predictive_variant(raw, params), "params": params})
    tick = 1.0 / sc.tick_hz
    for name in available_schedules():
        if name not in families:
            continue
        for period in grid["periods"]:
            if period < tick - 1e-12:
                continue
            out.append({**base, "family": name,
                        "trigger": SCHEDULES[name].format(period=period),
                        "raw": raw, "params": {"period": period}})
    if "continuous" in families:
        out.append({**base, "family": "continuous", "trigger": "continuous", "raw": raw,
                    "params": {}})
    return out


LEGACY_PREDICTIVE = {"area_s": 0.0, "area_deadband": 0.0, "area_sigma_k": 0.0,
                     "heartbeat_backoff": 1.0}
"""What a point recorded before a key of :data:`PRED_KEYS` existed was run at (the rule
it sets was not there: off)."""


def is_default(p: dict[str, Any], default: dict[str, Any]) -> bool:
    """Whether a point was run at the given parameters (None matches None; a key the
    point lacks, from a result file older than the key, reads as
    :data:`LEGACY_PREDICTIVE` says, or else as that key's default)."""
    def val(k: str, v: Any) -> Any:
        return p[k] if k in p else LEGACY_PREDICTIVE.get(k, v)
    return all((val(k, v) is None and v is None) or (
        val(k, v) is not None and v is not None and abs(val(k, v) - v) < 1e-12)
        for k, v in default.items())


def pareto(points: list[dict[str, Any]], err_key: str,
           cost_key: str = "msgs_per_robot") -> list[dict[str, Any]]:
    """Points no other point beats on both cost and error, by increasing cost."""
    pts = sorted(points, key=lambda p: (p[cost_key], p[err_key]))
    front, best = [], math.inf
    for p in pts:
        if p[err_key] < best:
            front.append(p)
            best = p[err_key]
    return front


def periodic_msgs_at(front: list[dict[str, Any]], err: float, err_key: str) -> float | None:
    """Messages periodic sampling needs for ``err`` (log-log interpolation of its front).

    None outside the range periodic's front covers (no extrapolation).
    """
    if not front:
        return None
    xs = np.log([p[err_key] for p in front])     # error falls as messages rise
    ys = np.log([p["msgs_per_robot"] for p in front])
    lx = math.log(err)
    if lx > xs.max() + 1e-12 or lx < xs.min() - 1e-12:
        return None
    order = np.argsort(xs)
    return float(math.exp(np.interp(lx, xs[order], ys[order])))


def periodic_err_at(points: list[dict[str, Any]], msgs: float, err_key: str) -> float | None:
    """Periodic sampling's error for a budget of ``msgs`` per robot: log-log interpolation
    along its curve in order of messages (every period, not only its best ones)."""
    per = sorted((p for p in points if p["family"] == "periodic"),
                 key=lambda p: p["msgs_per_robot"])
    if not per:
        return None
    xs = np.log([p["msgs_per_robot"] for p in per])
    if not xs.min() - 1e-12 <= math.log(msgs) <= xs.max() + 1e-12:
        return None
    ys = np.log([max(p[err_key], 1e-9) for p in per])
    return float(math.exp(np.interp(math.log(msgs), xs, ys)))


def passed(points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The runs that pass their verdict (a result file without verdicts: all)."""
    return [p for p in points if p.get("passed", True)]


def compare(points: list[dict[str, Any]], err_key: str, default: dict[str, Any],
            family: str = "event", msgs_key: str = "msgs_per_robot") -> dict[str, Any]:
    """How many times fewer messages ``family`` needs than plain periodic, at equal error
    (:func:`versus` against ``periodic``, in the layout of the per-scenario report)."""
    v = versus(points, family, "periodic", err_key, msgs_key, default)
    rows = [{**r, "event_msgs": r["cost"], "periodic_msgs": r["schedule_cost"],
             "periodic_err_same_msgs": r["schedule_err_same_cost"]} for r in v["front"]]
    d = v["default"]
    dflt = None if d is None else {**d, "event_msgs": d["cost"],
                                   "periodic_msgs": d["schedule_cost"],
                                   "periodic_err_same_msgs": d["schedule_err_same_cost"]}
    return {**v, "msgs_key": msgs_key, "event_front": rows, "default": dflt,
            "periodic_front": v["schedule_front"]}


def versus(points: list[dict[str, Any]], family: str, schedule: str, err_key: str,
           cost_key: str, default: dict[str, Any] | None = None) -> dict[str, Any]:
    """The trigger ``family`` against the fixed ``schedule`` at equal error (module
    docstring): per front point a ratio, "not reached" or "beyond the sweep".

    Only runs that pass their verdict are on the fronts; ``n_failed`` counts the others.
    """
    fam_all = [p for p in points if p["family"] == family]
    sch_all = [p for p in points if p["family"] == schedule]
    fam, sch = passed(fam_all), passed(sch_all)
    sch_front = pareto(sch, err_key, cost_key)
    fam_front = pareto(fam, err_key, cost_key)
    lo = min((q[err_key] for q in sch_front), default=None)
    hi = max((q[err_key] for q in sch_front), default=None)
    cheapest = sch_front[0] if sch_front else None

    def one(p: dict[str, Any]) -> dict[str, Any]:
        e, c = p[err_key], p[cost_key]
        row: dict[str, Any] = {"err": e, "cost": c, "schedule_cost": None, "ratio": None,
                               "status": "no schedule", "ratio_at_most": None,
                               "schedule_err_same_cost": None, "err_ratio": None}
        if lo is None or hi is None or cheapest is None:
            return row
        if e < lo - 1e-12:
            row["status"] = "not reached"
        elif e > hi + 1e-12:
            row["status"] = "beyond the sweep"
            row["ratio_at_most"] = cheapest[cost_key] / c
        else:
            m = periodic_msgs_at([{**q, "msgs_per_robot": q[cost_key]} for q in sch_front],
                                 e, err_key)
            row.update(status="compared", schedule_cost=m,
                       ratio=None if m is None else m / c)
        se = periodic_err_at([{**q, "family": "periodic", "msgs_per_robot": q[cost_key]}
                              for q in sch], c, err_key)
        if se is not None:
            row.update(schedule_err_same_cost=se, err_ratio=se / max(e, 1e-9))
        return row

    keys = [k for k in (default or {})]
    rows = [{**{k: p.get(k) for k in keys}, **one(p)} for p in fam_front]
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    err_ratios = [r["err_ratio"] for r in rows if r["err_ratio"] is not None]
    dflt = next((p for p in fam if default is not None and is_default(p, default)), None)
    status = [r["status"] for r in rows]
    return {
        "family": family, "schedule": schedule, "err_key": err_key, "cost_key": cost_key,
        "front": rows,
        "schedule_front": [{"period": q.get("period"), "err": q[err_key], "cost": q[cost_key],
                            "msgs": q["msgs_per_robot"]} for q in sch_front],
        "n_front": len(rows), "n_compared": len(ratios),
        "n_not_reached": status.count("not reached"),
        "n_beyond": status.count("beyond the sweep"),
        "beyond_ratio_at_most": min((r["ratio_at_most"] for r in rows
                                     if r["ratio_at_most"] is not None), default=None),
        "ratio_min": min(ratios) if ratios else None,
        "ratio_median": float(np.median(ratios)) if ratios else None,
        "ratio_max": max(ratios) if ratios else None,
        "err_ratio_median": float(np.median(err_ratios)) if err_ratios else None,
        "err_ratio_min": min(err_ratios) if err_ratios else None,
        "err_ratio_max": max(err_ratios) if err_ratios else None,
        "n_err_compared": len(err_ratios),
        "n_failed": len(fam_all) - len(fam), "n_schedule_failed": len(sch_all) - len(sch),
        "schedule_runs": len(sch_all),
        "default": None if dflt is None else one(dflt),
    }


def all_versus(points: list[dict[str, Any]], defaults: dict[str, dict[str, Any]],
               ) -> list[dict[str, Any]]:
    """Every trigger family against its same-content schedule and plain periodic, for
    each error and cost (:data:`ERR_KEYS`, :data:`COST_KEYS`)."""
    have = {p["family"] for p in points}
    out = []
    for fam in TRIGGER_FAMILIES:
        if fam not in have:
            continue
        refs = dict.fromkeys([SAME_CONTENT.get(fam, "periodic"), "periodic"])
        for ref in refs:
            for ek in ERR_KEYS:
                for ck in COST_KEYS:
                    v = versus(points, fam, ref, ek, ck, defaults.get(fam))
                    v["same_content"] = ref == SAME_CONTENT.get(fam)
                    out.append(v)
    return out


def _cell(v: dict[str, Any]) -> str:
    """One comparison: median / min (compared of front; not reached; beyond)."""
    if not v["schedule_runs"]:
        return "schedule not in this tree"
    if not v["n_front"]:
        return "no passing run"
    head = (f"{fmt(v['ratio_median'], '.2f')}× / {fmt(v['ratio_min'], '.2f')}×"
            if v["n_compared"] else "–")
    extra = [f"{v['n_compared']}/{v['n_front']}"]
    if v["n_not_reached"]:
        extra.append(f"{v['n_not_reached']} not reached")
    if v["n_beyond"]:
        extra.append(f"{v['n_beyond']} beyond (≤ {fmt(v['beyond_ratio_at_most'], '.2f')}×)")
    return f"{head} ({'; '.join(extra)})"


def savings_table(data: dict[str, Any]) -> str:
    """Per scenario and trigger family, against each reference schedule: the ratios at
    equal whole-run mean error and equal last-10 % error, in bytes and in messages
    (median / minimum over the trigger's front)."""
    rows = []
    for name, sd in data["scenarios"].items():
        pts = sd["points"]
        vs = sd.get("versus") or all_versus(pts, _defaults(sd))
        fails = {f: sum(not p.get("passed", True) for p in pts if p["family"] == f)
                 for f in {p["family"] for p in pts}}
        for fam in TRIGGER_FAMILIES:
            mine = [v for v in vs if v["family"] == fam]
            for ref in dict.fromkeys(v["schedule"] for v in mine):
                cells = [name, fam, ref + (" (same content)" if any(
                    v["same_content"] for v in mine if v["schedule"] == ref) else "")]
                for ek in ERR_KEYS:
                    for ck in COST_KEYS:
                        v = next(v for v in mine if v["schedule"] == ref
                                 and v["err_key"] == ek and v["cost_key"] == ck)
                        cells.append(_cell(v))
                d = next((p for p in passed(pts) if p["family"] == fam
                          and is_default(p, _defaults(sd)[fam])), None)
                cells.append("–" if d is None else
                             f"{d['link_bytes_per_robot'] / 1000:.1f} kB, "
                             f"{d['msgs_per_robot']:.0f} msgs, {d['err_run_mean_m']:.4f} / "
                             f"{d['err_last10_m']:.4f} m")
                cells.append(f"{fails.get(fam, 0)} / {fails.get(ref, 0)}")
                rows.append(cells)
    if not rows:
        return ""
    return md_table(["scenario", "trigger", "against", "bytes, equal whole-run mean error "
                     "(median / min)", "messages, equal whole-run mean error",
                     "bytes, equal last-10 % error", "messages, equal last-10 % error",
                     "at its default parameters: link bytes/robot, msgs, mean / last-10 % err",
                     "failing runs (trigger / schedule)"], rows)


DISTURBED = ("tree20cross", "lake_gusts", "lake_waves", "lake_steered")
"""Scenarios with a current, gusts, waves or a steered leader; the others are benign."""
TARGET = {"disturbed": (2.0, 1.5), "benign": (1.0, None)}
"""The beyond-paper trigger against its same-content schedule, in bytes at equal error:
(least median, least minimum) over its front, per kind of scenario."""


def targets_table(data: dict[str, Any], family: str = "predictive") -> str:
    """Per scenario: ``family`` against its same-content schedule in link bytes, at equal
    whole-run mean error and equal last-10 % error, median and minimum over its front,
    against :data:`TARGET`; a cell with no compared point cannot meet a target."""
    ref = SAME_CONTENT[family]
    rows = []
    for name, sd in data["scenarios"].items():
        vs = sd.get("versus") or all_versus(sd["points"], _defaults(sd))
        kind = "disturbed" if name in DISTURBED else "benign"
        want_med, want_min = TARGET[kind]
        cells: list[Any] = [name, kind]
        for ek in ERR_KEYS:
            v = next((v for v in vs if v["family"] == family and v["schedule"] == ref
                      and v["err_key"] == ek and v["cost_key"] == "link_bytes_per_robot"),
                     None)
            if v is None or not v["n_compared"]:
                if v is not None and v["n_beyond"]:
                    cells.append(f"no compared point; {v['n_beyond']}/{v['n_front']} beyond "
                                 f"the sweep (≤ {v['beyond_ratio_at_most']:.2f}×): **not met**")
                elif v is not None and v["n_not_reached"]:
                    cells.append(f"the schedule reaches none of its errors "
                                 f"({v['n_not_reached']}/{v['n_front']}): no ratio")
                else:
                    cells.append("no compared point: **not met**")
                continue
            ok = v["ratio_median"] >= want_med and (
                want_min is None or v["ratio_min"] >= want_min)
            cells.append(f"{v['ratio_median']:.2f}× / {v['ratio_min']:.2f}× "
                         f"({v['n_compared']}/{v['n_front']}) "
                         + ("met" if ok else "**not met**"))
        rows.append(cells)
    return md_table(["scenario", "kind (target: median / min)",
                     f"{family} vs {ref}, bytes at equal whole-run mean error",
                     "… at equal last-10 % error"], rows) + (
        f"\n\nTargets: disturbed ≥ {TARGET['disturbed'][0]:g}× median and ≥ "
        f"{TARGET['disturbed'][1]:g}× minimum; benign ≥ {TARGET['benign'][0]:g}× median.")


PLATEAU_TOL = 0.05
"""How much more error the plateau table lets the schedule have (a fraction)."""


def tolerant(points: list[dict[str, Any]], family: str, schedule: str, err_key: str,
             tol: float = PLATEAU_TOL, cost_key: str = "link_bytes_per_robot",
             ) -> dict[str, Any]:
    """Per front point of ``family``, the cheapest *run* of ``schedule`` (no
    interpolation) whose error is at most ``(1 + tol)`` times the point's, over the
    point's cost. Where the schedule's error is flat over its periods (a plateau), a
    ratio at exactly equal error is set by which period happens to be a hair more
    accurate; allowing it ``tol`` more error asks what the trigger saves over a schedule
    a user would call as good. Runs that fail their verdict take no part."""
    fam = pareto(passed([p for p in points if p["family"] == family]), err_key, cost_key)
    sch = passed([p for p in points if p["family"] == schedule])
    ratios, none = [], 0
    for p in fam:
        ok = [q[cost_key] for q in sch if q[err_key] <= (1.0 + tol) * p[err_key]]
        if ok:
            ratios.append(min(ok) / p[cost_key])
        else:
            none += 1
    return {"n_front": len(fam), "n_compared": len(ratios), "n_not_reached": none,
            "ratio_median": float(np.median(ratios)) if ratios else None,
            "ratio_min": min(ratios) if ratios else None}


def plateau_table(data: dict[str, Any], family: str = "predictive",
                  tol: float = PLATEAU_TOL) -> str:
    """:func:`targets_table`'s comparison, each cell also with the schedule allowed
    ``tol`` more error (:func:`tolerant`): median / minimum (compared of front)."""
    ref = SAME_CONTENT[family]
    rows = []
    for name, sd in data["scenarios"].items():
        cells: list[Any] = [name, "disturbed" if name in DISTURBED else "benign"]
        for ek in ERR_KEYS:
            t = tolerant(sd["points"], family, ref, ek, tol)
            if not t["n_compared"]:
                cells.append(f"none within {100 * tol:g} % ({t['n_not_reached']}/{t['n_front']})")
                continue
            nr = f"; {t['n_not_reached']} none within" if t["n_not_reached"] else ""
            cells.append(f"{t['ratio_median']:.2f}× / {t['ratio_min']:.2f}× "
                         f"({t['n_compared']}/{t['n_front']}{nr})")
        rows.append(cells)
    return md_table(["scenario", "kind", f"{family} vs {ref} within +{100 * tol:g} % error, "
                     "bytes (whole-run mean error)", "… (last-10 % error)"], rows)


def _defaults(sd: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {"event": sd["default_event"],
            "predictive": sd.get("default_predictive", DEFAULT_PREDICTIVE)}


def predictive_table(data: dict[str, Any]) -> str:
    """The savings table (:func:`savings_table`) and each trigger's cost split into
    cruise events and avoidance messages at its default parameters."""
    rows = []
    for name, sd in data["scenarios"].items():
        for fam in TRIGGER_FAMILIES:
            d = next((p for p in passed(sd["points"]) if p["family"] == fam
                      and is_default(p, _defaults(sd)[fam])), None)
            if d is None or "cruise_events_per_robot" not in d:
                continue
            kinds = d["bytes_by_kind_per_robot"]
            avoid = d.get("avoidance_bytes_per_robot")
            am = d.get("avoidance_msgs_per_robot")
            rows.append([name, fam, f"{d['msgs_per_robot']:.1f}",
                         f"{d['cruise_events_per_robot']:.1f}",
                         f"{d['avoidance_ticks_per_robot']:.1f}",
                         "–" if am is None else f"{am:.1f}",
                         "–" if avoid is None else f"{avoid / 1000:.1f}",
                         " / ".join(f"{kinds[k] / 1000:.1f}" for k in
                                    ("state", "cmd", "telemetry", "keepalive")),
                         f"{d['link_bytes_per_robot'] / 1000:.1f}"])
    split = md_table(["scenario", "trigger (default parameters)", "updates / robot",
                      "cruise events / robot", "avoidance ticks / robot",
                      "state + command msgs / robot sent in avoidance",
                      "kB / robot sent in avoidance (states, cmds)",
                      "payload kB / robot: state / cmd / telemetry "
                      "/ keep-alive", "link kB / robot"], rows) if rows else ""
    return savings_table(data) + "\n\n" + split + "\n\n" + targets_table(data)


def plot(data: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(data["scenarios"])
    every = [p for sd in data["scenarios"].values() for p in sd["points"]]
    ck = ("link_bytes_per_robot" if every and all("link_bytes_per_robot" in p for p in every)
          else "msgs_per_robot")
    keys = [("err_last10_m", "RMS error, last 10 % of the run (m)"),
            ("err_run_mean_m", "mean error over the whole run (m)")]
    fig, axes = plt.subplots(len(keys), len(names), figsize=(6.5 * len(names), 9.5),
                             squeeze=False, layout="constrained")
    for col, name in enumerate(names):
        sd = data["scenarios"][name]
        pts = sd["points"]
        for row, (ek, label) in enumerate(keys):
            ax = axes[row][col]
            ev = [p for p in pts if p["family"] == "event"]
            sc = ax.scatter([p[ck] for p in ev], [p[ek] for p in ev],
                            c=np.log10([p["sigma"] for p in ev]), cmap="viridis", marker="o",
                            s=22, alpha=0.75, label="event (colour: log10 σ)")
            front = pareto(passed(ev), ek, ck)
            ax.plot([p[ck] for p in front], [p[ek] for p in front], "-",
                    color="tab:green", lw=1, alpha=0.8, label="event Pareto front")
            for sched, colour in zip(SCHEDULES, ("tab:red", "tab:brown", "tab:pink")):
                per = sorted((p for p in pts if p["family"] == sched), key=lambda p: p[ck])
                if not per:
                    continue
                ax.plot([p[ck] for p in per], [p[ek] for p in per], "s--",
                        color=colour, ms=6, label=f"{sched} (period sweep)")
                for p in per:
                    ax.annotate(f"{p['period']:g}s", (p[ck], p[ek]), fontsize=7,
                                color=colour, xytext=(3, 3), textcoords="offset points")
            for p in pts:
                if p["family"] == "continuous":
                    ax.plot(p[ck], p[ek], "*", color="black", ms=14,
                            label="continuous")
            pr = [p for p in pts if p["family"] == "predictive"]
            if pr:
                ax.scatter([p[ck] for p in pr], [p[ek] for p in pr],
                           marker="^", s=26, color="tab:purple", alpha=0.6,
                           label="predictive (this project)")
                pf = pareto(passed(pr), ek, ck)
                ax.plot([p[ck] for p in pf], [p[ek] for p in pf], "-",
                        color="tab:purple", lw=1.5, label="predictive Pareto front")
            bad = [p for p in pts if not p.get("passed", True)]
            if bad:
                ax.scatter([p[ck] for p in bad], [p[ek] for p in bad], marker="x", s=40,
                           color="red", label="failed its verdict (on no front)")
            d = sd["default_event"]
            dp = [p for p in ev if all(abs(p[k] - v) < 1e-12 for k, v in d.items())]
            if dp:
                ax.plot(dp[0][ck], dp[0][ek], "o", mfc="none", mec="tab:orange",
                        ms=13, mew=2, label="event, scenario's σ, γ, c0")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("link bytes per robot (bench/engine_wire.py)" if ck != "msgs_per_robot"
                          else "messages per robot (updates = events + avoidance ticks)")
            ax.set_ylabel(label)
            ax.set_title(f"{name} ({sd['n_robots']} robots, {sd['ticks_per_robot']:.0f} ticks)")
            if row == 0 and col == 0:
                ax.legend(fontsize=7, loc="upper right")
        fig.colorbar(sc, ax=axes[:, col].tolist(), shrink=0.5, label="log10 σ")
    fig.suptitle("Savings frontier, in-process engine"
                 + (" (localization noise on)" if data["noise"] else " (noise off)"))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fmt(x: float | None, spec: str = ".3g") -> str:
    return "–" if x is None else format(x, spec)


def report(data: dict[str, Any]) -> str:
    """The markdown tables of a result file."""
    out = []
    for name, sd in data["scenarios"].items():
        pts = sd["points"]
        out.append(f"### {name} ({sd['n_robots']} robots, {sd['ticks_per_robot']:.0f} ticks "
                   f"per robot, {len(pts)} runs)\n")
        rows = []
        ev = [p for p in pts if p["family"] == "event"]
        front_ids = {id(p) for p in pareto(ev, "err_last10_m")}
        d = sd["default_event"]
        for p in sorted(pts, key=lambda p: (p["family"] != "continuous",
                                            p["family"] != "periodic", -p["msgs_per_robot"])):
            is_default = p["family"] == "event" and all(abs(p[k] - v) < 1e-12
                                                        for k, v in d.items())
            if p["family"] == "event" and id(p) not in front_ids and not is_default:
                continue
            if p["family"] == "predictive":
                continue
            if p["family"] == "event":
                what = f"σ={p['sigma']:g} γ={p['gamma']:g} c0={p['c0']:g}"
                what += " (scenario's)" if is_default else ""
            elif p["family"] in SCHEDULES:
                what = f"T={p['period']:g} s"
            else:
                what = "every tick"
            rows.append([p["family"], what, f"{p['msgs_per_robot']:.1f}",
                         f"{100 * p['reduction']:.2f} %", f"{p['err_last10_m']:.4f}",
                         f"{p['err_run_mean_m']:.4f}", str(p["collisions"])])
        out.append(md_table(["family", "parameters", "msgs/robot", "reduction",
                             "RMS err last 10 % (m)", "mean err whole run (m)", "collisions"],
                            rows))
        out.append("\n(event rows: the Pareto front on the last-10 % error, plus the "
                   "scenario's own parameters)\n")
        for ek, label in (("err_last10_m", "last-10 % RMS error"),
                          ("err_run_mean_m", "whole-run mean error")):
            c = sd["compare"][ek]
            dd = c["default"]
            line = (f"- at equal {label}: periodic needs {fmt(c['ratio_min'], '.2f')}× to "
                    f"{fmt(c['ratio_max'], '.2f')}× (median {fmt(c['ratio_median'], '.2f')}×) "
                    f"the event trigger's messages over the {c['n_compared']} of "
                    f"{c['n_front']} event-front points inside periodic's range")
            if dd is not None:
                line += (f"; scenario's σ, γ, c0: {dd['event_msgs']:.1f} msgs at "
                         f"{dd['err']:.4f} m vs periodic {fmt(dd['periodic_msgs'], '.1f')} "
                         f"({fmt(dd['ratio'], '.2f')}×)")
            out.append(line)
            line = (f"  - at equal messages, periodic's error (its curve over every period) is "
                    f"{fmt(c.get('err_ratio_min'), '.2f')}× to "
                    f"{fmt(c.get('err_ratio_max'), '.2f')}×"
                    f" (median {fmt(c.get('err_ratio_median'), '.2f')}×) the event trigger's")
            if dd is not None and dd.get("periodic_err_same_msgs") is not None:
                line += (f"; scenario's σ, γ, c0: periodic {dd['periodic_err_same_msgs']:.4f} m "
                         f"vs {dd['err']:.4f} m ({fmt(dd['err_ratio'], '.2f')}×)")
            out.append(line)
        out.append("")
    return "\n".join(out)


BRIEF_PERIODS = (0.5, 1.0, 1.5, 2.0, 3.0)
BRIEF_EVENT = ((1.0, 0.2, 0.02), (0.1, 0.2, 0.005), (0.05, 0.1, 0.0))


def brief(data: dict[str, Any]) -> str:
    """One condensed table over every scenario (the BENCHMARKS.md one) and the ratios."""
    rows, lines = [], []
    for name, sd in data["scenarios"].items():
        pts = sd["points"]
        pick = [p for p in pts if p["family"] == "continuous"]
        pick += sorted((p for p in pts if p["family"] == "periodic"
                        and any(abs(p["period"] - t) < 1e-9 for t in BRIEF_PERIODS)),
                       key=lambda p: p["period"])
        for sig, gam, c0 in BRIEF_EVENT:
            pick += [p for p in pts if p["family"] == "event" and p["sigma"] == sig
                     and abs(p["gamma"] - min(gam, sd["gamma_bound"])) < 1e-12 and p["c0"] == c0]
        d = sd["default_event"]
        for p in pick:
            if p["family"] == "event":
                what = f"event σ={p['sigma']:g} γ={p['gamma']:g} c0={p['c0']:g}"
                if all(abs(p[k] - v) < 1e-12 for k, v in d.items()):
                    what += " (scenario's)"
            elif p["family"] == "periodic":
                what = f"periodic T={p['period']:g} s"
            else:
                what = "continuous"
            rows.append([name, what, f"{p['msgs_per_robot']:.1f}", f"{100 * p['reduction']:.2f} %",
                         f"{p['err_last10_m']:.4f}", f"{p['err_run_mean_m']:.4f}"])
        for ek, label in (("err_last10_m", "last-10 % error"),
                          ("err_run_mean_m", "whole-run mean error")):
            c = compare(pts, ek, d)
            dd = c["default"] or {}
            lines.append(f"- {name}, {label}: at equal error periodic needs "
                         f"{fmt(c['ratio_median'], '.2f')}× (median over the event front; "
                         f"{fmt(c['ratio_min'], '.2f')}–{fmt(c['ratio_max'], '.2f')}×) the event "
                         f"trigger's messages, {fmt(dd.get('ratio'), '.2f')}× at the scenario's "
                         f"σ, γ, c0; at equal messages its error is "
                         f"{fmt(c['err_ratio_median'], '.2f')}× (median), "
                         f"{fmt(dd.get('err_ratio'), '.2f')}× at the scenario's σ, γ, c0")
    table = md_table(["scenario", "run", "msgs/robot", "reduction", "RMS err last 10 % (m)",
                      "mean err whole run (m)"], rows)
    return table + "\n\n" + "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sweep, paper_sim only")
    ap.add_argument("--medium", action="store_true",
                    help="the full predictive and periodic sweeps, 18 event points")
    ap.add_argument("--scenarios", nargs="+", default=None,
                    help="shipped scenario names and/or treeN, treeNturn, treeNcross, chainN "
                         "(default: paper_sim tree20 tree20turn chain10 tree20cross; --quick: "
                         "paper_sim)")
    ap.add_argument("--families", nargs="+", default=None,
                    help=f"families to run (default: all of {list(FAMILIES)} this tree has)")
    ap.add_argument("--schedule", action="append", default=[], metavar="NAME=TEMPLATE",
                    help="one more fixed schedule, e.g. 'periodic-plans=periodic-plans:"
                         "{period:g}' (a trigger spec with {period}); repeatable")
    ap.add_argument("--grid", default=None, metavar="JSON",
                    help="override keys of the chosen grid, a JSON mapping (inline or a "
                         "file), e.g. '{\"periods\": [0.5, 1, 2]}'")
    ap.add_argument("--noise", action="store_true", help="engine's localization noise on")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--out", default=None, help="result name (default frontier[_quick])")
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--report", action="store_true",
                    help="print the tables (and redraw the figure) of the recorded result")
    ap.add_argument("--brief", action="store_true",
                    help="with --report: one condensed table over the scenarios")
    ap.add_argument("--save", action="store_true",
                    help="with --report: write the recomputed comparisons back to the JSON")
    args = ap.parse_args(argv)
    for item in args.schedule:
        name, sep, template = item.partition("=")
        if not sep or "{period" not in template:
            ap.error(f"--schedule: expected NAME=TEMPLATE with {{period}}, got {item!r}")
        SCHEDULES[name] = template
    families = tuple(args.families or ("event", "predictive", *SCHEDULES, "continuous"))
    unknown = [f for f in families if f not in ("event", "predictive", "continuous")
               and f not in SCHEDULES]
    if unknown:
        ap.error(f"--families: unknown {unknown}; known: event, predictive, continuous, "
                 f"{', '.join(SCHEDULES)}")
    missing = [n for n in SCHEDULES if n in families and n not in available_schedules()]
    for n in missing:
        print(f"frontier: schedule {n!r} ({SCHEDULES[n]}) is not a trigger of this tree, "
              f"skipped", file=sys.stderr)

    grid = dict(QUICK if args.quick else MEDIUM if args.medium else FULL)
    if args.grid:
        text = args.grid if args.grid.lstrip().startswith("{") else Path(
            args.grid).read_text()
        try:
            grid = override_grid(grid, text)
        except ValueError as exc:
            ap.error(f"--grid: {exc}")
    names = args.scenarios or (["paper_sim", "lake_gusts"] if args.quick else SCENARIOS)
    out_name = args.out or ("frontier_quick" if args.quick else "frontier") + (
        "_noise" if args.noise else "")
    if args.report:
        data = json.loads((RESULTS / f"{out_name}.json").read_text())
        for sd in data["scenarios"].values():     # recomputed: cheap, and follows the code
            sd["compare"] = {ek: compare(sd["points"], ek, sd["default_event"])
                             for ek in ("err_last10_m", "err_run_mean_m")}
            sd["default_predictive"] = DEFAULT_PREDICTIVE
            sd["compare_predictive"] = {
                f"{ek}|{mk}": compare(sd["points"], ek, DEFAULT_PREDICTIVE, "predictive", mk)
                for ek in ("err_last10_m", "err_run_mean_m")
                for mk in ("msgs_per_robot", "wire_msgs_per_robot")}
            if all("link_bytes_per_robot" in p for p in sd["points"]):
                sd["versus"] = all_versus(sd["points"], _defaults(sd))
        if not args.no_plot:
            plot(data, RESULTS / f"{out_name}.png")
        if args.save:
            write_results(out_name, data)
        print(brief(data) if args.brief else report(data))
        print("\n" + predictive_table(data))
        return 0
    machine = machine_info()
    data: dict[str, Any] = {"bench": "frontier", "argv": sys.argv[1:], "grid": grid,
                            "noise": args.noise, "seed": args.seed, "jobs": args.jobs,
                            "schedules": {n: SCHEDULES[n] for n in available_schedules()},
                            "schedules_skipped": missing, "same_content": SAME_CONTENT,
                            "machine": machine, "scenarios": {}}
    t0 = time.time()
    for name in names:
        raw, gen = frontier_scenario(name, args.seed)
        sc = build(raw)
        tasks = tasks_for(name, raw, grid, args.noise, args.seed, families)
        print(f"frontier: {name}: {len(tasks)} runs of {sc.duration_s:.1f} s "
              f"({len(sc.robots)} robots) on {args.jobs} workers", file=sys.stderr, flush=True)
        if args.jobs > 1:
            with ProcessPoolExecutor(args.jobs) as pool:
                points = list(pool.map(run_point, tasks))
        else:
            points = [run_point(t) for t in tasks]
        default = {k: float(sc.raw["trigger"][k]) for k in ("sigma", "gamma", "c0")}
        data["scenarios"][name] = {
            "source": gen, "n_robots": len(sc.robots), "tick_hz": sc.tick_hz,
            "duration_s": sc.duration_s, "ticks_per_robot": points[0]["ticks_per_robot"],
            "gamma_bound": gamma_bound(sc.graph.laplacian()), "default_event": default,
            "points": points,
            "compare": {ek: compare(points, ek, default)
                        for ek in ("err_last10_m", "err_run_mean_m")},
            "default_predictive": DEFAULT_PREDICTIVE,
            "compare_predictive": {
                f"{ek}|{mk}": compare(points, ek, DEFAULT_PREDICTIVE, "predictive", mk)
                for ek in ("err_last10_m", "err_run_mean_m")
                for mk in ("msgs_per_robot", "wire_msgs_per_robot")},
        }
        data["scenarios"][name]["versus"] = all_versus(points, _defaults(data["scenarios"][name]))
        write_results(out_name, data)              # nothing lost if a later scenario fails
    data["wall_s"] = time.time() - t0
    path = write_results(out_name, data)
    if not args.no_plot:
        plot(data, RESULTS / f"{out_name}.png")
    print(report(data))
    print("\n" + predictive_table(data))
    print(f"wrote {path}" + ("" if args.no_plot else f" and {RESULTS / out_name}.png"),
          f"in {data['wall_s']:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
