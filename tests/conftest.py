"""Shared test fixtures.

Processes
---------
``procs``
    A :class:`ProcessGroup`: ``procs.swarm("router", "--listen", ep)`` starts
    ``python -m swarm ...`` (``procs.start(argv)`` any command) with its stdout and
    stderr collected line by line; every process it started is terminated, then
    killed, by PID at teardown.
``free_port``
    A free TCP port on 127.0.0.1.
``zenoh_router``
    A ``swarm router`` subprocess on a free loopback port, already answering:
    ``zenoh_router.endpoint`` (``tcp/127.0.0.1:<port>``), ``zenoh_router.proc``.

Waiting
-------
:func:`wait_until` polls a condition until it holds, failing the test after a bound;
:func:`wait_matching` waits until a Zenoh publisher (or querier) has a matching
subscriber (queryable), so that what it puts next is routed; :func:`holds_for` watches
that something that must not happen does not, for a bounded time. Tests wait for
conditions, never for a fixed time.

Every wait is bounded (:data:`PROCESS_TIMEOUT`): a test that starts processes fails,
it never hangs.
"""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import pytest

from swarm.net.node import parse_summary_line
from swarm.net.transport import free_tcp_port, wait_for_router
from swarm.ops.lifeline import end_child

PROCESS_TIMEOUT = 20.0  # s, default bound of every wait on a child process

T = TypeVar("T")


def wait_until(condition: Callable[[], T], timeout: float = PROCESS_TIMEOUT, *,
               what: str | Callable[[], str] = "condition", interval: float = 0.01) -> T:
    """Poll ``condition()`` until it returns something truthy and return that; fail the
    test (naming ``what``, or ``what()`` if a callable) if it has not within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            name = what() if callable(what) else what
            pytest.fail(f"{name}: not true within {timeout} s (last value {value!r})")
        time.sleep(interval)


def holds_for(condition: Callable[[], object], duration: float, *,
              what: str | Callable[[], str] = "condition", interval: float = 0.01) -> None:
    """Check that ``condition()`` stays truthy for ``duration`` s, failing the test the
    moment it does not. For what must *not* happen (a denied put arriving): there is no
    event to wait for, so the test watches for a bounded time instead."""
    deadline = time.monotonic() + duration
    while True:
        if not condition():
            name = what() if callable(what) else what
            pytest.fail(f"{name}: stopped holding within {duration} s")
        if time.monotonic() > deadline:
            return
        time.sleep(interval)


def wait_matching(entity: Any, timeout: float = PROCESS_TIMEOUT, *,
                  what: str = "a matching subscriber") -> None:
    """Wait until a Zenoh publisher or querier has a match on the other side."""
    wait_until(lambda: entity.matching_status.matching, timeout,
               what=f"{what} for {getattr(entity, 'key_expr', entity)}")


class ManagedProcess:
    """A child process whose output lines are collected by two reader threads.

    Not the run's :class:`swarm.ops.supervisor.Supervisor`, on purpose: a test needs
    what a run does not, and the supervisor does what a test must not.

    * Two streams, kept apart and read as they come: a test waits for a line on stdout
      or on stderr (:meth:`wait_line`, woken by the reader threads), reads the
      ``SUMMARY`` line from stdout only and shows both in its failure message. The
      supervisor writes a child's stdout and stderr into one log file and polls it.
    * Any command line with any environment: ``procs.start(argv, env)`` runs a helper
      script (tests/netobserver.py) or a compose service's command line, with the
      environment given, not only ``python -m swarm`` processes of a
      :class:`~swarm.ops.runplan.RunPlan` over the supervisor's own environment.
    * No run semantics: a test's process is neither restarted nor judged (deaths,
      readiness, the lifeline that a supervised child watches); the test decides.

    What the two share is the stop: :meth:`stop` is
    :func:`swarm.ops.lifeline.end_child`, the one SIGTERM-then-SIGKILL by PID of the
    supervisor and the helpers that start processes of their own.

    Attributes
    ----------
    popen : subprocess.Popen
    argv : list of str
    stdout_lines, stderr_lines : list of str
        Lines read so far, without their newline.
    """

    def __init__(self, argv: Sequence[str], env: dict[str, str] | None = None) -> None:
        self.argv = list(argv)
        self.popen = subprocess.Popen(
            self.argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, bufsize=1, env=env,
        )
        self.stdout_lines: list[str] = []
        self.stderr_lines: list[str] = []
        self._events: queue.Queue[tuple[str, str]] = queue.Queue()
        self._threads = [
            threading.Thread(target=self._read, args=(self.popen.stdout, "stdout",
                                                      self.stdout_lines), daemon=True),
            threading.Thread(target=self._read, args=(self.popen.stderr, "stderr",
                                                      self.stderr_lines), daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _read(self, stream, name: str, sink: list[str]) -> None:
        for line in stream:
            line = line.rstrip("\n")
            sink.append(line)
            self._events.put((name, line))
        self._events.put((name, None))  # EOF

    @property
    def pid(self) -> int:
        return self.popen.pid

    def wait_line(self, prefix: str, *, stream: str = "stdout",
                  timeout: float = PROCESS_TIMEOUT) -> str:
        """Return the first line of ``stream`` starting with ``prefix`` (already seen or
        to come); fail the test after ``timeout`` s or if the stream ends first."""
        sink = self.stdout_lines if stream == "stdout" else self.stderr_lines
        for line in list(sink):
            if line.startswith(prefix):
                return line
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                pytest.fail(f"no {stream} line starting with {prefix!r} within {timeout} s "
                            f"from {self.argv}:\n{self.output()}")
            try:
                name, line = self._events.get(timeout=remaining)
            except queue.Empty:
                continue
            if name != stream:
                continue
            if line is None:
                self.popen.wait(timeout=PROCESS_TIMEOUT)
                pytest.fail(f"{self.argv} closed its {stream} (exit {self.popen.returncode}) "
                            f"before a line starting with {prefix!r}:\n{self.output()}")
            if line.startswith(prefix):
                return line

    def wait(self, timeout: float = PROCESS_TIMEOUT) -> int:
        """Wait for the exit (fail the test after ``timeout`` s); return the status and
        let the readers collect the remaining output."""
        try:
            rc = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{self.argv} still running after {timeout} s:\n{self.output()}")
        for t in self._threads:
            t.join(timeout=5.0)
        return rc

    def signal(self, sig: int = signal.SIGTERM) -> None:
        """Send ``sig`` to this process (by PID) if it still runs."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGTERM, then SIGKILL after ``timeout`` s (:func:`swarm.ops.lifeline.end_child`,
        by PID); return the exit status."""
        end_child(self.popen, timeout)
        for t in self._threads:
            t.join(timeout=1.0)
        return self.popen.returncode

    def output(self) -> str:
        """Everything collected so far, for failure messages."""
        return ("--- stdout ---\n" + "\n".join(self.stdout_lines)
                + "\n--- stderr ---\n" + "\n".join(self.stderr_lines))

    def summary(self) -> dict[str, Any]:
        """The process's last ``SUMMARY {...}`` line (the test fails if there is none)."""
        for line in reversed(self.stdout_lines):
            data = parse_summary_line(line)
            if data is not None:
                return data
        pytest.fail(f"no SUMMARY line from {self.argv}:\n{self.output()}")


