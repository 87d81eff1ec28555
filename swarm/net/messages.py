"""The versioned msgpack wire schemas of the swarm, defined once.

Every message is a msgpack map carrying the schema version ``"v"``
(:data:`SCHEMA_VERSION`, 1, for every kind but ``state``, ``cmd`` and ``telemetry``, which
are at 2) and its
kind ``"k"``, then the fields of one of the frozen
``msgspec.Struct`` classes below, under their attribute names:

=========== ========= ================================================================
class       ``k``     fields
=========== ========= ================================================================
RobotState  state     id, seq, t, p(3), u(3), A, B, mode, events, plan[(t, vx, vy, vz)]
                      (version 2; version 1 without ``plan`` is read too, and a
                      state without a plan is written as version 1)
Command     cmd       id, seq, t, u(3), plan[(t, ux, uy, uz)] (version 2, as state)
CameraFix   camera    id, seq, t, p(3), std(3), near[(id, x, y, z)], obstacles[str]
Truth       truth     seq, t, ids[int], p[(3)], v[(3)] (wire name ``"vel"``: ``"v"`` is
                      the version), contacts, min_clearance
Telemetry   telemetry id, seq, t, mode, ticks, events, avoidance_ticks, updates,
                      state_msgs, cmd_msgs, err, link(3), link_d(3), p_hat(3), p_des(3),
                      kf_std, dropped{str: int}, missed_ticks, last_event_t,
                      safety_interventions, safety_infeasible (version 2; version 1
                      without the last two is read too: :class:`Telemetry`)
ClockInfo   clock     epoch, speed
=========== ========= ================================================================

Vectors travel as msgpack arrays of float64 and are tuples of ``float`` in Python
(numpy arrays and ints are accepted by the constructors and converted).

The schema is declared once, as msgspec types: each class is a
``msgspec.Struct(frozen=True, tag_field="k", tag=<kind>, forbid_unknown_fields=True)``
whose fields carry their ranges as ``Annotated[..., msgspec.Meta(ge=..., le=...,
max_length=...)]``; msgspec checks them in C. Two things are added by hand, and both
keep the wire format of the first (hand-written) encoder byte for byte
(``tests/test_wire_bytes.py`` compares against that encoder's saved output and an old
recording):

- the ``"v"`` entry. msgspec writes the tag first (``{"k", <fields>}``); the old maps
  start with ``"v"``, so :meth:`encode` swaps msgspec's map header for one with one more
  entry followed by ``"v": <the class's VERSION>``. :func:`decode` reads the map
  untyped, checks and removes ``"v"``, checks the kind, that it reads that version of
  it, and that every field of that version is present (no defaults on the wire), then
  converts it with ``msgspec.convert``.
- versions. A kind whose schema grew (:class:`RobotState`, :class:`Command` and
  :class:`Telemetry`, at version 2) declares
  ``VERSION`` and the fields it ``ADDED`` (the last ones, defaulting to None). A
  message whose added fields are all None is written as version 1 (the bytes an
  earlier build wrote), and version 1 is still read (the added fields None); a
  version-2 map must carry them with values.
- validation on construction. A Struct's ``__init__`` does not check types; the
  ``__post_init__`` hook converts the arguments through the same schema (numpy arrays
  and scalars become tuples and Python numbers first), so a sender cannot build (or
  encode) what a receiver would reject.

Whatever the payload (truncated msgpack, wrong types, missing or extra fields, NaN or
infinite numbers, out-of-range values, more than :data:`MAX_PAYLOAD` bytes, an unknown
version or kind), :func:`decode` raises :class:`swarm.errors.MessageError` and nothing
else, naming the field (``state.p[1]: expected a finite number, got nan``). Use
``msgspec.structs.replace`` (which validates) to change a field of a message.

Ranges (SI units): position components ``|x| <= POS_MAX`` (1e4 m), velocity components
``|u| <= VEL_MAX`` (50 m/s), ids ``0..MAX_ID`` (65535), ``0 <= seq <= MAX_COUNT``,
times ``|t| <= T_MAX`` (1e7 s), standard deviations ``>= 0``, angles finite, counters
``>= 0``, ``mode`` in {0 cruise, 1 avoidance}.

Receivers pair :func:`decode` with a :class:`DropCounter` (what was dropped, why) and a
:class:`SeqGuard` (drop duplicates and reordered samples per publisher).

Notes
-----
Cost per message kind, before (the hand-written checkers and ``exec``-generated fast
path on msgpack-python) and after (msgspec 0.23), in µs per call: ``bench/messages.py``,
``timeit`` best of 5 × 10 000, the two versions run alternately twice on the 2-core
development machine under a load average of about 10 (other jobs running; compare the
ratios, not the absolute figures), lower of the two runs. A Truth and a CameraFix as a
30-robot swarm sends them; results in ``bench/results/messages{_before,}.json``.

=========== ===== ================= ================ =================
kind        bytes construct         ``encode()``     ``decode()``
=========== ===== ================= ================ =================
state       130   2.2 → 5.3         1.7 → 0.3        6.4 → 3.9
cmd         62    1.5 → 3.9         0.9 → 0.2        4.6 → 3.3
camera      262   19.2 → 12.5       3.0 → 0.6        13.8 → 6.3
truth       1792  52.7 → 30.5       10.0 → 2.5       67.6 → 19.6
telemetry   332   17.5 → 12.5       5.1 → 1.5        23.6 → 6.7
clock       42    0.9 → 2.4         0.5 → 0.3        2.9 → 2.1
=========== ===== ================= ================ =================

Encoding is 3–6× faster, decoding 1.4–3.5×, constructing a large message 1.4–1.7×;
constructing a small one is 2.5× slower (about 3 µs more), because msgspec's
``__init__`` does not validate and ``__post_init__`` converts the values once more
through the schema, where the old code had a one-expression check for already-valid
floats. At the rates messages are built (a state per event, telemetry on a mode change
and every 5 s, a truth per physics step) this is noise; the physics process, which
builds and sends the largest messages, got faster.
"""

