"""Generated scenarios: a virtual leader and N robots in a random formation tree.

For benchmarks and scaling tests of the engine (``bench/bench_engine.py``), and as a
starting point for large swarms. :func:`generate_tree` builds the same mapping a YAML
scenario file holds and validates it with :func:`swarm.config.scenario.parse_scenario`, so a
generated scenario is exactly as valid as a shipped one (``scenario.raw`` is that
mapping: dump it to YAML to get a file ``swarm simulate`` can run).

What it builds, for ``n_robots`` robots and a ``seed``:

* a random rooted tree: each robot hangs from a node (the leader or an earlier robot)
  that has fewer than ``branching`` children, through a link ``(α, β, d)`` with
  ``d ∈ [1.2, 2.0]`` m and an elevation that keeps every cumulative ``|B| ≤ 0.35`` rad;
  a link is kept only if its desired position is at least 1.2 m from every other one,
  and 0.7 m seen from above (the overhead camera does not see a marker under another);
* initial positions within 0.1 m of the desired ones, so robots start at least 1 m apart
  (surface gap 0.7 m > ``d_r``): no robot starts in avoidance mode;
* a straight leader path along +x at 0.3 m/s for 30 s after a 2 s hold, then 10 s of
  settling;
* two sphere obstacles (radius 0.2 m) in the swept volume, each 0.45–0.55 m from the
  path of one robot (close enough to put it into avoidance mode) and at least 0.45 m from
  every robot's path and 1 m from every initial position;
* the gains of ``swarm/config/scenarios/paper_sim.yaml`` (read from that file), with the
  trigger's ``γ`` capped at the graph's bound ``min Re λ(L) / 2`` (eq. (10)).
"""

from __future__ import annotations

import math
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm.config.scenario import Scenario, parse_scenario
from swarm.control.graph import FormationGraph, Link, gamma_bound
from swarm.control.linkage import desired_edge, wrap

__all__ = ["KINDS", "dump_yaml", "generate_formation", "generate_tree", "run"]

_GAINS_FROM = Path(__file__).resolve().parent / "scenarios" / "paper_sim.yaml"
_COPIED = ("robot_defaults", "control", "apf", "trigger", "pendulum", "physics", "localization")

MIN_SPACING = 1.2       # m between desired positions
#: m between desired positions seen from above (xy): the overhead camera cannot see a
#: marker under another one, so two robots at different depths must not share a spot
#: of the image (0.4 m markers with their quiet border, 0.1 m start jitter each, slack)
MIN_TOP_VIEW_SPACING = 0.7
START_JITTER = 0.1      # m, largest offset of an initial position from its desired one
LINK_LENGTH = (1.2, 2.0)
MAX_ELEVATION = 0.35    # rad, bound of every cumulative elevation B
LEADER_SPEED = 0.3      # m/s
LEADER_HOLD = 2.0       # s
PATH_TIME = 30.0        # s
SETTLE = 10.0           # s
SPHERE_RADIUS = 0.2     # m
PASS_DISTANCE = (0.45, 0.55)   # m, centre of a sphere to the path of the robot it targets


def generate_tree(n_robots: int, seed: int = 0, branching: int = 3,
                  tick_hz: float = 20.0, obstacles: int | None = None,
                  top_view_spacing: float = MIN_TOP_VIEW_SPACING) -> Scenario:
    """A validated scenario: a leader and ``n_robots`` robots in a random tree.

    Parameters
    ----------
    n_robots : int
        Number of real robots (≥ 1); ids 1..n, the leader is id 0.
    seed : int
        Seeds the tree, the initial offsets and the obstacles (same seed, same scenario).
    branching : int
        Most children any node (leader included) may have (≥ 1; 1 gives a chain).
    tick_hz : float
        Control tick, Hz.
    obstacles : int, optional
        Number of spheres; ``None``: two, fewer where there is no room beside a path.
        A number is exact (ValueError if there is no room for them all).
    top_view_spacing : float
        Smallest distance between two desired positions seen from above, m (the overhead
        camera cannot see a marker under another). 0 gives the trees of the generator
        before this rule, for the engine benchmarks recorded with them (the engine has
        no camera); the same seed gives another tree for many seeds otherwise.

    Raises
    ------
    ValueError
        Bad arguments, or no room found for a robot (does not happen for branching ≥ 2).
    """
    _check_common(n_robots, tick_hz, obstacles)
    if not (top_view_spacing >= 0 and math.isfinite(top_view_spacing)):
        raise ValueError(f"top_view_spacing: expected a finite value >= 0 m, got "
                         f"{top_view_spacing!r}")
    if isinstance(branching, bool) or not isinstance(branching, int) or branching < 1:
        raise ValueError(f"branching: expected an integer >= 1, got {branching!r}")
    rng = np.random.default_rng(seed)
    parents, links, desired = _random_tree(n_robots, branching, rng, top_view_spacing)
    return _scenario("tree", n_robots, seed, tick_hz, obstacles, parents, links, desired, rng,
                     f"branching={branching}", "in a random tree")


