"""The scenario file format, declared once: msgspec Structs, defaults, JSON Schema.

Every section of a scenario YAML file is a frozen ``msgspec.Struct`` below with
``forbid_unknown_fields`` (a typo is an error, never a silent default), its field types
carrying their ranges (``Annotated[float, Meta(gt=0)]``), and its defaults. A default is
written once: here for the file's own fields, or in the runtime class the section fills
where that class has one (the control gains in ``swarm.control``, :class:`CameraSpec`),
which the declarations below read. :func:`swarm.config.scenario.parse_scenario` checks a
file against :class:`ScenarioFile` (types, ranges, required and unknown fields), then
checks what involves several fields (the tree, ids, the tank, the trigger bound) and
builds the :class:`~swarm.config.scenario.Scenario`.

Why msgspec and not pydantic v2: the wire schemas (``swarm.net.messages``) are msgspec
already, so one library validates both the bytes and the files; it adds no second
dependency (pydantic-core is a 2 MB compiled extension and pydantic adds ~0.3 s to
every process's import, which every robot, camera and physics process would pay);
and it generates the JSON Schema (:func:`json_schema`) from the same declarations.
pydantic would report every error of a file at once where msgspec stops at the first;
the loader reported one before too, so nothing is lost.

The generated schema is shipped as ``docs/scenario.schema.json`` (editors validate YAML
with it, e.g. ``# yaml-language-server: $schema=...``); regenerate it with::

    python -m swarm.config.schema > docs/scenario.schema.json

and a test checks that the shipped file is the generated one. The schema cannot say two
things the loader does: ``key: null`` is read as "not given", and the cross-field rules
above.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Union

import msgspec
from msgspec import Meta

from swarm.config.camera import CameraSection
from swarm.config.validate import Angle, Finite, NonNegative, Positive, Vec3
from swarm.control.laws import ControlParams
from swarm.control.pendulum import PendulumParams
from swarm.control.safety import SafetyParams
from swarm.control.trigger import PredictiveParams, TriggerParams

__all__ = [
    "BAUD_RATES",
    "DRIVER_TIMEOUT_S",
    "PHYSICS_MIN_RATE_HZ",
    "ScenarioFile",
    "json_schema",
    "physics_rate_hz",
]

Id = Annotated[int, Meta(ge=0, le=65535)]
"""A robot id (the wire schema's range, ``swarm.net.messages.MAX_ID``)."""

PHYSICS_MIN_RATE_HZ = 50.0
"""Slowest default step rate of the physics process, Hz (see :func:`physics_rate_hz`)."""


DEFAULT_TOLERANCE_M = 0.1
"""m: a robot whose final formation error is above it has not converged (the run's
verdict, swarm/ops/verdict.py), unless the scenario's ``tolerance_m`` says otherwise."""


def physics_rate_hz(tick_hz: float, given: float | None = None) -> float:
    """The physics process's step rate: ``physics.rate_hz`` if given, else the control
    tick but at least :data:`PHYSICS_MIN_RATE_HZ` (so a slow tick still gets contact
    resolution fine enough).

    >>> physics_rate_hz(20.0), physics_rate_hz(100.0), physics_rate_hz(20.0, 30.0)
    (50.0, 100.0, 30.0)
    """
    return float(given) if given is not None else max(float(tick_hz), PHYSICS_MIN_RATE_HZ)


class _Section(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """A mapping of the file: unknown keys rejected, fields by name."""


class RobotDefaults(_Section, frozen=True, kw_only=True):
    """``robot_defaults:``: what a robot entry leaves out."""

    radius: Positive = 0.15
    max_speed: Positive = 0.6


DRIVER_TIMEOUT_S = 0.5
"""Default link-silence timeout of a hardware driver, s: the controller stops the
thrusters when no frame came for this long (agents/drivers/link.py)."""

BAUD_RATES = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000,
              921600, 1000000, 1152000, 1500000, 2000000)
"""Baud rates a serial driver accepts (POSIX ``termios`` speeds from 9600 up)."""

DriverTimeout = Annotated[float, Meta(ge=0.001, le=65.0)]
"""s; a frame carries it as uint16 milliseconds."""


class _Driver(_Section, frozen=True, kw_only=True, tag_field="kind"):
    """``robots[i].driver:``: where the robot's commands go (docs/HARDWARE.md §5)."""


class PhysicsDriverEntry(_Driver, frozen=True, kw_only=True, tag="physics"):
    """``{kind: physics}``: a virtual robot, moved by the pool-physics process (default)."""


class SerialDriverEntry(_Driver, frozen=True, kw_only=True, tag="serial"):
    """``{kind: serial, device, baud, timeout_s}``: frames on a serial line to the
    robot's thruster controller."""

    device: Annotated[str, Meta(min_length=1)]
    baud: Annotated[int, Meta(gt=0)] = 115200
    """One of :data:`BAUD_RATES` (checked by the loader)."""
    timeout_s: DriverTimeout = DRIVER_TIMEOUT_S


class UdpDriverEntry(_Driver, frozen=True, kw_only=True, tag="udp"):
    """``{kind: udp, host, port, timeout_s}``: the same frames as UDP datagrams."""

    host: Annotated[str, Meta(min_length=1)]
    port: Annotated[int, Meta(ge=1, le=65535)]
    timeout_s: DriverTimeout = DRIVER_TIMEOUT_S


DriverEntry = Union[PhysicsDriverEntry, SerialDriverEntry, UdpDriverEntry]  # noqa: UP007


class RobotEntry(_Section, frozen=True, kw_only=True):
    """One entry of ``robots:``; radius and max_speed default to ``robot_defaults``;
    ``driver`` absent: ``{kind: physics}`` (a virtual robot)."""

    id: Id
    initial: Vec3
    radius: Positive | None = None
    max_speed: Positive | None = None
    driver: DriverEntry | None = None


class SteerSection(_Section, frozen=True, kw_only=True):
    """``leader.steer:``: a leader steered live (swarm/control/steering.py): heading and
    speed change at seeded random instants, nothing published in advance; ``swarm steer``
    lets a person steer it. The leader starts at its only waypoint at ``leader.speed``."""

    duration_s: Positive
    mean_interval_s: Positive = 8.0
    max_turn: Angle = 1.0
    speed_min: Positive
    speed_max: Positive
    heading: Angle = 0.0
    margin_m: NonNegative = 1.0
    seed: Annotated[int, Meta(ge=0)] = 0


class LeaderSection(_Section, frozen=True, kw_only=True):
    """``leader:``: the virtual leader's id and its reference trajectory (waypoints at a
    constant speed, or ``steer``)."""

    id: Id
    waypoints: list[Vec3]
    speed: Positive
    start_s: NonNegative = 0.0
    steer: SteerSection | None = None


class LinkEntry(_Section, frozen=True, kw_only=True):
    """One entry of ``links:``: parent, child and the desired link (alpha, beta, d)."""

    parent: int
    child: int
    alpha: Angle
    beta: Angle = 0.0
    d: Positive


class _Obstacle(_Section, frozen=True, kw_only=True, tag_field="type"):
    name: str


class SphereEntry(_Obstacle, frozen=True, kw_only=True, tag="sphere"):
    """``{type: sphere, name, center, radius}``."""

    center: Vec3
    radius: Positive


class BoxEntry(_Obstacle, frozen=True, kw_only=True, tag="box"):
    """``{type: box, name, lo, hi}`` (axis-aligned)."""

    lo: Vec3
    hi: Vec3


class PlaneEntry(_Obstacle, frozen=True, kw_only=True, tag="plane"):
    """``{type: plane, name, point, normal}``: the half-space the normal points into is free."""

    point: Vec3
    normal: Vec3


ObstacleEntry = Union[SphereEntry, BoxEntry, PlaneEntry]  # noqa: UP007


class TankSection(_Section, frozen=True, kw_only=True):
    """``tank:``: the box the robots swim in (six walls)."""

    lo: Vec3
    hi: Vec3


class ControlSection(_Section, frozen=True, kw_only=True):
    """``control:``: gains of the formation control law (ranges: ``ControlParams``)."""

    k: Finite
    omega: Finite
    feedforward: bool = ControlParams.feedforward


class APFSection(_Section, frozen=True, kw_only=True):
    """``apf:``: the artificial potential field (ranges: ``APFParams``)."""

    eta: Finite
    d0: Finite
    d_r: Finite
    d_sen: Finite
    f_max: Finite
    delta: Finite


class PredictiveSection(_Section, frozen=True, kw_only=True):
    """``trigger.predictive:``: the predictive trigger's parameters (docs/PREDICTIVE.md §9;
    ranges: ``PredictiveParams``). ``theta`` absent: the static rule; ``lag_tau`` absent:
    the scenario's ``physics.actuator_tau``."""

    rho: Finite = PredictiveParams.rho
    floor: Finite = PredictiveParams.floor
    pred: Finite = PredictiveParams.pred
    heartbeat_s: Finite = PredictiveParams.heartbeat_s
    lam: Finite = PredictiveParams.lam
    theta: Finite | None = None
    cmd_deadband: Finite = PredictiveParams.cmd_deadband
    drift_gain: Finite = PredictiveParams.drift_gain
    drift_min_s: Finite = PredictiveParams.drift_min_s
    lag_tau: Finite | None = None
    plans: bool = PredictiveParams.plans
    settle_s: Finite | None = PredictiveParams.settle_s
    pred_filter_s: Finite = PredictiveParams.pred_filter_s
    bias_budget: Finite | None = PredictiveParams.bias_budget
    bias_pred: bool = PredictiveParams.bias_pred
    rest_s: Finite | None = PredictiveParams.rest_s
    area_s: Finite = PredictiveParams.area_s
    area_deadband: Finite = PredictiveParams.area_deadband
    area_sigma_k: Finite = PredictiveParams.area_sigma_k
    heartbeat_backoff: Finite = PredictiveParams.heartbeat_backoff
    heartbeat_max_s: Finite = PredictiveParams.heartbeat_max_s


class TriggerSection(_Section, frozen=True, kw_only=True):
    """``trigger:``: the communication trigger (ranges: ``TriggerParams``); ``policy`` is
    what ``--trigger`` defaults to (``event``, the paper's, unless it says otherwise)."""

    sigma: Finite
    gamma: Finite
    c0: Finite = TriggerParams.c0
    reset_on_cruise: bool = TriggerParams.reset_on_cruise
    min_interval: Finite = TriggerParams.min_interval
    policy: str = "event"
    predictive: PredictiveSection = msgspec.field(default_factory=PredictiveSection)


class PendulumSection(_Section, frozen=True, kw_only=True):
    """``pendulum:``: the virtual-pendulum link adaptation (ranges: ``PendulumParams``)."""

    enabled: bool = PendulumParams.enabled
    m: Finite = PendulumParams.m
    k_g: Finite = PendulumParams.k_g
    max_deflection: Finite = PendulumParams.max_deflection


class GustSection(_Section, frozen=True, kw_only=True):
    """``physics.current.gusts:``: the drift changes at random instants (Poisson, mean
    interval s) to a random strength (uniform in [0, strength], m/s) and horizontal
    direction, reached by a ramp of ``ramp_s`` (swarm/control/current.py)."""

    mean_interval_s: Positive
    strength: NonNegative
    ramp_s: NonNegative = 1.0
    seed: Annotated[int, Meta(ge=0)] = 0


class WaveSection(_Section, frozen=True, kw_only=True):
    """``physics.current.waves:``: a periodic surge ``a sin(2π t / T + φ)`` along the
    horizontal ``direction`` (swarm/control/current.py)."""

    amplitude: NonNegative
    period_s: Positive
    direction: Angle = 0.0
    phase: Angle = 0.0


class TurbulenceSection(_Section, frozen=True, kw_only=True):
    """``physics.current.turbulence:``: a horizontal Ornstein–Uhlenbeck current sampled on
    a time grid of ``grid_s`` (the same at any step rate; swarm/control/current.py)."""

    std: NonNegative
    tau: Positive
    grid_s: Positive = 0.5
    seed: Annotated[int, Meta(ge=0)] = 0


class CurrentSection(_Section, frozen=True, kw_only=True):
    """``physics.current:``: mean water current, its per-step Ornstein–Uhlenbeck
    fluctuation (``std``, ``tau``), and the time-varying water of a lake (``gusts``,
    ``waves``, ``turbulence``: functions of simulation time, seeded)."""

    mean: Vec3 = (0.0, 0.0, 0.0)
    std: NonNegative = 0.0
    tau: Positive = 5.0
    gusts: GustSection | None = None
    waves: WaveSection | None = None
    turbulence: TurbulenceSection | None = None


class PhysicsSection(_Section, frozen=True, kw_only=True):
    """``physics:``: actuator lag, step rate (default :func:`physics_rate_hz`), current."""

    actuator_tau: NonNegative = 0.1
    rate_hz: Positive | None = None
    current: CurrentSection = msgspec.field(default_factory=CurrentSection)


class LocalizationSection(_Section, frozen=True, kw_only=True):
    """``localization:``: the engine's localization-noise model."""

    std_m: NonNegative = 0.01
    depth_std_m: NonNegative = 0.01
    rate_hz: Positive = 10.0
    q: NonNegative = 0.002
    miss_prob: Annotated[float, Meta(ge=0.0, lt=1.0)] = 0.0
    """A fix is missed with this probability, per robot per fix."""
    enabled: bool = False
    """The engine localizes with this model even without ``--noise``."""


class PathObstaclesSection(_Section, frozen=True, kw_only=True):
    """``obstacles_on_paths:``: ``count`` spheres placed at random (seeded) on robots'
    nominal paths, ``off_path_m`` off them (swarm/config/obstacles.py)."""

    count: Annotated[int, Meta(ge=0, le=64)]
    radius: Positive = 0.2
    off_path_m: tuple[NonNegative, NonNegative] = (0.0, 0.1)
    from_start_m: NonNegative = 1.0
    apart_m: NonNegative = 1.0
    seed: Annotated[int, Meta(ge=0)] = 0


class SafetySection(_Section, frozen=True, kw_only=True):
    """``safety:``: the safety filter and current rejection (docs/SAFETY.md; ranges:
    ``SafetyParams``). ``enabled: false`` is the paper's controller."""

    enabled: bool = SafetyParams.enabled
    filter: bool = SafetyParams.filter
    gamma: Finite = SafetyParams.gamma
    margin: Finite = SafetyParams.margin
    current: bool = SafetyParams.current
    current_bandwidth: Finite = SafetyParams.current_bandwidth
    current_max: Finite = SafetyParams.current_max


class ScenarioFile(_Section, frozen=True, kw_only=True):
    """A whole scenario file, as written."""

    name: str
    description: str = ""
    tick_hz: Positive
    settle_s: NonNegative = 10.0
    planar: bool = False
    tolerance_m: Positive = DEFAULT_TOLERANCE_M
    robot_defaults: RobotDefaults = msgspec.field(default_factory=RobotDefaults)
    robots: list[RobotEntry]
    leader: LeaderSection
    links: list[LinkEntry]
    obstacles: list[ObstacleEntry] = msgspec.field(default_factory=list)
    obstacles_on_paths: PathObstaclesSection | None = None
    tank: TankSection | None = None
    control: ControlSection
    apf: APFSection
    trigger: TriggerSection
    pendulum: PendulumSection = msgspec.field(default_factory=PendulumSection)
    physics: PhysicsSection = msgspec.field(default_factory=PhysicsSection)
    localization: LocalizationSection = msgspec.field(default_factory=LocalizationSection)
    camera: CameraSection = msgspec.field(default_factory=CameraSection)  # type: ignore[valid-type]
    safety: SafetySection = msgspec.field(default_factory=SafetySection)


def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario file, generated from the Structs."""
    schema = msgspec.json.schema(ScenarioFile)
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "swarm scenario",
        "description": "A scenario file of the swarm runtime (swarm/config/schema.py; "
                       "docs/SCENARIOS.md). `key: null` means the key is not given.",
        **schema,
    }


def json_schema_text() -> str:
    """:func:`json_schema` as the text shipped in ``docs/scenario.schema.json``."""
    return json.dumps(json_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


if __name__ == "__main__":  # pragma: no cover - python -m swarm.config.schema
    print(json_schema_text(), end="")
