"""A TCP proxy that delays, jitters, stalls and resets: ``netem`` in user space.

The kernels this project is tested on have no ``netem`` qdisc, so a link's delay is
made by a proxy between a client and its router: every chunk read from one side is
written to the other ``delay ± jitter`` seconds later (uniform jitter, seeded), and
never before the chunk read before it, as TCP would deliver it (in order, so jitter
delays but does not reorder). :meth:`DelayProxy.stall` holds every byte (a link that
is up but silent: Wi-Fi out of range) until :meth:`DelayProxy.resume`;
:meth:`DelayProxy.reset` closes every connection with a TCP RST (an access point
dropping its clients).

In a test (the proxy runs on its own event loop in a thread)::

    with ProxyThread(("127.0.0.1", router_port), delay_s=0.1, jitter_s=0.03) as proxy:
        endpoint = proxy.endpoint          # tcp/127.0.0.1:<port>: give it to --connect

Command line::

    python -m swarm.ops.tcpproxy --target 127.0.0.1:7447 [--listen 127.0.0.1:0]
        [--delay-ms 100] [--jitter-ms 30] [--seed 0]

Traffic stays where the addresses are: use loopback (or addresses inside network
namespaces of your own).
"""

from __future__ import annotations

import argparse
import asyncio
import random
import socket
import struct
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

__all__ = ["DelayProxy", "ProxyStats", "ProxyThread", "main"]

CHUNK = 65536


@dataclass
class ProxyStats:
    """What the proxy did (totals over every connection)."""

    connections: int = 0
    chunks: int = 0
    bytes: int = 0
    resets: int = 0
    delays_s: list[float] = field(default_factory=list)   # applied delay of each chunk

    def summary(self) -> dict[str, float]:
        d = sorted(self.delays_s)
        out: dict[str, float] = {"connections": self.connections, "chunks": self.chunks,
                                 "bytes": self.bytes, "resets": self.resets}
        if d:
            out.update(min_ms=1e3 * d[0], p50_ms=1e3 * d[len(d) // 2], max_ms=1e3 * d[-1])
        return out


class DelayProxy:
    """The proxy on the running asyncio loop (see :class:`ProxyThread` for threads).

    Parameters
    ----------
    target : (host, port)
        Where each accepted connection is forwarded.
    delay_s, jitter_s : float
        Each chunk is held ``delay_s + U(-jitter_s, jitter_s)`` (at least 0) seconds.
    listen : (host, port)
        Port 0 picks a free port (:attr:`port` once started).
    seed : int
        Of the jitter.
    """

    def __init__(self, target: tuple[str, int], delay_s: float = 0.0, jitter_s: float = 0.0,
                 listen: tuple[str, int] = ("127.0.0.1", 0), seed: int = 0) -> None:
        if delay_s < 0 or jitter_s < 0:
            raise ValueError(f"delay and jitter must be >= 0, got {delay_s}, {jitter_s}")
        self.target = target
        self.delay_s = delay_s
        self.jitter_s = jitter_s
        self.listen = listen
        self.rng = random.Random(seed)
        self.stats = ProxyStats()
        self.port = 0
        self._server: asyncio.base_events.Server | None = None
        self._flowing = asyncio.Event()
        self._flowing.set()
        self._conns: set[tuple[asyncio.StreamWriter, asyncio.StreamWriter]] = set()
        self._tasks: set[asyncio.Task[None]] = set()

    async def start(self) -> None:
        self._server = await asyncio.start_server(self._accept, *self.listen)
        self.port = self._server.sockets[0].getsockname()[1]

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
        for t in list(self._tasks):
            t.cancel()
        for a, b in list(self._conns):
            for w in (a, b):
                w.close()
        self._conns.clear()

    # -- faults --------------------------------------------------------------------
    def stall(self) -> None:
        """Hold every byte from now on (connections stay open)."""
        self._flowing.clear()

    def resume(self) -> None:
        """Deliver what was held (each chunk no earlier than its own delay)."""
        self._flowing.set()

    def reset(self) -> None:
        """Close every connection now with a TCP RST (both sides)."""
        for a, b in list(self._conns):
            for w in (a, b):
                sock = w.get_extra_info("socket")
                if sock is not None:
                    try:
                        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER,
                                        struct.pack("ii", 1, 0))
                    except OSError:
                        pass
                w.transport.abort()
            self.stats.resets += 1
        self._conns.clear()

    # -- forwarding ----------------------------------------------------------------
    def _hold(self) -> float:
        jitter = self.rng.uniform(-self.jitter_s, self.jitter_s) if self.jitter_s else 0.0
        return max(0.0, self.delay_s + jitter)

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.target)
        except OSError:
            writer.transport.abort()
            return
        for w in (writer, up_writer):
            sock = w.get_extra_info("socket")
            if sock is not None:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        pair = (writer, up_writer)
        self._conns.add(pair)
        self.stats.connections += 1
        for src, dst in ((reader, up_writer), (up_reader, writer)):
            queue: asyncio.Queue[tuple[float, bytes] | None] = asyncio.Queue()
            for coro in (self._read(src, queue), self._write(queue, dst, pair)):
                task = asyncio.ensure_future(coro)
                self._tasks.add(task)
                task.add_done_callback(self._tasks.discard)

    async def _read(self, src: asyncio.StreamReader,
                    queue: asyncio.Queue[tuple[float, bytes] | None]) -> None:
        last = 0.0
        try:
            while data := await src.read(CHUNK):
                now = time.monotonic()
                hold = self._hold()
                release = max(last, now + hold)     # in order, like TCP
                last = release
                self.stats.delays_s.append(release - now)
                self.stats.chunks += 1
                self.stats.bytes += len(data)
                queue.put_nowait((release, data))
        except (ConnectionError, OSError):
            pass
        finally:
            queue.put_nowait(None)

    async def _write(self, queue: asyncio.Queue[tuple[float, bytes] | None],
                     dst: asyncio.StreamWriter,
                     pair: tuple[asyncio.StreamWriter, asyncio.StreamWriter]) -> None:
        try:
            while (item := await queue.get()) is not None:
                release, data = item
                wait = release - time.monotonic()
                if wait > 0:
                    await asyncio.sleep(wait)
                await self._flowing.wait()
                dst.write(data)
                await dst.drain()
        except (ConnectionError, OSError):
            pass
        finally:
            self._conns.discard(pair)
            for w in pair:
                w.close()