from __future__ import annotations

import math
import numbers
import threading
from collections.abc import Iterable, Mapping
from types import MappingProxyType
from typing import Annotated, Any, ClassVar, Union, get_args, get_origin

import msgspec
from msgspec import Meta

from swarm.config.validate import locate, unwrap
from swarm.control.plan import MAX_BREAKPOINTS, advance, check_plan
from swarm.errors import MessageError

__all__ = [
    "DROP_INVALID",
    "DROP_STALE",
    "KINDS",
    "MAX_COUNT",
    "MAX_ID",
    "MAX_PAYLOAD",
    "POS_MAX",
    "SCHEMA_VERSION",
    "T_MAX",
    "VEL_MAX",
    "VERSIONS",
    "CameraFix",
    "ClockInfo",
    "Command",
    "Message",
    "RobotState",
    "Telemetry",
    "Truth",
    "decode",
]

SCHEMA_VERSION = 1
"""Value of the ``"v"`` field this build writes for a message without what version 2 added
(every ``clock``, ``camera`` and ``truth``; a state or command without a plan; a telemetry
without the safety counters)."""

VERSIONS = (1, 2)
"""Schema versions this build reads (``state``, ``cmd``, ``telemetry``: 1 and 2; every other
kind: 1)."""

MAX_PAYLOAD = 16 * 1024  # bytes
"""Largest payload :func:`decode` accepts and :meth:`encode` produces (16 KiB)."""

POS_MAX = 1.0e4  # m, bound of each position component
VEL_MAX = 50.0  # m/s, bound of each velocity component
T_MAX = 1.0e7  # s, bound of |simulation time|
MAX_ID = 65535  # largest robot id
MAX_COUNT = 2**63 - 1  # largest sequence number / counter
_FMAX = 1.0e300  # "finite" (angles, errors): anything a real computation produces
_STD_MAX = POS_MAX  # m, bound of a standard deviation
_EPOCH_MAX = 1.0e11  # s since 1970 (year ~5000)
_SPEED_MIN, _SPEED_MAX = 1.0e-6, 1.0e6  # simulated s per wall s
_MAX_NAME = 128  # characters of an obstacle name
_MAX_DROP_KEY = 64  # characters of a Telemetry.dropped key
_MAX_DROP_ENTRIES = 256
_MAX_ROBOTS = 4096  # Truth / CameraFix list bound (the payload limit binds first)

DROP_INVALID = "invalid"
"""DropCounter reason: the payload failed :func:`decode`."""
DROP_STALE = "stale"
"""DropCounter reason: :meth:`SeqGuard.accept` refused the sequence number."""


