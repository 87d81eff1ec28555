"""Summarise a mutmut 3 run (``make mutate``) per source file: killed, survived, not run.

Reads the ``mutants/**/*.py.meta`` files mutmut writes (one per mutated source file),
maps each mutant's exit code to its status with mutmut's own table, and writes
``bench/results/mutation.json`` (counts per file and the survivors' names) and a
Markdown table on stdout. ``mutmut show NAME`` prints the diff of one survivor.

    python bench/mutation_report.py [--mutants mutants] [--json bench/results/mutation.json]

The score is killed / (killed + survived + timeout + suspicious), that is over the mutants
that a test ran: "no tests" (code no selected test calls, e.g. code run at import
time) and "not checked" (the run was stopped before them) are counted apart.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from mutmut.stats import status_by_exit_code

RAN = ("killed", "survived", "timeout", "suspicious")


def collect(mutants: Path) -> dict[str, dict]:
    """Per source file: status counts and the surviving mutants' names."""
    out: dict[str, dict] = {}
    for meta in sorted(mutants.rglob("*.py.meta")):
        data = json.loads(meta.read_text())
        codes = data.get("exit_code_by_key", {})
        if not codes:
            continue
        status = {name: status_by_exit_code[code] for name, code in codes.items()}
        counts = Counter(status.values())
        src = str(meta.relative_to(mutants))[: -len(".meta")]
        out[src] = {"mutants": len(codes), "counts": dict(counts),
                    "survived": sorted(n for n, s in status.items() if s == "survived")}
    return out


def score(counts: dict[str, int]) -> float | None:
    ran = sum(counts.get(s, 0) for s in RAN)
    return None if ran == 0 else (counts.get("killed", 0) + counts.get("timeout", 0)) / ran


def table(files: dict[str, dict]) -> str:
    cols = ["killed", "survived", "timeout", "no tests", "not checked"]
    lines = ["| file | mutants | " + " | ".join(cols) + " | killed / run |",
             "| --- | ---: | " + " | ".join("---:" for _ in cols) + " | ---: |"]
    total: Counter[str] = Counter()
    n_total = 0
    for src, f in files.items():
        c = f["counts"]
        total.update(c)
        n_total += f["mutants"]
        sc = score(c)
        lines.append(f"| `{src}` | {f['mutants']} | "
                     + " | ".join(str(c.get(k, 0)) for k in cols)
                     + f" | {'–' if sc is None else f'{100 * sc:.1f} %'} |")
    sc = score(total)
    lines.append(f"| **all** | {n_total} | " + " | ".join(str(total.get(k, 0)) for k in cols)
                 + f" | {'–' if sc is None else f'**{100 * sc:.1f} %**'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mutants", default="mutants", help="mutmut's working directory")
    ap.add_argument("--json", default="bench/results/mutation.json", help="output file")
    args = ap.parse_args(argv)
    files = collect(Path(args.mutants))
    if not files:
        print(f"no mutmut results under {args.mutants}/ (run `make mutate` first)",
              file=sys.stderr)
        return 2
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(files, indent=1, sort_keys=True) + "\n")
    print(table(files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
