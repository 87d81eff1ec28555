"""Run every benchmark in turn (``make bench``): results in ``bench/results/``.

    .venv/bin/python bench/run_all.py            # all of them, ~30 min on 2 cores
    .venv/bin/python bench/run_all.py --quick    # in-process ones only, small (~1 min)

One after the other, never two at once: the launched benchmarks measure real-time
behaviour, which anything else running on the machine disturbs.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent

FULL = [
    ["bench_engine.py"],
    ["frontier.py"],
    ["paper_compare.py", "--repeat", "2"],
    ["latency.py"],
    ["link_bytes.py"],
    ["scale.py"],
]
QUICK = [
    ["bench_engine.py", "--no-trees"],
    ["frontier.py", "--quick"],
    ["paper_compare.py", "--no-launch"],
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="in-process benchmarks only, small")
    args = ap.parse_args(argv)
    failed = []
    for cmd in QUICK if args.quick else FULL:
        script = BENCH / cmd[0]
        if not script.is_file():
            print(f"run_all: {cmd[0]} is missing; skipped", file=sys.stderr)
            continue
        print(f"\n## {' '.join(cmd)}\n", flush=True)
        t0 = time.time()
        code = subprocess.call([sys.executable, str(script), *cmd[1:]])
        print(f"\n({cmd[0]}: exit {code}, {time.time() - t0:.0f} s)", flush=True)
        if code:
            failed.append(cmd[0])
    if failed:
        print(f"run_all: failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