# ---------------------------------------------------------------------------
# constrained field types (msgspec checks them in C, on decode and on construction)
# ---------------------------------------------------------------------------

Id = Annotated[int, Meta(ge=0, le=MAX_ID)]
Count = Annotated[int, Meta(ge=0, le=MAX_COUNT)]
Mode = Annotated[int, Meta(ge=0, le=1)]
Time = Annotated[float, Meta(ge=-T_MAX, le=T_MAX)]
Finite = Annotated[float, Meta(ge=-_FMAX, le=_FMAX)]
NonNeg = Annotated[float, Meta(ge=0.0, le=_FMAX)]
Pos = Annotated[float, Meta(ge=-POS_MAX, le=POS_MAX)]
Vel = Annotated[float, Meta(ge=-VEL_MAX, le=VEL_MAX)]
Std = Annotated[float, Meta(ge=0.0, le=_STD_MAX)]
Pos3 = tuple[Pos, Pos, Pos]
Vel3 = tuple[Vel, Vel, Vel]
Std3 = tuple[Std, Std, Std]
Fin3 = tuple[Finite, Finite, Finite]
Near = tuple[Id, Pos, Pos, Pos]
PlanPoint = tuple[Time, Vel, Vel, Vel]
Name = Annotated[str, Meta(min_length=1, max_length=_MAX_NAME)]
DropKey = Annotated[str, Meta(min_length=1, max_length=_MAX_DROP_KEY)]
Vec3 = tuple[float, float, float]


# ---------------------------------------------------------------------------
# the base class: validation on construction, encode()
# ---------------------------------------------------------------------------

_local = threading.local()  # .trusted: msgspec itself is building the message


def _tname(x: object) -> str:
    return type(x).__name__


def _plain(x: Any) -> Any:
    """Constructor arguments as msgspec converts them: numpy arrays and scalars to
    lists and Python numbers, other integral / real numbers to int / float, mappings to
    dicts, other iterables (not strings) to lists. Anything else is left for msgspec to
    reject with a message naming the field."""
    t = type(x)
    if t is float or t is int or t is str:
        return x
    if t is tuple or t is list:
        for e in x:
            te = type(e)
            if te is not float and te is not int:
                return [_plain(e) for e in x]
        return x  # already plain numbers (the hot path)
    if isinstance(x, (bool, str, bytes, bytearray)) or x is None:
        return x
    tolist = getattr(x, "tolist", None)  # numpy arrays and scalars
    if callable(tolist):
        return tolist()
    if isinstance(x, Mapping):
        return {_plain(k): _plain(v) for k, v in x.items()}
    if isinstance(x, numbers.Integral):
        return int(x)
    if isinstance(x, numbers.Real):
        try:
            return float(x)
        except (OverflowError, ValueError, TypeError):
            return x
    if isinstance(x, Iterable):
        try:
            return [_plain(e) for e in x]
        except Exception:  # a broken iterable: msgspec rejects it by type
            return x
    return x