class ProcessGroup:
    """Starts processes for one test and stops every one of them at teardown."""

    def __init__(self) -> None:
        self.processes: list[ManagedProcess] = []

    def start(self, argv: Sequence[str], env: dict[str, str] | None = None) -> ManagedProcess:
        """Start ``argv`` (unbuffered Python output) and track it."""
        full_env = dict(os.environ if env is None else env)
        full_env.setdefault("PYTHONUNBUFFERED", "1")
        proc = ManagedProcess(argv, env=full_env)
        self.processes.append(proc)
        return proc

    def swarm(self, *args: str, env: dict[str, str] | None = None) -> ManagedProcess:
        """Start ``python -m swarm <args>`` with this interpreter."""
        return self.start([sys.executable, "-m", "swarm", *args], env=env)

    def stop_all(self) -> None:
        for proc in reversed(self.processes):
            proc.stop()


@dataclass(frozen=True)
class RouterProcess:
    """A running ``swarm router`` subprocess."""

    endpoint: str
    proc: ManagedProcess


@pytest.fixture
def procs() -> Iterator[ProcessGroup]:
    """Start child processes; all are stopped (TERM, then KILL, by PID) at teardown."""
    group = ProcessGroup()
    try:
        yield group
    finally:
        group.stop_all()


@pytest.fixture
def free_port() -> int:
    """A TCP port of 127.0.0.1 that was free when the test started."""
    return free_tcp_port()


def start_router(procs: ProcessGroup, port: int | None = None) -> RouterProcess:
    """Start ``swarm router`` on ``tcp/127.0.0.1:<port>`` and wait until it answers."""
    endpoint = f"tcp/127.0.0.1:{port or free_tcp_port()}"
    proc = procs.swarm("router", "--listen", endpoint)
    line = proc.wait_line("router listening on ")
    assert endpoint in line, line
    wait_for_router(endpoint, timeout=PROCESS_TIMEOUT)
    return RouterProcess(endpoint, proc)


def start_joined_routers(procs: ProcessGroup) -> tuple[RouterProcess, RouterProcess]:
    """The multi-host pair: ``router-hostA`` and ``router-hostB`` (broker_configs/), each on
    a free loopback port and connected to the other; returned once both answer."""
    configs = Path(__file__).resolve().parents[1] / "broker_configs"
    ep_a, ep_b = (f"tcp/127.0.0.1:{free_tcp_port()}" for _ in range(2))
    routers = []
    for host, listen, other in (("A", ep_a, ep_b), ("B", ep_b, ep_a)):
        proc = procs.swarm("router", "--config", str(configs / f"router-host{host}.json5"),
                           "--listen", listen, "--connect", other)
        proc.wait_line("router listening on ")
        routers.append(RouterProcess(listen, proc))
    for r in routers:
        wait_for_router(r.endpoint, timeout=PROCESS_TIMEOUT)
    return routers[0], routers[1]


@pytest.fixture
def zenoh_router(procs: ProcessGroup, free_port: int) -> RouterProcess:
    """A ``swarm router`` subprocess on a free loopback port, ready for clients."""
    return start_router(procs, free_port)


SERIAL_SKIP = "serial: needs the machine to itself; run it with `pytest -m serial` (without -n)"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """A test marked ``serial`` must not run beside another (docs/DEVELOPMENT.md): on a
    pytest-xdist worker it would, so there it is skipped with the reason. ``make test``
    runs the serial tests afterwards, with ``pytest -m serial`` and no workers."""
    if not hasattr(config, "workerinput"):      # set on an xdist worker only
        return
    for item in items:
        if item.get_closest_marker("serial") is not None:
            item.add_marker(pytest.mark.skip(reason=SERIAL_SKIP))
