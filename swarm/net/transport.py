"""Zenoh configuration and sessions, shared by every process of the swarm.

Every process is a Zenoh ``client`` of one router (``swarm router``, an embedded
router: a Python session in router mode). Configs are the JSON5 files of
``broker_configs/`` (plain zenohd keys, so the official ``eclipse/zenoh`` image reads
them too), with the command-line endpoints written over them.

Typical use::

    conf = load_config(args.config, role="client", connect=args.connect)
    with open_session(conf) as session:
        ...

Launchers and tests start a router on :func:`free_tcp_port` and :func:`wait_for_router`
before starting its clients.

Notes
-----
The default configs are resolved as ``Path(__file__).parents[2] / "broker_configs"``,
i.e. beside the package in a source checkout (editable install, containers built from
the repository). A wheel does not ship them: pass ``--config`` there;
:func:`load_config` says so in its ConfigError.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Literal

import zenoh

from swarm.errors import ConfigError

__all__ = [
    "CONFIG_DIR",
    "Role",
    "config_endpoints",
    "default_config_path",
    "free_tcp_port",
    "handle_stop_signals",
    "load_config",
    "open_session",
    "wait_for_router",
]

Role = Literal["router", "client"]

CONFIG_DIR = Path(__file__).resolve().parents[2] / "broker_configs"
"""Directory of the default Zenoh configs (``router.json5``, ``client.json5``)."""

_ROLES = ("router", "client")
# proto/address[#metadata]: tcp/127.0.0.1:7447, udp/[::1]:7447, tls/host:7447, unixsock-stream/p
_ENDPOINT = re.compile(r"^[a-z][a-z0-9+-]*/\S+$")


def default_config_path(role: Role) -> Path:
    """Path of the default config of ``role`` (``broker_configs/<role>.json5``).

    Raises
    ------
    ConfigError
        If ``role`` is unknown, or the file is missing (e.g. a non-editable install).
    """
    if role not in _ROLES:
        raise ConfigError(f"role: expected one of {_ROLES}, got {role!r}")
    path = CONFIG_DIR / f"{role}.json5"
    if not path.is_file():
        raise ConfigError(
            f"default Zenoh {role} config not found: {path} (the broker_configs/ directory "
            "of the source tree is not beside the installed package; pass --config FILE)"
        )
    return path


def _check_endpoints(endpoints: Sequence[str], what: str, source: str) -> list[str]:
    if isinstance(endpoints, str):
        raise ConfigError(f"{source}: {what} endpoints: expected a list, got the string "
                          f"{endpoints!r}")
    out = []
    for ep in endpoints:
        if not isinstance(ep, str) or not _ENDPOINT.match(ep):
            raise ConfigError(
                f"{source}: {what} endpoint: expected PROTOCOL/ADDRESS such as "
                f"tcp/127.0.0.1:7447, got {ep!r}"
            )
        out.append(ep)
    return out


def load_config(
    path: str | Path | None,
    *,
    role: Role,
    connect: Sequence[str] = (),
    listen: Sequence[str] = (),
) -> zenoh.Config:
    """Load a Zenoh config and apply command-line endpoint overrides.

    Parameters
    ----------
    path : str, Path or None
        JSON5 (or YAML) Zenoh config; None for ``broker_configs/<role>.json5``.
    role : {"router", "client"}
        What the process is. A router config must have ``mode: "router"``; a client
        config may be ``client`` or ``peer`` (``peer`` bypasses the router's access
        control: prefer clients). A file without ``mode`` gets ``role``.
    connect : sequence of str
        If non-empty, replaces ``connect/endpoints`` (e.g. ``["tcp/127.0.0.1:7447"]``).
    listen : sequence of str
        If non-empty, replaces ``listen/endpoints``.

    Returns
    -------
    zenoh.Config

    Raises
    ------
    ConfigError
        Naming the file or endpoint: missing or unparsable file (Zenoh rejects unknown
        keys), a mode that does not fit ``role``, an invalid endpoint.
    """
    if role not in _ROLES:
        raise ConfigError(f"role: expected one of {_ROLES}, got {role!r}")
    file = default_config_path(role) if path is None else Path(path)
    source = str(file)
    if not file.is_file():
        raise ConfigError(f"Zenoh config not found: {file}")
    try:
        config = zenoh.Config.from_file(str(file))
    except Exception as exc:  # zenoh.ZError, or a JSON5 parse error
        raise ConfigError(f"{file}: invalid Zenoh config: {exc}") from None

    mode = json.loads(config.get_json("mode"))
    allowed = ("router",) if role == "router" else ("client", "peer")
    if mode is None:
        config.insert_json5("mode", json.dumps(role))
    elif mode not in allowed:
        raise ConfigError(f"{file}: mode: expected {' or '.join(allowed)} for a {role} "
                          f"process, got {mode!r}")

    for what, endpoints in (("connect", connect), ("listen", listen)):
        eps = _check_endpoints(endpoints, what, "command line")
        if eps:
            try:
                config.insert_json5(f"{what}/endpoints", json.dumps(eps))
            except Exception as exc:
                raise ConfigError(f"{source}: {what}/endpoints {eps}: {exc}") from None
    return config


def config_endpoints(config: zenoh.Config, what: Literal["connect", "listen"]) -> list[str]:
    """The ``connect`` or ``listen`` endpoints of a config, as a flat list.

    ``listen/endpoints`` may be a per-mode map (``{router: [...], peer: [...]}``); the
    entry of the config's mode is returned then.
    """
    value = json.loads(config.get_json(f"{what}/endpoints"))
    if isinstance(value, dict):
        mode = json.loads(config.get_json("mode")) or "peer"
        value = value.get(mode, [])
    return [str(v) for v in value or []]


@contextmanager
def open_session(config: zenoh.Config) -> Iterator[zenoh.Session]:
    """Open a Zenoh session, close it on exit (even on an exception or Ctrl-C).

    A session left open keeps the interpreter alive at exit when it has callback
    subscribers (docs/ZENOH.md), hence the context manager.

    Raises
    ------
    ConfigError
        If the session cannot be opened (no router at the connect endpoints, a port
        already taken...), naming the endpoints.
    """
    try:
        session = zenoh.open(config)
    except zenoh.ZError as exc:
        eps = config_endpoints(config, "connect") or config_endpoints(config, "listen")
        raise ConfigError(f"cannot open a Zenoh session (endpoints {eps}): {exc}") from None
    try:
        yield session
    finally:
        session.close()


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (bind to port 0).

    Another process may take it before it is used: pick it just before starting the
    router.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_router(endpoint: str, timeout: float = 10.0) -> None:
    """Block until a client session can be opened on ``endpoint``.

    Parameters
    ----------
    endpoint : str
        Router endpoint, e.g. ``tcp/127.0.0.1:7447``.
    timeout : float
        Seconds before giving up.

    Raises
    ------
    ConfigError
        If no router answered within ``timeout``, with the last error.
    """
    _check_endpoints([endpoint], "router", "wait_for_router")
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    deadline = time.monotonic() + timeout
    last: Exception | None = None
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise ConfigError(f"no Zenoh router at {endpoint} after {timeout:g} s: {last}")
        # A refused connection fails at once; a listening but silent peer is bounded
        # by connect/timeout_ms.
        config.insert_json5("connect/timeout_ms", str(max(50, min(1000, int(remaining * 1000)))))
        try:
            session = zenoh.open(config)
        except zenoh.ZError as exc:
            last = exc
            time.sleep(min(0.05, max(0.0, deadline - time.monotonic())))
            continue
        session.close()
        return


@contextmanager
def handle_stop_signals(stop_event: threading.Event) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM set ``stop_event`` (main thread only).

    The previous handlers are restored on exit.

    Notes
    -----
    The handler does not call ``stop_event.set()`` itself: a Python signal handler runs
    in the main thread between two bytecodes, possibly inside ``stop_event.wait()``
    while that thread holds the event's internal (non-reentrant) lock, and ``set()``
    would then deadlock (seen: ``swarm wire`` hung on SIGTERM about one time in
    three). It writes one byte to a pipe (async-signal-safe, no lock) and a watcher
    thread sets the event.
    """
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)

    def handler(signum: int, frame: object) -> None:
        try:
            os.write(write_fd, b"s")
        except OSError:  # pipe full: a stop is already pending
            pass

    def watch() -> None:
        while True:
            data = os.read(read_fd, 64)
            if b"s" in data:
                stop_event.set()
            if not data or b"q" in data:
                return

    watcher = threading.Thread(target=watch, name="stop-signals", daemon=True)
    watcher.start()
    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        os.set_blocking(write_fd, True)
        os.write(write_fd, b"q")
        watcher.join(timeout=5.0)
        os.close(write_fd)
        os.close(read_fd)
