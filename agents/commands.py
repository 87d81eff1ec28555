"""Argument definitions of the agents' sub-commands (``agent``, ``leader``)."""

from __future__ import annotations

from swarm.commands import Subparsers, add_clock_args, add_zenoh_args, lazy, trigger_spec


def register_agent(sub: Subparsers) -> None:
    p = sub.add_parser("agent", help="one robot's process: estimator, triggers, controller")
    p.add_argument("scenario")
    p.add_argument("--id", required=True, type=int, help="robot id in the scenario")
    add_zenoh_args(p)
    add_clock_args(p)
    p.add_argument("--trigger", type=trigger_spec, default="event")
    p.add_argument("--duration", type=float, default=None)
    p.set_defaults(func=lazy("agents.robot"))


def register_leader(sub: Subparsers) -> None:
    p = sub.add_parser("leader", help="the virtual leader's process")
    p.add_argument("scenario")
    add_zenoh_args(p)
    add_clock_args(p)
    p.add_argument("--duration", type=float, default=None)
    p.set_defaults(func=lazy("agents.leader"))
