"""Re-measure every result BENCHMARKS.md and docs/MUTATION.md show (``make bench``).

    .venv/bin/python bench/run_all.py             # every named run, one after the other
    .venv/bin/python bench/run_all.py --list      # what it would run, and what it cannot
    .venv/bin/python bench/run_all.py --only frontier_sigma_all latency
    .venv/bin/python bench/run_all.py --quick     # in-process ones only, small (~1 min)

The runs are the documents' own (``bench/report.py`` :func:`report.runs`): each result a
document shows, re-run with the command recorded in it, so after a full run every table
is at the revision checked out (then ``make bench-report`` renders them; ``make bench``
does both). A result whose command is not a ``bench/`` script (a launch by hand, a
comparison measured in an old checkout, the mutation run: ``make mutate``) is listed as
not re-measured, and the documents keep showing its own revision.

One after the other, never two at once: the launched benchmarks measure real-time
behaviour, which anything else running on the machine disturbs. A run that fails does not
stop the others; the exit status is 1 if any failed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

from report import Run, runs  # noqa: E402

QUICK = [
    ("engine_quick", ("bench/bench_engine.py", "--no-trees", "--out", "engine_quick")),
    ("frontier_quick", ("bench/frontier.py", "--quick")),
    ("paper_compare_inproc", ("bench/paper_compare.py", "--no-launch")),
]
"""``--quick``: small in-process runs, each written under a name no document shows."""


def as_documented(argv: tuple[str, ...]) -> tuple[str, ...]:
    """The argv to run for a documented result: the recorded one, except that a frontier
    recorded with ``--no-plot`` draws its figure this time (the documents show it)."""
    if argv and argv[0].endswith("frontier.py"):
        return tuple(a for a in argv if a != "--no-plot")
    return argv


def run_one(name: str, argv: tuple[str, ...]) -> int:
    """Run one benchmark script from the repository root; its exit status."""
    print(f"\n## {name}: python {' '.join(argv)}\n", flush=True)
    t0 = time.time()
    code = subprocess.call([sys.executable, *argv], cwd=ROOT)
    print(f"\n({name}: exit {code}, {time.time() - t0:.0f} s)", flush=True)
    return code


def select(all_runs: list[Run], only: list[str] | None) -> list[Run]:
    """The runs named by ``--only`` (all without it); an unknown name is a ``ValueError``
    naming the known ones (no run silently skipped)."""
    if not only:
        return all_runs
    known = {r.name: r for r in all_runs}
    unknown = [n for n in only if n not in known]
    if unknown:
        raise ValueError(f"unknown result(s) {unknown}; the documents show: "
                         f"{', '.join(known)}")
    return [known[n] for n in only]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="in-process benchmarks only, small")
    ap.add_argument("--list", action="store_true", help="print the runs, run nothing")
    ap.add_argument("--only", nargs="+", metavar="RESULT", help="only these results")
    args = ap.parse_args(argv)
    if args.quick:
        chosen = [Run(n, "python " + " ".join(a), a) for n, a in QUICK]
    else:
        try:
            chosen = select(runs(), args.only)
        except ValueError as exc:
            print(f"run_all: {exc}", file=sys.stderr)
            return 2
    todo = [(r.name, as_documented(r.argv)) for r in chosen if r.argv]
    manual = [r for r in chosen if not r.argv]
    if args.list:
        for r in chosen:
            print(f"{r.name}: python {' '.join(as_documented(r.argv))}" if r.argv
                  else f"{r.name}: not re-measured here: {r.command}")
        return 0
    failed = [name for name, a in todo if run_one(name, a)]
    print(f"\nrun_all: {len(todo) - len(failed)} of {len(todo)} runs succeeded", flush=True)
    for r in manual:
        print(f"run_all: {r.name} not re-measured (not a bench/ script): {r.command}")
    if failed:
        print(f"run_all: failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
