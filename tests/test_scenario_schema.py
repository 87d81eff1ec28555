"""The scenario format's one declaration (swarm/config/schema.py) and its JSON Schema.

docs/scenario.schema.json is generated from the msgspec Structs; editors validate YAML
with it. These tests keep the shipped file, the loader and the shipped scenarios in
agreement.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

from swarm.config import schema
from swarm.config.scenario import available_scenarios, parse_scenario, scenario_dir
from swarm.errors import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "docs" / "scenario.schema.json"


def _raw(name: str) -> dict[str, Any]:
    return yaml.safe_load((scenario_dir() / f"{name}.yaml").read_text(encoding="utf-8"))


def test_shipped_schema_is_the_generated_one():
    """Kills: a change of the declarations without regenerating the shipped schema
    (``python -m swarm.config.schema > docs/scenario.schema.json``)."""
    assert SHIPPED.read_text(encoding="utf-8") == schema.json_schema_text(), (
        "docs/scenario.schema.json is stale: run "
        "`python -m swarm.config.schema > docs/scenario.schema.json`")


def test_shipped_schema_is_valid_draft_2020_12():
    """Kills: a generated document that is not a JSON Schema at all."""
    jsonschema.Draft202012Validator.check_schema(json.loads(SHIPPED.read_text()))


@pytest.mark.parametrize("name", available_scenarios())
def test_every_shipped_scenario_validates_against_the_schema(name):
    """Kills: a schema stricter than the loader (a shipped file an editor would flag)."""
    validator = jsonschema.Draft202012Validator(json.loads(SHIPPED.read_text()))
    errors = [f"{list(e.absolute_path)}: {e.message}" for e in validator.iter_errors(_raw(name))]
    assert errors == []
    parse_scenario(_raw(name), f"{name}.yaml")


@pytest.mark.parametrize(("path", "value"), [
    (("apf", "etta"), 0.1),                   # a typo
    (("robots", 0, "radius"), -0.15),         # a range
    (("links", 0, "alpha"), "5pi/"),          # an angle string
    (("obstacles", 0, "type"), "cube"),       # a tag
    (("tick_hz",), True),                     # a type
    (("camera", "tilt"), 0.5),                # a camera range
])
def test_schema_and_loader_reject_the_same_mistakes(path, value):
    """Kills: a schema that lost ``additionalProperties: false``, a range, the angle
    pattern or the obstacle tags (editors would accept what the loader refuses)."""
    data = copy.deepcopy(_raw("paper_sim"))
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    validator = jsonschema.Draft202012Validator(json.loads(SHIPPED.read_text()))
    assert list(validator.iter_errors(data)), f"the schema accepts {path} = {value!r}"
    with pytest.raises(ScenarioError):
        parse_scenario(data, "bad.yaml")


@pytest.mark.parametrize(("tick_hz", "expected"), [(20, 50.0), (100, 100.0), (200, 200.0)])
def test_physics_rate_default_is_the_tick_but_at_least_50_hz(tick_hz, expected):
    """The one default of physics.rate_hz (formerly 100 in the dataclass and
    max(tick_hz, 50) in the parser, which is the one that applied). Kills: a constant
    default, or the dataclass's 100 creeping back."""
    data = _raw("paper_pool")
    data["tick_hz"] = tick_hz
    del data["physics"]["rate_hz"]
    assert parse_scenario(data, "x.yaml").physics.rate_hz == expected
    data["physics"]["rate_hz"] = 33
    assert parse_scenario(data, "x.yaml").physics.rate_hz == 33.0


def test_null_means_not_given():
    """YAML ``key:`` (null) takes the default, as the loader always did. Kills: nulls
    passed to msgspec (a TypeError-like "expected a number, got None")."""
    data = _raw("paper_pool")
    data["settle_s"] = None
    data["pendulum"]["k_g"] = None
    sc = parse_scenario(data, "x.yaml")
    assert sc.settle_s == 10.0 and sc.pendulum.k_g == 0.5
    data["tick_hz"] = None
    with pytest.raises(ScenarioError, match=r"x\.yaml\.tick_hz: missing"):
        parse_scenario(data, "x.yaml")


@pytest.mark.parametrize("n", [1, 12])
def test_generated_trees_validate_against_the_schema(n):
    """``swarm generate``'s scenarios are written as YAML too. Kills: a generator that
    emits a key or a value type the format (and so an editor) does not accept."""
    from swarm.config.generate import generate_tree

    raw = dict(generate_tree(n, seed=3).raw)
    validator = jsonschema.Draft202012Validator(json.loads(SHIPPED.read_text()))
    data = json.loads(json.dumps(raw))  # as a YAML/JSON file would hold it
    assert [e.message for e in validator.iter_errors(data)] == []


def _random_value(rng):
    import math
    return rng.choice([None, True, 0, -1, 1.5, math.nan, math.inf, "x", "5pi/4", "pi/0",
                       [], [1, 2], [1.0, 2.0, 3.0], {"a": 1}, {1: 2}, [[1, 2, 3]], 70000])


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


def test_any_mistake_is_a_scenario_error_naming_the_file():
    """Random values in random places (and random extra keys) of every shipped scenario:
    loading either succeeds or raises ScenarioError whose location starts with the file,
    never another exception. Kills: a crash in the translation of msgspec's errors (an
    unexpected path or type), an unhandled cross-field case."""
    import random

    rng = random.Random(14)
    for name in available_scenarios():
        base = _raw(name)
        paths = [p for p in _paths(base) if p]
        for _ in range(300):
            data = copy.deepcopy(base)
            path = rng.choice(paths)
            node = data
            for key in path[:-1]:
                node = node[key]
            if rng.random() < 0.2 and isinstance(node, dict):
                node[rng.choice(["zz", "rate", 3])] = _random_value(rng)
            else:
                node[path[-1]] = _random_value(rng)
            try:
                parse_scenario(data, "bad.yaml")
            except ScenarioError as exc:
                assert exc.where.startswith("bad.yaml"), (path, str(exc))
                assert "\n" not in str(exc)
