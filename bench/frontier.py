"""Savings frontier: formation error against messages, event trigger vs periodic vs continuous.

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

Messages = updates per robot (cruise events + avoidance ticks, docs/MATH.md §9), the mean over
the robots; on the wire each update is one state message plus (at most) one command, so
the ratios are the wire's too. Error = the mean over robots of the RMS formation error
over the last 10 % of the run (``rms_error_last10pct_m``) and, from the engine's per-tick
errors, the mean error over the whole run (transient included).

"Event beats periodic at equal error" is measured by interpolating periodic's Pareto
front (the fewest messages periodic needs for a given error, log-log linear between its
points) at each event point's error: ``ratio = periodic messages / event messages``.

    .venv/bin/python bench/frontier.py            # full sweep, five scenarios (~25 min on 2 cores)
    .venv/bin/python bench/frontier.py --medium   # 18 event points instead of 168 (~12 min idle)
    .venv/bin/python bench/frontier.py --quick    # small sweep, paper_sim only (~10 s)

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
    frontier_scenario,
    machine_info,
    md_table,
    variant,
    write_results,
)

from swarm.control.graph import gamma_bound
from swarm.control.trigger import PredictiveParams

FAMILIES = ("event", "predictive", "periodic", "continuous")
SCENARIOS = ["paper_sim", "tree20", "tree20turn", "chain10", "tree20cross"]
PRED_KEYS = ("rho", "floor", "pred", "theta", "drift_gain", "plans")
_PD = PredictiveParams()
DEFAULT_PREDICTIVE = {"rho": _PD.rho, "floor": _PD.floor, "pred": _PD.pred,
                      "theta": None if math.isinf(_PD.theta) else _PD.theta,
                      "drift_gain": _PD.drift_gain, "plans": _PD.plans}
"""The predictive trigger's documented defaults (``theta`` None = the static rule)."""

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
}


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """One engine run (in a worker process): the point's messages and errors."""
    from simulator.engine import Engine

    sc = build(task["raw"])
    eng = Engine(sc, task["trigger"], seed=task["seed"], noise=task["noise"])
    t0 = time.perf_counter()
    res = eng.run(task.get("duration"))
    wall = time.perf_counter() - t0
    s = res.summary
    robots = s["robots"].values()
    errs = np.array(eng.err_hist)                      # (ticks, robots)
    updates = np.array([r["updates"] for r in robots], dtype=float)
    ticks = np.array([r["ticks"] for r in robots], dtype=float)
    wire = np.array([r["publishes"] + r["commands"] for r in robots], dtype=float)
    return {
        "scenario": task["scenario"], "family": task["family"], "trigger": task["trigger"],
        **task["params"],
        "msgs_per_robot": float(updates.mean()),
        "wire_msgs_per_robot": float(wire.mean()),          # state + command messages
        "msgs_total": int(updates.sum()),
        "ticks_per_robot": float(ticks.mean()),
        "reduction": float(1.0 - updates.sum() / ticks.sum()),
        "err_last10_m": float(np.mean([r["rms_error_last10pct_m"] for r in robots])),
        "err_run_mean_m": float(errs.mean()),
        "err_run_rms_m": float(np.sqrt(np.mean(errs ** 2))),
        "err_max_m": float(errs.max()),
        "collisions": s["collisions"],
        "wall_s": wall,
    }


