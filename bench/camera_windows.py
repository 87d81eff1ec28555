"""Camera tiles: whole-frame detection against tracking windows, on the same mission.

The in-process engine flies a generated tree of N robots (``swarm generate tree --robots
N --seed 0``, event trigger) through its whole mission; its true positions at the camera
rate (10 Hz) are then replayed through every derived camera tile twice, with a fresh
:class:`simulator.camera.CameraModel` (camera noise on, same seed) each time:

- ``observe``: render, degrade and detect the whole tile image every frame (the camera
  process before the tracking windows);
- ``observe_tracked``: degrade and detect only a window per robot around its predicted
  position (what ``simulator/camera_node.py`` runs), with a full-tile search for a
  robot lost from its window, handed over or without a track.

Recorded per tile and in total: CPU s (``time.process_time``, so the figure does not
depend on the machine's load the way wall time does), the fixes of the robots the tile
owns (and how many owned robot-frames had none), the fixes' RMS error against the truth,
and the tracker's counters. No Zenoh: the model only.

    .venv/bin/python bench/camera_windows.py              # 64 robots, ~1 min
    .venv/bin/python bench/camera_windows.py --robots 16 32 64

Writes ``bench/results/camera_windows.json``, prints a markdown table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import build, finish, loadavg, machine_info, md_table, tree_scenario

from simulator.camera import CameraModel
from simulator.engine import Engine
from swarm.config.coverage import split_frame


def trajectory(sc: Any, rate_hz: float) -> list[tuple[float, dict[int, np.ndarray]]]:
    """True positions at every camera frame of the engine's mission (event trigger)."""
    eng = Engine(sc, "event", 0)
    every = max(1, round(sc.tick_hz / rate_hz))
    out = []
    while eng.k * eng.dt < sc.duration_s:
        eng.step()
        if eng.k % every == 0:
            out.append((eng.k * eng.dt,
                        {i: eng.state.p[eng._row[i]].copy() for i in eng.ids}))
    return out


def replay(sc: Any, traj: list[tuple[float, dict[int, np.ndarray]]], tracked: bool,
           seed: int) -> list[dict[str, Any]]:
    """Each tile's CPU, fixes and errors over the replayed frames."""
    rows = []
    for tile in sc.cameras:
        cam = CameraModel(tile.spec, max(sc.robot_ids), seed)
        cam.calibrate()
        cpu = 0.0
        owned_n = owned_fixed = rendered = 0
        err: list[float] = []
        for t, pos in traj:
            in_view, owned = split_frame(tile, pos)
            if not in_view:
                continue                    # as camera_node: an empty tile renders nothing
            rendered += 1
            arg = {i: np.asarray(p) for i, p in in_view.items()}
            c0 = time.process_time()
            fixes = cam.observe_tracked(arg, t, must=owned) if tracked else cam.observe(arg)
            cpu += time.process_time() - c0
            owned_n += len(owned)
            owned_fixed += sum(1 for i in owned if i in fixes)
            err += [float(np.linalg.norm(fixes[i].p[:2] - pos[i][:2])) for i in owned
                    if i in fixes]
        rows.append({"tile": tile.name, "frames": rendered, "cpu_s": cpu,
                     "ms_per_frame": 1e3 * cpu / rendered if rendered else None,
                     "owned_robot_frames": owned_n, "owned_fixed": owned_fixed,
                     "rms_m": float(np.sqrt(np.mean(np.square(err)))) if err else None,
                     "window_fixes": cam.window_fixes, "window_misses": cam.window_misses,
                     "full_searches": cam.full_searches,
                     "fallback_fixes": cam.fallback_fixes, "window_px": cam.window_px})
    return rows


def one(n: int, seed: int) -> dict[str, Any]:
    raw, gen = tree_scenario(n, 0)
    sc = build(raw)
    rate = sc.cameras[0].spec.rate_hz
    traj = trajectory(sc, rate)
    mission = traj[-1][0] if traj else 0.0
    out: dict[str, Any] = {"n_robots": n, "generator": gen, "tiles": len(sc.cameras),
                           "frames": len(traj), "mission_s": mission, "rate_hz": rate}
    for mode, tracked in (("whole_frame", False), ("windows", True)):
        rows = replay(sc, traj, tracked, seed)
        cpu = sum(r["cpu_s"] for r in rows)
        out[mode] = {"tiles": rows, "cpu_s": cpu,
                     "cores_at_rate": cpu / mission if mission else None,
                     "owned_fixed_frac": sum(r["owned_fixed"] for r in rows)
                     / max(1, sum(r["owned_robot_frames"] for r in rows)),
                     "full_searches": sum(r["full_searches"] for r in rows),
                     "frames_rendered": sum(r["frames"] for r in rows)}
    return out


def report(data: dict[str, Any]) -> str:
    rows = []
    for r in data["runs"]:
        w, f = r["whole_frame"], r["windows"]
        rows.append([r["n_robots"], r["tiles"], f"{w['cores_at_rate']:.2f}",
                     f"{f['cores_at_rate']:.2f}",
                     f"{w['cores_at_rate'] / f['cores_at_rate']:.1f}×",
                     f"{100 * w['owned_fixed_frac']:.1f} %",
                     f"{100 * f['owned_fixed_frac']:.1f} %",
                     f"{f['full_searches']} / {f['frames_rendered']}",
                     f"{max(t['rms_m'] or 0 for t in w['tiles']):.4f} / "
                     f"{max(t['rms_m'] or 0 for t in f['tiles']):.4f}"])
    return md_table(["robots", "tiles", "cores at 10 Hz, whole frame", "cores, windows",
                     "ratio", "owned robot-frames fixed, whole frame", "…, windows",
                     "full-tile searches / frames rendered",
                     "worst tile RMS m, whole / windows"], rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[64])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="camera_windows")
    args = ap.parse_args(argv)
    data: dict[str, Any] = {"bench": "camera_windows", "argv": sys.argv[1:],
                            "machine": machine_info(), "loadavg_before": loadavg(),
                            "runs": [one(n, args.seed) for n in args.robots]}
    return finish(args.out, data, report)


if __name__ == "__main__":
    sys.exit(main())
