"""Scenario files: robots, links, obstacles, tank, gains, tick rate (YAML).

A scenario is loaded by name (a file shipped in ``swarm/config/scenarios/``) or by path, and
validated in full on loading: every problem raises :class:`~swarm.errors.ScenarioError`
naming the file and the field (``paper_sim.yaml: links[2].parent: ...``). Unknown keys
are rejected, so a typo never silently falls back to a default.

Angles may be written as numbers (rad) or as strings ``"5pi/4"``, ``"-pi/2"``,
``"225deg"``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm.config.camera import CameraSpec
from swarm.control.controller import RobotController
from swarm.control.graph import FormationGraph, Link, gamma_bound
from swarm.control.laws import ControlParams
from swarm.control.leader import ReferenceTrajectory
from swarm.control.linkage import LinkSpec, desired_positions
from swarm.control.pendulum import PendulumParams
from swarm.control.potential import APFParams, Box, Obstacle, Plane, Sphere
from swarm.control.safety import SafetyParams
from swarm.control.trigger import TriggerParams, parse_policy
from swarm.errors import ConfigError, GraphError, ScenarioError

__all__ = [
    "LeaderSpec",
    "LocalizationSpec",
    "PhysicsSpec",
    "RobotSpec",
    "Scenario",
    "available_scenarios",
    "load_scenario",
    "parse_scenario",
]


@dataclass(frozen=True)
class RobotSpec:
    """A real robot: id, initial position (m), radius (m), speed limit (m/s)."""

    id: int
    initial: tuple[float, float, float]
    radius: float
    max_speed: float


@dataclass(frozen=True)
class LeaderSpec:
    """The virtual leader: its id and reference trajectory."""

    id: int
    waypoints: tuple[tuple[float, float, float], ...]
    speed: float
    start_s: float

    def trajectory(self) -> ReferenceTrajectory:
        """The reference trajectory the leader follows."""
        return ReferenceTrajectory(self.waypoints, self.speed, self.start_s)


@dataclass(frozen=True)
class PhysicsSpec:
    """Pool physics: actuator lag and an optional seeded water current.

    Attributes
    ----------
    actuator_tau : float
        First-order lag of the thrusters, s (0 = ideal).
    current_mean : tuple of 3 floats
        Mean water current, m/s.
    current_std : float
        Std of the current's Ornstein–Uhlenbeck fluctuation, m/s (0 = steady).
    current_tau : float
        Correlation time of the fluctuation, s.
    rate_hz : float
        Step rate of the physics process, Hz (the engine steps at the control tick).
    """

    actuator_tau: float = 0.1
    current_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    current_std: float = 0.0
    current_tau: float = 5.0
    rate_hz: float = 100.0


@dataclass(frozen=True)
class LocalizationSpec:
    """The engine's localization-noise model (the processes use the camera instead).

    Attributes
    ----------
    std_m : float
        Horizontal fix noise std, m.
    depth_std_m : float
        Depth (pressure sensor) noise std, m.
    rate_hz : float
        Fix rate, Hz.
    q : float
        Kalman process-noise density, m²/s.
    """

    std_m: float = 0.01
    depth_std_m: float = 0.01
    rate_hz: float = 10.0
    q: float = 0.002


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build it with :func:`load_scenario` or :func:`parse_scenario`."""

    name: str
    description: str
    source: str
    tick_hz: float
    settle_s: float
    planar: bool
    robots: tuple[RobotSpec, ...]
    leader: LeaderSpec
    link_ends: tuple[Link, ...]
    links: tuple[LinkSpec, ...]
    graph: FormationGraph
    obstacles: tuple[Obstacle, ...]
    tank: tuple[tuple[float, ...], tuple[float, ...]] | None
    control: ControlParams
    apf: APFParams
    trigger: TriggerParams
    pendulum: PendulumParams
    physics: PhysicsSpec
    localization: LocalizationSpec
    camera: CameraSpec
    raw: Mapping[str, Any] = field(repr=False, compare=False, default_factory=dict)
    safety: SafetyParams = field(default_factory=SafetyParams)

    @property
    def tick(self) -> float:
        """Control period ``1 / tick_hz``, s."""
        return 1.0 / self.tick_hz

    @property
    def duration_s(self) -> float:
        """The mission's length: the leader's trajectory plus the settling time, s."""
        return self.leader.trajectory().end_time + self.settle_s

    def without_safety(self) -> Scenario:
        """The same scenario with the safety filter and current rejection off (the paper's
        controller; ``--no-safety``)."""
        return replace(self, safety=replace(self.safety, enabled=False))

    @property
    def robot_ids(self) -> tuple[int, ...]:
        """Ids of the real robots (the leader excluded)."""
        return tuple(r.id for r in self.robots)

    def robot(self, robot_id: int) -> RobotSpec:
        """The spec of one real robot; ScenarioError if unknown."""
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise ScenarioError(f"{self.source}: robots", f"no robot with id {robot_id}; "
                            f"robots are {list(self.robot_ids)}")

    def link_of(self, robot_id: int) -> LinkSpec:
        """Nominal desired incoming link of a robot."""
        l = self.graph.incoming_link(robot_id)
        if l is None:
            raise ScenarioError(f"{self.source}: links", f"robot {robot_id} has no parent")
        return self.links[l]

    def child_lengths(self, robot_id: int) -> dict[int, float]:
        """Each child of ``robot_id`` with its link length d (for eq. (14))."""
        return {c: self.link_of(c).d for c in self.graph.children(robot_id)}

    def desired_offsets(self) -> Mapping[int, np.ndarray]:
        """Nominal desired positions relative to the leader (SPEC §2)."""
        return desired_positions(self.graph, self.links)

    def controller(self, robot_id: int, trigger: str = "event") -> RobotController:
        """The formation controller of one robot, as the engine and ``swarm agent`` run it.

        Parameters
        ----------
        robot_id : int
            A real robot of the scenario.
        trigger : str
            ``event`` | ``continuous`` | ``periodic:SECONDS``.
        """
        spec = self.robot(robot_id)
        policy, period = parse_policy(trigger)
        control = replace(self.control, max_speed=spec.max_speed)   # its own limit
        parent = self.graph.parent(robot_id)
        if parent is None:
            raise ScenarioError(f"{self.source}: links", f"robot {robot_id} has no parent")
        return RobotController(
            robot_id, parent, self.link_of(robot_id), self.child_lengths(robot_id),
            spec.radius, control, self.trigger, self.apf, self.pendulum,
            self.obstacles, self.tick, policy, period, planar=self.planar,
            safety=self.safety, actuator_tau=self.physics.actuator_tau,
            virtual_ids=(self.leader.id,))

    def obstacle_names(self) -> tuple[str, ...]:
        """Names of every obstacle, tank walls included."""
        return tuple(o.name for o in self.obstacles)


