"""A launched swarm for multi-process tests: its children's PIDs and its clock."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Sequence

STARTED = re.compile(r"launch: started (\S+) \(pid (\d+)\)")
CLOCK = re.compile(r"launch: clock epoch (\S+) speed (\S+)")


class LaunchedSwarm:
    """``swarm launch ...`` as a subprocess (own session), read until its robots started.

    Attributes
    ----------
    proc : subprocess.Popen
    pids : dict[str, int]
        PID of each child the launcher reported, by name.
    epoch, speed : float
        The shared clock: simulated t = (wall − epoch) · speed.
    """

    def __init__(self, args: Sequence[str], robots: Sequence[str], timeout: float = 90.0) -> None:
        argv = [sys.executable, "-m", "swarm", "launch", *args]
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, start_new_session=True)
        self.pids: dict[str, int] = {}
        self.lines: list[str] = []      # the launcher's stderr lines read so far
        self.epoch = self.speed = 0.0
        assert self.proc.stderr is not None
        deadline = time.monotonic() + timeout
        try:
            while not all(r in self.pids for r in robots) or not self.epoch:
                if time.monotonic() > deadline:
                    raise AssertionError(f"launcher did not start {robots} in {timeout} s")
                line = self.proc.stderr.readline()
                self.lines.append(line.rstrip("\n"))
                if not line and self.proc.poll() is not None:
                    raise AssertionError(f"launcher exited with {self.proc.returncode}")
                if m := STARTED.match(line):
                    self.pids[m.group(1)] = int(m.group(2))
                elif m := CLOCK.match(line):
                    self.epoch, self.speed = float(m.group(1)), float(m.group(2))
        except BaseException:
            self.kill()
            raise

    def wait_sim(self, t: float) -> None:
        """Sleep until simulated time ``t``."""
        delay = self.epoch + t / self.speed - time.time()
        if delay > 0:
            time.sleep(delay)

    def readline(self) -> str:
        assert self.proc.stderr is not None
        return self.proc.stderr.readline()

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            self.kill()

    def kill(self) -> None:
        """Stop the launcher (it stops its children), then SIGKILL anything left, by PID."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        for pid in self.pids.values():
            if _is_ours(pid):
                os.kill(pid, signal.SIGKILL)


def _is_ours(pid: int) -> bool:
    """Whether PID still runs a swarm process (not a recycled PID of something else)."""
    try:
        cmdline = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z" and b"swarm" in cmdline
