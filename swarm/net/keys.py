"""The Zenoh key space of a swarm (docs/ARCHITECTURE.md, "Key space").

Everything a swarm publishes lives under ``swarm/<ns>/`` so that two swarms can share
one router:

- ``swarm/<ns>/robot/<id>/state``: class ``state``, payload ``RobotState``
- ``swarm/<ns>/robot/<id>/cmd``: class ``cmd``, payload ``Command``
- ``swarm/<ns>/robot/<id>/telemetry``: class ``telemetry``, payload ``Telemetry``
- ``swarm/<ns>/camera/<id>``: class ``camera``, payload ``CameraFix``
- ``swarm/<ns>/sim/truth``: class ``truth``, payload ``Truth``
- ``swarm/<ns>/sim/clock``: class ``clock``, a queryable answering ``ClockInfo``
- ``swarm/<ns>/alive/<role>/<id>``: class ``alive``, liveliness tokens

(payload schemas in :mod:`swarm.net.messages`).

Every builder validates its arguments and raises :class:`swarm.errors.ConfigError`.
The robot-keyed builders also accept the wildcard :data:`ANY` (``"*"``) in place of an
id, e.g. ``state_key(ns, ANY)`` is ``swarm/<ns>/robot/*/state``, for subscribers.

:func:`parse` is the inverse: it never raises, and classifies any key it does not
recognise as ``"other"``.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Literal, NamedTuple

from swarm.errors import ConfigError

__all__ = [
    "ANY",
    "CLASSES",
    "DATA_CLASSES",
    "MAX_ROBOT_ID",
    "PREFIX",
    "KeyClass",
    "KeyInfo",
    "alive_key",
    "all_keys",
    "camera_key",
    "classify",
    "clock_key",
    "cmd_key",
    "parse",
    "state_key",
    "telemetry_key",
    "truth_key",
    "validate_ns",
]

PREFIX = "swarm"
"""First chunk of every key of the swarm runtime."""

ANY = "*"
"""Wildcard accepted in place of a robot id (or an alive role / id) by the builders."""

MAX_ROBOT_ID = 65535
"""Largest robot id (ids are 0..65535, as in :mod:`swarm.net.messages`)."""

KeyClass = Literal["state", "cmd", "telemetry", "camera", "truth", "clock", "alive", "other"]

CLASSES: tuple[str, ...] = (
    "state", "cmd", "telemetry", "camera", "truth", "clock", "alive", "other",
)
"""Every class :func:`parse` can return, in display order."""

DATA_CLASSES: tuple[str, ...] = CLASSES[:5]
"""The classes of the swarm's data (``state cmd telemetry camera truth``): what the wire
monitor and the dashboard always list, zeros included."""

_FORBIDDEN = frozenset("/*$#?")  # key-expression separators and wildcards, plus Zenoh's reserved
_ROBOT_LEAVES = {"state": "state", "cmd": "cmd", "telemetry": "telemetry"}


class KeyInfo(NamedTuple):
    """What a key names.

    Attributes
    ----------
    ns : str or None
        The namespace, or None for a key outside ``swarm/<ns>/``.
    klass : str
        One of :data:`CLASSES`.
    robot_id : int or None
        The robot the key belongs to (state, cmd, telemetry, camera; alive when the id
        chunk is a number), else None.
    role : str or None
        The role chunk of an ``alive`` key (``robot``, ``leader``, ``physics``...), else None.
    """

    ns: str | None
    klass: str
    robot_id: int | None
    role: str | None = None


def _check_chunk(value: object, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{what}: expected a non-empty string, got {value!r}")
    bad = sorted(set(value) & _FORBIDDEN)
    if bad:
        raise ConfigError(
            f"{what}: must not contain any of '/ * $ # ?', "
            f"got {value!r} (contains {''.join(bad)!r})"
        )
    if value.strip() != value or value in (".", ".."):
        raise ConfigError(f"{what}: expected a plain name, got {value!r}")
    return value


def validate_ns(ns: str) -> str:
    """Return ``ns`` if it is a valid namespace, else raise ConfigError.

    A namespace is one non-empty key chunk: no ``/``, no wildcard ``*``, none of Zenoh's
    reserved ``$ # ?``, no leading or trailing whitespace.
    """
    return _check_chunk(ns, "namespace")


def _robot(robot_id: int | str) -> str:
    if robot_id == ANY and isinstance(robot_id, str):
        return ANY
    if isinstance(robot_id, bool) or not isinstance(robot_id, int):
        raise ConfigError(f"robot id: expected an int 0..{MAX_ROBOT_ID} or '*', got {robot_id!r}")
    if not 0 <= robot_id <= MAX_ROBOT_ID:
        raise ConfigError(f"robot id: expected 0..{MAX_ROBOT_ID}, got {robot_id}")
    return str(robot_id)


def state_key(ns: str, robot_id: int | str) -> str:
    """``swarm/<ns>/robot/<id>/state``: a robot's (or the leader's) broadcast state."""
    return f"{PREFIX}/{validate_ns(ns)}/robot/{_robot(robot_id)}/state"


def cmd_key(ns: str, robot_id: int | str) -> str:
    """``swarm/<ns>/robot/<id>/cmd``: a robot's commanded velocity."""
    return f"{PREFIX}/{validate_ns(ns)}/robot/{_robot(robot_id)}/cmd"


