"""Wire-schema error messages and edge cases, written against surviving mutants.

The mutation run of ``swarm/net/messages.py`` (docs/MUTATION.md) showed that the tests
checked the *type* of every rejection (``MessageError``) but not its wording, and left
some conversions and the payload limit's boundary open. The wording is what an operator
reads in a receiver's drop log, so it is asserted here exactly, one case per branch of
``_expected`` / ``_field_error``; the boundary cases are built to hit the limit to the
byte.
"""

from __future__ import annotations

import threading
from array import array
from collections.abc import Callable
from fractions import Fraction

import msgspec
import pytest

from swarm.errors import MessageError
from swarm.net import messages as m

STATE = {"id": 3, "seq": 1, "t": 1.0, "p": (1.0, 2.0, 3.0), "u": (0.0, 0.0, 0.0),
         "A": 0.0, "B": 0.0, "mode": 0, "events": 0}
CAM = {"id": 1, "seq": 1, "t": 0.0, "p": (0.0, 0.0, 0.0), "std": (0.0, 0.0, 0.0)}
TEL = m.Telemetry(id=2, seq=5, t=3.0, mode=0, ticks=300, events=12, avoidance_ticks=0,
                  updates=10, state_msgs=12, cmd_msgs=3, err=0.05, link=(0.1, -0.2, 1.5),
                  link_d=(0.1, -0.2, 1.4), p_hat=(1.0, 2.0, 0.0), p_des=(1.1, 2.0, 0.0),
                  kf_std=0.02)


@pytest.mark.parametrize("build,text", [
    (lambda: m.RobotState(**{**STATE, "p": (1.0, "2", 3.0)}),
     "state.p[1]: expected a number, got str"),
    (lambda: m.RobotState(**{**STATE, "t": None}), "state.t: expected a number, got NoneType"),
    (lambda: m.RobotState(**{**STATE, "id": 1.0}), "state.id: expected an int, got float"),
    (lambda: m.RobotState(**{**STATE, "p": "abc"}), "state.p: expected 3 numbers, got str"),
    (lambda: m.RobotState(**{**STATE, "p": (1.0, 2.0)}),
     "state.p: expected 3 numbers, got 2 items"),
    (lambda: m.CameraFix(**CAM, obstacles=[3]),
     "camera.obstacles[0]: expected a string, got int"),
    (lambda: m.CameraFix(**CAM, obstacles=[""]),
     "camera.obstacles[0]: expected 1..128 characters, got 0"),
    (lambda: m.CameraFix(**CAM, obstacles="rock"), "camera.obstacles: expected a list, got str"),
    (lambda: m.CameraFix(**CAM, near=[(1, 0, 0)]),
     "camera.near[0]: expected (id, x, y, z), got 3 items"),
    (lambda: m.CameraFix(**CAM, near=[5]), "camera.near[0]: expected (id, x, y, z), got int"),
    (lambda: m.CameraFix(**CAM, near=5), "camera.near: expected a list, got int"),
    (lambda: msgspec.structs.replace(TEL, dropped=[("x", 1)]),
     "telemetry.dropped: expected `object`, got `array`"),
    (lambda: msgspec.structs.replace(TEL, dropped={3: 1}),
     "telemetry.dropped key: expected `str`, got `int`"),
    (lambda: m.Truth(seq=1, t=0, ids=[1, 1], p=[(0, 0, 0)] * 2, v=[(0, 0, 0)] * 2,
                     contacts=0, min_clearance=0),
     "truth: truth.ids: expected unique ids, got [1, 1]"),
    (lambda: m.Truth(seq=1, t=0, ids=[1, 2], p=[(0, 0, 0)], v=[(0, 0, 0)] * 2,
                     contacts=0, min_clearance=0),
     "truth: truth: expected as many p and v as ids (2), got 1 and 2"),
    (lambda: m.CameraFix(**CAM, obstacles=["r"] * (m._MAX_ROBOTS + 1)),
     f"camera.obstacles: expected a list of at most {m._MAX_ROBOTS} items, "
     f"got {m._MAX_ROBOTS + 1}"),
    (lambda: msgspec.structs.replace(TEL, link=(0.0, 0.0, -1.0)),
     "telemetry: telemetry.link[2]: expected a distance >= 0, got -1.0"),
    (lambda: m.decode(msgspec.msgpack.encode({"v": 1, "k": "state", **STATE, "extra": 1})),
     "state: missing fields [], unexpected fields [\"'extra'\"]"),
    (lambda: m.decode(object()), "expected a bytes payload, got object"),
    (lambda: m.decode(b""), "empty payload"),
    (lambda: m.decode(b"\x05"), "expected a msgpack map, got int"),
])
def test_rejections_say_what_was_expected_and_what_came(build, text) -> None:
    """Each message names the field (with its index), what the schema expects and what
    was found, in the words of ``_expected``.

    Kills (``messages.py``): every ``_tname(None)`` ("got NoneType" everywhere),
    ``_tname``'s ``type(None)``, ``MessageError(None)``, ``"XX…XX"`` and case mutants of
    "3 numbers", "(id, x, y, z)", "a list", "1..{max} characters", "empty payload";
    ``_expected``'s tuple tests (``and``/``or`` swapped, ``args[+1]``, ``args[-2]``,
    ``.get(len, None)``, key 5 for 4); ``type(x) is not str`` on ``None``; the
    ``list`` / ``map`` branch mutants (``get_origin(None)``, ``not in``, ``is not
    dict``); ``_field_error``'s ``path and type is None`` and the key message's
    ``upper()`` / ``[:2]`` / ``[2:]``; ``Truth._check_more``'s two messages and
    ``list(None)``; ``decode``'s type and map messages.
    """
    with pytest.raises(MessageError) as info:
        build()
    assert str(info.value) == text


