"""Validation of configuration mappings against msgspec types, with errors that name the
file and the field.

The scenario format is declared once, as msgspec types (``swarm.config.schema`` and
:class:`swarm.config.camera.CameraSpec`); :func:`convert` checks a mapping parsed from
YAML against such a type and turns msgspec's error (``Expected `float` > 0.0 - at
`$.links[0].d```) into a :class:`~swarm.errors.ScenarioError` in the project's words
(``paper_sim.yaml.links[0].d: expected > 0, got -1.0``).

This module holds the constrained number types the declarations share and nothing
specific to one section. :func:`locate` (where in a type and a value msgspec's error
points) also serves the wire schemas (``swarm.net.messages``), which phrase their own
messages.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, TypeVar, Union, get_args, get_origin

import msgspec
from msgspec import Meta

from swarm.errors import ScenarioError

__all__ = [
    "ANGLE_PATTERN",
    "Angle",
    "Finite",
    "Location",
    "NonNegative",
    "Positive",
    "Vec3",
    "convert",
    "drop_nulls",
    "locate",
    "parse_angle",
    "unwrap",
]

_FMAX = sys.float_info.max

Finite = Annotated[float, Meta(ge=-_FMAX, le=_FMAX)]
"""A finite number (NaN and infinities fail both bounds)."""
Positive = Annotated[float, Meta(gt=0.0, le=_FMAX)]
"""A finite number > 0."""
NonNegative = Annotated[float, Meta(ge=0.0, le=_FMAX)]
"""A finite number >= 0."""
Vec3 = tuple[Finite, Finite, Finite]
"""``[x, y, z]``, m."""

_PI = r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)?)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?\s*$"
_DEG = r"^\s*([+-]?\d+\.?\d*)\s*deg\s*$"
_PI_RE, _DEG_RE = re.compile(_PI), re.compile(_DEG)
ANGLE_PATTERN = f"{_PI}|{_DEG}"
"""The strings an angle may be written as: ``"5pi/4"``, ``"-pi/2"``, ``"225deg"``."""
Angle = Union[Finite, Annotated[str, Meta(pattern=ANGLE_PATTERN)]]  # noqa: UP007
"""An angle: a number (rad) or a string matching :data:`ANGLE_PATTERN`."""

T = TypeVar("T")


def parse_angle(value: float | str, where: str) -> float:
    """An :data:`Angle` in radians: a number as is, ``"Npi/M"`` or ``"Ndeg"`` converted.

    >>> parse_angle("5pi/4", "x") == 5 * math.pi / 4, parse_angle("-90deg", "x")
    (True, -1.5707963267948966)
    """
    if not isinstance(value, str):
        return float(value)
    m = _PI_RE.match(value)
    if m:
        coef = m.group(1)
        c = 1.0 if coef in ("", "+") else -1.0 if coef == "-" else float(coef)
        den = float(m.group(2)) if m.group(2) else 1.0
        if den == 0.0:
            raise ScenarioError(where, f"expected a non-zero denominator, got {value!r}")
        return c * math.pi / den
    m = _DEG_RE.match(value)
    if m:
        return math.radians(float(m.group(1)))
    raise ScenarioError(where, f"expected an angle in rad, 'Npi/M' or 'Ndeg', got {value!r}")


def drop_nulls(data: Any) -> Any:
    """``data`` with every ``key: null`` of every mapping removed (as if absent).

    YAML writes an empty value (``settle_s:``) as null; the format reads that as "not
    given", so a field with a default takes it and a required field is reported missing.
    Nulls inside lists are kept (and rejected where a number is expected).
    """
    if isinstance(data, Mapping):
        return {k: drop_nulls(v) for k, v in data.items() if v is not None}
    if isinstance(data, list):
        return [drop_nulls(v) for v in data]
    return data


def convert(data: Any, type_: type[T], where: str) -> T:
    """Check ``data`` against ``type_`` and build it.

    Parameters
    ----------
    data : Any
        A mapping as parsed from YAML (nulls already dropped, see :func:`drop_nulls`).
    type_ : type
        A msgspec Struct (or dataclass) declaring the section.
    where : str
        The file and the section, e.g. ``"paper_sim.yaml"`` or ``"pool.yaml.camera"``;
        errors are reported at ``f"{where}.{field path}"``.

    Raises
    ------
    ScenarioError
        Naming the field, with what was expected and what was found.

    Examples
    --------
    >>> class Tank(msgspec.Struct, forbid_unknown_fields=True):
    ...     depth: Positive = 1.0
    >>> convert({"depth": -2}, Tank, "pool.yaml.tank")
    Traceback (most recent call last):
    ...
    swarm.errors.ScenarioError: pool.yaml.tank.depth: expected > 0, got -2
    >>> convert({}, Tank, "pool.yaml.tank")
    Tank(depth=1.0)
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(where, f"expected a mapping, got {type(data).__name__}")
    try:
        return msgspec.convert(data, type_)
    except msgspec.ValidationError as exc:
        path, problem = explain(type_, str(exc), data)
        raise ScenarioError(where + path, problem) from None


