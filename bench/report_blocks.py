"""The generated blocks of BENCHMARKS.md and docs/MUTATION.md (used by ``bench/report.py``).

One :class:`report.Block` per block name of the templates: the result files it reads and
a function rendering them as Markdown. Where a benchmark has its own report function
(``frontier.savings_table``, ``paper_compare.report``, ``link_bytes.report``,
``stress.report``, ``mutation_report.table``, …) the block calls it, so the document shows
what ``--report`` prints; the other blocks render the recorded fields directly. Every
figure in a block comes from a result file; the prose around it is the template's.

The savings frontier's result file is one constant, :data:`FRONTIER`: point it at a new
run, then ``make bench-report``.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import statistics
from collections.abc import Callable
from typing import Any

from report import Block, ReportError, Results, machine, machine_label, revision

FRONTIER = "frontier_sigma_all"
"""The savings-frontier result BENCHMARKS.md §1 and §1b show (``bench/frontier.py --out``)."""

MUTATION = "mutation"
"""The mutation-testing result docs/MUTATION.md shows (``bench/mutation_report.py --json``)."""


def md_table(header: list[str], rows: list[list[Any]]) -> str:
    from _common import md_table as table

    return table(header, rows)


def pct(x: float, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f} %"


def _need(results: Results, name: str, *path: str) -> Any:
    return results.need(name, *path)


# --------------------------------------------------------------------------------------
# §1, §1b: the savings frontier (bench/frontier.py's own tables)
# --------------------------------------------------------------------------------------
def _frontier(results: Results) -> dict[str, Any]:
    data = results[FRONTIER]
    for name in _need(results, FRONTIER, "scenarios"):
        _need(results, FRONTIER, "scenarios", name, "points")
        _need(results, FRONTIER, "scenarios", name, "default_event")
    return data


def frontier_run(results: Results) -> str:
    data = _frontier(results)
    runs = sum(len(sd["points"]) for sd in data["scenarios"].values())
    wall = data.get("wall_s")
    when = f", {wall / 60:.1f} min of wall time on {data.get('jobs', '?')} jobs" if wall else ""
    text = (f"{runs} engine runs over {len(data['scenarios'])} scenarios "
            f"({', '.join(f'`{n}`' for n in data['scenarios'])}){when}; every run with its "
            f"verdict in the result file.")
    if (results.root / f"{FRONTIER}.png").exists():     # not drawn with --no-plot
        text += f"\n\n![savings frontier in bytes](bench/results/{FRONTIER}.png)"
    else:
        text += (f"\n\n(No figure: draw it with `python bench/frontier.py --report --out "
                 f"{FRONTIER}`.)")
    return text


def frontier_savings(results: Results) -> str:
    import frontier

    return frontier.savings_table(_frontier(results))


def frontier_split(results: Results) -> str:
    import frontier

    data = _frontier(results)
    whole = frontier.predictive_table(data)
    head = frontier.savings_table(data) + "\n\n"
    tail = "\n\n" + frontier.targets_table(data)
    if not (whole.startswith(head) and whole.endswith(tail)):   # pragma: no cover
        raise ReportError("bench/frontier.py: predictive_table is no longer savings, split, "
                          "targets; update bench/report_blocks.py frontier_split")
    return whole[len(head): len(whole) - len(tail)]


def _targets(results: Results) -> tuple[str, int, int, int]:
    """frontier.targets_table, and (cells met, cells, scenarios) counted off it."""
    import frontier

    table = frontier.targets_table(_frontier(results))
    body = [ln for ln in table.splitlines() if ln.startswith("| ")][2:]   # no head, no rule
    cells = [c for ln in body for c in ln.strip("|").split("|")[2:]]
    return table, sum(c.strip().endswith(") met") for c in cells), len(cells), len(body)


def frontier_mod() -> Any:
    import frontier

    return frontier


def _plateau_losses(results: Results) -> str:
    """The scenario × error cells where the trigger's median against the schedule allowed
    :data:`frontier.PLATEAU_TOL` more error is below 1×, as text."""
    fr = frontier_mod()
    lost = []
    for name, sd in _frontier(results)["scenarios"].items():
        for ek, label in zip(fr.ERR_KEYS, ("whole-run", "last-10 %"), strict=True):
            t = fr.tolerant(sd["points"], "predictive", fr.SAME_CONTENT["predictive"], ek)
            if t["ratio_median"] is not None and t["ratio_median"] < 1.0:
                lost.append(f"`{name}` ({label})")
    return f"{len(lost)} cells: " + ", ".join(lost) if lost else "no cell"


def frontier_targets(results: Results) -> str:
    table, met, cells, scenarios = _targets(results)
    return f"{table}\n\n**Met in {met} of the {cells} cells** ({scenarios} scenarios × 2 errors)."


def error_floor(results: Results) -> str:
    import error_floor as ef

    _need(results, "error_floor", "runs")
    return ef.report(results["error_floor"])


def frontier_plateau(results: Results) -> str:
    import frontier

    return frontier.plateau_table(_frontier(results))


# --------------------------------------------------------------------------------------
# §2 paper's reductions, §3 latency
# --------------------------------------------------------------------------------------
def paper_compare(results: Results) -> str:
    import paper_compare as pc

    _need(results, "paper_compare", "scenarios")
    return pc.report(results["paper_compare"])


def latency(results: Results) -> str:
    import latency as lt

    data = results["latency"]
    rows, cpu = [], {}
    for run in _need(results, "latency", "runs"):
        tag = f"{run['scenario']} {run['trigger']}"
        for rid, r in run["robots"].items():
            L = r["latency"]
            rows.append([tag, rid, *lt.lat(L.get("parent_state", {})),
                         *lt.lat(L.get("camera_frame_to_command", {})),
                         f"{r['missed_ticks']}/{r['executed_ticks']}"])
        for name, st in run.get("steady", {}).items():
            kind = "each robot" if name.startswith("robot") else name
            cpu.setdefault(kind, {}).setdefault(tag, []).append(st["cpu_pct"])
    tags = [f"{r['scenario']} {r['trigger']}" for r in data["runs"]]

    def span(xs: list[float]) -> str:
        lo, hi = min(xs), max(xs)
        return f"{lo:.1f} %" if f"{lo:.1f}" == f"{hi:.1f}" else f"{lo:.1f}–{hi:.1f} %"

    crows = [[kind, *(span(by[t]) if t in by else "–" for t in tags)]
             for kind, by in cpu.items()]
    return (md_table(["run", "robot", "parent→child n", "p50 ms", "p99 ms", "max ms",
                      "frame→cmd n", "p50 ms", "p99 ms", "max ms", "skipped / run ticks"],
                     rows)
            + "\n\nCPU in % of one core in the steady state, per process:\n\n"
            + md_table(["process", *tags], crows))


# --------------------------------------------------------------------------------------
# §4 scale
# --------------------------------------------------------------------------------------
SCALE_RUNS = ("scale_rt_base", "scale_rt_on", "scale_rt", "scale_rt_b")
"""The launched scale runs of §4.1d, one row per run and size."""


def _launch_args(argv: list[str]) -> str:
    args = [a.split("=", 1)[1] for a in argv if a.startswith("--launch-arg=")]
    return " ".join(args) if args else "default"


def scale(results: Results) -> str:
    rows = []
    for name in SCALE_RUNS:
        argv = _need(results, name, "argv")
        for r in sorted(_need(results, name, "runs"), key=lambda r: -r["n_robots"]):
            tg = r.get("targets")
            if not tg:
                raise ReportError(f"bench/results/{name}.json: a run without 'targets'")
            lat = tg["fix_lateness_ms"]
            pss = [r["steady"].get(f"robot{i}", {}).get("pss_mb", math.nan)
                   for i in range(1, r["n_robots"] + 1)]
            pss = [x for x in pss if x == x]
            rows.append([
                f"`{name}`", f"`{_launch_args(argv)}`", r["n_robots"],
                pct(tg["physics_steps_kept"]),
                " / ".join(f"{100 * c['kept']:.0f}" for c in tg["cameras"].values()) + " %",
                f"{lat['lag_p50_ms']:.0f} / {lat['lag_p99_ms']:.0f}",
                pct(r["missed_frac"], 2), pct(tg["min_executed_frac"]),
                f"{r['robot_startup_cpu_s_mean']:.2f}",
                f"{statistics.fmean(pss):.0f}" if pss else "–",
                f"{r['cpu_pct']['robot_mean']:.2f}",
                f"{r['cpu_pct'].get('cameras_sum') or math.nan:.0f} / "
                f"{r['cpu_pct']['physics']:.1f} / {r['cores_used_steady']:.2f}",
                f"{tg['rms_max_m']:.3f} m",
                f"{tg['localized']}/{r['n_robots']}, {tg['converged']}/{r['n_robots']}",
                tg["contacts"], tg["exit_code"],
                f"{r['loadavg_before'][0]:g}" if r["loadavg_before"] else "?"])
    return md_table(["run", "launch arguments, as run", "robots", "physics steps kept",
                     "camera frames kept, per camera", "fix lateness p50 / p99 ms",
                     "robots' ticks skipped (running)", "ticks run, worst robot",
                     "start-up CPU s/robot", "PSS MB/robot", "CPU %/robot, steady",
                     "CPU %, steady: cameras / physics; cores used",
                     "RMS last 10 %, worst", "localized / converged", "contacts", "exit",
                     "load before"], rows)


def camera_windows(results: Results) -> str:
    import camera_windows as cw

    _need(results, "camera_windows", "runs")
    return cw.report(results["camera_windows"])


def routers(results: Results) -> str:
    rows = []
    for r in _need(results, "routers", "runs"):
        d = r["digest"]
        rows.append([r["routers"], f"{d['rms_max_m']:.3f} / {d['rms_mean_m']:.3f}",
                     pct(d["reduction_mean"]) if d["reduction_mean"] else "–",
                     f"{d['state_cmd_on_wire']} / {d['state_cmd_own']}",
                     d["lost_on_the_wire"], d["contacts"], r.get("exit_code", "–")])
    n = _need(results, "routers", "robots")
    return (f"A generated tree of {n} robots (seed {results['routers'].get('seed', '?')}):\n\n"
            + md_table(["routers", "RMS last 10 % max / mean (m)", "wire reduction",
                        "state + cmd on the wire / sent", "lost", "contacts", "exit"], rows))


# --------------------------------------------------------------------------------------
# §5 engine, §6 messages, §7 link bytes
# --------------------------------------------------------------------------------------
def engine(results: Results) -> str:
    import bench_engine

    return bench_engine.table(_need(results, "engine", "runs"))


def messages(results: Results) -> str:
    import messages as msgs

    return msgs.table(_need(results, "messages", "kinds"))


def link_bytes(results: Results) -> str:
    import link_bytes as lb

    _need(results, "link_bytes", "runs")
    return _cell_bars(lb.report(results["link_bytes"]))


def link_bytes_lake(results: Results) -> str:
    import link_bytes as lb

    _need(results, "link_bytes_lake", "runs")
    return _cell_bars(lb.report(results["link_bytes_lake"]))


def _cell_bars(text: str) -> str:
    """``|estimate − TCP|`` inside a table cell, escaped (a bare bar ends the cell)."""
    return text.replace("|estimate − TCP|", "\\|estimate − TCP\\|")


# --------------------------------------------------------------------------------------
# §8 safety
# --------------------------------------------------------------------------------------
def stress(results: Results) -> str:
    import stress as st

    return st.report(_need(results, "stress_verdict", "summary"))


def safety_scenarios(results: Results) -> str:
    rows = [[r["scenario"], r["trigger"], "on" if r["safety"] else "off",
             "on" if r["noise"] else "off", pct(r["reduction"]),
             f"{max(r['rms_last10pct_m'].values()):.4f}",
             ", ".join(f"{c['a']}–{c['b']} {c['t']:.2f} s" for c in r["contacts"]) or "0",
             f"{r['min_clearance_m']:.3f}", r["interventions"], r["infeasible"]]
            for r in _need(results, "safety_scenarios", "runs")]
    return md_table(["scenario", "trigger", "safety", "noise", "reduction (swarm)",
                     "RMS last 10 % max (m)", "contacts (onset)", "min clearance (m)",
                     "interventions", "infeasible"], rows)


def safety_launch(results: Results) -> str:
    import safety_launch as sl

    return sl.report({"runs": _need(results, "safety_launch_lagoon", "runs")})


def safety_cost(results: Results) -> str:
    import safety_cost as sc

    _need(results, "safety_cost", "best_us")
    return sc.table(results["safety_cost"])


def safety_solver(results: Results) -> str:
    rows = [[r["barriers"], r["problems"], f"{r['closed_form_us']:.1f}",
             f"{r['quadprog_cutting_planes_us']:.1f}", f"{r['qpsolvers_quadprog_us']:.1f}",
             f"{r['agree']}/{r['problems']}"]
            for r in _need(results, "safety_solver", "runs")]
    return md_table(["barriers", "problems", "closed form (µs)", "quadprog + ball cuts (µs)",
                     "qpsolvers→quadprog, no ball (µs)", "agree"], rows)


# --------------------------------------------------------------------------------------
# §9 network faults (bench/netfaults.py's own reports, which print)
# --------------------------------------------------------------------------------------
def _printed(fn: Callable[[dict[str, Any]], None], data: dict[str, Any]) -> str:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        fn(data)
    return buf.getvalue().strip()


def netfaults_delay(results: Results) -> str:
    """Both delay sweeps in one table (a run that could not finish has no errors: "did not
    run"), and the breaking delay per trigger: the shortest delay that broke a run."""
    import netfaults

    rows, broken = [], {}
    runs = [(r, "fine" if name.endswith("_fine") else "coarse")
            for name in ("netfaults_delay", "netfaults_delay_fine")
            for r in _need(results, name, "runs")]
    for r, sweep in sorted(runs, key=lambda x: (x[0]["trigger"] != "event", x[0]["delay_ms"])):
        bad = netfaults.broke(r)
        if bad:
            broken.setdefault(r["trigger"], []).append(r["delay_ms"])
        if "error" in r:
            rows.append([r["trigger"], f"{r['delay_ms']:g} ± {r['jitter_ms']:g}", sweep,
                         "—", "—", "—", "—", "did not run: the robots' sessions did not open "
                         "or got no state", f"{r['load_before'][0]:.1f}"])
            continue
        rows.append([r["trigger"], f"{r['delay_ms']:g} ± {r['jitter_ms']:g}", sweep,
                     " / ".join(f"{r['rms_last10pct_m'][k]:.3f}" for k in ("1", "2")),
                     r["contacts"],
                     " / ".join(str(r["state_msgs"][k] + r["cmd_msgs"][k]) for k in ("1", "2")),
                     f"{r['parent_state_latency_p50_ms']:.0f}"
                     if r.get("parent_state_latency_p50_ms") else "—",
                     "broken" if bad else "ok", f"{r['load_before'][0]:.1f}"])
    table = md_table(["trigger", "delay each way (ms)", "sweep", "RMS last 10 % r1 / r2 (m)",
                      "contacts", "state + cmd msgs r1 / r2", "parent state latency p50 (ms)",
                      "verdict", "load"], rows)
    lines = [f"- **{trig}: broken from {min(ds):g} ms each way**" + (
        "; fine at every shorter delay of the sweeps" if all(
            not netfaults.broke(r) for r, _ in runs
            if r["trigger"] == trig and r["delay_ms"] < min(ds)) else "")
        for trig, ds in broken.items()]
    failed = [r["delay_ms"] for r, _ in runs if "error" in r]
    if failed:
        lines.append(f"- from {min(failed):g} ms each way the runs did not start")
    return table + "\n\n" + "\n".join(lines)


def netfaults_partition(results: Results) -> str:
    import netfaults

    _need(results, "netfaults_partition", "cases")
    return _printed(netfaults.partition_report, results["netfaults_partition"])


# --------------------------------------------------------------------------------------
# docs/MUTATION.md (bench/mutation_report.py's own tables)
# --------------------------------------------------------------------------------------
def _mutation_files(results: Results) -> dict[str, dict[str, Any]]:
    import mutation_report

    try:
        return mutation_report.files_of(results[MUTATION])
    except ValueError as exc:
        raise ReportError(f"bench/results/{MUTATION}.json: {exc}") from None


def mutation_table(results: Results) -> str:
    import mutation_report

    return mutation_report.table(_mutation_files(results))


MUTATION_TARGET = 0.9
"""The mutation score every file should reach (killed / run)."""


def mutation_summary(results: Results) -> str:
    """The overall score, the files under :data:`MUTATION_TARGET`, the mutants no test ran."""
    import mutation_report

    files = _mutation_files(results)
    total: dict[str, int] = {}
    for f in files.values():
        for k, v in f["counts"].items():
            total[k] = total.get(k, 0) + v
    score = mutation_report.score(total)
    low = [(src, mutation_report.score(f["counts"])) for src, f in files.items()]
    low = [(src, sc) for src, sc in low if sc is not None and sc < MUTATION_TARGET]
    n = sum(f["mutants"] for f in files.values())
    head = (f"**{'–' if score is None else pct(score)} of the mutants a test ran were "
            f"killed** ({n} mutants in {len(files)} files; target ≥ "
            f"{100 * MUTATION_TARGET:g} % overall and per file). ")
    head += ("Below the target: " + ", ".join(f"`{src}` ({pct(sc)})" for src, sc in low)
             + "." if low else "Every file reaches it.")
    untested = total.get("no tests", 0) + total.get("not checked", 0)
    if untested:
        head += (f" {total.get('no tests', 0)} mutants had no test (code run at import "
                 f"time), {total.get('not checked', 0)} were not checked.")
    return head


def mutation_survivors(results: Results) -> str:
    import mutation_report

    files = _mutation_files(results)
    rows = [r for f in files.values() for r in f["survivors"]]
    msg = sum(r["kind"] == "message" for r in rows)
    by_class: dict[str, int] = {}
    for r in rows:
        by_class[r.get("class", "unclassified")] = by_class.get(
            r.get("class", "unclassified"), 0) + 1
    classes = "; ".join(f"{c}: {k}" for c, k in sorted(by_class.items(),
                                                        key=lambda x: (-x[1], x[0])))
    return (f"{len(rows)} survivors, {msg} of them in a line that builds an exception "
            f"(\"message\"). By kind: {classes}.\n\n" + mutation_report.survivor_list(files))


# --------------------------------------------------------------------------------------
# Headlines: one generated sentence per question
# --------------------------------------------------------------------------------------
def _span(xs: list[float], spec: str, unit: str = "") -> str:
    lo, hi = format(min(xs), spec), format(max(xs), spec)
    return f"{lo}{unit}" if lo == hi else f"{lo}–{hi}{unit}"


def headlines(results: Results) -> str:
    import paper_compare as pc

    out = []
    paper = _need(results, "paper_compare", "scenarios")
    parts = []
    for name in ("paper_sim", "paper_pool"):
        runs = paper[name].get("launch_noise") or []
        mine = " / ".join(f"{100 * pc.agg(runs, rid, 'reduction')[0]:.1f}"
                          for rid in pc.PAPER[name])
        theirs = " / ".join(f"{100 * v:.1f}" for v in pc.PAPER[name].values())
        parts.append(f"{name} robots {', '.join(pc.PAPER[name])}: {mine} % (paper {theirs} %)")
    out.append("- **Reductions on the wire** (launched, camera noise on, the paper's trigger): "
               + "; ".join(parts) + " (§2).")
    _, met, cells, _ = _targets(results)
    out.append(f"- **The predictive trigger (beyond the paper) against the same content on a "
               f"fixed period** (its own merit, link bytes at equal error): its targets met in "
               f"**{met} of {cells}** scenario × error cells (§1b); with the schedule "
               f"allowed {100 * frontier_mod().PLATEAU_TOL:g} % more error, the trigger's median "
               f"is below 1× (more bytes) on {_plateau_losses(results)} (§1b).")
    errs = [abs(r["est_error"]) for run in _need(results, "link_bytes", "runs")
            for r in run["robots"].values() if r["est_error"] is not None]
    out.append(f"- **The wire monitor's per-robot byte estimate is within "
               f"{100 * max(errs):.1f} %** of a counting TCP proxy's on every run (§7).")
    lat = [r["latency"]["parent_state"] for run in _need(results, "latency", "runs")
           for r in run["robots"].values() if r["latency"].get("parent_state", {}).get("n")]
    out.append(f"- **Latency on the embedded router**: parent state → child p50 "
               f"{_span([x['p50_ms'] for x in lat], '.1f')} ms, p99 "
               f"{_span([x['p99_ms'] for x in lat], '.0f')} ms (§3).")
    big = [r for name in ("scale_rt", "scale_rt_b") for r in _need(results, name, "runs")
           if r["n_robots"] == 64]
    if big:
        tg = [r["targets"] for r in big]
        ok = _all_converged(tg, 64)
        out.append(
            f"- **64 robot processes on 2 cores at the default settings** ({len(big)} runs): "
            f"physics kept {_span([100 * t['physics_steps_kept'] for t in tg], '.1f', ' %')} "
            f"of its steps, the worst camera "
            f"{_span([100 * t['camera_frames_kept_min'] for t in tg], '.0f', ' %')} of its "
            f"frames, fix lateness p99 "
            f"{_span([t['fix_lateness_ms']['lag_p99_ms'] for t in tg], '.0f', ' ms')}, "
            f"start-up {_span([r['robot_startup_cpu_s_mean'] for r in big], '.2f')} CPU s "
            f"per robot; every robot localized and converged with exit 0 in {ok} of "
            f"{len(big)}{_normal_scheduling(results)} (§4.1d).")
    import netfaults

    broken: dict[str, float] = {}
    for name in ("netfaults_delay", "netfaults_delay_fine"):
        for r in _need(results, name, "runs"):
            if netfaults.broke(r):
                broken[r["trigger"]] = min(broken.get(r["trigger"], math.inf), r["delay_ms"])
    out.append("- **Network delay on every robot's link** (paper_pool): broken from "
               + ", ".join(f"{d:g} ms each way with `{t}`" for t, d in broken.items())
               + " (§9).")
    return "\n".join(out)


# --------------------------------------------------------------------------------------
# The index and the machines (over every block's results)
# --------------------------------------------------------------------------------------
QUESTIONS: list[tuple[str, str, tuple[str, ...]]] = [
    ("savings frontier: each trigger against a fixed period at equal error", "1, 1b",
     (FRONTIER,)),
    ("what the disturbed scenarios' error is made of: each disturbance taken out", "1c",
     ("error_floor",)),
    ("the paper's reductions beside this project's", "2", ("paper_compare",)),
    ("latency on the embedded router; CPU per process", "3", ("latency",)),
    ("scale: robot processes on one machine", "4.1d", SCALE_RUNS),
    ("the camera model alone: whole frame against tracking windows", "4.1c",
     ("camera_windows",)),
    ("several joined routers", "4.2", ("routers",)),
    ("in-process engine speed", "5", ("engine",)),
    ("wire schemas: cost per message kind", "6", ("messages",)),
    ("bytes on each robot's link, proxy against wire monitor", "7", ("link_bytes",)),
    ("launched on a lake: predictive against the same content on a period", "7b",
     ("link_bytes_lake",)),
    ("safety filter under stress", "8", ("stress_verdict",)),
    ("safety filter on lagoon and crossing, launched lagoon; engine cost; the QP", "8",
     ("safety_scenarios", "safety_launch_lagoon", "safety_cost", "safety_solver")),
    ("network faults: delay, partitions", "9",
     ("netfaults_delay", "netfaults_delay_fine", "netfaults_partition")),
]
"""BENCHMARKS.md's questions: (question, section, result names)."""


def index(results: Results) -> str:
    rows = []
    for question, section, names in QUESTIONS:
        revs = [revision(results, n) for n in names]
        rows.append([question, section, ", ".join(f"`{n}.json`" for n in names),
                     ", ".join(dict.fromkeys(f"`{g}`" for g, _ in revs)),
                     ", ".join(dict.fromkeys(d for _, d in revs))])
    return md_table(["question", "§", "result (bench/results/)", "revision", "measured"], rows)


def _all_converged(targets: list[dict[str, Any]], n: int) -> int:
    """How many scale runs (their ``targets``) had all ``n`` robots localized and
    converged, with exit 0."""
    return sum(t["localized"] == t["converged"] == n and t["exit_code"] == 0
               for t in targets)


def _normal_scheduling(results: Results) -> str:
    """``"; at --rt-priority 0: …"``: the 64-robot runs of ``scale_rt_base`` when they ran
    at normal scheduling (the comparison the default's headline needs), else ``""``."""
    argv = list(results["scale_rt_base"].get("argv") or [])
    pairs = set(itertools.pairwise(argv))
    runs = [r for r in _need(results, "scale_rt_base", "runs") if r["n_robots"] == 64]
    if ("--launch-arg=--rt-priority", "--launch-arg=0") not in pairs or not runs:
        return ""
    tg = [r["targets"] for r in runs]
    ok = _all_converged(tg, 64)
    return (f"; at normal scheduling (`--rt-priority 0`) in {ok} of {len(runs)}, physics "
            f"keeping {_span([100 * t['physics_steps_kept'] for t in tg], '.1f', ' %')} of "
            f"its steps")


def revisions(results: Results) -> str:
    """One sentence: the revision(s) the results of this document were measured at, each
    with the results measured there, the most common first (so a table re-measured alone,
    or not re-measured, stands out)."""
    at: dict[str, list[str]] = {}
    for n in dict.fromkeys(n for _, _, names in QUESTIONS for n in names):
        git, date = revision(results, n)
        at.setdefault(f"`{git}` ({date})", []).append(n)
    if len(at) == 1:
        (rev, names), = at.items()
        return f"All {len(names)} results below were measured at revision {rev}."
    ranked = sorted(at.items(), key=lambda kv: -len(kv[1]))
    (rev, names), rest = ranked[0], ranked[1:]
    others = "; ".join(f"{', '.join(f'`{n}`' for n in ns)} at {r}" for r, ns in rest)
    return (f"{len(names)} of {sum(len(v) for v in at.values())} results below were "
            f"measured at revision {rev}; {others}.")


def machines(results: Results) -> str:
    seen: dict[tuple[str, ...], list[str]] = {}
    for _, _, names in QUESTIONS:
        for n in names:
            m = machine(results, n)
            key = (machine_label(m), m.get("platform", "–"),
                   " / ".join(str(m.get(k, "?")) for k in ("python", "numpy", "zenoh"))
                   if m else "–")
            seen.setdefault(key, []).append(f"`{n}`")
    rows = [[*key, ", ".join(names)] for key, names in seen.items()]
    return md_table(["CPUs × model, memory", "OS", "Python / numpy / Zenoh", "results"], rows)


BLOCKS: dict[str, Block] = {
    "index": Block((), index),
    "headlines": Block((), headlines),
    "machines": Block((), machines),
    "revisions": Block((), revisions),
    "frontier_run": Block((FRONTIER,), frontier_run),
    "frontier_savings": Block((), frontier_savings),
    "frontier_split": Block((), frontier_split),
    "frontier_targets": Block((), frontier_targets),
    "frontier_plateau": Block((), frontier_plateau),
    "error_floor": Block(("error_floor",), error_floor),
    "paper_compare": Block(("paper_compare",), paper_compare),
    "latency": Block(("latency",), latency),
    "scale": Block(SCALE_RUNS, scale),
    "camera_windows": Block(("camera_windows",), camera_windows),
    "routers": Block(("routers",), routers),
    "engine": Block(("engine",), engine),
    "messages": Block(("messages",), messages),
    "link_bytes": Block(("link_bytes",), link_bytes),
    "link_bytes_lake": Block(("link_bytes_lake",), link_bytes_lake),
    "stress": Block(("stress_verdict",), stress),
    "safety_scenarios": Block(("safety_scenarios",), safety_scenarios),
    "safety_launch": Block(("safety_launch_lagoon",), safety_launch),
    "safety_cost": Block(("safety_cost",), safety_cost),
    "safety_solver": Block(("safety_solver",), safety_solver),
    "netfaults_delay": Block(("netfaults_delay", "netfaults_delay_fine"), netfaults_delay),
    "netfaults_partition": Block(("netfaults_partition",), netfaults_partition),
    "mutation_summary": Block((), mutation_summary),
    "mutation_table": Block((MUTATION,), mutation_table),
    "mutation_survivors": Block((), mutation_survivors),
}
