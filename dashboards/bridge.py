"""``swarm foxglove``: a live Foxglove view of a running swarm (listen only).

A client Zenoh session subscribes to ``swarm/<ns>/**``; every sample becomes its viewer
twin (:mod:`swarm.ops.viewer`: ``/robot_<id>/state``, ``/sim/truth``... as JSON with a
JSON Schema) and goes through the same :class:`swarm.ops.scene.SceneBuilder` as in the
recorder (``/scene/pool``, ``/scene/robots``, ``/robot_<id>/stats``,
``/robot_<id>/events``; docs/RECORDING.md). The ``foxglove-sdk`` WebSocket server (the
Foxglove WebSocket protocol) serves these channels from a private loopback port, behind
:class:`dashboards.wsfront.SubprotocolFront` on the public one, so that clients offering
the protocol's original name ``foxglove.websocket.v1`` connect as well as those offering
the SDK's ``foxglove.sdk.v1``. Open ``ws://127.0.0.1:PORT`` in Foxglove or Lichtblick
("Open connection") with the layout ``docs/foxglove-layout.json``.

Keeping out of the swarm's way, as the terminal dashboard (:mod:`dashboards.live`):

* no liveliness token, no queryable, nothing published on Zenoh;
* the subscriber's handler is a ``zenoh.handlers.RingChannel``: Zenoh's threads push
  each sample into a bounded ring (no Python on the receive path) that drops the oldest
  when the bridge falls behind, so a slow bridge only loses samples of its own;
* the WebSocket server runs in the SDK's own (Rust) threads and keeps a bounded
  backlog per client: a slow viewer only loses its own messages (the front relays each
  connection in its own threads and blocks with a slow client, which the SDK sees as
  that client's backlog).

Stops on ``--duration`` (wall seconds), SIGINT or SIGTERM and prints one ``SUMMARY``
line. Its ready line, on stderr, flushed::

    foxglove listening on ws://127.0.0.1:PORT (swarm/<ns>/**)
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from dashboards.wsfront import SubprotocolFront
from swarm.config.scenario import Scenario, load_scenario
from swarm.errors import MessageError, SwarmError
from swarm.net import keys
from swarm.net.messages import decode
from swarm.net.node import session_config, summary_line
from swarm.net.transport import handle_stop_signals, open_session
from swarm.ops.scene import BRIDGE_READY_PREFIX, SceneBuilder
from swarm.ops.viewer import SCHEMA_ENCODING, TWIN_ENCODING, twin_topic
from swarm.ops.viewer import twin as viewer_twin

__all__ = ["DEFAULT_PORT", "READY_PREFIX", "RING_CAPACITY", "Bridge", "main", "run"]

DEFAULT_PORT = 8765        # Foxglove's default for a WebSocket connection
RING_CAPACITY = 8192       # samples between two drains at most (≈ 30 s of paper_pool)
DRAIN_MAX = 5000           # samples handled per loop at most
POLL_S = 0.01              # s the loop sleeps when the ring is empty
READY_PREFIX = BRIDGE_READY_PREFIX


class Bridge:
    """Samples in, viewer channels out: each sample's twin and a SceneBuilder's channels,
    logged into a foxglove Context.

    Parameters
    ----------
    context : foxglove.Context
        Where the channels are created (the server's).
    scenario : Scenario, optional
    trigger : str
        The swarm's trigger spec (for the threshold series).
    clock : callable
        Wall time in s, for the messages' log time.
    """

    def __init__(self, context: Any, scenario: Scenario | None = None, trigger: str = "event",
                 clock: Callable[[], float] = time.time) -> None:
        import foxglove

        self._foxglove = foxglove
        self.context = context
        self.builder = SceneBuilder(scenario, trigger=trigger.split(":")[0])
        self.clock = clock
        self.channels: dict[str, Any] = {}
        self.samples = 0
        self.invalid = 0
        self.derived = 0
        self.twinned = 0

    def feed(self, payload: bytes, key: str | None = None) -> None:
        """One wire payload: decode (invalid ones are counted), log its viewer twin (when
        the key is given and names a channel of the message's kind) and what the scene
        derives."""
        self.samples += 1
        try:
            msg = decode(payload)
        except MessageError:
            self.invalid += 1
            return
        now_ns: int | None = None
        if key is not None:
            topic = twin_topic(key)
            if topic is not None and msg.KIND == keys.parse(key).klass:
                tw = viewer_twin(msg)
                now_ns = int(self.clock() * 1e9)
                self._channel(topic, TWIN_ENCODING, tw.schema_name, SCHEMA_ENCODING,
                              tw.schema_data).log(tw.encode(msg), log_time=now_ns)
                self.twinned += 1
        outs = self.builder.on_message(msg)
        if not outs:
            return
        if now_ns is None:
            now_ns = int(self.clock() * 1e9)
        for out in outs:
            spec = out.channel
            self._channel(spec.topic, spec.message_encoding, spec.schema_name,
                          spec.schema_encoding, spec.schema_data).log(out.data, log_time=now_ns)
            self.derived += 1

    def _channel(self, topic: str, encoding: str, schema_name: str, schema_encoding: str,
                 schema_data: bytes) -> Any:
        ch = self.channels.get(topic)
        if ch is None:
            fg = self._foxglove
            ch = self.channels[topic] = fg.Channel(
                topic, message_encoding=encoding, context=self.context,
                schema=fg.Schema(name=schema_name, encoding=schema_encoding, data=schema_data))
        return ch


def main(conf: Any, ns: str, *, scenario: Scenario | None = None, trigger: str = "event",
         host: str = "127.0.0.1", port: int = DEFAULT_PORT, duration: float | None = None,
         stop: threading.Event | None = None, ring: int = RING_CAPACITY,
         on_ready: Callable[[str], Any] | None = None) -> dict[str, Any]:
    """Serve the viewer channels of namespace ``ns`` until ``duration`` or ``stop``.

    Parameters
    ----------
    conf : zenoh.Config
        A client config.
    ns : str
    scenario : Scenario, optional
        For the pool, the radii and links.
    trigger : str
    host, port : str, int
        Where the WebSocket server listens (port 0: a free one).
    duration : float, optional
        Wall seconds; None until ``stop``.
    stop : threading.Event, optional
    ring : int
        Capacity of the subscriber's ring channel.
    on_ready : callable, optional
        Called with the ``ws://`` URL once the server listens and the subscriber is
        declared.

    Returns
    -------
    dict
        ``{"ns", "url", "clients", "legacy_clients", "samples", "invalid", "derived",
        "twinned", "scenes", "duration_s"}``: ``clients`` connections relayed,
        ``legacy_clients`` of which offered only ``foxglove.websocket.v1``.
    """
    import foxglove
    import zenoh

    keys.validate_ns(ns)
    stop = stop if stop is not None else threading.Event()
    context = foxglove.Context()
    server, front = _serve(context, ns, host, port)
    url = f"ws://{host}:{front.port}"
    bridge = Bridge(context, scenario, trigger)
    try:
        with open_session(conf) as session, session.declare_subscriber(
                keys.all_keys(ns), zenoh.handlers.RingChannel(ring)) as sub:
            if on_ready is not None:
                on_ready(url)
            elapsed = _relay(sub, bridge, stop, duration)
    finally:
        front.stop()
        server.stop()
    return {"ns": ns, "url": url, "clients": front.relayed, "legacy_clients": front.renamed,
            "samples": bridge.samples, "invalid": bridge.invalid, "derived": bridge.derived,
            "twinned": bridge.twinned, "scenes": bridge.builder.scenes,
            "duration_s": elapsed}


def _serve(context: Any, ns: str, host: str, port: int) -> tuple[Any, SubprotocolFront]:
    """The SDK's server on a private loopback port, the front on the public one."""
    import foxglove

    try:
        server = foxglove.start_server(name=f"swarm {ns}", host="127.0.0.1", port=0,
                                       context=context)
    except Exception as exc:  # the SDK raises its own error types
        raise SwarmError(f"foxglove: cannot start the WebSocket server: {exc}") from None
    try:
        return server, SubprotocolFront(host, port, server.port)
    except OSError as exc:
        server.stop()
        raise SwarmError(f"foxglove: cannot listen on {host}:{port}: {exc.strerror}") from None


def _relay(sub: Any, bridge: Bridge, stop: threading.Event, duration: float | None) -> float:
    """Feed the subscriber's samples to the bridge until ``stop`` or ``duration``;
    returns the seconds relayed."""
    import zenoh

    start = time.monotonic()
    while not stop.is_set():
        if duration is not None and time.monotonic() - start >= duration:
            break
        n = 0
        while n < DRAIN_MAX:
            sample = sub.try_recv()
            if sample is None:
                break
            if sample.kind == zenoh.SampleKind.PUT:
                bridge.feed(sample.payload.to_bytes(), str(sample.key_expr))
            n += 1
        if n == 0:
            stop.wait(POLL_S)
    return time.monotonic() - start


def run(args: argparse.Namespace) -> int:
    """``swarm foxglove [--connect E] [--ns NS] [--scenario S] [--trigger T] [--port P]
    [--host H] [--duration S]``."""
    keys.validate_ns(args.ns)
    scenario = load_scenario(args.scenario) if args.scenario else None
    conf = session_config(args)
    stop = threading.Event()

    def ready(url: str) -> None:
        print(f"{READY_PREFIX}{url} ({keys.all_keys(args.ns)})", file=sys.stderr, flush=True)

    with handle_stop_signals(stop):
        summary = main(conf, args.ns, scenario=scenario, trigger=args.trigger or "event",
                       host=args.host, port=args.port, duration=args.duration, stop=stop,
                       on_ready=ready)
    print(summary_line("foxglove", None, summary), flush=True)
    return 0
