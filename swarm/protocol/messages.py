"""Every message of the wire protocol, defined once: these types are what the world and the agents encode and
decode, and the JSON Schemas in docs/schemas/ and the field tables of docs/protocol.md are generated from them
(``python -m swarm.protocol.docs``), so code and documentation cannot disagree.

Integers follow JSON Schema's ``integer``: ``5`` and ``5.0`` are the integer 5; ``"5"`` and ``true`` are not
numbers. Optional fields are left out when they have no value (``UNSET``); a field that may be ``null`` says so.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, ClassVar, Literal

from msgspec import UNSET, Meta, Struct, UnsetType

from swarm.core.kinds import EventKind, Outcome, RobotStatus
from swarm.ids import ID_PATTERN

__all__ = [
    "MAX_CELLS",
    "MAX_COORDINATE",
    "MAX_ITEMS",
    "MAX_POPULATION",
    "MESSAGE_TYPES",
    "PROTOCOL_VERSION",
    "Body",
    "Cells",
    "Cmd",
    "Debug",
    "DebugMap",
    "Error",
    "Event",
    "Info",
    "InfoMap",
    "InfoObstacle",
    "InfoRobot",
    "InfoShape",
    "InfoTarget",
    "Integer",
    "Join",
    "JoinOk",
    "Kinematics",
    "LaserScan",
    "Message",
    "Mode",
    "ObstacleState",
    "Phase",
    "RobotConfig",
    "RobotState",
    "Sense",
    "Sensor",
    "Severity",
    "Shape",
    "ShapeState",
    "State",
    "Status",
    "TargetState",
    "Tick",
    "Velocity",
]

PROTOCOL_VERSION = 1
MAX_COORDINATE = 1e9  # metres; a position beyond this is garbage, not a place
MAX_ITEMS = 10_000  # bodies, robots or events in one message
MAX_POPULATION = 1000  # points of a debug message's population
MAX_CELLS = 120  # a debug map's cells per side
MAX_VERTICES = 10_000  # points of one shape


class Integer(int):
    """An integer written as JSON Schema's ``integer`` (``5`` or ``5.0``), within ``[minimum, maximum]``."""

    minimum: ClassVar[int] = 0
    maximum: ClassVar[int] = 2**62 - 1
    description: ClassVar[str] = ""


class Version(Integer):
    minimum = maximum = PROTOCOL_VERSION
    description = "the protocol version"


class Tick(Integer):
    description = "a tick, counted from 0"


class Count(Integer):
    description = "a non-negative integer"


class MaxTicks(Integer):
    minimum = 1
    description = "the tick at which the run ends if the end rule is not met"


class Cells(Integer):
    minimum, maximum = 2, MAX_CELLS
    description = "grid cells per side"


class Mode(StrEnum):
    LOCKSTEP = "lockstep"  # a tick waits for every driven robot's command, up to the step timeout
    REALTIME = "realtime"  # a tick lasts the tick period


class Phase(StrEnum):
    WAITING = "waiting"
    RUNNING = "running"
    ENDED = "ended"


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"