# --------------------------------------------------------------------------------------
# msgspec's message -> (field path, problem in the project's words)
# --------------------------------------------------------------------------------------
_AT = re.compile(r"^(?P<what>.*?)(?: - at (?P<key>`key` in )?`\$(?P<path>[^`]*)`)?$")
_STEP = re.compile(r"\.(\w+)|\[(\d+)\]")
_FIELD = re.compile(r"(?:missing required|unknown) field `(\w+)`")


def unwrap(tp: Any) -> tuple[Any, Meta | None]:
    """``Annotated[base, Meta(...)]`` -> ``(base, meta)``; ``(tp, None)`` otherwise."""
    if get_origin(tp) is Annotated:
        base, *extra = get_args(tp)
        return base, next((e for e in extra if isinstance(e, Meta)), None)
    return tp, None


def _struct_types(tp: Any) -> list[Any]:
    """The Struct types of a (possibly optional / union) type."""
    base, _ = unwrap(tp)
    if get_origin(base) is Union:
        return [t for a in get_args(base) for t in _struct_types(a)]
    return [base] if isinstance(base, type) and hasattr(base, "__struct_fields__") else []


def _matching_structs(tp: Any, value: Any) -> list[Any]:
    """The Struct types of ``tp`` that ``value`` may be (a tagged union picks by tag)."""
    out = []
    for st in _struct_types(tp):
        tag_field, tag = st.__struct_config__.tag_field, st.__struct_config__.tag
        if tag_field is None or not isinstance(value, Mapping) or value.get(tag_field, tag) == tag:
            out.append(st)
    return out


def _field(tp: Any, name: str, value: Any) -> msgspec.structs.FieldInfo | None:
    """Field ``name`` (wire name) of the Struct that ``value`` is as ``tp``."""
    for st in _matching_structs(tp, value):
        for f in msgspec.structs.fields(st):
            if f.encode_name == name:
                return f
    return None


@dataclass(frozen=True)
class Location:
    """Where msgspec's validation error points, resolved against the type and the data.

    Attributes
    ----------
    path : str
        ``".links[0].alpha"``: attribute names and indices ("" for the whole object).
    type : Any
        The declared type there (None where the data has no counterpart in the type).
    value : Any
        The value found there (None if absent).
    parent_type : Any
        The declared type one step up (a tagged union, for an invalid tag).
    what : str
        msgspec's message without its location (``"Expected `float` > 0.0"``).
    key : bool
        The error is about a mapping's key, not a value.
    """

    path: str
    type: Any
    value: Any
    parent_type: Any
    what: str
    key: bool


def locate(tp: Any, text: str, data: Any) -> Location:
    """Resolve msgspec's error ``text`` about ``data`` converted as ``tp``.

    >>> class Tank(msgspec.Struct):
    ...     lo: Vec3
    >>> loc = locate(Tank, "Expected `float`, got `str` - at `$.lo[1]`", {"lo": [0, "a", 1]})
    >>> loc.path, loc.value, loc.type is get_args(Vec3)[1]
    ('.lo[1]', 'a', True)
    """
    m = _AT.match(text)
    what, path = (m["what"], m["path"] or "") if m else (text, "")
    steps: list[str | int] = [a or int(b) for a, b in _STEP.findall(path)]
    value, where = data, ""
    parent_tp = tp
    for step in steps:
        parent_tp = tp
        if isinstance(step, str):
            info = _field(tp, step, value)
            tp = info.type if info is not None else None
            value = value.get(step) if isinstance(value, Mapping) else None
            where += f".{info.name if info is not None else step}"
        else:
            base, _ = unwrap(tp)
            args = get_args(base)
            tp = args[0] if len(args) == 1 or (len(args) == 2 and args[1] is Ellipsis) else (
                args[step] if step < len(args) else None)
            value = (value[step] if isinstance(value, (list, tuple)) and step < len(value)
                     else None)
            where += f"[{step}]"
    return Location(where, tp, value, parent_tp, what, bool(m and m["key"]))