def telemetry_key(ns: str, robot_id: int | str) -> str:
    """``swarm/<ns>/robot/<id>/telemetry``: a robot's low-rate diagnostics."""
    return f"{PREFIX}/{validate_ns(ns)}/robot/{_robot(robot_id)}/telemetry"


def camera_key(ns: str, robot_id: int | str) -> str:
    """``swarm/<ns>/camera/<id>``: the camera's fix of one robot."""
    return f"{PREFIX}/{validate_ns(ns)}/camera/{_robot(robot_id)}"


def truth_key(ns: str) -> str:
    """``swarm/<ns>/sim/truth``: physics' ground truth, every step."""
    return f"{PREFIX}/{validate_ns(ns)}/sim/truth"


def clock_key(ns: str) -> str:
    """``swarm/<ns>/sim/clock``: the queryable answering the shared clock."""
    return f"{PREFIX}/{validate_ns(ns)}/sim/clock"


def alive_key(ns: str, role: str, robot_id: int | str) -> str:
    """``swarm/<ns>/alive/<role>/<id>``: a process's liveliness token.

    Parameters
    ----------
    ns : str
        Namespace.
    role : str
        ``robot``, ``leader``, ``physics``, ``camera``, ``wire``... or :data:`ANY`.
    robot_id : int or str
        A robot id, a process name without ``/ * $ # ?`` (e.g. ``"0"`` or ``"main"``), or
        :data:`ANY`.
    """
    role_s = ANY if role == ANY else _check_chunk(role, "alive role")
    if isinstance(robot_id, int) and not isinstance(robot_id, bool):
        id_s = _robot(robot_id)
    elif robot_id == ANY:
        id_s = ANY
    else:
        id_s = _check_chunk(robot_id, "alive id")
    return f"{PREFIX}/{validate_ns(ns)}/alive/{role_s}/{id_s}"


def all_keys(ns: str) -> str:
    """``swarm/<ns>/**``: every key of a namespace (what ``swarm wire`` subscribes to)."""
    return f"{PREFIX}/{validate_ns(ns)}/**"


def _parse_id(chunk: str) -> int | None:
    # str.isdigit accepts non-ASCII digits ("²"); int() would then raise.
    if not (chunk.isascii() and chunk.isdigit()) or len(chunk) > 5:
        return None
    if len(chunk) > 1 and chunk[0] == "0":  # one spelling per id: "07" is not robot 7
        return None
    value = int(chunk)
    return value if value <= MAX_ROBOT_ID else None


def parse(key: str) -> KeyInfo:
    """Classify a key of the swarm key space.

    Parameters
    ----------
    key : str
        A concrete key (as in ``str(sample.key_expr)``).

    Returns
    -------
    KeyInfo
        ``klass`` is ``"other"`` for anything that is not exactly one of the documented
        keys (with a valid namespace and, where there is one, a valid robot id); ``ns``
        is then still filled when the key starts with ``swarm/<ns>/``. Never raises.
    """
    if not isinstance(key, str):
        return KeyInfo(None, "other", None)
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != PREFIX:
        return KeyInfo(None, "other", None)
    ns = parts[1]
    try:
        validate_ns(ns)
    except ConfigError:
        return KeyInfo(None, "other", None)
    rest = parts[2:]
    n = len(rest)
    head = rest[0]
    if head == "robot" and n == 3 and rest[2] in _ROBOT_LEAVES:
        rid = _parse_id(rest[1])
        if rid is not None:
            return KeyInfo(ns, _ROBOT_LEAVES[rest[2]], rid)
    elif head == "camera" and n == 2:
        rid = _parse_id(rest[1])
        if rid is not None:
            return KeyInfo(ns, "camera", rid)
    elif head == "sim" and n == 2 and rest[1] in ("truth", "clock"):
        return KeyInfo(ns, rest[1], None)
    elif head == "alive" and n == 3:
        role, ident = rest[1], rest[2]
        if role and ident and not (set(role) | set(ident)) & _FORBIDDEN:
            return KeyInfo(ns, "alive", _parse_id(ident), role)
    return KeyInfo(ns, "other", None)


@lru_cache(maxsize=8192)
def classify(key: str) -> KeyInfo:
    """:func:`parse`, remembered for the last 8192 distinct keys.

    For code that classifies every sample it sees (the wire monitor, the recorder, the
    dashboard): a swarm has a few keys per robot, so nearly every call is a hit.
    """
    return parse(key)
