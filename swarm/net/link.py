"""A process's link to its router: up or cut, and the rule while it is cut.

Every swarm process is a Zenoh client of one router (or of the first reachable of
several listed routers). When the network between them fails (pool-side Wi-Fi, a
cable, a switch), nothing tells the process at once: TCP just stops delivering. The
Zenoh session notices when its lease expires (``transport/link/tx/lease`` of
``broker_configs/client.json5``, 2 s) and then has no router until it reconnects
(``connect/retry``, at most every 1 s). :class:`RouterLink` turns that into two events
a control loop can act on, checked once per tick (``session.info.routers_zid()``, well
under a microsecond):

* **cut** — the session lost its router, or its router lost the rest of the swarm
  (the robot's leader and ancestors vanished together: a router-to-router link is
  down, the caller passes ``isolated``). A robot **holds** from this tick: it stops
  running its controller and commands nothing (its last command is not re-sent),
  because everything it knows of its parent is now stale and its camera fixes have
  stopped. Physics' watchdog stops the real robot on its side (the router withdraws
  the robot's liveliness token at the same lease). So a robot acts on a parent state
  received before a cut for at most the lease (2 s) plus one tick.
* **rejoined** — the session has a router again. A robot forgets what it held of its
  neighbours, asks their queryables for their latest states (so it never acts on a
  pre-cut state, and the sequence guard drops any duplicate or older sample), and
  re-announces itself: its last event's state again and its next command whatever it
  is, since physics and its children missed what it sent while cut.

The rule is pure given the session's answer; :meth:`RouterLink.update` takes that
answer so that it is tested without a network.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["RouterLink"]


@dataclass
class RouterLink:
    """Tracks whether a session has a router; records every cut.

    Attributes
    ----------
    connected : bool
        As of the last :meth:`update` (a session starts connected: ``zenoh.open`` of a
        client fails without a router).
    cuts : list of dict
        One per cut: ``{"cut_t", "rejoined_t"}`` (simulated s; ``rejoined_t`` None while
        cut), and ``held_ticks``.
    """

    connected: bool = True
    cuts: list[dict[str, Any]] = field(default_factory=list)

    def update(self, has_router: bool, t: float) -> str | None:
        """Feed the session's state at tick ``t``; ``"cut"``, ``"rejoined"`` or None."""
        if self.connected and not has_router:
            self.connected = False
            self.cuts.append({"cut_t": t, "rejoined_t": None, "held_ticks": 1})
            return "cut"
        if not self.connected and has_router:
            self.connected = True
            self.cuts[-1]["rejoined_t"] = t
            return "rejoined"
        if not self.connected:
            self.cuts[-1]["held_ticks"] += 1
        return None

    def check(self, session: Any, t: float, *, isolated: bool = False) -> str | None:
        """:meth:`update` with a Zenoh session's answer (any router connected?).

        ``isolated``: the router is there but has lost the rest of the swarm (every
        remote token the caller watches vanished at once); treated as a cut.
        """
        has_router = any(True for _ in session.info.routers_zid())
        return self.update(has_router and not isolated, t)

    @property
    def held_ticks(self) -> int:
        """Ticks held (controller not run) over all cuts."""
        return sum(c["held_ticks"] for c in self.cuts)
