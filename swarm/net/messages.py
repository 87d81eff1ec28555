"""The versioned msgpack wire schemas of the swarm, defined once.

Every message is a msgpack map carrying the schema version ``"v"``
(:data:`SCHEMA_VERSION`) and its kind ``"k"``, then the fields of one of the frozen
dataclasses below, under their attribute names:

=========== ========= ================================================================
class       ``k``     fields
=========== ========= ================================================================
RobotState  state     id, seq, t, p(3), u(3), A, B, mode, events
Command     cmd       id, seq, t, u(3)
CameraFix   camera    id, seq, t, p(3), std(3), near[(id, x, y, z)], obstacles[str]
Truth       truth     seq, t, ids[int], p[(3)], v[(3)] (wire name ``"vel"``: ``"v"`` is
                      the version), contacts, min_clearance
Telemetry   telemetry id, seq, t, mode, ticks, events, avoidance_ticks, updates,
                      state_msgs, cmd_msgs, err, link(3), link_d(3), p_hat(3), p_des(3),
                      kf_std, dropped{str: int}, missed_ticks, last_event_t
ClockInfo   clock     epoch, speed
=========== ========= ================================================================

Vectors travel as msgpack arrays of float64 and are tuples of ``float`` in Python
(numpy arrays and ints are accepted by the constructors and converted).

Validation happens in the constructors, so a sender cannot build (or encode) what a
receiver would reject, and :func:`decode` is the same validation applied to the bytes:
whatever the payload (truncated msgpack, wrong types, missing or extra fields, NaN or
infinite numbers, out-of-range values, more than :data:`MAX_PAYLOAD` bytes, an unknown
version or kind), it raises :class:`swarm.errors.MessageError` and nothing else.

Ranges (SI units): position components ``|x| <= POS_MAX`` (1e4 m), velocity components
``|u| <= VEL_MAX`` (50 m/s), ids ``0..MAX_ID`` (65535), ``0 <= seq <= MAX_COUNT``,
times ``|t| <= T_MAX`` (1e7 s), standard deviations ``>= 0``, angles finite, counters
``>= 0``, ``mode`` in {0 cruise, 1 avoidance}.

Receivers pair :func:`decode` with a :class:`DropCounter` (what was dropped, why) and a
:class:`SeqGuard` (drop duplicates and reordered samples per publisher).

Notes
-----
Cost on the hot path, measured on the development machine (2 cores, CPython 3.11.7,
msgpack 1.1 C extension, ``timeit`` best of 3 x 100 000; ±30 % with other processes
running), for a :class:`RobotState` of plain floats:

- construction (validation included): ≈ 5 µs (≈ 11 µs from numpy arrays);
- ``encode()``: ≈ 2.6 µs, 130 bytes;
- ``decode()``: ≈ 10 µs (of which msgpack ``unpackb`` ≈ 3 µs);
- construct + encode + decode: ≈ 19 µs (bare ``packb`` + ``unpackb`` of the same map:
  ≈ 5 µs). ``tests/test_messages.py::test_encode_decode_cost_is_small`` prints it.

A :class:`Truth` of 30 robots (1.8 kB) decodes in ≈ 90 µs. Valid, already-normalised
values take one generated boolean expression (``_fast_ok``); anything else goes through
per-field checkers, which convert and name the failing field.
"""

from __future__ import annotations

import math
import numbers
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, ClassVar, Union

import msgpack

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
"""Value of the ``"v"`` field this build writes and the only one it reads."""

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

DROP_INVALID = "invalid"
"""DropCounter reason: the payload failed :func:`decode`."""
DROP_STALE = "stale"
"""DropCounter reason: :meth:`SeqGuard.accept` refused the sequence number."""

_Check = Callable[[Any, str], Any]


# ---------------------------------------------------------------------------
# field checkers: check(value, name) -> normalised value, or raise MessageError
# ---------------------------------------------------------------------------

def _tname(x: object) -> str:
    return type(x).__name__


def _as_int(x: Any, name: str) -> int:
    # Slow path: numpy integers and other Integral types (never bool).
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise MessageError(f"{name}: expected an int, got {_tname(x)}")
    return int(x)


