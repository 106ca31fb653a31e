"""The wire protocol: every key expression and message of a run, defined once (docs/protocol.md).

Pure: it builds and checks messages, never touches the network. Everything of a run lives under
``swarm/<run_id>/``:

    join/<robot>      queryable (world)   agent asks to drive <robot>; reply: join_ok (config + token) or error
    alive/<robot>     liveliness (agent)  present while the agent's session lives
    world/alive       liveliness (world)  present while the world's session lives
    sense/<robot>     world -> agent      what <robot> senses at a tick (only bodies within its sensor range)
    cmd/<robot>       agent -> world      the waypoint for a tick, with the join token (attachment: its debug data)
    state             world -> all        ground truth after each tick (attachment: the debug data of the tick)
    status            world -> all        run phase: waiting / running / ended (with the outcome)
    errors/<robot>    world -> all        every rejected input, with the reason (<robot> is "_" if unknown)
    debug/<robot>     agent -> recorders  optional planning data (population, waypoint, map), when not attached
    info              queryable (world)   the run's fixed facts: bounds, dt, robots (radius, sensor range), ...
    recorder/alive    liveliness          a recorder that the world waits for before its first tick

``messages`` defines the messages, ``codec`` turns them into bytes and back, ``convert`` builds them from the
core's objects, ``keys`` names the keys, and ``docs`` writes the JSON Schemas and the doc's field tables.
"""

from swarm.protocol.codec import (
    MAX_PAYLOAD,
    ProtocolError,
    decode,
    encode,
    pack_debug_frames,
    pack_f32,
    too_large,
    unpack_debug_frames,
    unpack_f32,
)
from swarm.protocol.keys import UNKNOWN_ROBOT, Keys, valid_id
from swarm.protocol.messages import (
    PROTOCOL_VERSION,
    Body,
    Cmd,
    Debug,
    DebugMap,
    Error,
    Event,
    Info,
    InfoObstacle,
    InfoRobot,
    InfoShape,
    InfoTarget,
    Join,
    JoinOk,
    Message,
    Mode,
    ObstacleState,
    Phase,
    RobotConfig,
    RobotState,
    Sense,
    Severity,
    Shape,
    ShapeState,
    State,
    Status,
    TargetState,
)

__all__ = [
    "MAX_PAYLOAD",
    "PROTOCOL_VERSION",
    "UNKNOWN_ROBOT",
    "Body",
    "Cmd",
    "Debug",
    "DebugMap",
    "Error",
    "Event",
    "Info",
    "InfoObstacle",
    "InfoRobot",
    "InfoShape",
    "InfoTarget",
    "Join",
    "JoinOk",
    "Keys",
    "Message",
    "Mode",
    "ObstacleState",
    "Phase",
    "ProtocolError",
    "RobotConfig",
    "RobotState",
    "Sense",
    "Severity",
    "Shape",
    "ShapeState",
    "State",
    "Status",
    "TargetState",
    "decode",
    "encode",
    "pack_debug_frames",
    "pack_f32",
    "too_large",
    "unpack_debug_frames",
    "unpack_f32",
    "valid_id",
]
