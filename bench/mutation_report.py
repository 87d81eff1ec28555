"""Summarise a mutmut 3 run (``make mutate``) per source file: killed, survived, not run.

Reads the ``mutants/**/*.py.meta`` files mutmut writes (one per mutated source file),
maps each mutant's exit code to its status with mutmut's own table, and writes
``bench/results/mutation.json`` (the command, the machine, and per file the counts and
the survivors with their changed lines) and a Markdown table on stdout; docs/MUTATION.md's
tables are rendered from that JSON by ``bench/report.py``. ``mutmut show NAME`` prints
the diff of one survivor.

    python bench/mutation_report.py [--mutants mutants] [--json bench/results/mutation.json]
                                    [--recheck OTHER_MUTANTS_DIR]...
    python bench/mutation_report.py --report [--survivors]   # from the JSON, no mutants/

``--recheck`` merges a second run (``mutmut run NAME...`` of the first run's survivors
after tests were added, in a copy of the tree): every mutant the second run checked takes
its status from there (a survivor it killed counts as killed; a function changed in
between is re-run in full and its mutants replace the first run's), the others keep the
first run's.
Each remaining survivor is listed with its changed line, and marked ``message`` when
that line builds an exception (its wording is not asserted by design).

The score is killed / (killed + survived + timeout + suspicious), that is over the mutants
that a test ran: "no tests" (code no selected test calls, e.g. code run at import
time) and "not checked" (the run was stopped before them) are counted apart.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import json
import sys
from collections import Counter
from pathlib import Path

RAN = ("killed", "survived", "timeout", "suspicious")
FILE_FIELDS = ("mutants", "counts", "survivors")
"""What each file's entry of the JSON must have (:func:`files_of`)."""


def files_of(data: dict) -> dict[str, dict]:
    """The per-file entries of a result JSON: its ``"files"``, or, in results written
    before the JSON had a command and machine, the whole mapping. ``ValueError`` naming
    the field when an entry lacks one the tables need."""
    files = data["files"] if "files" in data else data
    if not isinstance(files, dict) or not files:
        raise ValueError("no per-file results ('files')")
    for src, f in files.items():
        missing = [k for k in FILE_FIELDS if not isinstance(f, dict) or k not in f]
        if missing:
            raise ValueError(f"no field {missing[0]!r} for {src}")
        for row in f["survivors"]:
            for k in ("name", "line", "kind"):
                if k not in row:
                    raise ValueError(f"a survivor of {src} without {k!r}")
    return files


def collect(mutants: Path) -> dict[str, dict]:
    """Per source file: status of every mutant, counts and the surviving mutants' names."""
    out: dict[str, dict] = {}
    for meta in sorted(mutants.rglob("*.py.meta")):
        data = json.loads(meta.read_text())
        codes = data.get("exit_code_by_key", {})
        if not codes:
            continue
        src = str(meta.relative_to(mutants))[: -len(".meta")]
        from mutmut.stats import status_by_exit_code  # only here: --report needs no mutmut

        status = {name: status_by_exit_code[code] for name, code in codes.items()}
        out[src] = _summarise({"status": status, "source": {n: str(mutants) for n in status}})
    return out


def _summarise(f: dict) -> dict:
    """Counts and survivors from ``f["status"]`` (in place; returns ``f``)."""
    status = f["status"]
    f["mutants"] = len(status)
    f["counts"] = dict(Counter(status.values()))
    f["survived"] = sorted(n for n, s in status.items() if s == "survived")
    return f


def recheck(files: dict[str, dict], other: dict[str, dict], other_root: Path) -> None:
    """Every mutant the second run checked takes its status from there (in place)."""
    for src, o in other.items():
        f = files.setdefault(src, {"status": {}, "source": {}})
        before = {n for n, s in f["status"].items() if s == "survived"}
        for name, st in o["status"].items():
            if st != "not checked":
                f["status"][name] = st
                f["source"][name] = str(other_root)
        _summarise(f)
        f["killed_on_recheck"] = sorted(set(f.get("killed_on_recheck", ())) | {
            n for n in before if f["status"][n] in ("killed", "timeout")})


def changed_line(mutants: Path, name: str) -> str:
    """The line a mutant changed, read from mutmut's generated source."""
    module, func = name.rsplit(".", 1)
    path = mutants / (module.replace(".", "/") + ".py")
    try:
        tree = ast.parse(path.read_text())
    except (OSError, SyntaxError):
        return "?"
    text = path.read_text()
    base = func.rsplit("__mutmut_", 1)[0] + "__mutmut_orig"
    src: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in (
                func, base):
            src[node.name] = ast.get_source_segment(text, node) or ""
    if len(src) != 2:
        return "?"
    a = [ln.strip() for ln in src[base].splitlines()[1:]]
    b = [ln.strip() for ln in src[func].splitlines()[1:]]
    new = [ln[1:].strip() for ln in difflib.unified_diff(a, b, lineterm="", n=0)
           if ln.startswith("+") and not ln.startswith("+++")]
    return new[0] if new else "?"