def _as_float(x: Any, name: str) -> float:
    # Slow path: ints, numpy floats, other Real types (never bool).
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise MessageError(f"{name}: expected a number, got {_tname(x)}")
    try:
        return float(x)
    except (OverflowError, ValueError, TypeError):
        raise MessageError(f"{name}: number out of range: {x!r}") from None


def _int_check(lo: int, hi: int) -> _Check:
    def check(x: Any, name: str) -> int:
        if type(x) is not int:
            x = _as_int(x, name)
        if not lo <= x <= hi:
            raise MessageError(f"{name}: expected {lo}..{hi}, got {x}")
        return x

    check.fast = f"(type({{v}}) is int and {lo!r} <= {{v}} <= {hi!r})"  # type: ignore[attr-defined]
    return check


def _range_error(name: str, x: float, lo: float, hi: float) -> MessageError:
    if not math.isfinite(x):
        return MessageError(f"{name}: expected a finite number, got {x!r}")
    return MessageError(f"{name}: expected {lo:g}..{hi:g}, got {x!r}")


def _float_check(lo: float, hi: float) -> _Check:
    def check(x: Any, name: str) -> float:
        if type(x) is not float:
            x = _as_float(x, name)
        if not lo <= x <= hi:  # also false for NaN
            raise _range_error(name, x, lo, hi)
        return x

    check.fast = f"(type({{v}}) is float and {lo!r} <= {{v}} <= {hi!r})"  # type: ignore[attr-defined]
    return check


def _as_tuple(x: Any, name: str, what: str) -> tuple[Any, ...]:
    if type(x) is tuple:
        return x
    if isinstance(x, (str, bytes, bytearray, Mapping)) or not isinstance(x, Iterable):
        raise MessageError(f"{name}: expected {what}, got {_tname(x)}")
    try:
        tolist = getattr(x, "tolist", None)  # numpy arrays: fast, and plain floats
        return tuple(tolist() if callable(tolist) else x)
    except Exception as exc:  # a broken iterable
        raise MessageError(f"{name}: expected {what}, got {_tname(x)} ({exc})") from None


def _vec3_check(lo: float, hi: float) -> _Check:
    one = _float_check(lo, hi)

    def check(x: Any, name: str) -> tuple[float, float, float]:
        x = _as_tuple(x, name, "3 numbers")
        if len(x) != 3:
            raise MessageError(f"{name}: expected 3 numbers, got {len(x)}")
        a, b, c = x
        if (type(a) is float and type(b) is float and type(c) is float
                and lo <= a <= hi and lo <= b <= hi and lo <= c <= hi):
            return x  # fast path: already a tuple of valid floats
        return (one(a, f"{name}[0]"), one(b, f"{name}[1]"), one(c, f"{name}[2]"))

    elem = " and ".join(
        f"type({{v}}[{i}]) is float and {lo!r} <= {{v}}[{i}] <= {hi!r}" for i in range(3)
    )
    check.fast = f"(type({{v}}) is tuple and len({{v}}) == 3 and {elem})"  # type: ignore[attr-defined]
    return check


def _seq_check(item: _Check, max_len: int, what: str) -> _Check:
    def check(x: Any, name: str) -> tuple[Any, ...]:
        x = _as_tuple(x, name, f"a list of {what}")
        if len(x) > max_len:
            raise MessageError(f"{name}: expected at most {max_len} items, got {len(x)}")
        return tuple([item(e, f"{name}[{i}]") for i, e in enumerate(x)])

    return check


def _str_check(max_len: int) -> _Check:
    def check(x: Any, name: str) -> str:
        if type(x) is not str:
            raise MessageError(f"{name}: expected a string, got {_tname(x)}")
        if not 0 < len(x) <= max_len:
            raise MessageError(f"{name}: expected 1..{max_len} characters, got {len(x)}")
        return x

    return check


