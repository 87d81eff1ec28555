"""Bytes of an engine run, from the real encoders: what each process would publish.

The in-process engine steps the very controllers the robot processes run, but puts no
message on a wire. :class:`EngineWire` watches an :class:`~simulator.engine.Engine`'s
decisions and encodes, with the wire schemas of ``swarm/net/messages.py``, every
message the processes of ``swarm launch`` publish at those decisions, by the rules of
``agents/robot.py`` and ``agents/leader.py``:

* a **state** (``RobotState``, with its plan if any) at every event — ``publish_state``;
* a **command** (``Command``, with its plan) whenever the control changed —
  ``publish_command``;
* **telemetry** (``Telemetry`` v2) when the robot's :class:`~swarm.net.telemetry.TelemetryGate`
  lets it (first opportunity, mode change, infeasible solve, 5 s heartbeat) —
  ``publish_telemetry``; ``kf_std``, ``dropped`` and ``missed_ticks`` take the values of a
  loss-free run (0, ``{}``, 0), which only changes the bytes of those few fields;
* **keep-alives** (the last state again, a new sequence number) after ``keepalive_s`` of
  silence, when the run's processes would be given ``--keepalive`` (off by default, as in
  ``swarm launch``);
* **catch-up replies**: a robot fetches its parent's and children's latest states once,
  when it starts; all processes of a run start behind the start-up barrier, before any
  state exists, so these replies are empty and counted as 0 (a late joiner's would be
  one state each);
* the **liveliness token**: its appearance and its disappearance, each counted as the
  wire monitor counts it (the key's length, ``swarm/<ns>/alive/robot/<id>``);
* the session's handshake, declarations and Zenoh keep-alives:
  :data:`swarm.ops.wire.SESSION_BYTES` per process, and :data:`~swarm.ops.wire.FRAME_BYTES`
  of framing per message — the wire monitor's link estimate, which ``bench/link_bytes.py``
  checks against a counting TCP proxy on each robot's link (within 5 %).

So ``link_bytes`` of a robot = payload + ``FRAME_BYTES`` × messages + ``SESSION_BYTES``:
the bytes its TCP connection to the router carries upwards.

A message the encoder refuses (a plan that breaks the wire schema's rules) is not
counted as bytes but kept in :attr:`EngineWire.errors`: a robot process would fail
there, so the run cannot count as a success (the frontier adds it to the run's
failures).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarm.net import keys
from swarm.net.keepalive import KeepAlive
from swarm.net.messages import Command, MessageError, RobotState, Telemetry
from swarm.net.telemetry import TelemetryGate
from swarm.ops.wire import FRAME_BYTES, SESSION_BYTES

__all__ = ["KINDS", "SEQ_START", "EngineWire", "LinkCount"]

KINDS = ("state", "cmd", "telemetry", "keepalive", "catchup", "liveliness")
SEQ_START = 1_700_000_000_000_000
"""First sequence number: a process's :class:`~swarm.net.node.SeqCounter` starts at the
wall clock in µs (so that it keeps increasing across restarts), a 64-bit integer on the
wire; a fixed value of the same size keeps the count deterministic."""


@dataclass
class LinkCount:
    """Messages and payload bytes per kind of one process's link."""

    msgs: dict[str, int] = field(default_factory=lambda: dict.fromkeys(KINDS, 0))
    payload: dict[str, int] = field(default_factory=lambda: dict.fromkeys(KINDS, 0))
    avoidance_msgs: int = 0
    """Of the states and commands, those sent in avoidance mode."""
    avoidance_payload: int = 0

    def add(self, kind: str, payload: bytes) -> None:
        self.msgs[kind] += 1
        self.payload[kind] += len(payload)

    def encode(self, kind: str, build: Callable[[], Any], errors: list[dict[str, Any]],
               who: int, t: float, avoidance: bool = False) -> None:
        """Add the message ``build()`` makes; one it cannot make goes to ``errors``."""
        try:
            payload = build().encode()
        except MessageError as exc:
            errors.append({"robot": who, "kind": kind, "t": t, "error": str(exc)})
            return
        self.add(kind, payload)
        if avoidance:
            self.avoidance_msgs += 1
            self.avoidance_payload += len(payload)

    @property
    def total_msgs(self) -> int:
        return sum(self.msgs.values())

    @property
    def total_payload(self) -> int:
        return sum(self.payload.values())

    @property
    def link_bytes(self) -> int:
        """Payload + framing per message + one session (module docstring)."""
        return self.total_payload + FRAME_BYTES * self.total_msgs + SESSION_BYTES

    def as_dict(self) -> dict[str, Any]:
        return {"msgs": dict(self.msgs), "payload": dict(self.payload),
                "total_msgs": self.total_msgs, "payload_bytes": self.total_payload,
                "avoidance_msgs": self.avoidance_msgs,
                "avoidance_payload": self.avoidance_payload,
                "link_bytes": self.link_bytes}


