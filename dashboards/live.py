"""``swarm dashboard``: a live terminal view of a running swarm (listen only).

Like ``htop`` for a swarm: a client session subscribes to ``swarm/<ns>/**`` and to the
liveliness tokens ``swarm/<ns>/alive/**`` (with history, so processes already running
are listed), feeds a :class:`~dashboards.model.DashboardModel` and redraws
:func:`~dashboards.render.render` with ``rich.live.Live`` :data:`REFRESH_HZ` times a
second. It publishes nothing and declares no token or queryable.

Keeping out of the swarm's way
------------------------------
* The data subscriber's handler is a ``zenoh.handlers.RingChannel``: Zenoh's own
  threads push each sample into a bounded ring (no Python callback, no GIL taken on
  the receive path) and the ring drops the oldest samples when the UI falls behind.
  Nothing the dashboard does can block the router or a publisher; a slow dashboard
  only loses samples of its own.
* The UI thread drains the ring every frame: classify the key, count the payload
  bytes (wire panel), then run the sample through a :class:`swarm.net.node.Inbox`
  callback (decode, validate, drop duplicates; bad messages are counted in its
  :class:`~swarm.net.receive.DropCounter`, never raised) whose ``on_message`` is the
  model's ``on_*`` method.
* The liveliness callback is tiny (appends ``(key, alive)`` to a deque), as Zenoh runs
  every callback of a session on one FIFO (docs/ZENOH.md, slow callbacks).
* A frame is a few ms of work (:mod:`dashboards.render`, Notes).

Stops on ``--duration`` (wall seconds), SIGINT (Ctrl-C) or SIGTERM; the terminal is
restored (``Live.stop()``, cursor shown) in ``finally`` whatever happens, and the last
frame stays on screen (``screen=False``, not transient).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import zenoh
from rich.console import Console
from rich.live import Live

from dashboards.model import DashboardModel
from dashboards.render import render
from swarm.config.scenario import Scenario, load_scenario
from swarm.net import keys
from swarm.net.node import Inbox, session_config
from swarm.net.transport import handle_stop_signals, open_session

__all__ = ["DRAIN_MAX", "REFRESH_HZ", "RING_CAPACITY", "Feeder", "main", "run",
           "terminal_size"]

REFRESH_HZ = 5.0        # frames per second (wall): ≈ 6 ms a frame, 3 % of a core
RING_CAPACITY = 8192    # samples the ring keeps between two frames (≈ 30 s of paper_pool)
DRAIN_MAX = 20000       # samples handled per frame at most (the rest waits a frame)

_HANDLED = ("state", "telemetry", "truth", "camera", "cmd")


class Feeder:
    """Routes Zenoh samples into a model, through an Inbox. No Zenoh session of its own.

    Parameters
    ----------
    model : DashboardModel
    clock : callable
        Monotonic seconds (injected by tests).
    """

    def __init__(self, model: DashboardModel, clock: Callable[[], float] = time.monotonic
                 ) -> None:
        self.model = model
        self.clock = clock
        self.inbox = Inbox()
        self.samples = 0
        on = {
            "state": model.on_state, "telemetry": model.on_telemetry,
            "truth": model.on_truth, "camera": model.on_camera,
        }
        self._handlers = {
            kind: self.inbox.handler(kind, on_message=on.get(kind)) for kind in _HANDLED
        }

    def sample(self, sample: zenoh.Sample, now: float | None = None) -> None:
        """Count one data sample on the wire panel and hand it to the model."""
        now = self.clock() if now is None else now
        self.model.advance(now)
        info = keys.classify(str(sample.key_expr))
        self.model.on_bytes(info.klass, len(sample.payload), now, robot_id=info.robot_id)
        handler = self._handlers.get(info.klass)
        if handler is not None:
            handler(sample)       # validates; calls the model's on_* if the message is good
        self.samples += 1

    def token(self, key: str, alive: bool, now: float | None = None) -> None:
        """A liveliness PUT (``alive``) or DELETE on ``key``."""
        info = keys.classify(key)
        if info.klass != "alive" or info.role is None:
            return
        ident = key.rsplit("/", 1)[-1]
        self.model.on_alive(info.role, ident, alive, self.clock() if now is None else now)

    def sync_drops(self) -> None:
        """Copy the Inbox's drop counts into the model."""
        self.model.on_drops(self.inbox.drops.as_dict())


def terminal_size() -> tuple[int, int] | None:
    """``(columns, lines)`` of the terminal on stdout (or stderr, stdin), None if none.

    Asked of the terminal itself, every frame: rich's Console prefers the ``COLUMNS``
    and ``LINES`` environment variables, which can be stale (GNU readline exports
    them at start-up, so a process started from a Python tool such as pytest inherits
    ``80 × 24`` whatever the window) and never follow a resize.
    """
    for stream in (sys.__stdout__, sys.__stderr__, sys.__stdin__):
        try:
            size = os.get_terminal_size(stream.fileno())  # type: ignore[union-attr]
        except (AttributeError, ValueError, OSError):
            continue
        if size.columns > 0 and size.lines > 0:
            return size.columns, size.lines
    return None