class _Message(msgspec.Struct, frozen=True, tag_field="k", forbid_unknown_fields=True):
    """Common behaviour: validation on construction, :meth:`encode`."""

    KIND: ClassVar[str]
    VERSION: ClassVar[int] = SCHEMA_VERSION  # the schema version this build writes
    ADDED: ClassVar[tuple[str, ...]] = ()  # fields VERSION added to version 1 (last ones)
    _PREFIX: ClassVar[bytes]  # map header (fields + 2) and the "v" entry
    _PREFIX_V1: ClassVar[bytes]  # the same for version 1 (without ADDED)
    _SKIP: ClassVar[int]  # bytes of msgspec's own map header (fields + 1)
    _NIL_TAIL: ClassVar[bytes]  # msgspec's encoding of the ADDED fields, all None
    _WIRESET: ClassVar[frozenset[str]]  # keys of the wire map but "v"
    _WIRESETS: ClassVar[Mapping[int, frozenset[str]]]  # the same per version read

    def __post_init__(self) -> None:
        if getattr(_local, "trusted", False):
            self._check_more()  # msgspec checked the fields; the cross-field rules
            return
        # Built by user code: msgspec's __init__ does not check, so convert the values
        # through the schema (as a decoder would) and keep the normalised result.
        given = msgspec.structs.astuple(self)
        values = {}
        for wire, x in zip(self.__struct_encode_fields__, given):
            t = type(x)
            values[wire] = x if t is float or t is int or t is str else _plain(x)
        checked = _convert(type(self), values)
        setter = msgspec.structs.force_setattr
        for name, old, new in zip(self.__struct_fields__, given,
                                  msgspec.structs.astuple(checked)):
            if new is not old:  # a rebuilt tuple, an int made float...
                setter(self, name, new)

    def _check_more(self) -> None:
        """Cross-field checks (none by default)."""

    def encode(self) -> bytes:
        """Serialise to a msgpack map ``{"v", "k", <fields>}``.

        Returns
        -------
        bytes
            At most :data:`MAX_PAYLOAD` bytes.

        Raises
        ------
        MessageError
            If the encoding is larger than :data:`MAX_PAYLOAD` (e.g. too many items in
            a list).
        """
        # msgspec writes {"k", <fields>}; the map gets one more entry, "v", in front.
        body = _ENCODER.encode(self)[self._SKIP:]
        if self.ADDED and body.endswith(self._NIL_TAIL):
            # the fields of VERSION absent (a message decoded from a version-1 peer):
            # the version-1 bytes, so that it re-encodes to what was received
            data = self._PREFIX_V1 + body[: len(body) - len(self._NIL_TAIL)]
        else:
            data = self._PREFIX + body
        if len(data) > MAX_PAYLOAD:
            raise MessageError(
                f"{self.KIND}: encoded size {len(data)} bytes exceeds MAX_PAYLOAD={MAX_PAYLOAD}"
            )
        return data


def _finish(cls: type[_Message]) -> None:
    """Attach the wire constants of a message class (once msgspec has built it)."""
    tag = cls.__struct_config__.tag
    names = cls.__struct_encode_fields__
    if not isinstance(tag, str) or {"v", "k"} & set(names):  # pragma: no cover
        raise RuntimeError(f"{cls.__name__}: needs a tag, and no wire name v / k: {names}")
    added = cls.ADDED
    if (cls.VERSION not in VERSIONS or (cls.VERSION > 1) != bool(added)
            or names[len(names) - len(added):] != added):  # pragma: no cover
        raise RuntimeError(f"{cls.__name__}: version {cls.VERSION} must add its last "
                           f"fields: {added}")
    cls.KIND = tag
    cls._PREFIX = _map_header(len(names) + 2) + b"\xa1v" + bytes([cls.VERSION])
    cls._PREFIX_V1 = _map_header(len(names) - len(added) + 2) + b"\xa1v" + bytes([1])
    cls._SKIP = len(_map_header(len(names) + 1))
    cls._NIL_TAIL = b"".join(_ENCODER.encode(f) + b"\xc0" for f in added)
    cls._WIRESET = frozenset(names) | {"k"}
    cls._WIRESETS = MappingProxyType({1: cls._WIRESET - set(added), cls.VERSION: cls._WIRESET})


def _map_header(n: int) -> bytes:
    """The msgpack header of a map of ``n`` entries (fixmap or map16)."""
    return bytes([0x80 | n]) if n < 16 else b"\xde" + n.to_bytes(2, "big")


def _enc_hook(obj: Any) -> Any:
    if isinstance(obj, MappingProxyType):
        return dict(obj)
    raise TypeError(f"cannot serialise {_tname(obj)}")


_ENCODER = msgspec.msgpack.Encoder(enc_hook=_enc_hook)
_DECODER = msgspec.msgpack.Decoder()  # untyped: the envelope is checked by hand first


def _convert(cls: type[_Message], values: dict[str, Any]) -> Any:
    """``msgspec.convert`` into ``cls``, with msgspec's error turned into MessageError."""
    before = getattr(_local, "trusted", False)
    _local.trusted = True
    try:
        return msgspec.convert(values, cls)
    except msgspec.ValidationError as exc:
        raise _field_error(cls, str(exc), values) from None
    finally:
        _local.trusted = before


# ---------------------------------------------------------------------------
# error messages: what was expected, what was found, which field
# ---------------------------------------------------------------------------