class EngineWire:
    """Counts, per robot and for the leader, the bytes of :class:`LinkCount`.

    Wraps the engine's controllers' and leader's ``step`` (the engine calls them through
    the instances); build it before running the engine.

    Parameters
    ----------
    engine : simulator.engine.Engine
    keepalive_s : float
        The processes' ``--keepalive`` (0: off, the default).
    ns : str
        The namespace (the length of the liveliness keys).
    """

    def __init__(self, engine: Any, keepalive_s: float = 0.0, ns: str = "default") -> None:
        self.engine = engine
        self.robots: dict[int, LinkCount] = {rid: LinkCount() for rid in engine.ctrl}
        self.leader = LinkCount()
        for rid, count in self.robots.items():        # the token up, and down at the end
            token = keys.alive_key(ns, "robot", rid).encode()
            count.add("liveliness", token)
            count.add("liveliness", token)
        lead_token = keys.alive_key(ns, "leader", engine.leader_id).encode()
        self.leader.add("liveliness", lead_token)
        self.leader.add("liveliness", lead_token)
        self.errors: list[dict[str, Any]] = []
        """Messages the encoder refused: ``{"robot", "kind", "t", "error"}``."""
        self._keepalive_s = keepalive_s
        for rid, ctrl in engine.ctrl.items():
            ctrl.step = self._robot_step(rid, ctrl, ctrl.step)
        lead = engine.leader
        lead.step = self._leader_step(lead, lead.step)

    def _robot_step(self, rid: int, ctrl: Any, step: Callable[..., Any]) -> Callable[..., Any]:
        count = self.robots[rid]
        keep = KeepAlive(self._keepalive_s)
        gate = TelemetryGate()
        seq = {"state": SEQ_START, "cmd": SEQ_START, "telemetry": SEQ_START}

        def nxt(kind: str) -> int:
            seq[kind] += 1
            return seq[kind]

        errors = self.errors

        def wrapped(t: float, p: Any, parent: Any, children: Any, near: Any,
                    sigma: float | None = None) -> Any:
            d = step(t, p, parent, children, near, sigma)
            if d.publish:                                   # agents/robot.py publish_state
                fields = (t, d.p_broadcast(p), tuple(d.u_broadcast), d.A, d.B,
                          int(d.avoidance), ctrl.counters.events, d.plan or None)
                count.encode("state", lambda: RobotState(rid, nxt("state"), *fields),
                             errors, rid, t, d.avoidance)
                keep.event(t, fields)
            elif keep.due(t):
                assert keep.fields is not None
                kf = keep.fields
                count.encode("keepalive", lambda: RobotState(rid, nxt("state"), *kf),
                             errors, rid, t)
                keep.resent(t)
            if d.command_changed:                           # publish_command
                count.encode("cmd", lambda: Command(rid, nxt("cmd"), t, tuple(d.u),
                                                    d.cmd_plan or None), errors, rid, t,
                             d.avoidance)
            if parent is not None and gate.due(t, int(d.avoidance), ctrl.counters.infeasible):
                c = ctrl.counters                           # publish_telemetry
                count.encode("telemetry", lambda: Telemetry(
                    id=rid, seq=nxt("telemetry"), t=t, mode=int(d.avoidance),
                    ticks=c.ticks, events=c.events, avoidance_ticks=c.avoidance_ticks,
                    updates=ctrl.updates, state_msgs=count.msgs["state"]
                    + count.msgs["keepalive"], cmd_msgs=count.msgs["cmd"],
                    err=float(np.linalg.norm(d.delta_e)),
                    link=ctrl.link_display(np.asarray(p), parent, t),
                    link_d=(ctrl.adapt.alpha_d, ctrl.adapt.beta_d, ctrl.link.d),
                    p_hat=tuple(float(x) for x in p), p_des=tuple(d.p_des), kf_std=0.0,
                    dropped={}, missed_ticks=0, last_event_t=t if d.publish else 0.0,
                    safety_interventions=c.interventions,
                    safety_infeasible=c.infeasible), errors, rid, t)
            return d

        return wrapped

    def _leader_step(self, lead: Any, step: Callable[[float], Any]) -> Callable[[float], Any]:
        count, lid = self.leader, self.engine.leader_id
        keep = KeepAlive(self._keepalive_s)
        seq = [SEQ_START]

        def wrapped(t: float) -> Any:
            d = step(t)
            if d.publish:                                   # agents/leader.py tick
                keep.event(t, (t, tuple(d.p), tuple(d.u), 0.0, 0.0, 0, lead.events,
                               d.plan or None))
                kind = "state"
            elif keep.due(t):
                keep.resent(t)
                kind = "keepalive"
            else:
                return d
            seq[0] += 1
            kf = keep.fields
            assert kf is not None
            count.encode(kind, lambda: RobotState(lid, seq[0], *kf), self.errors, lid, t)
            return d

        return wrapped

    def summary(self) -> dict[str, Any]:
        """Per robot and for the leader (:meth:`LinkCount.as_dict`), and the means over
        the robots: ``link_bytes_per_robot``, ``payload_bytes_per_robot``,
        ``wire_msgs_per_robot`` (every kind), ``control_bytes_per_robot`` (states,
        commands and keep-alives, with their framing)."""
        rows = list(self.robots.values())

        def mean(f: Callable[[LinkCount], float]) -> float:
            return float(np.mean([f(r) for r in rows]))

        return {
            "link_bytes_per_robot": mean(lambda r: r.link_bytes),
            "payload_bytes_per_robot": mean(lambda r: r.total_payload),
            "wire_msgs_per_robot": mean(lambda r: r.total_msgs),
            "control_bytes_per_robot": mean(lambda r: sum(
                r.payload[k] + FRAME_BYTES * r.msgs[k] for k in ("state", "cmd", "keepalive"))),
            "bytes_by_kind_per_robot": {k: mean(lambda r, k=k: r.payload[k]) for k in KINDS},
            "msgs_by_kind_per_robot": {k: mean(lambda r, k=k: r.msgs[k]) for k in KINDS},
            "avoidance_msgs_per_robot": mean(lambda r: r.avoidance_msgs),
            "avoidance_bytes_per_robot": mean(lambda r: r.avoidance_payload
                                              + FRAME_BYTES * r.avoidance_msgs),
            "leader": self.leader.as_dict(),
            "encode_errors": len(self.errors),
            "first_encode_errors": self.errors[:5],
            "robots": {str(rid): r.as_dict() for rid, r in self.robots.items()},
        }
