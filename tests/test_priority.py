"""swarm/net/priority.py: physics and cameras under SCHED_RR, or a refusal said aloud.

Each case runs in a child interpreter, so the test runner itself never becomes a
real-time process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from swarm.errors import ConfigError
from swarm.net.priority import use_realtime

_CHILD = """
import json, os, sys
from swarm.net.priority import use_realtime
if len(sys.argv) > 2:
    os.setuid(int(sys.argv[2]))          # an unprivileged user: no CAP_SYS_NICE
got = use_realtime(int(sys.argv[1]), "physics")
print(json.dumps({"got": got, "policy": os.sched_getscheduler(0)}))
"""


def _child(*args: str) -> tuple[dict, str]:
    proc = subprocess.run([sys.executable, "-c", _CHILD, *args], capture_output=True,
                          text=True, timeout=60, check=True)
    return json.loads(proc.stdout), proc.stderr


def test_zero_leaves_scheduling_alone_and_bad_priorities_are_named() -> None:
    """Kills: 0 treated as a priority, an out-of-range value passed to the kernel."""
    assert use_realtime(0, "x") == {"policy": "normal"}
    with pytest.raises(ConfigError, match=r"--rt-priority: expected 0 \(off\) or 1\.\.99"):
        use_realtime(100, "x")


def _has_cap(bit: int) -> bool:
    """Whether this process holds capability ``bit`` (CapEff of /proc/self/status)."""
    for line in open("/proc/self/status", encoding="ascii"):
        if line.startswith("CapEff:"):
            return bool(int(line.split()[1], 16) >> bit & 1)
    return False


CAP_SETUID, CAP_SYS_NICE = 7, 23


@pytest.mark.skipif(not _has_cap(CAP_SYS_NICE),
                    reason="granting SCHED_RR needs CAP_SYS_NICE (root outside a container)")
def test_granted_with_the_capability() -> None:
    """With CAP_SYS_NICE the process (and the threads it starts later) is SCHED_RR, and
    says so. Kills: the policy not set, or set on nothing."""
    out, err = _child("10")
    assert out == {"got": {"policy": "rr", "priority": 10}, "policy": os.SCHED_RR}
    assert "physics: real-time priority SCHED_RR 10" in err


@pytest.mark.skipif(not _has_cap(CAP_SETUID), reason="becoming uid 65534 needs CAP_SETUID")
def test_refused_aloud_without_the_capability() -> None:
    """As an unprivileged user the kernel refuses; the refusal is on stderr and in the
    result, and the process runs on at normal priority — never silent, never a crash.
    Kills: a refusal swallowed or raised."""
    out, err = _child("10", "65534")
    assert out["policy"] == os.SCHED_OTHER
    assert out["got"]["policy"] == "normal" and "CAP_SYS_NICE" in out["got"]["refused"]
    assert "real-time priority 10 refused" in err