def test_to_bytes_returning_text_is_named() -> None:
    """A payload object whose ``to_bytes()`` returns a ``str``.

    Kills (``decode``): ``MessageError(None)``, ``_tname(None)`` in that message and in
    the "invalid msgpack" one.
    """
    class Text:
        def to_bytes(self):
            return "not bytes"

    with pytest.raises(MessageError) as info:
        m.decode(Text())
    assert str(info.value) == "payload.to_bytes() returned str, not bytes"
    with pytest.raises(MessageError) as info:          # msgspec's own words follow
        m.decode(b"\xc1")
    assert str(info.value).startswith("invalid msgpack (DecodeError: ")


def test_payload_of_exactly_max_payload_bytes_is_valid() -> None:
    """A camera fix whose encoding is exactly ``MAX_PAYLOAD`` bytes is encoded and
    decoded; one byte more is refused by both.

    Kills: ``len(data) >= MAX_PAYLOAD`` in ``encode``, ``size >= MAX_PAYLOAD`` in
    ``decode``.
    """
    near = [(i, 0.5, 0.25, 0.125) for i in range(500)]
    names = ["r" * 128] * 8                    # 15 230 + 8 · 131 bytes; the 9th fills up
    exact = None
    for n in range(1, 129):
        msg = m.CameraFix(**CAM, near=near, obstacles=[*names, "x" * n])
        try:
            size = len(msg.encode())
        except MessageError:
            break
        if size == m.MAX_PAYLOAD:
            exact = msg
            break
    assert exact is not None, "no obstacle name length gives exactly MAX_PAYLOAD"
    data = exact.encode()
    assert len(data) == m.MAX_PAYLOAD and m.decode(data) == exact
    bigger = m.CameraFix(**CAM, near=near, obstacles=[*exact.obstacles, "y"])
    with pytest.raises(MessageError, match="MAX_PAYLOAD"):
        bigger.encode()
    with pytest.raises(MessageError, match="MAX_PAYLOAD"):
        m.decode(data + b"\x00")


def test_memoryview_size_is_counted_in_bytes() -> None:
    """A memoryview of 8-byte floats: its ``len`` counts items, its size is
    ``nbytes`` (2100 items = 16 800 bytes > MAX_PAYLOAD).

    Kills (``decode``): ``payload.nbytes if … and False`` (the size read as 2100).
    """
    view = memoryview(array("d", [0.0] * 2100))
    with pytest.raises(MessageError) as info:
        m.decode(view)
    assert str(info.value) == f"payload of 16800 bytes exceeds MAX_PAYLOAD={m.MAX_PAYLOAD}"


def test_other_numbers_and_iterables_are_converted() -> None:
    """A ``Fraction`` is a real number (→ float) and a ``range`` an iterable of ints
    (→ 3 floats), as msgspec would convert them.

    Kills (``_plain``): ``float(None)`` (the Fraction handed on and refused),
    ``[_plain(None) for e in x]`` (three ``None``).
    """
    msg = m.RobotState(**{**STATE, "t": Fraction(1, 4), "p": range(1, 4)})
    assert msg.t == 0.25 and type(msg.t) is float
    assert msg.p == (1.0, 2.0, 3.0)


def test_validation_on_a_fresh_thread() -> None:
    """On a thread that has built no message yet (no ``trusted`` flag in its
    thread-local), a message built by user code is validated, and still is after a
    first valid one.

    Kills (``__post_init__``): ``getattr(_local, "trusted", True)`` and the missing
    default (an AttributeError); (``_convert``) ``before = getattr(…, True)`` (the
    flag left set: the next message not validated) and the missing default.
    """
    out: list[object] = []

    def refused(make: Callable[[], object], accepted: str) -> None:
        """Record "ok" if ``make()`` raises MessageError, else what happened."""
        try:
            make()
            out.append(accepted)
        except MessageError:
            out.append("ok")
        except Exception as exc:
            out.append(repr(exc))

    def work() -> None:
        refused(lambda: m.RobotState(**{**STATE, "id": -1}), "first invalid accepted")
        refused(lambda: (m.RobotState(**STATE), m.RobotState(**{**STATE, "id": -1})),
                "second invalid accepted")

    for _ in range(2):
        t = threading.Thread(target=work)
        t.start()
        t.join(timeout=10)
    assert out == ["ok"] * 4