def _field_error(cls: type[_Message], text: str, values: Mapping[str, Any]) -> MessageError:
    loc = locate(cls, text, values)
    if not loc.path or loc.type is None:  # not about one field
        return MessageError(f"{cls.KIND}{loc.path}: {text}")
    if loc.key:
        return MessageError(f"{cls.KIND}{loc.path} key: {loc.what[:1].lower()}{loc.what[1:]}")
    return MessageError(f"{cls.KIND}{loc.path}: {_expected(loc.type, loc.value, loc.what)}")


def _expected(tp: Any, x: Any, fallback: str) -> str:
    """What ``tp`` expects and what ``x`` is, in the words of the old messages."""
    base, meta = unwrap(tp)
    lo, hi = (meta.ge, meta.le) if meta is not None else (None, None)
    if base is float:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            return f"expected a number, got {_tname(x)}"
        if not math.isfinite(x):
            return f"expected a finite number, got {x!r}"
        return f"expected {lo:g}..{hi:g}, got {x!r}"
    if base is int:
        if type(x) is not int:
            return f"expected an int, got {_tname(x)}"
        return f"expected {lo}..{hi}, got {x}"
    if base is str:
        if type(x) is not str:
            return f"expected a string, got {_tname(x)}"
        return f"expected 1..{meta.max_length if meta else '?'} characters, got {len(x)}"
    args = get_args(base)
    if get_origin(base) is tuple and args and args[-1] is not Ellipsis:
        what = {3: "3 numbers", 4: "(id, x, y, z)"}.get(len(args), f"{len(args)} items")
        if not isinstance(x, (list, tuple)):
            return f"expected {what}, got {_tname(x)}"
        return f"expected {what}, got {len(x)} items"
    if get_origin(base) in (tuple, dict):
        limit = meta.max_length if meta is not None else None
        what = "a map of str to int" if get_origin(base) is dict else "a list"
        if not isinstance(x, (dict if get_origin(base) is dict else (list, tuple))):
            return f"expected {what}, got {_tname(x)}"
        return f"expected {what} of at most {limit} items, got {len(x)}"
    return fallback[:1].lower() + fallback[1:]  # pragma: no cover - every field type is above


# ---------------------------------------------------------------------------
# message classes
# ---------------------------------------------------------------------------

def _check_plan_field(msg: Any, kind: str) -> None:
    """A ``plan`` after the message's ``t``, in time order; an empty one is None (the
    version-1 message: no changes planned)."""
    if msg.plan is not None:
        try:
            check_plan(msg.t, msg.plan)
        except ValueError as exc:
            raise MessageError(f"{kind}.plan: {exc}") from None
        if not msg.plan:
            msgspec.structs.force_setattr(msg, "plan", None)


class RobotState(_Message, frozen=True, tag="state"):
    """A robot's (or the leader's) broadcast state, published at its trigger events.

    Attributes
    ----------
    id : int
        Robot id, 0..65535 (the leader's id in the scenario).
    seq : int
        Per-publisher sequence number, increasing.
    t : float
        Simulation time (s) at which ``p`` holds.
    p : tuple of 3 float
        Position (m).
    u : tuple of 3 float
        Commanded velocity (m/s); a child extrapolates ``p + u (t' - t)``.
    A, B : float
        Cumulative desired azimuth / elevation of the robot's incoming link (rad);
        0 for the leader.
    mode : int
        0 cruise, 1 avoidance.
    events : int
        Number of communication events so far.
    plan : tuple of (t, vx, vy, vz) or None
        The sender's planned velocity changes after ``t`` (docs/PREDICTIVE.md §11): at
        most ``MAX_BREAKPOINTS``, times strictly increasing and after ``t``. Version 2;
        None (or empty) is written as version 1, the bytes of earlier builds, and a
        version-1 state decodes with None (a receiver extrapolates ``u`` alone).

    Examples
    --------
    >>> s = RobotState(id=1, seq=0, t=0.5, p=(1, 2, 0), u=(0.1, 0, 0), A=0, B=0,
    ...                mode=0, events=1)
    >>> s.p, len(s.encode())
    ((1.0, 2.0, 0.0), 128)
    >>> decode(s.encode(), "state") == s
    True
    >>> s2 = msgspec.structs.replace(s, plan=[(2.5, 0.0, 0.1, 0.0)])
    >>> s2.plan, len(s2.encode()), decode(s2.encode(), "state") == s2
    (((2.5, 0.0, 0.1, 0.0),), 171, True)
    """

    VERSION: ClassVar[int] = 2
    ADDED: ClassVar[tuple[str, ...]] = ("plan",)

    id: Id
    seq: Count
    t: Time
    p: Pos3
    u: Vel3
    A: Finite
    B: Finite
    mode: Mode
    events: Count
    plan: Annotated[tuple[PlanPoint, ...], Meta(max_length=MAX_BREAKPOINTS)] | None = None

    def _check_more(self) -> None:
        _check_plan_field(self, "state")

    def position_at(self, t: float) -> tuple[float, float, float]:
        """Where the state puts its sender at ``t``: ``p`` moved by ``u`` and the plan
        (:func:`swarm.control.plan.advance`), m."""
        return advance(self.t, self.p, self.u, self.plan or (), t)