def generate_formation(kind: str, n_robots: int, seed: int = 0, tick_hz: float = 20.0,
                       obstacles: int | None = None, spacing: float = MIN_SPACING,
                       branching: int = 3) -> Scenario:
    """A validated scenario of a regular formation behind the leader, or a random tree.

    Parameters
    ----------
    kind : {"tree", "chain", "wedge", "grid"}
        ``chain``: each robot follows the previous one, in a line behind the leader;
        ``wedge``: a V behind the leader, two such chains at ±30° off its wake;
        ``grid``: rows of ⌈√N⌉ robots across the path, each column a chain behind its
        front robot, the front row hanging from the leader;
        ``tree``: :func:`generate_tree`.
    n_robots, seed, tick_hz, obstacles
        As :func:`generate_tree`; ``seed`` draws the initial offsets and the obstacles.
    spacing : float
        Distance between neighbours, m (≥ :data:`MIN_SPACING`).
    branching : int
        For ``tree`` only.
    """
    if kind == "tree":
        return generate_tree(n_robots, seed, branching, tick_hz, obstacles)
    _check_common(n_robots, tick_hz, obstacles)
    if not spacing >= MIN_SPACING:
        raise ValueError(f"spacing: expected >= {MIN_SPACING} m, got {spacing!r}")
    pos = np.zeros((n_robots + 1, 3))
    parents: list[int] = []
    if kind == "chain":
        for i in range(1, n_robots + 1):
            parents.append(i - 1)
            pos[i] = pos[i - 1] + (-spacing, 0.0, 0.0)
    elif kind == "wedge":
        for i in range(1, n_robots + 1):
            side = 1.0 if i % 2 else -1.0          # odd ids left arm, even ids right arm
            parent = max(0, i - 2)
            parents.append(parent)
            a = math.radians(180.0 - 30.0 * side)
            pos[i] = pos[parent] + spacing * np.array([math.cos(a), math.sin(a), 0.0])
    elif kind == "grid":
        cols = math.ceil(math.sqrt(n_robots))
        for i in range(1, n_robots + 1):
            row, col = divmod(i - 1, cols)
            parent = 0 if row == 0 else i - cols
            parents.append(parent)
            pos[i] = (-spacing * (row + 1), spacing * (col - (cols - 1) / 2), 0.0)
    else:
        raise ValueError(f"kind: expected tree, chain, wedge or grid, got {kind!r}")
    links = _links_of(parents, pos)
    rng = np.random.default_rng(seed)
    return _scenario(kind, n_robots, seed, tick_hz, obstacles, parents, links, pos, rng,
                     f"spacing={spacing:g}", f"in a {kind}")


def _check_common(n_robots: int, tick_hz: float, obstacles: int | None) -> None:
    if isinstance(n_robots, bool) or not isinstance(n_robots, int) or n_robots < 1:
        raise ValueError(f"n_robots: expected an integer >= 1, got {n_robots!r}")
    if not (tick_hz > 0 and math.isfinite(tick_hz)):
        raise ValueError(f"tick_hz: expected a finite number > 0, got {tick_hz!r}")
    if obstacles is not None and (isinstance(obstacles, bool) or not isinstance(obstacles, int)
                                  or obstacles < 0):
        raise ValueError(f"obstacles: expected an integer >= 0, got {obstacles!r}")