_id = _int_check(0, MAX_ID)
_count = _int_check(0, MAX_COUNT)
_mode = _int_check(0, 1)
_time = _float_check(-T_MAX, T_MAX)
_finite = _float_check(-_FMAX, _FMAX)
_nonneg = _float_check(0.0, _FMAX)
_pos3 = _vec3_check(-POS_MAX, POS_MAX)
_vel3 = _vec3_check(-VEL_MAX, VEL_MAX)
_std3 = _vec3_check(0.0, _STD_MAX)
_fin3 = _vec3_check(-_FMAX, _FMAX)
_pos1 = _float_check(-POS_MAX, POS_MAX)


def _near_item(x: Any, name: str) -> tuple[int, float, float, float]:
    x = _as_tuple(x, name, "(id, x, y, z)")
    if len(x) != 4:
        raise MessageError(f"{name}: expected (id, x, y, z), got {len(x)} items")
    return (_id(x[0], f"{name}.id"), _pos1(x[1], f"{name}.x"),
            _pos1(x[2], f"{name}.y"), _pos1(x[3], f"{name}.z"))


def _dropped(x: Any, name: str) -> Mapping[str, int]:
    if not isinstance(x, Mapping):
        raise MessageError(f"{name}: expected a map of str to int, got {_tname(x)}")
    if len(x) > _MAX_DROP_ENTRIES:
        raise MessageError(f"{name}: expected at most {_MAX_DROP_ENTRIES} entries, got {len(x)}")
    key = _str_check(_MAX_DROP_KEY)
    out = {key(k, f"{name} key"): _count(v, f"{name}[{k!r}]") for k, v in x.items()}
    return MappingProxyType(out)


_MAX_ROBOTS = 4096  # Truth / CameraFix list bound (the payload limit binds first)


# ---------------------------------------------------------------------------
# message classes
# ---------------------------------------------------------------------------

class _Message:
    """Common behaviour: validation on construction, :meth:`encode`."""

    __slots__ = ()
    KIND: ClassVar[str]
    _SPEC: ClassVar[tuple[tuple[str, str, _Check], ...]]  # (attribute, "kind.attr", check)
    _WIRESET: ClassVar[frozenset[str]]  # field names on the wire
    _FROM_WIRE: ClassVar[dict[str, str] | None]  # wire name -> attribute, where they differ

    def __post_init__(self) -> None:
        if self._fast_ok():
            return
        setter = object.__setattr__
        for attr, qual, check in self._SPEC:
            value = getattr(self, attr)
            checked = check(value, qual)
            if checked is not value:
                setter(self, attr, checked)
        self._check_more()

    def _fast_ok(self) -> bool:
        """True if every field is already valid and normalised (generated by _finish)."""
        return False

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
        data = _packer().pack(self._to_map())
        if len(data) > MAX_PAYLOAD:
            raise MessageError(
                f"{self.KIND}: encoded size {len(data)} bytes exceeds MAX_PAYLOAD={MAX_PAYLOAD}"
            )
        return data

    def _to_map(self) -> dict[str, Any]:
        """``{"v", "k", <fields>}`` (generated by _finish)."""
        raise NotImplementedError


def _pack_default(obj: Any) -> Any:
    if isinstance(obj, MappingProxyType):
        return dict(obj)
    raise TypeError(f"cannot serialise {_tname(obj)}")


_local = threading.local()


def _packer() -> msgpack.Packer:
    # One Packer per thread (a Packer is not thread-safe; packb builds one per call).
    try:
        return _local.packer
    except AttributeError:
        _local.packer = msgpack.Packer(use_bin_type=True, default=_pack_default)
        return _local.packer