class Command(_Message, frozen=True, tag="cmd"):
    """A robot's commanded velocity, published when its control changes.

    Attributes
    ----------
    id, seq : int
        Robot id and sequence number.
    t : float
        Simulation time (s) from which ``u`` applies.
    u : tuple of 3 float
        Commanded velocity (m/s).
    plan : tuple of (t, ux, uy, uz) or None
        The command's planned changes after ``t`` (docs/PREDICTIVE.md §11): the
        actuators switch to each ``(ux, uy, uz)`` at its time without another message.
        Version 2, under the same rules as :attr:`RobotState.plan`.
    """

    VERSION: ClassVar[int] = 2
    ADDED: ClassVar[tuple[str, ...]] = ("plan",)

    id: Id
    seq: Count
    t: Time
    u: Vel3
    plan: Annotated[tuple[PlanPoint, ...], Meta(max_length=MAX_BREAKPOINTS)] | None = None

    def _check_more(self) -> None:
        _check_plan_field(self, "cmd")


class CameraFix(_Message, frozen=True, tag="camera"):
    """The overhead camera's fix of one robot, every frame.

    Attributes
    ----------
    id, seq : int
        Robot id and per-camera sequence number.
    t : float
        Simulation time (s) of the frame.
    p : tuple of 3 float
        Measured position (m).
    std : tuple of 3 float
        Standard deviation of each component of ``p`` (m), >= 0.
    near : tuple of (int, float, float, float)
        ``(id, x, y, z)`` of every robot the robot would perceive within its sensing
        radius (m).
    obstacles : tuple of str
        Names of the scenario obstacles within the sensing radius.
    """

    id: Id
    seq: Count
    t: Time
    p: Pos3
    std: Std3
    near: Annotated[tuple[Near, ...], Meta(max_length=_MAX_ROBOTS)] = ()
    obstacles: Annotated[tuple[Name, ...], Meta(max_length=_MAX_ROBOTS)] = ()


class Truth(_Message, frozen=True, tag="truth"):
    """Physics' ground truth, every physics step.

    Attributes
    ----------
    seq : int
        Step sequence number.
    t : float
        Simulation time (s).
    ids : tuple of int
        Robot ids, unique; ``p[i]`` and ``v[i]`` belong to ``ids[i]``.
    p : tuple of (3 float)
        Positions (m), same length as ``ids``.
    v : tuple of (3 float)
        Velocities (m/s), same length as ``ids``. On the wire this field is named
        ``"vel"``, because ``"v"`` is the schema version of every message.
    contacts : int
        Number of robot-robot and robot-obstacle contacts so far.
    min_clearance : float
        Smallest clearance between bodies (m), ``|.| <= POS_MAX`` (send POS_MAX when
        there is no pair).
    """

    seq: Count
    t: Time
    ids: Annotated[tuple[Id, ...], Meta(max_length=_MAX_ROBOTS)]
    p: Annotated[tuple[Pos3, ...], Meta(max_length=_MAX_ROBOTS)]
    v: Annotated[tuple[Vel3, ...], Meta(max_length=_MAX_ROBOTS)] = msgspec.field(name="vel")
    contacts: Count = msgspec.field()
    min_clearance: Pos = msgspec.field()

    def _check_more(self) -> None:
        n = len(self.ids)
        if len(self.p) != n or len(self.v) != n:
            raise MessageError(
                f"truth: expected as many p and v as ids ({n}), got {len(self.p)} and {len(self.v)}"
            )
        if len(set(self.ids)) != n:
            raise MessageError(f"truth.ids: expected unique ids, got {list(self.ids)}")