def _links_of(parents: list[int], pos: np.ndarray) -> list[tuple[float, float, float]]:
    """Links ``(α, β, d)`` (increments on the parent's cumulative angles) of positions."""
    angles = [(0.0, 0.0)]
    links = []
    for i, parent in enumerate(parents, start=1):
        e = pos[i] - pos[parent]
        d = float(np.linalg.norm(e))
        A, B = math.atan2(e[1], e[0]), math.asin(max(-1.0, min(1.0, e[2] / d)))
        pa, pb = angles[parent]
        links.append((wrap(A - pa), B - pb, d))
        angles.append((A, B))
    return links


def _scenario(kind: str, n_robots: int, seed: int, tick_hz: float, obstacles: int | None,
              parents: list[int], links: list[tuple[float, float, float]],
              desired: np.ndarray, rng: np.random.Generator, extra: str,
              shape: str) -> Scenario:
    """The scenario mapping of a formation (row 0 of ``desired`` the leader), validated."""
    initial = desired[1:] + _in_ball(rng, n_robots, START_JITTER)
    gains = yaml.safe_load(_GAINS_FROM.read_text(encoding="utf-8"))
    spheres = _spheres(desired[1:], initial, rng, 2 if obstacles is None else obstacles)
    if obstacles is not None and len(spheres) < obstacles:
        raise ValueError(f"obstacles: room for only {len(spheres)} of {obstacles} spheres "
                         f"beside the robots' paths; ask for fewer or another seed")
    data: dict[str, Any] = {
        "name": f"{kind}{n_robots}",
        "description": f"Generated by `swarm generate {kind} --robots {n_robots} --seed "
                       f"{seed}` ({extra}, tick {tick_hz:g} Hz): a leader and {n_robots} "
                       f"robots {shape}, a straight path, {len(spheres)} spheres; no "
                       f"camera section, so the cameras are derived from the path and "
                       f"the formation (swarm/config/coverage.py).",
        "tick_hz": float(tick_hz),
        "settle_s": SETTLE,
        "planar": False,
        **{key: dict(gains[key]) for key in _COPIED if key in gains},
        "leader": {
            "id": 0, "speed": LEADER_SPEED, "start_s": LEADER_HOLD,
            "waypoints": [[0.0, 0.0, 0.0], [LEADER_SPEED * PATH_TIME, 0.0, 0.0]],
        },
        "robots": [{"id": i + 1, "initial": [float(v) for v in initial[i]]}
                   for i in range(n_robots)],
        "links": [{"parent": parents[i], "child": i + 1, "alpha": a, "beta": b, "d": d}
                  for i, (a, b, d) in enumerate(links)],
        "obstacles": spheres,
    }
    graph = FormationGraph(range(n_robots + 1), [Link(p, i + 1) for i, p in enumerate(parents)])
    trigger = data.setdefault("trigger", {})
    trigger["gamma"] = min(float(trigger.get("gamma", 0.2)), gamma_bound(graph.laplacian()))
    return parse_scenario(data, source=f"<generate {kind} {n_robots} seed={seed}>")


