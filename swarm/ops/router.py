"""``swarm router``: an embedded Zenoh router in this process.

A Python session opened in ``router`` mode is a full Zenoh router for other processes'
client sessions (routing, liveliness, access control, admin space; docs/ZENOH.md), so the
swarm needs no ``zenohd`` binary.

Output contract (for launchers and tests): once the router listens, one line on
stdout, flushed::

    router listening on tcp/127.0.0.1:7447

(several endpoints are separated by ``", "``; with port 0 the actual port is shown,
read from the admin space). On SIGINT or SIGTERM the session is closed and the process
exits with status 0.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from collections.abc import Callable

import zenoh

from swarm.net.transport import config_endpoints, handle_stop_signals, load_config, open_session

# handle_stop_signals lives in swarm.net.transport; re-exported here for process shells.
__all__ = ["READY_PREFIX", "handle_stop_signals", "listening_endpoints", "run", "serve"]

READY_PREFIX = "router listening on "
"""Start of the line :func:`run` prints once the router listens."""


def listening_endpoints(session: zenoh.Session, config: zenoh.Config) -> list[str]:
    """The endpoints a router session actually listens on.

    Read from the session's admin space (``@/<zid>/router``, field ``locators``) when
    it is enabled, which resolves port 0 to the real port; else the configured
    ``listen/endpoints``.
    """
    try:
        for reply in session.get(f"@/{session.zid()}/router", timeout=2.0):
            if reply.ok is not None:
                locators = json.loads(reply.ok.payload.to_string()).get("locators")
                if locators:
                    return [str(x) for x in locators]
    except Exception:  # admin space disabled or unexpected payload: use the config
        pass
    return config_endpoints(config, "listen")


def serve(
    config: zenoh.Config,
    stop_event: threading.Event,
    *,
    on_ready: Callable[[list[str]], None] | None = None,
    poll: float = 0.2,
) -> None:
    """Run a router session until ``stop_event`` is set, then close it.

    Parameters
    ----------
    config : zenoh.Config
        A router config (``load_config(..., role="router")``).
    stop_event : threading.Event
        Set it (from a signal handler, another thread) to stop.
    on_ready : callable, optional
        Called once with the listening endpoints when the router is up.
    poll : float
        Seconds between checks of ``stop_event`` (the wait is also woken by set()).

    Raises
    ------
    ConfigError
        If the router cannot start (e.g. its port is taken).
    """
    with open_session(config) as session:
        if on_ready is not None:
            on_ready(listening_endpoints(session, config))
        while not stop_event.wait(poll):
            pass


def run(args: argparse.Namespace) -> int:
    """Handler of ``swarm router [--config F] [--listen E]... [--connect E]...``."""
    config = load_config(args.config, role="router", connect=args.connect, listen=args.listen)
    stop = threading.Event()

    def ready(endpoints: list[str]) -> None:
        print(READY_PREFIX + ", ".join(endpoints), flush=True)

    with handle_stop_signals(stop):
        serve(config, stop, on_ready=ready)
    print("router stopped", file=sys.stderr, flush=True)
    return 0