class Telemetry(_Message, frozen=True, tag="telemetry"):
    """A robot's low-rate diagnostics: on a mode change, on a new infeasible solve and
    every 5 s (:mod:`swarm.net.telemetry`). Schema version 2.

    Version 2 adds the safety filter's counters (``safety_interventions``,
    ``safety_infeasible``, docs/SAFETY.md §3) as the last two fields. A version-1
    telemetry (a robot of an earlier build, a recording made before) is still accepted:
    it decodes with both fields ``None`` (not reported, which is not 0) and re-encodes
    to its version-1 bytes; a message built without them is written as version 1. A
    version-2 one carries both, as integers (``nil`` there is rejected). Builds before
    version 2 drop a version-2 telemetry as ``telemetry.invalid`` (unsupported
    version); every other kind is unchanged, at version 1.

    Attributes
    ----------
    id, seq : int
        Robot id and sequence number.
    t : float
        Simulation time (s).
    mode : int
        0 cruise, 1 avoidance.
    ticks, events, avoidance_ticks, updates, state_msgs, cmd_msgs : int
        Counters since start: control ticks, communication events, ticks spent in
        avoidance, control updates (events + avoidance ticks, docs/MATH.md §9), states
        and commands sent.
    err : float
        Link error (m), >= 0.
    link : tuple of 3 float
        Actual link (alpha rad, beta rad, d m), d >= 0.
    link_d : tuple of 3 float
        Desired link after pendulum adaptation (alpha_d, beta_d, d_d), d_d >= 0.
    p_hat : tuple of 3 float
        Kalman estimate of the robot's position (m).
    p_des : tuple of 3 float
        Desired position (m).
    kf_std : float
        Standard deviation of the estimate (m), >= 0.
    dropped : mapping of str to int
        Dropped messages per ``"<class>.<reason>"`` (:meth:`DropCounter.as_dict`);
        stored read-only.
    missed_ticks : int
        Control ticks that started late.
    last_event_t : float
        Simulation time (s) of the last communication event.
    safety_interventions, safety_infeasible : int or None
        Ticks since start at which the safety filter changed the command, and those at
        which no safe command existed (the safest stop was actuated); both None in a
        version-1 message, both integers in a version-2 one.
    """

    VERSION: ClassVar[int] = 2
    ADDED: ClassVar[tuple[str, ...]] = ("safety_interventions", "safety_infeasible")

    id: Id
    seq: Count
    t: Time
    mode: Mode
    ticks: Count
    events: Count
    avoidance_ticks: Count
    updates: Count
    state_msgs: Count
    cmd_msgs: Count
    err: NonNeg
    link: Fin3
    link_d: Fin3
    p_hat: Pos3
    p_des: Pos3
    kf_std: NonNeg
    dropped: Annotated[Mapping[DropKey, Count], Meta(max_length=_MAX_DROP_ENTRIES)] = (
        msgspec.field(default_factory=dict))
    missed_ticks: Count = 0
    last_event_t: Time = 0.0
    safety_interventions: Count | None = None
    safety_infeasible: Count | None = None

    def _check_more(self) -> None:
        if (self.safety_interventions is None) != (self.safety_infeasible is None):
            raise MessageError("telemetry.safety_infeasible: expected both safety counters "
                               "or neither (version 1), got one")
        for attr in ("link", "link_d"):
            d = getattr(self, attr)[2]
            if d < 0.0:
                raise MessageError(f"telemetry.{attr}[2]: expected a distance >= 0, got {d!r}")
        if type(self.dropped) is not MappingProxyType:
            msgspec.structs.force_setattr(self, "dropped", MappingProxyType(dict(self.dropped)))


class ClockInfo(_Message, frozen=True, tag="clock"):
    """The shared clock: simulation time ``t = (time.time() - epoch) * speed``.

    Attributes
    ----------
    epoch : float
        Wall time (s since 1970) of simulation time 0, 0..1e11.
    speed : float
        Simulated seconds per wall second, 1e-6..1e6.
    """

    epoch: Annotated[float, Meta(ge=0.0, le=_EPOCH_MAX)]
    speed: Annotated[float, Meta(ge=_SPEED_MIN, le=_SPEED_MAX)]


Message = Union[RobotState, Command, CameraFix, Truth, Telemetry, ClockInfo]  # noqa: UP007

