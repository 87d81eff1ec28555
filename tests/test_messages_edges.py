"""Edges of the wire schemas the mutation run found untested (docs/MUTATION.md).

Behaviour only (what is accepted, what is refused, what round-trips), not the wording
of the errors, so these hold for any implementation of the same schemas.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarm.errors import MessageError
from swarm.net import messages as m


def _fix(**kw) -> m.CameraFix:
    base = dict(id=1, seq=1, t=0.0, p=(0.0, 0.0, 0.0), std=(0.01, 0.01, 0.01))
    return m.CameraFix(**{**base, **kw})


def _tel(dropped) -> m.Telemetry:
    z = (0.0, 0.0, 0.0)
    return m.Telemetry(1, 1, 0.0, 0, 1, 1, 0, 1, 1, 1, 0.0, z, z, z, z, 0.0, dropped, 0, 0.0)


def test_names_of_one_character_are_valid_and_empty_ones_not() -> None:
    """Kills: ``0 < len`` → ``1 < len`` or ``0 <= len`` in the string check."""
    assert m.decode(_fix(obstacles=("a",)).encode()).obstacles == ("a",)
    with pytest.raises(MessageError):
        _fix(obstacles=("",))
    with pytest.raises(MessageError):
        _fix(obstacles=(3,))


def test_dropped_counts_up_to_the_limit() -> None:
    """Kills: ``len > MAX`` → ``len >= MAX`` for the drop-counter map, keys or counts not
    checked."""
    full = {f"k{i}": i for i in range(256)}
    assert m.decode(_tel(full).encode()).dropped == full
    with pytest.raises(MessageError):
        _tel({**full, "one.more": 1})
    with pytest.raises(MessageError):
        _tel({"state.stale": -1})
    with pytest.raises(MessageError):
        _tel({5: 1})
    with pytest.raises(MessageError):
        _tel([("state.stale", 1)])


def test_numpy_inputs_are_converted_to_plain_tuples() -> None:
    """Kills: the ``tolist`` conversion of numpy arrays skipped (numpy scalars would then
    be stored, and compare or encode differently), the plain-tuple fast path broken."""
    s = m.RobotState(1, 1, 0.5, np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.0, 0.0]),
                     0.0, 0.0, 0, 0)
    assert type(s.p) is tuple and all(type(v) is float for v in s.p)
    assert s == m.RobotState(1, 1, 0.5, (1.0, 2.0, 3.0), (0.1, 0.0, 0.0), 0.0, 0.0, 0, 0)
    assert m.decode(s.encode()) == s
    f = _fix(near=[(np.int64(2), *np.array([1.0, 2.0, 3.0]))])
    assert f.near == ((2, 1.0, 2.0, 3.0),) and type(f.near[0][0]) is int
    assert all(type(v) is float for v in f.near[0][1:])
    with pytest.raises(MessageError):
        _fix(near=((2, 1.0, 2.0),))                    # 3 items, not (id, x, y, z)
    with pytest.raises(MessageError):
        m.RobotState(1, 1, 0.5, "abc", (0.0, 0.0, 0.0), 0.0, 0.0, 0, 0)


def test_bytes_fields_encode_as_binary() -> None:
    """Kills: the packer built without ``use_bin_type`` (str and bytes would be mixed up
    on the wire): a payload's strings decode as str."""
    data = _fix(obstacles=("sphere_a",)).encode()
    assert m.decode(data).obstacles == ("sphere_a",)
    assert b"\xa8sphere_a" in data                     # msgpack fixstr, not bin
