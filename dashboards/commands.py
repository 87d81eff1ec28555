"""Argument definitions of the dashboards' sub-commands (``dashboard``, ``report``)."""

from __future__ import annotations

from swarm.ops.commands import Subparsers, add_process_args, lazy


def register_dashboard(sub: Subparsers) -> None:
    from swarm.ops.commands import positive_float

    p = sub.add_parser("dashboard", help="live terminal view of a running swarm (listen only)")
    add_process_args(p, scenario="option", clock=False,
                     scenario_help="scenario for the map, nominal links and tick rate "
                                   "(default: learnt from what is seen)",
                     duration="wall seconds (default: until Ctrl-C or SIGTERM)")
    p.add_argument("--refresh", type=positive_float, default=5.0, metavar="HZ",
                   help="frames per second, 1..60 (default: 5)")
    p.set_defaults(func=lazy("dashboards.live"))


def register_report(sub: Subparsers) -> None:
    p = sub.add_parser("report", help="write the paper's figures (Fig. 10-13) for a recording")
    p.add_argument("file", nargs="+", help="recording; a second one adds the comparison")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--scenario", default=None, metavar="NAME",
                   help="scenario name or YAML path (default: from the recording's header)")
    p.add_argument("--video", action="store_true",
                   help="also write DIR/camera.mp4, the camera's view re-rendered from truth")
    p.set_defaults(func=lazy("dashboards.report"))
