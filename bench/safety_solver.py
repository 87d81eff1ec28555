"""Cost of one safety-filter QP: the closed form against quadprog (direct and via qpsolvers).

Random problems of the filter's shape (3 unknowns, 1–4 barriers with unit normals, the
speed ball ‖u‖ ≤ 0.6 m/s, a nominal command inside it that violates at least one
barrier, feasible), the same problems for every solver. The closed form
(``solve_closed_form``, active-set enumeration) and ``solve_quadprog`` (quadprog with
the ball as cutting planes) are the two the filter can use;
``qpsolvers.solve_qp(..., solver="quadprog")``, the usual way to call a PyPI solver, is
timed for its overhead (linear constraints only: the ball is left out there, so it is a
lower bound of what it would cost). Agreement with the closed form is counted.

    .venv/bin/python bench/safety_solver.py            # ~10 s

Writes ``bench/results/safety_solver.json`` and prints a markdown table.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from _common import machine_info, md_table, write_results

from swarm.control.safety import solve_closed_form, solve_quadprog

VMAX = 0.6


def problems(n: int, m: int, seed: int) -> list[tuple[tuple[float, ...], list[tuple]]]:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        rows = []
        for _ in range(m):
            a = rng.normal(size=3)
            a /= np.linalg.norm(a)
            rows.append((*a.tolist(), float(rng.uniform(-0.5, 0.2))))
        u0 = rng.normal(size=3)
        u0 = tuple((u0 / np.linalg.norm(u0) * rng.uniform(0.1, VMAX)).tolist())
        violated = any(np.dot(r[:3], u0) < r[3] for r in rows)
        if violated and solve_closed_form(u0, rows, VMAX) is not None:
            out.append((u0, rows))      # the filter must act, and it can
    return out


def timed(fn: Any, probs: list, repeat: int = 3) -> tuple[float, list]:
    best = float("inf")
    sols: list = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sols = [fn(u0, rows) for u0, rows in probs]
        best = min(best, time.perf_counter() - t0)
    return best / len(probs) * 1e6, sols


def main() -> None:
    import qpsolvers

    def via_qpsolvers(u0: tuple, rows: list) -> Any:
        G = -np.array([r[:3] for r in rows])
        h = -np.array([r[3] for r in rows])
        return qpsolvers.solve_qp(np.eye(3), -np.array(u0), G, h, solver="quadprog")

    table = []
    for m in (1, 2, 3, 4):
        probs = problems(2000, m, seed=m)
        cf_us, cf = timed(lambda u, r: solve_closed_form(u, r, VMAX), probs)
        qp_us, qp = timed(lambda u, r: solve_quadprog(u, r, VMAX, cuts=60), probs)
        qs_us, _ = timed(via_qpsolvers, probs)
        agree = sum(b is not None and np.allclose(a, b, atol=2e-3) for a, b in zip(cf, qp))
        table.append({"barriers": m, "problems": len(probs), "closed_form_us": cf_us,
                      "quadprog_cutting_planes_us": qp_us, "qpsolvers_quadprog_us": qs_us,
                      "agree": agree})
    write_results("safety_solver", {
        "benchmark": "safety-filter QP: closed form vs quadprog",
        "command": "python bench/safety_solver.py", "machine": machine_info(),
        "runs": table})
    print(md_table(["barriers", "problems", "closed form (µs)",
                    "quadprog + ball cuts (µs)", "qpsolvers→quadprog, no ball (µs)",
                    "agree"],
                   [[r["barriers"], r["problems"], f"{r['closed_form_us']:.1f}",
                     f"{r['quadprog_cutting_planes_us']:.1f}",
                     f"{r['qpsolvers_quadprog_us']:.1f}", f"{r['agree']}/{r['problems']}"]
                    for r in table]))


if __name__ == "__main__":
    main()