# --------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------
def scenario_dir() -> Path:
    return Path(__file__).resolve().parent / "scenarios"


def available_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.stem for p in scenario_dir().glob("*.yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario by shipped name (``paper_sim``) or by file path, validated.

    Raises
    ------
    ScenarioError
        Unknown name, unreadable file, YAML syntax error, or any invalid field.
    """
    text_path = str(name_or_path)
    path = Path(text_path)
    looks_like_path = path.suffix in (".yaml", ".yml") or "/" in text_path
    if not looks_like_path:
        path = scenario_dir() / f"{text_path}.yaml"
        if not path.is_file():
            raise ScenarioError(text_path, f"no such scenario; shipped scenarios are "
                                f"{available_scenarios()}, or give a path to a .yaml file")
    where = path.name
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(text_path, f"cannot read the file: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(where, f"invalid YAML{at}: {getattr(exc, 'problem', exc)}") from None
    return parse_scenario(data, source=where)


_PI_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)?)\s*\*?\s*pi\s*(?:/\s*(\d+\.?\d*))?\s*$")
_DEG_RE = re.compile(r"^\s*([+-]?\d+\.?\d*)\s*deg\s*$")


class _Reader:
    """Reads one mapping of the scenario, tracking the field path for error messages."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, Mapping):
            raise ScenarioError(where, f"expected a mapping, got {type(data).__name__}")
        self.data = data
        self.where = where
        self.used: set[str] = set()

    def at(self, key: str) -> str:
        return f"{self.where}.{key}"

    def has(self, key: str) -> bool:
        return key in self.data and self.data[key] is not None

    def raw(self, key: str, default: Any = ..., required: bool = False) -> Any:
        self.used.add(key)
        if key not in self.data or self.data[key] is None:
            if required or default is ...:
                raise ScenarioError(self.at(key), "missing (required)")
            return default
        return self.data[key]

    def num(self, key: str, default: Any = ..., *, lo: float | None = None,
            hi: float | None = None, strict_lo: bool = False, angle: bool = False) -> float:
        value = self.raw(key, default)
        where = self.at(key)
        x = _as_angle(value, where) if angle else _as_float(value, where)
        if lo is not None and (x < lo or (strict_lo and x == lo)):
            op = ">" if strict_lo else ">="
            raise ScenarioError(where, f"expected {op} {lo}, got {value!r}")
        if hi is not None and x > hi:
            raise ScenarioError(where, f"expected <= {hi}, got {value!r}")
        return x

    def integer(self, key: str, default: Any = ...) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(self.at(key), f"expected an integer, got {value!r}")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ScenarioError(self.at(key), f"expected true or false, got {value!r}")
        return value

    def text(self, key: str, default: Any = ...) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise ScenarioError(self.at(key), f"expected a string, got {value!r}")
        return value

    def vec3(self, key: str, default: Any = ...) -> tuple[float, float, float]:
        return _as_vec3(self.raw(key, default), self.at(key))

    def seq(self, key: str, default: Any = ...) -> list[Any]:
        value = self.raw(key, default)
        if not isinstance(value, list):
            raise ScenarioError(self.at(key), f"expected a list, got {type(value).__name__}")
        return value

    def sub(self, key: str) -> _Reader:
        return _Reader(self.raw(key, {}), self.at(key))

    def done(self) -> None:
        unknown = sorted(set(map(str, self.data)) - self.used)
        if unknown:
            raise ScenarioError(self.at(unknown[0]),
                                f"unknown field; expected one of {sorted(self.used)}")


def _as_float(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(where, f"expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ScenarioError(where, f"expected a finite number, got {value!r}")
    return x


def _as_angle(value: Any, where: str) -> float:
    if isinstance(value, str):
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
    return _as_float(value, where)


def _as_vec3(value: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ScenarioError(where, f"expected [x, y, z], got {value!r}")
    x, y, z = (_as_float(v, f"{where}[{k}]") for k, v in enumerate(value))
    return (x, y, z)


def _tank_planes(lo: Sequence[float], hi: Sequence[float]) -> list[Obstacle]:
    return [
        Plane("wall_x-", (lo[0], 0.0, 0.0), (1.0, 0.0, 0.0)),
        Plane("wall_x+", (hi[0], 0.0, 0.0), (-1.0, 0.0, 0.0)),
        Plane("wall_y-", (0.0, lo[1], 0.0), (0.0, 1.0, 0.0)),
        Plane("wall_y+", (0.0, hi[1], 0.0), (0.0, -1.0, 0.0)),
        Plane("floor", (0.0, 0.0, lo[2]), (0.0, 0.0, 1.0)),
        Plane("surface", (0.0, 0.0, hi[2]), (0.0, 0.0, -1.0)),
    ]


def _obstacle(data: Any, where: str) -> Obstacle:
    r = _Reader(data, where)
    name = r.text("name")
    kind = r.text("type")
    ob: Obstacle
    if kind == "sphere":
        ob = Sphere(name, r.vec3("center"), r.num("radius", lo=0.0, strict_lo=True))
    elif kind == "box":
        lo, hi = r.vec3("lo"), r.vec3("hi")
        if any(a >= b for a, b in zip(lo, hi)):
            raise ScenarioError(r.at("hi"), f"expected hi > lo in every axis, got lo={lo} "
                                f"hi={hi}")
        ob = Box(name, lo, hi)
    elif kind == "plane":
        try:
            ob = Plane(name, r.vec3("point"), r.vec3("normal"))
        except ConfigError as exc:
            raise ScenarioError(r.at("normal"), str(exc)) from None
    else:
        raise ScenarioError(r.at("type"), f"expected sphere, box or plane, got {kind!r}")
    r.done()
    return ob


def _params(cls: Any, where: str, **kwargs: Any) -> Any:
    """Build a parameter dataclass; its own validation errors gain the file name."""
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ScenarioError(where, str(exc)) from None


def parse_scenario(data: Any, source: str = "<scenario>") -> Scenario:
    """Validate a scenario mapping (as loaded from YAML) and build a :class:`Scenario`."""
    top = _Reader(data, source)
    where = source
    name = top.text("name")
    description = top.text("description", "")
    tick_hz = top.num("tick_hz", lo=0.0, strict_lo=True)
    settle_s = top.num("settle_s", 10.0, lo=0.0)
    planar = top.boolean("planar", False)

    defaults = top.sub("robot_defaults")
    radius0 = defaults.num("radius", 0.15, lo=0.0, strict_lo=True)
    vmax0 = defaults.num("max_speed", 0.6, lo=0.0, strict_lo=True)
    defaults.done()

    robots: list[RobotSpec] = []
    for k, item in enumerate(top.seq("robots")):
        r = _Reader(item, f"{source}.robots[{k}]")
        robots.append(RobotSpec(
            id=r.integer("id"), initial=r.vec3("initial"),
            radius=r.num("radius", radius0, lo=0.0, strict_lo=True),
            max_speed=r.num("max_speed", vmax0, lo=0.0, strict_lo=True)))
        r.done()
    if not robots:
        raise ScenarioError(f"{source}.robots", "expected at least one robot")
    ids = [r.id for r in robots]
    for i in ids:
        if ids.count(i) > 1:
            raise ScenarioError(f"{source}.robots", f"robot id {i} appears twice")
        if not 0 <= i <= 65535:
            raise ScenarioError(f"{source}.robots", f"robot id {i} outside 0..65535")

    if not top.has("leader"):
        raise ScenarioError(f"{source}.leader", "missing (required): the virtual leader and "
                            "its trajectory")
    lr = top.sub("leader")
    leader_id = lr.integer("id")
    if not 0 <= leader_id <= 65535:
        raise ScenarioError(lr.at("id"), f"expected an id in 0..65535, got {leader_id}")
    if leader_id in ids:
        raise ScenarioError(lr.at("id"), f"the leader's id {leader_id} is also a robot's")
    if not lr.has("waypoints"):
        raise ScenarioError(lr.at("waypoints"), "missing (required): the leader's trajectory")
    waypoints = tuple(_as_vec3(w, f"{lr.where}.waypoints[{k}]")
                      for k, w in enumerate(lr.seq("waypoints")))
    if not waypoints:
        raise ScenarioError(lr.at("waypoints"), "expected at least one waypoint")
    speed = lr.num("speed", lo=0.0, strict_lo=True)
    slowest = min(r.max_speed for r in robots)
    if speed > slowest:
        raise ScenarioError(lr.at("speed"), f"expected <= the robots' max_speed {slowest} "
                            f"(they could not keep up), got {speed}")
    leader = LeaderSpec(leader_id, waypoints, speed, lr.num("start_s", 0.0, lo=0.0))
    lr.done()

    link_ends: list[Link] = []
    link_specs: list[LinkSpec] = []
    all_ids = [leader_id, *ids]
    for k, item in enumerate(top.seq("links")):
        r = _Reader(item, f"{source}.links[{k}]")
        parent, child = r.integer("parent"), r.integer("child")
        for key, rid in (("parent", parent), ("child", child)):
            if rid not in all_ids:
                raise ScenarioError(r.at(key), f"unknown robot {rid}; robots are {ids} "
                                    f"and the leader {leader_id}")
        if child == leader_id:
            raise ScenarioError(r.at("child"), f"the leader {leader_id} cannot be a child")
        link_ends.append(Link(parent, child))
        link_specs.append(LinkSpec(r.num("alpha", angle=True), r.num("beta", 0.0, angle=True),
                                   r.num("d", lo=0.0, strict_lo=True)))
        r.done()
    try:
        graph = FormationGraph(all_ids, link_ends)
    except GraphError as exc:
        raise ScenarioError(f"{source}.links", str(exc)) from None
    if graph.root != leader_id:
        raise ScenarioError(f"{source}.links", f"the root of the tree is robot {graph.root}, "
                            f"expected the leader {leader_id}")

    obstacles: list[Obstacle] = [
        _obstacle(item, f"{source}.obstacles[{k}]")
        for k, item in enumerate(top.seq("obstacles", []))
    ]
    names = [o.name for o in obstacles]
    tank = None
    if top.has("tank"):
        tr = top.sub("tank")
        lo, hi = tr.vec3("lo"), tr.vec3("hi")
        tr.done()
        if any(a >= b for a, b in zip(lo, hi)):
            raise ScenarioError(f"{source}.tank", f"expected hi > lo in every axis, got "
                                f"lo={lo} hi={hi}")
        tank = (lo, hi)
        obstacles += _tank_planes(lo, hi)
        for r_ in robots:
            if any(not (lo[a] + r_.radius <= r_.initial[a] <= hi[a] - r_.radius)
                   for a in range(3)):
                raise ScenarioError(f"{source}.robots", f"robot {r_.id} starts outside the "
                                    f"tank at {list(r_.initial)}")
    for n in names:
        if names.count(n) > 1:
            raise ScenarioError(f"{source}.obstacles", f"obstacle name {n!r} appears twice")

    cr = top.sub("control")
    control = _params(ControlParams, cr.where, k=cr.num("k"), omega=cr.num("omega"),
                      feedforward=cr.boolean("feedforward", True), max_speed=slowest)
    cr.done()
    ar = top.sub("apf")
    apf = _params(APFParams, ar.where, eta=ar.num("eta"), d0=ar.num("d0"),
                  d_r=ar.num("d_r"), d_sen=ar.num("d_sen"), f_max=ar.num("f_max"),
                  delta=ar.num("delta"))
    ar.done()
    gr = top.sub("trigger")
    trigger = _params(TriggerParams, gr.where, sigma=gr.num("sigma"), gamma=gr.num("gamma"),
                      c0=gr.num("c0", 0.0), reset_on_cruise=gr.boolean("reset_on_cruise", True),
                      min_interval=gr.num("min_interval", 0.0))
    gr.done()
    bound = gamma_bound(graph.laplacian())
    if trigger.gamma > bound + 1e-12:
        raise ScenarioError(gr.at("gamma"), f"expected <= {bound:g} (min Re λ(L) / 2, eq. (10)),"
                            f" got {trigger.gamma:g}")
    pr = top.sub("pendulum")
    pendulum = _params(PendulumParams, pr.where, enabled=pr.boolean("enabled", True),
                       m=pr.num("m", 1.0), k_g=pr.num("k_g", 0.5),
                       max_deflection=pr.num("max_deflection", 0.8))
    pr.done()
    yr = top.sub("physics")
    cur = yr.sub("current")
    physics = PhysicsSpec(
        actuator_tau=yr.num("actuator_tau", 0.1, lo=0.0),
        current_mean=cur.vec3("mean", (0.0, 0.0, 0.0)),
        current_std=cur.num("std", 0.0, lo=0.0),
        current_tau=cur.num("tau", 5.0, lo=0.0, strict_lo=True),
        rate_hz=yr.num("rate_hz", max(tick_hz, 50.0), lo=0.0, strict_lo=True))
    cur.done()
    yr.done()
    zr = top.sub("localization")
    localization = LocalizationSpec(
        std_m=zr.num("std_m", 0.01, lo=0.0), depth_std_m=zr.num("depth_std_m", 0.01, lo=0.0),
        rate_hz=zr.num("rate_hz", 10.0, lo=0.0, strict_lo=True), q=zr.num("q", 0.002, lo=0.0))
    zr.done()
    camera = CameraSpec.from_mapping(top.raw("camera", {}), f"{source}.camera")
    sr = top.sub("safety")          # docs/SAFETY.md: default on; enabled: false = the paper
    safety = _params(SafetyParams, sr.where, enabled=sr.boolean("enabled", True),
                     filter=sr.boolean("filter", True), gamma=sr.num("gamma", 2.0),
                     margin=sr.num("margin", 0.03), current=sr.boolean("current", True),
                     current_bandwidth=sr.num("current_bandwidth", 0.5),
                     current_max=sr.num("current_max", 0.2))
    sr.done()
    top.done()
    return Scenario(
        name=name, description=description, source=where, tick_hz=tick_hz, settle_s=settle_s,
        planar=planar, robots=tuple(robots), leader=leader, link_ends=tuple(link_ends),
        links=tuple(link_specs), graph=graph, obstacles=tuple(obstacles), tank=tank,
        control=control, apf=apf, trigger=trigger, pendulum=pendulum, physics=physics,
        localization=localization, camera=camera, raw=dict(data), safety=safety)