def _in_ball(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    """n points uniform in a ball of ``radius`` (m) around the origin."""
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * radius * rng.random((n, 1)) ** (1.0 / 3.0)


def _random_tree(n: int, branching: int, rng: np.random.Generator,
                 top_view_spacing: float = MIN_TOP_VIEW_SPACING,
                 ) -> tuple[list[int], list[tuple[float, float, float]], np.ndarray]:
    """Parents, links ``(α, β, d)`` and desired positions (row 0 the leader at the origin)."""
    pos = np.zeros((n + 1, 3))
    angles = [(0.0, 0.0)]           # cumulative (A, B) of each node's incoming link
    free = [0]                      # nodes with fewer than `branching` children
    n_children = [0]
    parents: list[int] = []
    links: list[tuple[float, float, float]] = []
    for node in range(1, n + 1):
        for _ in range(400):
            parent = free[int(rng.integers(len(free)))]
            A = float(rng.uniform(-math.pi, math.pi))
            B = float(rng.uniform(-MAX_ELEVATION, MAX_ELEVATION))
            d = float(rng.uniform(*LINK_LENGTH))
            p = pos[parent] + desired_edge(A, B, d)         # p_child^d = p_parent^d + e^d
            if (np.min(np.linalg.norm(pos[:node] - p, axis=1)) >= MIN_SPACING
                    and np.min(np.linalg.norm(pos[:node, :2] - p[:2], axis=1))
                    >= top_view_spacing):
                break
        else:
            raise ValueError(f"no room found for robot {node} of {n} "
                             f"(branching {branching}); try another seed")
        pa, pb = angles[parent]
        parents.append(parent)
        links.append((wrap(A - pa), B - pb, d))       # α, β are increments on the parent's
        angles.append((pa + links[-1][0], pb + links[-1][1]))   # as the scenario sums them
        pos[node] = p
        n_children.append(0)
        free.append(node)
        n_children[parent] += 1
        if n_children[parent] == branching:
            free.remove(parent)
    return parents, links, pos


def _segment_distance(c: np.ndarray, starts: np.ndarray, length: float) -> np.ndarray:
    """Distance from c to each segment ``start + s x̂``, ``0 ≤ s ≤ length``."""
    s = np.clip(c[0] - starts[:, 0], 0.0, length)
    nearest = starts + s[:, None] * np.array([1.0, 0.0, 0.0])
    return np.linalg.norm(nearest - c, axis=1)


def _spheres(desired: np.ndarray, initial: np.ndarray, rng: np.random.Generator,
             count: int = 2) -> list[dict[str, Any]]:
    """``count`` spheres, each beside one robot's path (see the module docstring), at
    fractions ``(k + 1) / (count + 1)`` of the path (0.35 and 0.7 for two)."""
    length = LEADER_SPEED * PATH_TIME
    out: list[dict[str, Any]] = []
    centers: list[np.ndarray] = []
    alongs = (0.35, 0.7) if count == 2 else tuple((k + 1) / (count + 1) for k in range(count))
    for k, along in enumerate(alongs):
        name = f"sphere_{chr(ord('a') + k)}" if k < 26 else f"sphere_{k}"
        for _ in range(2000):
            j = int(rng.integers(len(desired)))
            phi = rng.uniform(0.0, 2.0 * math.pi)
            side = np.array([0.0, math.cos(phi), math.sin(phi)]) * rng.uniform(*PASS_DISTANCE)
            c = desired[j] + np.array([along * length, 0.0, 0.0]) + side
            if (_segment_distance(c, desired, length).min() >= PASS_DISTANCE[0]
                    and np.linalg.norm(initial - c, axis=1).min() >= 1.0
                    and all(np.linalg.norm(c - o) >= 2.0 for o in centers)):
                break
        else:
            continue                # no room beside any path: fewer obstacles
        centers.append(c)
        out.append({"name": name, "type": "sphere", "center": [float(v) for v in c],
                    "radius": SPHERE_RADIUS})
    return out


KINDS = ("tree", "chain", "wedge", "grid")


def dump_yaml(scenario: Scenario) -> str:
    """The YAML text of a generated scenario (loads back to an equal scenario)."""
    head = "".join(f"# {line}\n" for line in textwrap.wrap(scenario.description, 86))
    cams = scenario.cameras
    head += (f"# Cameras (derived at load): {len(cams)} process(es), views "
             f"{cams[0].spec.view_m[0]:g} x {cams[0].spec.view_m[1]:g} m at "
             f"{cams[0].spec.px_per_m:g} px/m.\n")
    return head + yaml.safe_dump(dict(scenario.raw), sort_keys=False, width=100)


def run(args: Any) -> int:
    """``swarm generate KIND --robots N [...] [-o FILE]``: write (or print) the YAML."""
    from swarm.errors import SwarmError

    try:
        sc = generate_formation(args.kind, args.robots, seed=args.seed,
                                tick_hz=args.tick_hz, obstacles=args.obstacles,
                                branching=args.branching)
    except ValueError as exc:
        raise SwarmError(f"swarm generate: {exc}") from None
    text = dump_yaml(sc)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}: {sc.name}, {len(sc.robots)} robots, "
              f"{len(sc.obstacles)} obstacles, {len(sc.cameras)} camera(s), "
              f"{sc.duration_s:.0f} s mission", file=sys.stderr)
    return 0