def main(conf: zenoh.Config, ns: str, scenario: Scenario | None = None,
         console: Console | None = None, clock: Callable[[], float] = time.monotonic,
         duration: float | None = None, stop: threading.Event | None = None, *,
         refresh_hz: float = REFRESH_HZ, ring: int = RING_CAPACITY,
         size: Callable[[], tuple[int, int] | None] | None = None,
         on_frame: Callable[[DashboardModel], Any] | None = None,
         end_t: float | None = None) -> DashboardModel:
    """Show the dashboard of namespace ``ns`` until ``duration`` or ``stop``.

    Parameters
    ----------
    conf : zenoh.Config
        A client config.
    ns : str
        Namespace to watch.
    scenario : Scenario, optional
        For the map, the nominal links and the tick rate (else learnt from the wire).
    console : rich Console, optional
        Where to draw (a fixed-size capture console in tests); default a new Console
        on stdout. Its size is read at every frame, so the layout follows the window.
    clock : callable
        Monotonic seconds for rates, alert ages and ``duration`` (injected by tests).
    duration : float, optional
        Seconds of ``clock`` to run; None until ``stop`` (or SIGINT in the caller).
    stop : threading.Event, optional
        Set it to stop.
    refresh_hz : float
        Frames per second, >= 1.
    ring : int
        Capacity of the ring channel of the data subscriber.
    size : callable, optional
        Returns the terminal's ``(columns, lines)`` (or None), asked every frame and
        given to the console (:func:`terminal_size` for a real terminal); without it
        the console's own size is used (a fixed-size capture console in tests).
    on_frame : callable, optional
        Called with the model after each frame (tests).

    Returns
    -------
    DashboardModel
        The model as it was at the end.
    """
    keys.validate_ns(ns)
    if not 1.0 <= refresh_hz <= 60.0:
        raise ValueError(f"refresh_hz: expected 1..60, got {refresh_hz}")
    console = console if console is not None else Console()
    stop = stop if stop is not None else threading.Event()
    model = DashboardModel(scenario, ns=ns, end_t=end_t)
    feeder = Feeder(model, clock)
    tokens: deque[tuple[str, bool]] = deque()

    def on_token(sample: zenoh.Sample) -> None:
        # Zenoh's callback thread: only queue (docs/ZENOH.md, slow callbacks).
        tokens.append((str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    period = 1.0 / refresh_hz
    with open_session(conf) as session:
        sub = session.declare_subscriber(keys.all_keys(ns), zenoh.handlers.RingChannel(ring))
        alive_sub = session.liveliness().declare_subscriber(
            f"{keys.PREFIX}/{ns}/alive/**", on_token, history=True)
        if size is not None and (wh := size()) is not None:
            console.size = wh
        live = Live(render(model, console.width, console.height), console=console,
                    screen=False, auto_refresh=False, refresh_per_second=refresh_hz,
                    transient=False, redirect_stdout=False, redirect_stderr=False)
        start = clock()
        try:
            live.start(refresh=True)
            while not stop.is_set():
                now = clock()
                if duration is not None and now - start >= duration:
                    break
                for _ in range(DRAIN_MAX):
                    sample = sub.try_recv()
                    if sample is None:
                        break
                    feeder.sample(sample, now)
                while tokens:
                    key, alive = tokens.popleft()
                    feeder.token(key, alive, now)
                feeder.sync_drops()
                model.advance(now)
                if size is not None and (wh := size()) is not None:
                    console.size = wh
                width, height = console.size
                live.update(render(model, width, height), refresh=True)
                if on_frame is not None:
                    on_frame(model)
                left = period - (clock() - now)
                if duration is not None:
                    left = min(left, duration - (clock() - start))
                stop.wait(max(0.0, min(period, left)))
        finally:
            live.stop()
            alive_sub.undeclare()
            sub.undeclare()
    return model


def run(args: argparse.Namespace) -> int:
    """``swarm dashboard [--connect E] [--ns NS] [--scenario S] [--duration SECONDS]
    [--refresh HZ]``."""
    keys.validate_ns(args.ns)
    scenario = load_scenario(args.scenario) if args.scenario else None
    conf = session_config(args)
    stop = threading.Event()
    with handle_stop_signals(stop):
        main(conf, args.ns, scenario, duration=args.duration, stop=stop,
             refresh_hz=getattr(args, "refresh", None) or REFRESH_HZ, size=terminal_size,
             end_t=getattr(args, "end_t", None))
    return 0