class ProxyThread:
    """A :class:`DelayProxy` on its own event loop in a daemon thread.

    ``with ProxyThread(target, delay_s, jitter_s) as p:`` starts it (``p.port``,
    ``p.endpoint``) and stops it; :meth:`stall`, :meth:`resume`, :meth:`reset` and
    :meth:`set_delay` are thread-safe.
    """

    def __init__(self, target: tuple[str, int], delay_s: float = 0.0, jitter_s: float = 0.0,
                 listen: tuple[str, int] = ("127.0.0.1", 0), seed: int = 0) -> None:
        self.loop = asyncio.new_event_loop()
        self.proxy = DelayProxy(target, delay_s, jitter_s, listen, seed)
        self._thread = threading.Thread(target=self.loop.run_forever, daemon=True,
                                        name="tcp-delay-proxy")

    @property
    def port(self) -> int:
        return self.proxy.port

    @property
    def endpoint(self) -> str:
        return f"tcp/{self.proxy.listen[0]}:{self.port}"

    def start(self) -> ProxyThread:
        self._thread.start()
        asyncio.run_coroutine_threadsafe(self.proxy.start(), self.loop).result(10.0)
        return self

    def _call(self, fn: object, *args: object) -> None:
        self.loop.call_soon_threadsafe(fn, *args)  # type: ignore[arg-type]

    def stall(self) -> None:
        self._call(self.proxy.stall)

    def resume(self) -> None:
        self._call(self.proxy.resume)

    def reset(self) -> None:
        self._call(self.proxy.reset)

    def set_delay(self, delay_s: float, jitter_s: float) -> None:
        def apply() -> None:
            self.proxy.delay_s, self.proxy.jitter_s = delay_s, jitter_s
        self._call(apply)

    def close(self) -> None:
        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self.proxy.close(), self.loop).result(10.0)
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(10.0)
        self.loop.close()

    def __enter__(self) -> ProxyThread:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()


def _hostport(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m swarm.ops.tcpproxy --target H:P [...]``: run until Ctrl-C."""
    parser = argparse.ArgumentParser(prog="python -m swarm.ops.tcpproxy",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--target", type=_hostport, required=True)
    parser.add_argument("--listen", type=_hostport, default=("127.0.0.1", 0))
    parser.add_argument("--delay-ms", type=float, default=0.0)
    parser.add_argument("--jitter-ms", type=float, default=0.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    async def serve() -> None:
        proxy = DelayProxy(args.target, args.delay_ms / 1e3, args.jitter_ms / 1e3,
                           args.listen, args.seed)
        await proxy.start()
        print(f"tcpproxy listening on tcp/{args.listen[0]}:{proxy.port} -> "
              f"{args.target[0]}:{args.target[1]}", file=sys.stderr, flush=True)
        await asyncio.Event().wait()

    try:
        asyncio.run(serve())
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