def predictive_variant(raw: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
    """A copy of a scenario mapping with ``trigger.predictive`` set to ``params``."""
    out = variant(raw)
    out["trigger"]["predictive"] = {k: v for k, v in params.items()}
    return out


def tasks_for(name: str, raw: dict[str, Any], grid: dict[str, list[Any]], noise: bool,
              seed: int, families: tuple[str, ...] = FAMILIES) -> list[dict[str, Any]]:
    """Every run of one scenario: event grid, predictive grid, periodic sweep, continuous."""
    sc = build(raw)
    bound = gamma_bound(sc.graph.laplacian())
    gammas = sorted({min(g, bound) for g in grid["gamma"]})
    base = {"scenario": name, "seed": seed, "noise": noise}
    out = []
    if "event" in families:
        for sigma, gamma, c0 in itertools.product(grid["sigma"], gammas, grid["c0"]):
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
    for period in (grid["periods"] if "periodic" in families else ()):
        if period < tick - 1e-12:
            continue
        out.append({**base, "family": "periodic", "trigger": f"periodic:{period:g}",
                    "raw": raw, "params": {"period": period}})
    if "continuous" in families:
        out.append({**base, "family": "continuous", "trigger": "continuous", "raw": raw,
                    "params": {}})
    return out


def is_default(p: dict[str, Any], default: dict[str, Any]) -> bool:
    """Whether a point was run at the given parameters (None matches None)."""
    return all((p.get(k) is None and v is None) or (
        p.get(k) is not None and v is not None and abs(p[k] - v) < 1e-12)
        for k, v in default.items())


def pareto(points: list[dict[str, Any]], err_key: str) -> list[dict[str, Any]]:
    """Points no other point beats on both messages and error, by increasing messages."""
    pts = sorted(points, key=lambda p: (p["msgs_per_robot"], p[err_key]))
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


def compare(points: list[dict[str, Any]], err_key: str, default: dict[str, Any],
            family: str = "event", msgs_key: str = "msgs_per_robot") -> dict[str, Any]:
    """How many times fewer messages ``family`` needs than periodic, at equal error.

    For each point of the family's Pareto front, periodic's messages at the same error
    (its own Pareto front, log-log interpolation, no extrapolation), ``ratio = periodic /
    family``. ``default`` picks the family's point at its default parameters.
    """
    per_pts = [p for p in points if p["family"] == "periodic"]
    if msgs_key != "msgs_per_robot":
        per_pts = [{**p, "msgs_per_robot": p[msgs_key]} for p in per_pts]
    per_front = pareto(per_pts, err_key)
    ev = [p if msgs_key == "msgs_per_robot" else {**p, "msgs_per_robot": p[msgs_key]}
          for p in points if p["family"] == family]
    keys = list(default)
    ev_front = pareto(ev, err_key)
    all_pts = [p for p in points if p["family"] != "periodic"] + per_pts
    # periodic's most accurate point: an error below it periodic reaches at no period
    best = min(per_front, key=lambda q: q[err_key]) if per_front else None
    rows = []
    for p in ev_front:
        m = periodic_msgs_at(per_front, p[err_key], err_key)
        e = periodic_err_at(all_pts, p["msgs_per_robot"], err_key)
        below = m is None and best is not None and p[err_key] < best[err_key]
        rows.append({**{k: p.get(k) for k in keys},
                     "err": p[err_key], "event_msgs": p["msgs_per_robot"],
                     "periodic_msgs": m, "ratio": None if m is None else m / p["msgs_per_robot"],
                     # a lower bound: periodic spends best's messages and still errs more
                     "ratio_bound": (best["msgs_per_robot"] / p["msgs_per_robot"]
                                     if below else None),
                     "periodic_err_same_msgs": e,
                     "err_ratio": None if e is None else e / max(p[err_key], 1e-9)})
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    bounded = ratios + [r["ratio_bound"] for r in rows if r["ratio_bound"] is not None]
    err_ratios = [r["err_ratio"] for r in rows if r["err_ratio"] is not None]
    dflt = next((p for p in ev if is_default(p, default)), None)
    dflt_cmp = None
    if dflt is not None:
        m = periodic_msgs_at(per_front, dflt[err_key], err_key)
        e = periodic_err_at(all_pts, dflt["msgs_per_robot"], err_key)
        dflt_cmp = {"err": dflt[err_key], "event_msgs": dflt["msgs_per_robot"],
                    "periodic_msgs": m, "ratio": None if m is None else m / dflt["msgs_per_robot"],
                    "periodic_err_same_msgs": e,
                    "err_ratio": None if e is None else e / max(dflt[err_key], 1e-9)}
    return {"family": family, "msgs_key": msgs_key, "event_front": rows, "periodic_front": [
                {"period": p["period"], "err": p[err_key], "msgs": p["msgs_per_robot"]}
                for p in per_front],
            "ratio_min": min(ratios) if ratios else None,
            "ratio_median": float(np.median(ratios)) if ratios else None,
            "ratio_max": max(ratios) if ratios else None,
            "n_compared": len(ratios), "n_front": len(rows), "default": dflt_cmp,
            # the median with the front points periodic cannot reach at their lower bound
            "ratio_median_bounded": float(np.median(bounded)) if bounded else None,
            "n_below_periodic": len(bounded) - len(ratios),
            "periodic_best": (None if best is None else
                              {"period": best["period"], "err": best[err_key],
                               "msgs": best["msgs_per_robot"]}),
            "err_ratio_median": float(np.median(err_ratios)) if err_ratios else None,
            "err_ratio_min": min(err_ratios) if err_ratios else None,
            "err_ratio_max": max(err_ratios) if err_ratios else None,
            "n_err_compared": len(err_ratios)}


def predictive_table(data: dict[str, Any]) -> str:
    """The predictive family against periodic and against the paper's trigger (§1 table)."""
    rows = []
    for name, sd in data["scenarios"].items():
        pts = sd["points"]
        if not any(p["family"] == "predictive" for p in pts):
            continue
        dp = next((p for p in pts if p["family"] == "predictive"
                   and is_default(p, DEFAULT_PREDICTIVE)), None)
        de = next((p for p in pts if p["family"] == "event"
                   and is_default(p, sd["default_event"])), None)
        cells = [name + (" (noise)" if data["noise"] else "")]
        for ek in ("err_last10_m", "err_run_mean_m"):
            for mk in ("msgs_per_robot", "wire_msgs_per_robot"):
                c = compare(pts, ek, DEFAULT_PREDICTIVE, "predictive", mk)
                r = c["ratio_median_bounded"]
                mark = "" if r is None else (" ✓" if r >= 2.0 else " ✗")
                ge = "≥ " if c["n_below_periodic"] else ""
                cells.append(f"{ge}{fmt(r, '.2f')}×{mark} ({c['n_compared']}+"
                             f"{c['n_below_periodic']}/{c['n_front']})")
        if dp is not None and de is not None:
            ok = (dp["msgs_per_robot"] < de["msgs_per_robot"]
                  and dp["err_last10_m"] <= de["err_last10_m"]
                  and dp["err_run_mean_m"] <= de["err_run_mean_m"])
            cells.append(f"{dp['msgs_per_robot']:.1f} / {dp['err_last10_m']:.4f} / "
                         f"{dp['err_run_mean_m']:.4f}")
            cells.append(f"{de['msgs_per_robot']:.1f} / {de['err_last10_m']:.4f} / "
                         f"{de['err_run_mean_m']:.4f}")
            cells.append("yes" if ok else "**no**")
        else:
            cells += ["–", "–", "–"]
        rows.append(cells)
    if not rows:
        return ""
    return md_table(["scenario", "periodic/predictive, last 10 %, state msgs (front pts)",
                     "… last 10 %, state + cmd", "… whole run, state msgs",
                     "… whole run, state + cmd",
                     "predictive default: msgs / err10 / mean err",
                     "paper's trigger (scenario's σ, γ, c0)", "default beats paper's"], rows)


def plot(data: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(data["scenarios"])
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
            sc = ax.scatter([p["msgs_per_robot"] for p in ev], [p[ek] for p in ev],
                            c=np.log10([p["sigma"] for p in ev]), cmap="viridis", marker="o",
                            s=22, alpha=0.75, label="event (colour: log10 σ)")
            front = pareto(ev, ek)
            ax.plot([p["msgs_per_robot"] for p in front], [p[ek] for p in front], "-",
                    color="tab:green", lw=1, alpha=0.8, label="event Pareto front")
            per = sorted((p for p in pts if p["family"] == "periodic"),
                         key=lambda p: p["msgs_per_robot"])
            ax.plot([p["msgs_per_robot"] for p in per], [p[ek] for p in per], "s--",
                    color="tab:red", ms=6, label="periodic (period sweep)")
            for p in per:
                ax.annotate(f"{p['period']:g}s", (p["msgs_per_robot"], p[ek]), fontsize=7,
                            color="tab:red", xytext=(3, 3), textcoords="offset points")
            for p in pts:
                if p["family"] == "continuous":
                    ax.plot(p["msgs_per_robot"], p[ek], "*", color="black", ms=14,
                            label="continuous")
            pr = [p for p in pts if p["family"] == "predictive"]
            if pr:
                ax.scatter([p["msgs_per_robot"] for p in pr], [p[ek] for p in pr],
                           marker="^", s=26, color="tab:purple", alpha=0.6,
                           label="predictive (this project)")
                pf = pareto(pr, ek)
                ax.plot([p["msgs_per_robot"] for p in pf], [p[ek] for p in pf], "-",
                        color="tab:purple", lw=1.5, label="predictive Pareto front")
            d = sd["default_event"]
            dp = [p for p in ev if all(abs(p[k] - v) < 1e-12 for k, v in d.items())]
            if dp:
                ax.plot(dp[0]["msgs_per_robot"], dp[0][ek], "o", mfc="none", mec="tab:orange",
                        ms=13, mew=2, label="event, scenario's σ, γ, c0")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("messages per robot (updates = events + avoidance ticks)")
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
            elif p["family"] == "periodic":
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
    ap.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES,
                    help="families to run (default: all)")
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

    grid = QUICK if args.quick else MEDIUM if args.medium else FULL
    names = args.scenarios or (["paper_sim"] if args.quick else SCENARIOS)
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
                            "machine": machine, "scenarios": {}}
    t0 = time.time()
    for name in names:
        raw, gen = frontier_scenario(name, args.seed)
        sc = build(raw)
        tasks = tasks_for(name, raw, grid, args.noise, args.seed, tuple(args.families))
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