def classify(files: dict[str, dict]) -> None:
    """Each survivor with its changed line, ``message`` if it builds an exception."""
    for f in files.values():
        rows = []
        for name in f["survived"]:
            line = changed_line(Path(f["source"][name]), name)
            kind = "message" if ("Error(" in line or line.startswith("raise ")) else "logic"
            rows.append({"name": name, "line": line, "kind": kind})
        f["survivors"] = rows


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


def _readable(name: str) -> str:
    """mutmut's ``swarm.m.xǁClsǁmeth__mutmut_N`` / ``swarm.m.x_f__mutmut_N`` as ``m.Cls.meth N``."""
    module, func = name.removeprefix("swarm.").rsplit(".", 1)
    func, _, number = func.rpartition("__mutmut_")
    if func.startswith("x\u01c1"):
        func = func[2:].replace("\u01c1", ".")
    elif func.startswith("x_"):
        func = func[2:]
    return f"{module}.{func} {number}"


def survivor_list(files: dict[str, dict]) -> str:
    """The survivors as a Markdown table: name (without ``swarm.``), kind, why it survives
    (its ``class`` and ``reason`` as classified when it was first read; "unclassified"
    until then), changed line."""
    lines = ["| mutant | kind | why it survives | changed line |", "| --- | --- | --- | --- |"]
    for f in files.values():
        for row in f["survivors"]:
            name = _readable(row["name"])
            code = row["line"].replace("|", "\\|")
            why = row.get("class", "**unclassified**")
            if row.get("reason"):
                why += ": " + row["reason"]
            why = why.replace("|", "\\|")
            lines.append(f"| `{name}` | {row['kind']} | {why} | `{code}` |")
    return "\n".join(lines)


def carry_classes(files: dict[str, dict], previous: dict[str, dict]) -> None:
    """Each survivor keeps the ``class`` and ``reason`` it had in the previous result when
    its name and changed line are the same (in place): a survivor is classified once, by
    reading it, and a new or changed one shows as unclassified."""
    old = {(r["name"], r["line"]): r for f in previous.values()
           for r in f.get("survivors", ()) if "class" in r}
    for f in files.values():
        for row in f["survivors"]:
            was = old.get((row["name"], row["line"]))
            if was:
                row.update({k: was[k] for k in ("class", "reason") if k in was})


def _machine() -> dict:
    """The benchmarks' machine block (revision, date, CPUs, versions, load)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import loadavg, machine_info

    m = machine_info()
    m["loadavg_end"] = loadavg()
    return m


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mutants", default="mutants", help="mutmut's working directory")
    ap.add_argument("--json", default="bench/results/mutation.json", help="output file")
    ap.add_argument("--recheck", action="append", default=[],
                    help="mutants dir of a re-run of survivors (repeatable, in order)")
    ap.add_argument("--survivors", action="store_true", help="also list the survivors")
    ap.add_argument("--report", action="store_true",
                    help="print the table (and --survivors) from --json; run nothing")
    args = ap.parse_args(argv)
    if args.report:
        try:
            saved = files_of(json.loads(Path(args.json).read_text()))
        except (OSError, ValueError) as e:
            print(f"cannot read {args.json}: {e}", file=sys.stderr)
            return 2
        print(table(saved))
        if args.survivors:
            print()
            print(survivor_list(saved))
        return 0
    files = collect(Path(args.mutants))
    if not files:
        print(f"no mutmut results under {args.mutants}/ (run `make mutate` first)",
              file=sys.stderr)
        return 2
    for other in args.recheck:
        recheck(files, collect(Path(other)), Path(other))
    classify(files)
    try:
        carry_classes(files, files_of(json.loads(Path(args.json).read_text())))
    except (OSError, ValueError):
        pass                                  # no previous result: nothing classified yet
    for f in files.values():                  # the JSON keeps counts and survivors
        f.pop("status")
        f.pop("source")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    record = {"command": "python bench/mutation_report.py " + " ".join(
        sys.argv[1:] if argv is None else argv), "machine": _machine(), "files": files}
    Path(args.json).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    print(table(files))
    if args.survivors:
        for f in files.values():
            for row in f["survivors"]:
                print(f"{row['kind']:8s} {row['name']}: {row['line']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
