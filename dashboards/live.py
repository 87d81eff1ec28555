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

Keys (:mod:`dashboards.view`) are read from the terminal without blocking: stdin when
it is a terminal, else the terminal the dashboard draws on (under ``swarm launch`` the
dashboard's stdin is ``/dev/null`` and it runs in a session of its own, so it opens
its stdout's terminal by name, ``O_NOCTTY``), switched to cbreak mode (no echo, no line
buffering; Ctrl-C still raises SIGINT in the terminal's foreground job) and restored on
exit. Without a terminal there are no keys and nothing else changes.

Stops on ``--duration`` (wall seconds), ``q``, SIGINT (Ctrl-C) or SIGTERM; the terminal
is restored (``Live.stop()``, cursor shown, its mode) in ``finally`` whatever happens,
and the last frame stays on screen (``screen=False``, not transient).

``--plain`` (and any run whose stdout is not a terminal, e.g. a log file) draws
nothing in place: it prints the summary line every few seconds and each new alert as a
line of plain text, and at the end the whole table.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from contextlib import ExitStack
from typing import Any, TextIO

import zenoh
from rich.console import Console
from rich.live import Live

from dashboards.model import Alert, DashboardModel
from dashboards.render import render, robot_table, summary_line
from dashboards.view import ViewState, handle_key, parse_keys
from swarm.config.scenario import Scenario, load_scenario
from swarm.net import keys
from swarm.net.node import Inbox, session_config
from swarm.net.transport import handle_stop_signals, open_session

__all__ = ["DRAIN_MAX", "PLAIN_EVERY_S", "REFRESH_HZ", "RING_CAPACITY", "Feeder", "KeyReader",
           "PlainPrinter", "main", "run", "terminal_size"]

REFRESH_HZ = 5.0        # frames per second (wall): ≈ 6 ms a frame, 3 % of a core
RING_CAPACITY = 8192    # samples the ring keeps between two frames (≈ 30 s of paper_pool)
DRAIN_MAX = 20000       # samples handled per frame at most (the rest waits a frame)
PLAIN_EVERY_S = 5.0     # s (wall) between two summary lines of the plain mode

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
            "truth": model.on_truth, "camera": model.on_camera, "cmd": model.on_command,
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


class KeyReader:
    """Keys from the terminal, without blocking; a context manager.

    Opens ``fd`` if given, else stdin when it is a terminal, else the terminal of stdout
    (or stderr) by name with ``O_NOCTTY`` (never becoming its controlling process), puts
    it in cbreak mode and gives it back as it was on exit. ``fd`` is None when there is
    no terminal: then :meth:`read` returns nothing.
    """

    def __init__(self, fd: int | None = None) -> None:
        self.fd: int | None = None
        self._given = fd             # a terminal's descriptor to use (tests: a pty)
        self._own = False
        self._saved: Any = None

    def __enter__(self) -> KeyReader:
        import termios
        import tty

        fd, own = self._given, False
        try:
            if fd is None and sys.__stdin__ is not None and os.isatty(sys.__stdin__.fileno()):
                fd = sys.__stdin__.fileno()
        except (ValueError, OSError):
            fd = None
        if fd is None and self._given is None:
            for stream in (sys.__stdout__, sys.__stderr__):
                try:
                    if stream is not None and os.isatty(stream.fileno()):
                        fd = os.open(os.ttyname(stream.fileno()), os.O_RDONLY | os.O_NOCTTY)
                        own = True
                        break
                except OSError:
                    continue
        if fd is None:
            return self
        if self._given is None and _background(fd):
            if own:
                os.close(fd)
            return self      # a background job (``&``): setting the mode would stop it
        try:
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)
        except (termios.error, OSError):
            if own:
                os.close(fd)
            return self
        self.fd, self._own = fd, own
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fd is None:
            return
        import termios

        try:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
        except (termios.error, OSError):
            pass
        if self._own:
            os.close(self.fd)
        self.fd = None

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for a key; True when one is there."""
        if self.fd is None:
            return False
        try:
            ready, _, _ = select.select([self.fd], [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return False
        return bool(ready)

    def read(self) -> list[str]:
        """The keys typed since the last call (names, :func:`dashboards.view.parse_keys`)."""
        data = b""
        while self.fd is not None and self.wait(0.0):
            try:
                chunk = os.read(self.fd, 256)
            except OSError:
                chunk = b""
            if not chunk:
                # the terminal hung up (an SSH connection gone): no more keys, and no
                # select() that is always ready (the loop would spin)
                self.__exit__()
                break
            data += chunk
            if len(data) > 4096:
                break
        return parse_keys(data.decode("utf-8", "replace"))


def _background(fd: int) -> bool:
    """Whether ``fd`` is this process's controlling terminal and the process is not in
    its foreground job (changing its mode would stop the process with SIGTTOU)."""
    try:
        return os.tcgetpgrp(fd) != os.getpgrp()
    except OSError:          # not our controlling terminal (swarm launch's children)
        return False


class PlainPrinter:
    """The plain mode: lines of text for a log, no drawing in place, no escape codes.

    Every ``every`` s (wall) the summary line; each new alert once, as it comes; at
    :meth:`close`, the summary, the whole robot table and the alerts.
    """

    def __init__(self, out: TextIO, every: float = PLAIN_EVERY_S, width: int = 160) -> None:
        self.out = out
        self.every = every
        self.width = width
        self._next = -float("inf")
        self._seen: set[tuple[float, str]] = set()

    def frame(self, model: DashboardModel, now: float) -> None:
        """Print what is due at ``now``."""
        for a in model.alert_log:
            key = (a.now, a.text)
            if key not in self._seen:
                self._seen.add(key)
                self._line(f"alert {_t(a)} {a.level}: {a.text}")
        if now >= self._next:
            self._next = now + self.every
            self._line(summary_line(model, self.width).plain.rstrip())

    def close(self, model: DashboardModel) -> None:
        """The final report: summary, every robot, the alerts now standing."""
        self._line(f"swarm dashboard  ns {model.ns}"
                   + (f"  {model.scenario.name}" if model.scenario is not None else ""))
        self._line(summary_line(model, self.width).plain.rstrip())
        for line in robot_table(model, self.width, None, ViewState()):
            self._line(line.plain.rstrip())
        alerts = model.alerts()
        self._line("alerts: " + (" · ".join(a.text for a in alerts) if alerts else "none"))

    def _line(self, text: str) -> None:
        self.out.write(text + "\n")
        self.out.flush()


def _t(a: Alert) -> str:
    return "t=–" if a.t is None else f"t={a.t:.1f}"


class _Loop:
    """The dashboard's frame loop: drain the wire into the model, take keys, draw, wait.

    Zenoh's callback thread only queues liveliness changes (docs/ZENOH.md, slow
    callbacks); the loop's thread does everything else.
    """

    def __init__(self, model: DashboardModel, clock: Callable[[], float], console: Console,
                 view: ViewState, size: Callable[[], tuple[int, int] | None] | None,
                 keys_in: KeyReader | None, plain: PlainPrinter | None,
                 on_frame: Callable[[DashboardModel], Any] | None) -> None:
        self.model, self.clock, self.console, self.view = model, clock, console, view
        self.size, self.keys_in, self.plain, self.on_frame = size, keys_in, plain, on_frame
        self.feeder = Feeder(model, clock)
        self.tokens: deque[tuple[str, bool]] = deque()
        self.sub: Any = None

    def declare(self, session: zenoh.Session, stack: ExitStack, ns: str, ring: int) -> None:
        """The data subscriber (a ring channel) and the liveliness subscriber."""
        self.sub = stack.enter_context(session.declare_subscriber(
            keys.all_keys(ns), zenoh.handlers.RingChannel(ring)))
        stack.enter_context(session.liveliness().declare_subscriber(
            f"{keys.PREFIX}/{ns}/alive/**", self.on_token, history=True))

    def on_token(self, sample: zenoh.Sample) -> None:
        """Zenoh's callback thread: only queue."""
        self.tokens.append((str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def run(self, stop: threading.Event, duration: float | None, period: float,
            refresh_hz: float) -> None:
        """Frames until ``stop``, ``duration`` or the quit key; the last frame drawn."""
        self.resize()
        live = None if self.plain is not None else Live(
            self.renderable(), console=self.console, screen=False, auto_refresh=False,
            refresh_per_second=refresh_hz, transient=False, redirect_stdout=False,
            redirect_stderr=False)
        start = self.clock()
        try:
            if live is not None:
                live.start(refresh=True)
            while not stop.is_set() and not self.view.quit:
                now = self.clock()
                if duration is not None and now - start >= duration:
                    break
                self.drain(now)
                if self.view.quit:
                    break
                self.draw(live, now)
                self.wait(stop, now, start, period, duration)
        finally:
            if live is not None:
                try:        # the last frame, as the model ended
                    live.update(self.renderable(), refresh=True)
                finally:
                    live.stop()
            if self.plain is not None:
                self.plain.close(self.model)

    def drain(self, now: float) -> None:
        """Samples and liveliness changes into the model; then the keys."""
        for _ in range(DRAIN_MAX):
            sample = self.sub.try_recv()
            if sample is None:
                break
            self.feeder.sample(sample, now)
        while self.tokens:
            key, alive = self.tokens.popleft()
            self.feeder.token(key, alive, now)
        self.feeder.sync_drops()
        self.model.advance(now)
        self.resize()
        if self.keys_in is not None:
            for key in self.keys_in.read():
                handle_key(self.view, key, self.model)

    def resize(self) -> None:
        """Follow the terminal's size, asked every frame."""
        if self.size is not None and (wh := self.size()) is not None:
            self.console.size = wh

    def renderable(self) -> Any:
        """The frame for the console's current size."""
        width, height = self.console.size
        return render(self.model, width, height, self.view)

    def draw(self, live: Live | None, now: float) -> None:
        """One frame: the live screen or the plain lines, then the test hook."""
        if live is not None:
            live.update(self.renderable(), refresh=True)
        if self.plain is not None:
            self.plain.frame(self.model, now)
        if self.on_frame is not None:
            self.on_frame(self.model)

    def wait(self, stop: threading.Event, now: float, start: float, period: float,
             duration: float | None) -> None:
        """Until the next frame, the end of ``duration``, ``stop`` or a key."""
        left = period - (self.clock() - now)
        if duration is not None:
            left = min(left, duration - (self.clock() - start))
        left = max(0.0, min(period, left))
        if self.keys_in is not None and self.keys_in.fd is not None:
            self.keys_in.wait(left)       # a key redraws at once
        else:
            stop.wait(left)


def main(conf: zenoh.Config, ns: str, scenario: Scenario | None = None,
         console: Console | None = None, clock: Callable[[], float] = time.monotonic,
         duration: float | None = None, stop: threading.Event | None = None, *,
         refresh_hz: float = REFRESH_HZ, ring: int = RING_CAPACITY,
         size: Callable[[], tuple[int, int] | None] | None = None,
         on_frame: Callable[[DashboardModel], Any] | None = None,
         end_t: float | None = None, trigger: str | None = None,
         view: ViewState | None = None, keys_in: KeyReader | None = None,
         plain: PlainPrinter | None = None) -> DashboardModel:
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
    duration, stop : float, threading.Event, optional
        Seconds of ``clock`` to run (None: until ``stop`` is set, or SIGINT).
    refresh_hz, ring : float, int
        Frames per second (1–60); capacity of the data subscriber's ring channel.
    size : callable, optional
        Returns the terminal's ``(columns, lines)`` (or None), asked every frame and
        given to the console (:func:`terminal_size` for a real terminal); without it
        the console's own size is used (a fixed-size capture console in tests).
    on_frame : callable, optional
        Called with the model after each frame (tests).
    end_t, trigger : float, str, optional
        Simulated second the mission ends and the swarm's trigger (default: the
        scenario's end and ``trigger.policy``).
    view : ViewState, optional
        Navigation state (tests may hold it and change it between frames).
    keys_in : KeyReader, optional
        Where keys come from (an entered :class:`KeyReader`); None: no keys.
    plain : PlainPrinter, optional
        Print lines of text instead of drawing (``--plain``).

    Returns
    -------
    DashboardModel
        The model as it was at the end.
    """
    keys.validate_ns(ns)
    if not 1.0 <= refresh_hz <= 60.0:
        raise ValueError(f"refresh_hz: expected 1..60, got {refresh_hz}")
    loop = _Loop(DashboardModel(scenario, ns=ns, end_t=end_t, trigger=trigger), clock,
                 console if console is not None else Console(),
                 view if view is not None else ViewState(), size, keys_in, plain, on_frame)
    stop = stop if stop is not None else threading.Event()
    with open_session(conf) as session, ExitStack() as stack:
        loop.declare(session, stack, ns, ring)
        loop.run(stop, duration, 1.0 / refresh_hz, refresh_hz)
    return loop.model


def run(args: argparse.Namespace) -> int:
    """``swarm dashboard [--connect E] [--ns NS] [--scenario S] [--duration SECONDS]
    [--refresh HZ] [--trigger T] [--no-color] [--plain]``."""
    keys.validate_ns(args.ns)
    scenario = load_scenario(args.scenario) if args.scenario else None
    conf = session_config(args)
    stop = threading.Event()
    no_color = bool(getattr(args, "no_color", False))
    plain_mode = bool(getattr(args, "plain", False)) or not _is_terminal(sys.stdout)
    common: dict[str, Any] = dict(
        duration=args.duration, stop=stop,
        refresh_hz=getattr(args, "refresh", None) or REFRESH_HZ,
        end_t=getattr(args, "end_t", None), trigger=getattr(args, "trigger", None))
    with handle_stop_signals(stop):
        if plain_mode:
            main(conf, args.ns, scenario, Console(no_color=True), plain=PlainPrinter(sys.stdout),
                 **common)
        else:
            with KeyReader() as reader:
                main(conf, args.ns, scenario, Console(no_color=no_color or None),
                     size=terminal_size, keys_in=reader, **common)
    return 0


def _is_terminal(stream: TextIO) -> bool:
    try:
        return os.isatty(stream.fileno())
    except (AttributeError, ValueError, OSError):
        return False
