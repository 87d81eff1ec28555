"""Argument definitions of the simulator's sub-commands (``simulate``, ``physics``, ``camera``)."""

from __future__ import annotations

import argparse

from swarm.ops.commands import (
    Subparsers,
    add_process_args,
    add_trigger_arg,
    lazy,
    positive_float,
)


def register_simulate(sub: Subparsers) -> None:
    p = sub.add_parser("simulate", help="run a scenario in the fast in-process engine")
    add_process_args(p, zenoh=False, clock=False, duration="simulated seconds")
    add_trigger_arg(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="FILE", help="write the run summary as JSON")
    p.add_argument("--trace", metavar="FILE", help="write a per-tick trace as .npz")
    p.add_argument("--record", metavar="FILE", help="write a recording (swarm record format)")
    p.add_argument("--noise", action="store_true", help="enable the localization-noise model")
    p.add_argument("--quiet", action="store_true", help="no progress bar or table")
    p.add_argument("--no-safety", action="store_true",
                   help="the paper's controller: no safety filter, no current rejection")
    p.set_defaults(func=lazy("simulator.engine", "run"))


def register_physics(sub: Subparsers) -> None:
    p = sub.add_parser("physics", help="pool-physics process: moves the robots")
    add_process_args(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--watchdog", type=positive_float, default=0.2, metavar="S",
                   help="stop a robot S simulated s after its process is gone (default 0.2)")
    p.add_argument("--follow-clock", action="store_true",
                   help="without --epoch: take the clock from the master (swarm launch's "
                        "start-up barrier) instead of being it")
    p.add_argument("--barrier", action="store_true",
                   help="as clock master: fix t = 0 only once every camera, the leader and "
                        "every robot of the scenario declared its token (docker compose)")
    _add_rt_priority(p)
    p.set_defaults(func=lazy("simulator.physics_node"))


def register_camera(sub: Subparsers) -> None:
    p = sub.add_parser("camera", help="overhead-camera process: renders, detects, publishes fixes")
    add_process_args(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-noise", action="store_true", help="ideal camera: no noise, blur or misses")
    p.add_argument("--rate", type=positive_float, default=None, help="frames per simulated second")
    p.add_argument("--tile", type=int, default=0, metavar="K",
                   help="which camera of the scenario's set-up (0..; several for a large pool)")
    _add_rt_priority(p)
    p.set_defaults(func=lazy("simulator.camera_node"))


def _add_rt_priority(p: argparse.ArgumentParser) -> None:
    """``--rt-priority`` of the world processes (swarm/net/priority.py)."""
    p.add_argument("--rt-priority", type=int, default=0, metavar="P",
                   help="run under SCHED_RR at priority P (1..99; needs root or CAP_SYS_NICE; "
                        "default 0: normal scheduling)")
