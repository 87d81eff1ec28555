"""Cost of the wire schemas per message kind: construct (validation), encode, decode.

Each figure is the best and the median of ``--repeat`` runs of ``--number`` calls, µs per
call, for one representative message of each kind (a :class:`Truth` and a
:class:`CameraFix` of 30 robots, as a 30-robot swarm sends them). Writes
``bench/results/<name>.json`` (``--name``, default ``messages``) with the machine block.

Usage (from the repository root)::

    .venv/bin/python bench/messages.py [--number 20000] [--repeat 5] [--name messages]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import timeit
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine_info, md_table, write_results

from swarm.net import messages as m


def builders() -> dict[str, Any]:
    """A zero-argument constructor of one representative message per kind."""
    n = 30
    ids = list(range(n))
    pos = [(float(i), 2.0 * i, -0.5) for i in range(n)]
    vel = [(0.1, -0.2, 0.0)] * n
    return {
        "state": lambda: m.RobotState(id=3, seq=12345, t=123.456, p=(1.0, 2.0, 3.0),
                                      u=(0.1, 0.2, 0.0), A=0.5, B=-0.1, mode=0, events=17),
        "cmd": lambda: m.Command(id=3, seq=12345, t=123.456, u=(0.1, 0.2, 0.0)),
        "camera": lambda: m.CameraFix(id=3, seq=99, t=12.5, p=(1.0, 2.0, 3.0),
                                      std=(0.01, 0.01, 0.02),
                                      near=[(i, 1.0, 2.0, 0.5) for i in range(5)],
                                      obstacles=["rock"]),
        "truth": lambda: m.Truth(seq=1000, t=10.0, ids=ids, p=pos, v=vel, contacts=0,
                                 min_clearance=0.4),
        "telemetry": lambda: m.Telemetry(
            id=2, seq=5, t=3.0, mode=0, ticks=300, events=12, avoidance_ticks=0, updates=10,
            state_msgs=12, cmd_msgs=3, err=0.05, link=(0.1, -0.2, 1.5),
            link_d=(0.1, -0.2, 1.4), p_hat=(1.0, 2.0, 0.0), p_des=(1.1, 2.0, 0.0),
            kf_std=0.02, dropped={"state.stale": 2}, missed_ticks=1, last_event_t=2.9),
        "clock": lambda: m.ClockInfo(epoch=1.7e9, speed=4.0),
    }


def timed_us(func: Any, number: int, repeat: int) -> tuple[float, float]:
    """(best, median) µs per call over ``repeat`` runs of ``number`` calls."""
    runs = timeit.repeat(func, number=number, repeat=repeat)
    return min(runs) / number * 1e6, statistics.median(runs) / number * 1e6


def table(rows: dict[str, dict[str, Any]]) -> str:
    """Per kind: bytes, and best / median µs of construct, encode and decode (a result
    recorded before medians were, best only)."""
    def cell(r: dict[str, Any], k: str) -> str:
        med = r.get(k.replace("_us", "_median_us"))
        return f"{r[k]:.2f}" + (f" / {med:.2f}" if med is not None else "")

    return md_table(["kind", "bytes", "construct µs (best / median)", "`encode()` µs",
                     "`decode()` µs"],
                    [[k, r["bytes"], cell(r, "construct_us"), cell(r, "encode_us"),
                      cell(r, "decode_us")] for k, r in rows.items()])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--name", default="messages")
    args = ap.parse_args(argv)
    machine = machine_info()
    rows = {}
    for kind, build in builders().items():
        msg = build()
        data = msg.encode()
        number = max(1, args.number // (10 if kind == "truth" else 1))
        rows[kind] = {"bytes": len(data), "number": number}
        for key, func in (("construct", build), ("encode", msg.encode),
                          ("decode", lambda d=data, k=kind: m.decode(d, k))):
            best, med = timed_us(func, number, args.repeat)
            rows[kind][f"{key}_us"] = round(best, 3)
            rows[kind][f"{key}_median_us"] = round(med, 3)
    path = write_results(args.name, {"machine": machine, "repeat": args.repeat,
                                     "kinds": rows})
    print(table(rows))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