def _finish(
    cls: type[_Message], kind: str, checks: dict[str, _Check], wire: dict[str, str] | None = None
) -> None:
    """Attach the schema to a message class.

    ``checks`` maps each attribute to its checker; ``wire`` renames attributes on the
    wire where an attribute would collide with ``"v"`` / ``"k"`` (``Truth.v``).
    """
    names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
    if sorted(names) != sorted(checks):
        raise RuntimeError(f"{cls.__name__}: checks {sorted(checks)} != fields {sorted(names)}")
    wire = wire or {}
    wire_names = [wire.get(n, n) for n in names]
    if {"v", "k"} & set(wire_names) or len(set(wire_names)) != len(names):
        raise RuntimeError(f"{cls.__name__}: wire names {wire_names} collide")
    cls.KIND = kind
    cls._SPEC = tuple((n, f"{kind}.{n}", checks[n]) for n in names)
    cls._WIRESET = frozenset(wire_names)
    cls._FROM_WIRE = {w: n for n, w in zip(names, wire_names) if w != n} or None
    # Generated code, as dataclasses generate __init__: _to_map builds the wire map in
    # one dict display; _fast_ok, when every field has a one-line test (ints, floats,
    # 3-vectors) and there is no cross-field check, accepts already-normalised values
    # in one boolean expression. Anything else takes the slow path, which normalises
    # and names the failing field.
    items = ", ".join(f"{w!r}: self.{n}" for n, w in zip(names, wire_names))
    code = f"def _to_map(self):\n    return {{'v': {SCHEMA_VERSION}, 'k': {kind!r}, {items}}}\n"
    templates = [getattr(checks[n], "fast", None) for n in names]
    if all(templates) and cls._check_more is _Message._check_more:
        body = " and ".join(t.format(v=f"self.{n}") for t, n in zip(templates, names))
        code += f"def _fast_ok(self):\n    return {body}\n"
    namespace: dict[str, Any] = {}
    exec(code, {}, namespace)  # trusted: built from the field names and bounds above
    for name, func in namespace.items():
        func.__qualname__ = f"{cls.__name__}.{name}"
        setattr(cls, name, func)


Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class RobotState(_Message):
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
    """

    id: int
    seq: int
    t: float
    p: Vec3
    u: Vec3
    A: float
    B: float
    mode: int
    events: int


_finish(RobotState, "state", {
    "id": _id, "seq": _count, "t": _time, "p": _pos3, "u": _vel3,
    "A": _finite, "B": _finite, "mode": _mode, "events": _count,
})


@dataclass(frozen=True, slots=True)
class Command(_Message):
    """A robot's commanded velocity, published when its control changes.

    Attributes
    ----------
    id, seq : int
        Robot id and sequence number.
    t : float
        Simulation time (s) from which ``u`` applies.
    u : tuple of 3 float
        Commanded velocity (m/s).
    """

    id: int
    seq: int
    t: float
    u: Vec3


_finish(Command, "cmd", {"id": _id, "seq": _count, "t": _time, "u": _vel3})


@dataclass(frozen=True, slots=True)
class CameraFix(_Message):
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

    id: int
    seq: int
    t: float
    p: Vec3
    std: Vec3
    near: tuple[tuple[int, float, float, float], ...] = ()
    obstacles: tuple[str, ...] = ()


_finish(CameraFix, "camera", {
    "id": _id, "seq": _count, "t": _time, "p": _pos3, "std": _std3,
    "near": _seq_check(_near_item, _MAX_ROBOTS, "(id, x, y, z)"),
    "obstacles": _seq_check(_str_check(_MAX_NAME), _MAX_ROBOTS, "names"),
})


@dataclass(frozen=True, slots=True)
class Truth(_Message):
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

    seq: int
    t: float
    ids: tuple[int, ...]
    p: tuple[Vec3, ...]
    v: tuple[Vec3, ...]
    contacts: int
    min_clearance: float

    def _check_more(self) -> None:
        n = len(self.ids)
        if len(self.p) != n or len(self.v) != n:
            raise MessageError(
                f"truth: expected as many p and v as ids ({n}), got {len(self.p)} and {len(self.v)}"
            )
        if len(set(self.ids)) != n:
            raise MessageError(f"truth.ids: expected unique ids, got {list(self.ids)}")


_finish(Truth, "truth", {
    "seq": _count, "t": _time,
    "ids": _seq_check(_id, _MAX_ROBOTS, "ids"),
    "p": _seq_check(_pos3, _MAX_ROBOTS, "positions"),
    "v": _seq_check(_vel3, _MAX_ROBOTS, "velocities"),
    "contacts": _count, "min_clearance": _pos1,
}, wire={"v": "vel"})


@dataclass(frozen=True, slots=True)
class Telemetry(_Message):
    """A robot's low-rate diagnostics (5 Hz).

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
        avoidance, control updates (events + avoidance ticks, SPEC §9), states and
        commands sent.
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
    safety_interventions, safety_infeasible : int
        Ticks the safety filter changed the command, and those without any safe command
        (docs/SAFETY.md).
    """

    id: int
    seq: int
    t: float
    mode: int
    ticks: int
    events: int
    avoidance_ticks: int
    updates: int
    state_msgs: int
    cmd_msgs: int
    err: float
    link: Vec3
    link_d: Vec3
    p_hat: Vec3
    p_des: Vec3
    kf_std: float
    dropped: Mapping[str, int] = field(default_factory=dict)
    missed_ticks: int = 0
    last_event_t: float = 0.0
    safety_interventions: int = 0
    safety_infeasible: int = 0

    def _check_more(self) -> None:
        for attr in ("link", "link_d"):
            d = getattr(self, attr)[2]
            if d < 0.0:
                raise MessageError(f"telemetry.{attr}[2]: expected a distance >= 0, got {d!r}")


_finish(Telemetry, "telemetry", {
    "id": _id, "seq": _count, "t": _time, "mode": _mode,
    "ticks": _count, "events": _count, "avoidance_ticks": _count, "updates": _count,
    "state_msgs": _count, "cmd_msgs": _count, "err": _nonneg,
    "link": _fin3, "link_d": _fin3, "p_hat": _pos3, "p_des": _pos3,
    "kf_std": _nonneg, "dropped": _dropped, "missed_ticks": _count, "last_event_t": _time,
    "safety_interventions": _count, "safety_infeasible": _count,
})


@dataclass(frozen=True, slots=True)
class ClockInfo(_Message):
    """The shared clock: simulation time ``t = (time.time() - epoch) * speed``.

    Attributes
    ----------
    epoch : float
        Wall time (s since 1970) of simulation time 0, 0..1e11.
    speed : float
        Simulated seconds per wall second, 1e-6..1e6.
    """

    epoch: float
    speed: float


_finish(ClockInfo, "clock", {
    "epoch": _float_check(0.0, _EPOCH_MAX),
    "speed": _float_check(_SPEED_MIN, _SPEED_MAX),
})


Message = Union[RobotState, Command, CameraFix, Truth, Telemetry, ClockInfo]  # noqa: UP007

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
        obj = msgpack.unpackb(payload, raw=False, use_list=False, strict_map_key=True)
    except Exception as exc:  # ExtraData, FormatError, StackError, ValueError, Unicode...
        raise MessageError(f"invalid msgpack ({_tname(exc)}: {exc})") from None
    if type(obj) is not dict:
        raise MessageError(f"expected a msgpack map, got {_tname(obj)}")
    version = obj.pop("v", None)
    if type(version) is not int or version != SCHEMA_VERSION:
        raise MessageError(f"unsupported schema version {version!r} (expected {SCHEMA_VERSION})")
    kind = obj.pop("k", None)
    cls = KINDS.get(kind) if type(kind) is str else None
    if cls is None:
        raise MessageError(f"unknown kind {kind!r} (expected one of {sorted(KINDS)})")
    if expected_kind is not None and kind != expected_kind:
        raise MessageError(f"expected kind {expected_kind!r}, got {kind!r}")
    if obj.keys() != cls._WIRESET:
        missing = sorted(cls._WIRESET - obj.keys())
        extra = sorted(map(repr, obj.keys() - cls._WIRESET))
        raise MessageError(f"{kind}: missing fields {missing}, unexpected fields {extra}")
    if cls._FROM_WIRE:
        obj = {cls._FROM_WIRE.get(w, w): value for w, value in obj.items()}
    try:
        return cls(**obj)  # type: ignore[return-value]
    except MessageError:
        raise
    except Exception as exc:  # defensive: validation should have caught everything
        raise MessageError(f"{kind}: {_tname(exc)}: {exc}") from None