def explain(tp: Any, text: str, data: Any) -> tuple[str, str]:
    """Turn msgspec's message about ``data`` as ``tp`` into ``(".a.b[2]", problem)``."""
    loc = locate(tp, text, data)
    where, value, what = loc.path, loc.value, loc.what
    named = _FIELD.search(what)
    if named and what.startswith("Object missing"):
        return f"{where}.{named[1]}", "missing (required)"
    if named:
        known = sorted(_field_names(loc.type, value))
        return (f"{where}.{named[1]}",
                f"unknown field; expected one of {known}, got the unknown key {named[1]!r}")
    if loc.key:
        return where, f"expected string keys only ({what})"
    if what.startswith("Invalid value") and _struct_types(loc.parent_type):  # a union's tag
        tags = [st.__struct_config__.tag for st in _struct_types(loc.parent_type)]
        words = ", ".join(tags[:-1]) + f" or {tags[-1]}" if len(tags) > 1 else tags[0]
        return where, f"expected {words}, got {value!r}"
    return where, expected(loc.type, value, what)


def _field_names(tp: Any, value: Any) -> list[str]:
    names = set()
    for st in _matching_structs(tp, value):
        names |= {f.encode_name for f in msgspec.structs.fields(st)}
        if st.__struct_config__.tag_field is not None:
            names.add(st.__struct_config__.tag_field)
    return sorted(names)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _bounds(meta: Meta | None) -> str:
    """``"> 0"``, ``">= 0"``, ``"in [0, 1]"`` (infinite bounds left out)."""
    if meta is None:
        return ""
    lo = (">", meta.gt) if meta.gt is not None else (">=", meta.ge)
    hi = ("<", meta.lt) if meta.lt is not None else ("<=", meta.le)
    has_lo = lo[1] is not None and abs(lo[1]) < _FMAX
    has_hi = hi[1] is not None and abs(hi[1]) < _FMAX
    if has_lo and has_hi:
        return f"in [{lo[1]:g}, {hi[1]:g}]"
    if has_lo:
        return f"{lo[0]} {lo[1]:g}"
    if has_hi:
        return f"{hi[0]} {hi[1]:g}"
    return ""


def expected(tp: Any, x: Any, fallback: str) -> str:
    """What ``tp`` expects and what ``x`` is."""
    if tp == Angle:
        return f"expected an angle in rad, 'Npi/M' or 'Ndeg', got {x!r}"
    base, meta = unwrap(tp)
    if get_origin(base) is Union:  # an optional field: explain its non-null member
        members = [a for a in get_args(base) if a is not type(None)]
        if len(members) == 1:
            return expected(members[0], x, fallback)
    if base is float:
        if not _is_number(x):
            return f"expected a number, got {x!r}"
        if not math.isfinite(x):
            return f"expected a finite number, got {x!r}"
        return f"expected {_bounds(meta)}, got {x!r}"
    if base is int:
        if not isinstance(x, int) or isinstance(x, bool):
            return f"expected an integer, got {x!r}"
        return f"expected {_bounds(meta)}, got {x!r}"
    if base is bool:
        return f"expected true or false, got {x!r}"
    if base is str:
        if not isinstance(x, str):
            return f"expected a string, got {x!r}"
        return f"expected a string matching {meta.pattern if meta else '?'}, got {x!r}"
    args = get_args(base)
    if get_origin(base) is tuple and args and args[-1] is not Ellipsis:
        what = "[x, y, z]" if len(args) == 3 else f"a list of {len(args)} numbers"
        if isinstance(x, (list, tuple)):
            return f"expected {what}, got {len(x)} items: {list(x)!r}"
        return f"expected {what}, got {x!r}"
    if get_origin(base) in (list, tuple):
        if not isinstance(x, list):
            return f"expected a list, got {type(x).__name__}"
        if meta is not None and meta.min_length and len(x) < meta.min_length:
            return f"expected at least {meta.min_length} item(s), got {len(x)}"
    if _struct_types(base) and not isinstance(x, Mapping):
        return f"expected a mapping, got {type(x).__name__}"
    return f"{fallback[:1].lower()}{fallback[1:]} (got {x!r})"