for _cls in (RobotState, Command, CameraFix, Truth, Telemetry, ClockInfo):
    _finish(_cls)

KINDS: Mapping[str, type[_Message]] = MappingProxyType({
    cls.KIND: cls for cls in (RobotState, Command, CameraFix, Truth, Telemetry, ClockInfo)
})
"""Message class of each kind ``"k"``."""


# ---------------------------------------------------------------------------
# decoding
# ---------------------------------------------------------------------------

def decode(payload: Any, expected_kind: str | None = None) -> Message:
    """Validate a payload and return its message.

    Parameters
    ----------
    payload : bytes, bytearray, memoryview, or an object with ``to_bytes()``
        The sample payload (a ``zenoh.ZBytes`` is accepted as is).
    expected_kind : str, optional
        If given, the payload must be of this kind (``"state"``, ``"cmd"``...).

    Returns
    -------
    Message
        A validated, frozen message.

    Raises
    ------
    MessageError
        For any invalid payload, and nothing else, whatever the bytes; also when
        ``expected_kind`` is not a known kind.

    Examples
    --------
    >>> decode(ClockInfo(epoch=1.7e9, speed=2.0).encode())
    ClockInfo(epoch=1700000000.0, speed=2.0)
    >>> decode(b"\\x81\\xa1v\\x03")
    Traceback (most recent call last):
    ...
    swarm.errors.MessageError: unsupported schema version 3 (expected 1 or 2)
    """
    if expected_kind is not None and expected_kind not in KINDS:
        raise MessageError(f"expected_kind: expected one of {sorted(KINDS)}, got {expected_kind!r}")
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        to_bytes = getattr(payload, "to_bytes", None)
        if to_bytes is None:
            raise MessageError(f"expected a bytes payload, got {_tname(payload)}")
        try:
            payload = to_bytes()
        except Exception as exc:
            raise MessageError(f"payload.to_bytes() failed: {exc}") from None
        if not isinstance(payload, (bytes, bytearray, memoryview)):
            raise MessageError(f"payload.to_bytes() returned {_tname(payload)}, not bytes")
    size = payload.nbytes if isinstance(payload, memoryview) else len(payload)
    if size > MAX_PAYLOAD:
        raise MessageError(f"payload of {size} bytes exceeds MAX_PAYLOAD={MAX_PAYLOAD}")
    if size == 0:
        raise MessageError("empty payload")
    try:
        obj = _DECODER.decode(payload)
    except Exception as exc:  # DecodeError (malformed, truncated, trailing), recursion...
        raise MessageError(f"invalid msgpack ({_tname(exc)}: {exc})") from None
    if type(obj) is not dict:
        raise MessageError(f"expected a msgpack map, got {_tname(obj)}")
    version = obj.pop("v", None)
    if type(version) is not int or version not in VERSIONS:
        raise MessageError(f"unsupported schema version {version!r} (expected "
                           f"{' or '.join(map(str, VERSIONS))})")
    kind = obj.get("k")
    cls = KINDS.get(kind) if type(kind) is str else None
    if cls is None:
        raise MessageError(f"unknown kind {kind!r} (expected one of {sorted(KINDS)})")
    if expected_kind is not None and kind != expected_kind:
        raise MessageError(f"expected kind {expected_kind!r}, got {kind!r}")
    wireset = cls._WIRESETS.get(version)
    if wireset is None:
        raise MessageError(f"{kind}: unsupported schema version {version} (expected "
                           f"{' or '.join(map(str, sorted(cls._WIRESETS)))})")
    if obj.keys() != wireset:  # every field present (defaults are not used on the wire)
        missing = sorted(wireset - obj.keys())
        extra = sorted(map(repr, obj.keys() - wireset))
        raise MessageError(f"{kind}: missing fields {missing}, unexpected fields {extra}")
    if version > 1:
        for name in cls.ADDED:  # present in this version: a value, not "not reported"
            if obj[name] is None:
                what = "a list" if name == "plan" else "an int"
                raise MessageError(f"{kind}.{name}: expected {what} (version {version}), "
                                   f"got NoneType")
    try:
        return _convert(cls, obj)
    except MessageError:
        raise
    except Exception as exc:  # defensive: validation should have caught everything
        raise MessageError(f"{kind}: {_tname(exc)}: {exc}") from None