Id = Annotated[str, Meta(pattern=ID_PATTERN, description="1-64 letters, digits, '_', '-', '.'")]
Coordinate = Annotated[float, Meta(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Point = Annotated[tuple[Coordinate, Coordinate], Meta(description="[x, y] in metres")]
Bounds = Annotated[
    tuple[Coordinate, Coordinate, Coordinate, Coordinate], Meta(description="[xmin, ymin, xmax, ymax] in metres")
]
Metres = Annotated[float, Meta(ge=0, le=MAX_COORDINATE, description="metres")]
PositiveMetres = Annotated[float, Meta(gt=0, le=MAX_COORDINATE, description="metres")]
Seconds = Annotated[float, Meta(ge=0, le=1e12, description="seconds")]
PositiveSeconds = Annotated[float, Meta(gt=0, le=1e12, description="seconds")]
Milliseconds = Annotated[float, Meta(ge=0, le=1e12, description="milliseconds")]
Finite = Annotated[float, Meta(ge=-1e300, le=1e300)]
Radians = Annotated[float, Meta(ge=-1e6, le=1e6, description="radians, counter-clockwise from +x")]
Heading = Annotated[float, Meta(ge=-4.0, le=4.0, description="radians in [-π, π], counter-clockwise from +x")]
Speed = Annotated[float, Meta(ge=-1e9, le=1e9, description="m/s")]
Motion = Annotated[
    tuple[Finite, Finite],
    Meta(
        description="[vx, vy] in m/s: the world's own move of the body over the last tick / dt (exact, not an "
        "estimate); [0, 0] at tick 0 and for a body that did not move"
    ),
]
TurnRate = Annotated[float, Meta(ge=-1e9, le=1e9, description="rad/s, counter-clockwise")]
Text = Annotated[str, Meta(max_length=256)]
Packed = Annotated[
    str,
    Meta(
        pattern=r"^[A-Za-z0-9+/]*={0,2}$",
        max_length=4 * 64 * 1024,
        title="packed float32",
        description="base64 (RFC 4648, standard alphabet, padded) of little-endian IEEE-754 float32 numbers",
        extra_json_schema={"contentEncoding": "base64"},
    ),
]


PackedSurface = Annotated[
    str,
    Meta(
        pattern=r"^[A-Za-z0-9+/]*={0,2}$",
        max_length=12 * 1024 * 1024,  # within what the world may send (16 MiB): ~590 000 segments
        title="packed float32",
        description="base64 (RFC 4648, standard alphabet, padded) of little-endian IEEE-754 float32 numbers",
        extra_json_schema={"contentEncoding": "base64"},
    ),
]


class Message(Struct, tag_field="type", kw_only=True):
    """Every message: ``v`` (the protocol version) and ``type`` (its name)."""

    v: Version = PROTOCOL_VERSION  # type: ignore[assignment]


# -- joining -------------------------------------------------------------------------------------------------------


class Join(Message, tag="join"):
    """agent -> world: the payload of a get on ``swarm/<run>/join/<robot>``."""

    robot: Annotated[Id, Meta(description="the robot to drive: equal to the key's last chunk")]
    pid: Annotated[Count | None, Meta(description="the agent's process id, for the report")] | UnsetType = UNSET
    agent: Annotated[str, Meta(max_length=128, description="the agent's name, for the report")] = ""
    nonce: Annotated[
        str,
        Meta(
            max_length=128,
            description="the same in every join this agent sends (16 random hex digits, say): a join repeated "
            "while its grant is pending or held (a late reply; a world out of sight) gets that grant again",
        ),
    ] = ""


class Kinematics(Struct, kw_only=True):
    """How the robot moves (docs/scenarios.md, kinematics): a limit that is null does not apply."""

    kind: Annotated[
        Literal["holonomic", "unicycle", "ackermann"],
        Meta(
            description="holonomic: moves any way within its moving step; unicycle: differential drive; ackermann: "
            "car-like"
        ),
    ]
    max_speed: Annotated[Speed, Meta(description="m/s, at most moving_step / dt")]
    max_angular_speed: Annotated[TurnRate | None, Meta(description="rad/s (unicycle)")] = None
    max_acceleration: Annotated[Speed | None, Meta(description="m/s²")] = None
    max_angular_acceleration: Annotated[TurnRate | None, Meta(description="rad/s²")] = None
    wheelbase: Annotated[Metres | None, Meta(description="m (ackermann)")] = None
    max_steering: Annotated[Radians | None, Meta(description="rad (ackermann)")] = None
    max_steering_rate: Annotated[TurnRate | None, Meta(description="rad/s on the steering angle (ackermann)")] = None
    speed_noise: Annotated[float, Meta(ge=0, le=1e6, description="std of the factor on the applied speed")] = 0.0
    turn_noise: Annotated[TurnRate, Meta(description="std of the rad/s added to the applied turn rate")] = 0.0
    reverse: Annotated[bool, Meta(description="it may drive backwards toward a waypoint behind it")] = False


class Sensor(Struct, kw_only=True):
    """What the robot senses with (docs/scenarios.md, sensor)."""

    kind: Annotated[
        Literal["disc", "lidar"],
        Meta(description="disc: bodies within range, exactly; lidar: a scan, and nothing else"),
    ]
    fov: Annotated[float, Meta(gt=0, le=6.3, description="field of view (rad), centred on the heading")]
    beams: Annotated[Count, Meta(description="lidar: beams per scan")] | UnsetType = UNSET
    angle_min: Annotated[Radians, Meta(description="lidar: the first beam's angle from the heading")] | UnsetType = (
        UNSET
    )
    angle_increment: Annotated[Radians, Meta(description="lidar: the angle between beams")] | UnsetType = UNSET
    noise: Annotated[Metres, Meta(description="lidar: std of the range noise (m)")] | UnsetType = UNSET
    dropout: Annotated[float, Meta(ge=0, lt=1, description="lidar: chance a beam returns nothing")] | UnsetType = UNSET


class RobotConfig(Struct, kw_only=True):
    """The robot an agent drives: its body, its sensor and the scenario's planner configuration."""

    id: Id
    start: Annotated[Point, Meta(description="where the robot started")]
    radius: PositiveMetres
    sensor_range: Annotated[Metres, Meta(description="bodies whose surface is this close to its centre are sensed")]
    moving_step: Annotated[PositiveMetres, Meta(description="the farthest a robot moves in one tick")]
    target: Annotated[Id | None, Meta(description="the target it chases, if any")]
    catch_radius: Annotated[Metres, Meta(description="the target is caught once its centre is this close")]
    planner: Annotated[
        dict[str, Any], Meta(description="the scenario's planner: `name` and its parameters (an agent may ignore it)")
    ]
    heading: Annotated[Heading, Meta(description="its heading at the start (rad)")] = 0.0
    kinematics: Kinematics | UnsetType = UNSET
    sensor: Sensor | UnsetType = UNSET


class JoinOk(Message, tag="join_ok"):
    """world -> agent: the reply to an accepted join."""

    run_id: Id
    token: Annotated[str, Meta(max_length=128, description="put it in every cmd of this robot")]
    seed: Annotated[Count, Meta(description="the run's seed (our agents derive their random stream from it)")]
    tick: Annotated[Tick, Meta(description="the world's tick now (a rejoining agent continues from there)")]
    dt: Annotated[PositiveSeconds, Meta(description="seconds of simulated time per tick")]
    bounds: Bounds
    max_ticks: MaxTicks
    mode: Mode
    step_timeout: Annotated[PositiveSeconds, Meta(description="lockstep: how long a tick waits for commands")]
    tick_period: Annotated[PositiveSeconds, Meta(description="realtime: how long a tick lasts")]
    robot: RobotConfig


# -- a tick --------------------------------------------------------------------------------------------------------


class Body(Struct, kw_only=True):
    """A sensed disc: an obstacle or a peer robot."""

    id: Annotated[Id, Meta(description="stable across ticks")]
    position: Point
    radius: Metres
    velocity: Motion | UnsetType = UNSET


ShapePoints = Annotated[
    list[Point],
    Meta(
        min_length=2,
        max_length=MAX_VERTICES,
        description="the vertices as they are now, in order (a polygon: at least 3, its last joined to its first)",
    ),
]
Closed = Annotated[bool, Meta(description="true: a polygon (a box is sent as its four corners); false: a wall")]
Thickness = Annotated[Metres, Meta(description="a wall's thickness: its surface lies half of it from the polyline")]


class Shape(Struct, kw_only=True):
    """A sensed obstacle that is not a disc: a polygon, or a wall (a polyline with a thickness)."""

    id: Annotated[Id, Meta(description="stable across ticks; shared with the discs' ids")]
    closed: Closed
    points: ShapePoints
    thickness: Thickness = 0.0


class LaserScan(Struct, kw_only=True):
    """A lidar robot's scan, laid out as ROS sensor_msgs/LaserScan: beam b points at heading + angle_min + b ·
    angle_increment and reads ranges[b] metres; +inf is no return within range_max."""

    angle_min: Annotated[Radians, Meta(description="the first beam's angle from the robot's heading (rad)")]
    angle_increment: Annotated[Radians, Meta(description="the angle from one beam to the next (rad)")]
    range_max: Annotated[PositiveMetres, Meta(description="the lidar's range: the robot's sensor_range (m)")]
    ranges_f32: Annotated[Packed, Meta(description="one float32 per beam")]


class Sense(Message, tag="sense"):
    """world -> agent on ``swarm/<run>/sense/<robot>``: what the robot senses at a tick."""

    tick: Tick
    time: Annotated[Seconds, Meta(description="tick · dt")]
    robot: Id
    position: Point
    target: Annotated[Point | None, Meta(description="the target's position, wherever it is; null once caught")]
    target_id: Id | None
    obstacles: Annotated[
        list[Body], Meta(max_length=MAX_ITEMS, description="obstacles whose surface is within sensor range")
    ]
    peers: Annotated[list[Body], Meta(max_length=MAX_ITEMS, description="robots whose surface is within sensor range")]
    deadline: Annotated[
        PositiveSeconds | None, Meta(description="seconds the world waits for the command (lockstep) or the period")
    ]
    shapes: (
        Annotated[
            list[Shape],
            Meta(
                max_length=MAX_ITEMS,
                description="boxes, polygons and walls whose surface is within sensor range (a map's surface: "
                "thin walls `map.<k>`); absent if none",
            ),
        ]
        | UnsetType
    ) = UNSET
    heading: Annotated[Heading, Meta(description="the robot's heading now")] | UnsetType = UNSET
    scan: Annotated[LaserScan, Meta(description="lidar robots: the scan (their only view of bodies)")] | UnsetType = (
        UNSET
    )


class Velocity(Struct, kw_only=True):
    """A velocity command: forward speed and turn rate, held for the tick, within the robot's limits."""

    v: Speed
    omega: TurnRate


class Cmd(Message, tag="cmd", kw_only=True):
    """agent -> world on ``swarm/<run>/cmd/<robot>``: the waypoint (or the velocity) for a tick."""

    tick: Annotated[Tick, Meta(description="the tick of the sense message it answers")]
    waypoint: (
        Annotated[
            Point,
            Meta(
                description="where to go (farther than one moving step is clipped to it; a steering robot drives "
                "toward it within its limits); give exactly one of waypoint and velocity"
            ),
        ]
        | UnsetType
    ) = UNSET
    velocity: Annotated[Velocity, Meta(description="instead of a waypoint: speed and turn rate")] | UnsetType = UNSET
    token: Annotated[str, Meta(max_length=128, description="the join token")]
    plan_ms: Annotated[Milliseconds, Meta(description="planning time, for the world's report")] | UnsetType = UNSET

    def __post_init__(self) -> None:
        if (self.waypoint is UNSET) == (self.velocity is UNSET):
            raise ValueError("give exactly one of waypoint and velocity")


class RobotState(Struct, kw_only=True):
    id: Id
    position: Point
    radius: Metres
    status: RobotStatus
    clearance: Annotated[
        Finite | None, Meta(description="smallest surface-to-surface gap to any body now (m); null if none")
    ]
    target_distance: Annotated[Metres | None, Meta(description="distance to its target (m); null if none")]
    heading: Heading | UnsetType = UNSET
    velocity: Motion | UnsetType = UNSET
    scan_f32: (
        Annotated[Packed, Meta(description="lidar robots: this tick's ranges (layout in info's sensor)")] | UnsetType
    ) = UNSET


class ObstacleState(Struct, kw_only=True):
    id: Id
    position: Point
    radius: Metres
    detected_by: Annotated[list[Id], Meta(max_length=MAX_ITEMS, description="robots that sense it now")]
    velocity: Motion | UnsetType = UNSET


class ShapeState(Struct, kw_only=True):
    id: Id
    closed: Closed
    points: ShapePoints
    thickness: Thickness = 0.0
    detected_by: Annotated[list[Id], Meta(max_length=MAX_ITEMS, description="robots that sense it now")]


class TargetState(Struct, kw_only=True):
    id: Id
    position: Point
    caught: bool


class Event(Struct, kw_only=True):
    kind: EventKind
    robot: Id
    other: Annotated[Text, Meta(description="the obstacle, target or `robot:<id>` involved")] = ""
    detail: Text = ""


class State(Message, tag="state"):
    """world -> anyone on ``swarm/<run>/state``: ground truth after a tick (and at tick 0, before any move)."""

    tick: Tick
    time: Seconds
    robots: Annotated[list[RobotState], Meta(max_length=MAX_ITEMS)]
    obstacles: Annotated[list[ObstacleState], Meta(max_length=MAX_ITEMS)]
    targets: Annotated[list[TargetState], Meta(max_length=MAX_ITEMS)]
    events: Annotated[list[Event], Meta(max_length=MAX_ITEMS, description="what happened in this tick")]
    shapes: (
        Annotated[list[ShapeState], Meta(max_length=MAX_ITEMS, description="the obstacles that are not discs")]
        | UnsetType
    ) = UNSET


class Status(Message, tag="status"):
    """world -> anyone on ``swarm/<run>/status``: the run's phase (and, once ended, its outcome)."""

    phase: Phase
    tick: Tick
    max_ticks: MaxTicks
    joined: Annotated[list[Id], Meta(max_length=MAX_ITEMS, description="robots driven by an agent")]
    robots: Annotated[list[Id], Meta(max_length=MAX_ITEMS, description="every robot of the run")]
    outcome: Annotated[Outcome, Meta(description="only when the phase is `ended`")] | UnsetType = UNSET


class Error(Message, tag="error"):
    """world -> anyone on ``swarm/<run>/errors/<robot>``: why an input was rejected (or, as a warning, changed)."""

    severity: Severity
    robot: Annotated[str, Meta(max_length=64, description="the robot the input was for; `_` if its key named none")]
    key: Annotated[str, Meta(max_length=256, description="the key the input arrived on")]
    tick: Annotated[Tick | None, Meta(description="the world's tick")]
    reason: Annotated[str, Meta(max_length=512)]


class InfoRobot(Struct, kw_only=True):
    id: Id
    start: Point
    radius: PositiveMetres
    sensor_range: Metres
    moving_step: PositiveMetres
    target: Id | None
    catch_radius: Metres
    planner: Annotated[str, Meta(max_length=64)]
    heading: Heading = 0.0
    kinematics: Kinematics | UnsetType = UNSET
    sensor: Sensor | UnsetType = UNSET


class InfoObstacle(Struct, kw_only=True):
    id: Id
    radius: Metres


class InfoShape(Struct, kw_only=True):
    id: Id
    closed: Closed
    thickness: Thickness = 0.0
    moving: Annotated[bool, Meta(description="it moves or turns (else its points never change)")] = False


class InfoTarget(Struct, kw_only=True):
    id: Id


class InfoMap(Struct, kw_only=True):
    """The scenario's occupancy map: its grid and the exact boundary of its occupied cells."""

    source: Annotated[str, Meta(max_length=256, description="the map_server YAML file")]
    resolution: PositiveMetres
    origin: Annotated[Point, Meta(description="the lower-left corner of the grid")]
    size: Annotated[tuple[Count, Count], Meta(description="[width, height] in cells")]
    segments_f32: Annotated[
        PackedSurface,
        Meta(description="the occupied region's boundary: x0, y0, x1, y1 per segment; segment k is map.<k>"),
    ]


class Info(Message, tag="info"):
    """world -> anyone: the reply to a get on ``swarm/<run>/info``, the run's fixed facts."""

    run_id: Id
    scenario: Annotated[str, Meta(max_length=256)]
    seed: Count
    dt: PositiveSeconds
    bounds: Bounds
    max_ticks: MaxTicks
    mode: Mode
    robots: Annotated[list[InfoRobot], Meta(max_length=MAX_ITEMS)]
    obstacles: Annotated[list[InfoObstacle], Meta(max_length=MAX_ITEMS)]
    targets: Annotated[list[InfoTarget], Meta(max_length=MAX_ITEMS)]
    shapes: Annotated[list[InfoShape], Meta(max_length=MAX_ITEMS)] | UnsetType = UNSET
    map: InfoMap | UnsetType = UNSET


# -- planning data for recorders -------------------------------------------------------------------------------------


class DebugMap(Struct, kw_only=True):
    """A robot's imaginary map on an n × n grid: value i·n + j is the fitness at (origin + (j, i) · cell)."""

    origin: Annotated[Point, Meta(description="the grid's lower-left point")]
    cell: PositiveMetres
    cells: Cells
    values: Annotated[list[Finite], Meta(max_length=MAX_CELLS**2, description="cells² numbers")] | UnsetType = UNSET
    values_f32: Annotated[Packed, Meta(description="instead of values: the same numbers, packed")] | UnsetType = UNSET

    def __post_init__(self) -> None:
        if (self.values is UNSET) == (self.values_f32 is UNSET):
            raise ValueError("give exactly one of map.values and map.values_f32")


class Debug(Message, tag="debug"):
    """agent -> recorders: planning data of a tick, attached to its cmd or put on ``swarm/<run>/debug/<robot>``."""

    tick: Tick
    robot: Annotated[Id, Meta(description="equal to the robot of the key or of the cmd it rides on")]
    position: Point
    waypoint: Point
    plan_ms: Milliseconds
    fitness: Annotated[Finite | None, Meta(description="the waypoint's fitness")] | UnsetType = UNSET
    trapped: Annotated[bool, Meta(description="a trap was detected and the hills raised")] | UnsetType = UNSET
    population: (
        Annotated[list[Point], Meta(max_length=MAX_POPULATION, description="the final SOMA population")] | UnsetType
    ) = UNSET
    population_f32: (
        Annotated[Packed, Meta(description="instead of population: x0, y0, x1, y1, … packed")] | UnsetType
    ) = UNSET
    map: DebugMap | UnsetType = UNSET

    def __post_init__(self) -> None:
        if self.population is not UNSET and self.population_f32 is not UNSET:
            raise ValueError("give population or population_f32, not both")


MESSAGE_TYPES: tuple[type[Message], ...] = (Join, JoinOk, Sense, Cmd, State, Status, Error, Info, Debug)
MessageType = Literal["join", "join_ok", "sense", "cmd", "state", "status", "error", "info", "debug"]
