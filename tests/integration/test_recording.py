"""Recordings: a real multi-process run with --record, read back with rerun's own reader."""

import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.support.procs import ROOT, SWARM, endpoint, spawn, stop, wait_for_text
from tests.support.zenoh_tap import Tap

rr = pytest.importorskip("rerun")
pytest.importorskip("datafusion", reason="reading .rrd back needs rerun-sdk[catalog] (the test extra)")

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")


@pytest.fixture(autouse=True)
def quiet_rerun_home(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))  # rerun's CLI writes analytics config under $HOME


def read(path):
    return rr.chunk.RrdReader(str(path)).stream().collect().reader(index="tick", contents="/**").to_pandas()


def rerun_cli(home, *args) -> subprocess.CompletedProcess:
    """The rerun CLI from the wheel (not whatever ``rerun`` is on PATH), its analytics files kept out of $HOME."""
    from swarm.recording.stream import rerun_executable

    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home), "XDG_DATA_HOME": str(home)}
    return subprocess.run([rerun_executable(), *args], capture_output=True, text=True, timeout=60, env=env)


def make_info(run_id, bounds, robots=("a",), targets=()):
    from swarm.protocol import Info, InfoRobot, InfoTarget, Mode

    return Info(
        run_id=run_id,
        scenario="test",
        seed=0,
        dt=1.0,
        bounds=bounds,
        max_ticks=1000,
        mode=Mode.LOCKSTEP,
        robots=[
            InfoRobot(
                id=r,
                start=(0.0, 0.0),
                radius=0.5,
                sensor_range=3.0,
                moving_step=0.3,
                target=None,
                catch_radius=0.5,
                planner="soma",
            )
            for r in robots
        ],
        obstacles=[],
        targets=[InfoTarget(id=t) for t in targets],
    )


def make_state(tick, robots, targets=()):
    from swarm.protocol import RobotState, State, TargetState

    return State(
        tick=tick,
        time=float(tick),
        obstacles=[],
        events=[],
        robots=[
            RobotState(id=r, position=p, radius=0.5, status="active", clearance=None, target_distance=None)
            for r, p in robots
        ],
        targets=[TargetState(id=t, position=p, caught=False) for t, p in targets],
    )


def path_of(frame, k: int, upto: int | None = None) -> np.ndarray:
    """Body ``k``'s path (robots in the info's order, then targets) as the top view draws it at tick ``upto``
    (default: the end): the moves of every row of /world/trails up to there, joined."""
    rows = frame[["tick", "/world/trails:LineStrips2D:strips"]].dropna()
    segments = [
        np.array([tuple(point) for point in strips[k]], dtype=float)
        for tick, strips in rows.itertuples(index=False)
        if upto is None or tick <= upto
    ]
    for before, after in itertools.pairwise(segments):
        assert np.array_equal(before[1], after[0])  # each move starts where the last one ended
    assert np.array_equal(segments[0][0], segments[0][1])  # the first row: where it started
    return np.array([segment[1] for segment in segments])


def instance_rows(frame, column, k: int) -> dict[int, np.ndarray]:
    """tick -> instance ``k`` of a batch in which every robot has one (bodies, sensors, metrics): robot ``k``'s."""
    rows = frame[["tick", column]].dropna()
    return {int(tick): np.asarray(items[k], dtype=float) for tick, items in rows.itertuples(index=False)}


def class_rows(frame, entity: str, k: int) -> dict[int, list]:
    """tick -> the points (or arrows' vectors, ``entity`` as ``path:Archetype:component``) of a batch whose class id
    is ``k``: robot ``k``'s share of the scans, populations, waypoints or headings (an empty list for none)."""
    path, archetype = entity.split(":")[:2]
    rows = frame[["tick", entity, f"{path}:{archetype}:class_ids"]].dropna()
    return {
        int(tick): [np.asarray(item, dtype=float) for item, c in zip(items, classes) if c == k]
        for tick, items, classes in rows.itertuples(index=False)
    }


def static_of(path, contents="/**") -> dict[str, list]:
    """Every static component of a recording, by column name."""
    table = rr.chunk.RrdReader(str(path)).stream().collect().reader(index=None, contents=contents).to_arrow_table()
    return {name: table.column(name).to_pylist()[0] for name in table.column_names if name.startswith("/")}


def test_three_robot_run_is_recorded_with_everything(tmp_path):
    rrd, report = tmp_path / "run.rrd", tmp_path / "run.json"
    log = tmp_path / "run.log"
    run = spawn(["run", THREE, "--record", str(rrd), "--map-every", "5", "--report", str(report)], log=log)
    try:
        assert run.wait(timeout=180) == 0, log.read_text()
    finally:
        stop(run)
    ticks = json.loads(report.read_text())["ticks"]
    frame = read(rrd)
    columns = set(frame.columns)
    assert "/world/obstacles:Ellipses2D:centers" in columns
    static = static_of(rrd)
    assert static["/world/robots/sensors:Ellipses2D:half_sizes"] is not None
    for k, robot in enumerate("abc"):
        trail_ticks = frame[["tick", "/world/trails:LineStrips2D:strips"]].dropna()["tick"].tolist()
        assert trail_ticks == list(range(ticks + 1))  # one row per tick, tick 0 included
        bodies = instance_rows(frame, "/world/robots/bodies:Ellipses2D:centers", k)
        assert sorted(bodies) == trail_ticks
        path = path_of(frame, k)
        assert len(path) == ticks + 1 and np.allclose(path[-1], bodies[ticks])  # the whole path, to here
        populations = class_rows(frame, "/world/robots/populations:Points2D:positions", k)
        assert {len(p) for p in populations.values() if p} == {40}  # PopSize, every tick it planned
        assert len(class_rows(frame, "/world/robots/waypoints:Points2D:positions", k)) >= ticks - 1
        assert f"/map/{robot}:Mesh3D:vertex_positions" in columns  # 3 robots: every map is recorded
        assert frame[f"/map/{robot}:Mesh3D:vertex_positions"].notna().sum() >= 1
        for metric in ("distance_to_target", "clearance", "plan_ms"):
            values = instance_rows(frame, f"/metrics/{metric}:Scalars:scalars", k).values()
            assert sum(not np.isnan(v) for v in values) > 0, (robot, metric)
    texts = frame["/events:TextLog:text"].dropna().astype(str)
    # timed events, not shadowed by a static one: the run's start, detections and catches
    assert (
        texts.str.contains("run ").any()
        and texts.str.contains("caught target").any()
        and texts.str.contains("detected").any()
    )


def test_a_long_path_is_drawn_from_its_moves_at_every_tick(tmp_path):
    """Each tick's row holds one move per body (the data grows with the run, not its square); at any tick the moves
    shown (every row up to the cursor: the blueprint's visible time range) are exactly the path so far."""
    from swarm.recording.run_recording import RunRecorder

    info = make_info("long", (0, 0, 300, 10), targets=("t",))
    ticks = 150
    path = np.stack([np.arange(ticks + 1) * 0.3, np.sin(np.arange(ticks + 1))], axis=1)
    recorder = RunRecorder(str(tmp_path / "long.rrd"), info)
    for tick, (x, y) in enumerate(path):
        recorder.log_state(make_state(tick, [("a", (float(x), float(y)))], [("t", (0.0, 0.0))]))
    recorder.close()
    frame = read(tmp_path / "long.rrd")
    for upto in (0, 1, 63, 64, 65, ticks):  # what the viewer shows at that tick
        assert np.allclose(path_of(frame, 0, upto), path[: upto + 1], atol=1e-5)
    assert np.allclose(path_of(frame, 1), 0.0)  # the target stood still
    blueprint = blueprint_of(tmp_path / "long.rrd")
    ranges = [
        v for k, v in blueprint.items() if "overrides/world/trails" in k and k.endswith("VisibleTimeRanges:ranges")
    ]
    assert ranges and ranges[0][0][0]["timeline"] == "tick"  # the top view draws the trails' whole history


def test_map_triangles_are_static_and_a_changed_grid_is_said_not_torn(tmp_path):
    from swarm.protocol.convert import DebugData, DebugMapData
    from swarm.recording.run_recording import RunRecorder

    info = make_info("m", (0, 0, 10, 10))
    recorder = RunRecorder(str(tmp_path / "m.rrd"), info)
    for tick, n in enumerate([3, 3, 4, 4, 3]):
        surface = DebugMapData((0.0, 0.0), 0.5, n, np.arange(n * n, dtype=float))
        recorder.log_debug(DebugData("a", tick, (1.0, 1.0), (1.0, 1.0), 0.1, None, False, np.zeros((0, 2)), surface))
    recorder.close()
    frame = read(tmp_path / "m.rrd")
    assert frame["/map/a:Mesh3D:vertex_positions"].notna().tolist() == [True, True, False, False, True]
    assert len(frame["/map/a:Mesh3D:triangle_indices"].dropna().iloc[0]) == 2 * 2 * 2  # 3 x 3 grid: 8 triangles
    events = frame["/events:TextLog:text"].dropna().astype(str)
    assert events.str.contains("changed its map grid from 3 to 4").sum() == 1


def blueprint_of(path) -> dict[str, list]:
    """The blueprint stored in a recording: every component's values, by column name."""
    reader = rr.chunk.RrdReader(str(path))
    (store,) = reader.blueprints()
    table = reader.stream(store=store).collect().reader(index="blueprint").to_arrow_table()
    return {name: [v for v in table.column(name).to_pylist() if v is not None] for name in table.column_names}


@pytest.mark.parametrize("maps, shown", [(None, ["a", "b"]), ("b", ["b"])])
def test_the_blueprint_has_every_view_and_the_3d_one_shows_the_chosen_robots_maps(tmp_path, maps, shown):
    from swarm.recording.run_recording import RunRecorder

    RunRecorder(str(tmp_path / "bp.rrd"), make_info("bp", (0, 0, 10, 10), robots=("a", "b")), maps=maps).close()
    blueprint = blueprint_of(tmp_path / "bp.rrd")
    placed = [k.split(":")[0] for k in static_of(tmp_path / "bp.rrd") if k.endswith("Transform3D:translation")]
    assert sorted(placed) == [f"/map/{rid}" for rid in shown]  # each chosen map has its place in the one view
    views = {}
    for name, values in blueprint.items():
        if name.endswith("ViewBlueprint:class_identifier"):
            entity = name.split(":")[0]
            views[blueprint[f"{entity}:ViewBlueprint:space_origin"][0][0]] = values[0][0]
    assert views == {
        "/world": "2D",
        "/map": "3D",
        "/metrics/distance_to_target": "TimeSeries",
        "/metrics/clearance": "TimeSeries",
        "/metrics/plan_ms": "TimeSeries",
        "/events": "TextLog",
    }
    eye = next(v for k, v in blueprint.items() if k.endswith("EyeControls3D:position"))[0][0]
    target = next(v for k, v in blueprint.items() if k.endswith("EyeControls3D:look_target"))[0][0]
    # the eye stands back from the whole 12 x 12 m map (drawn around the robot), above it
    assert np.linalg.norm(np.subtract(eye, target)) > 12 and eye[2] > target[2]
    kinds = sorted(v[0][0] for k, v in blueprint.items() if k.endswith("ContainerBlueprint:container_kind"))
    assert kinds == sorted(["horizontal", "vertical", "tabs"]) or len(kinds) == 3


def test_the_maps_of_a_grid_of_robots_are_all_in_the_eyes_view(tmp_path):
    """--maps all of 10 robots: 4 x 3 places, the grid centred, no two maps overlapping; the eye sees the whole grid."""
    from swarm.recording.blueprint import map_places
    from swarm.recording.run_recording import RunRecorder

    robots = [f"r{k}" for k in range(10)]
    places = np.array(list(map_places(robots, 6.0).values()))
    assert len(places) == 10 and len(set(places[:, 0])) == 4 and len(set(places[:, 1])) == 3
    gaps = np.abs(places[:, None, :] - places[None, :, :]).max(axis=2)
    assert gaps[~np.eye(10, dtype=bool)].min() >= 12.0  # maps are 12 m wide: side by side, never on each other
    assert np.allclose(places.min(axis=0) + places.max(axis=0), 0.0)
    RunRecorder(str(tmp_path / "grid.rrd"), make_info("grid", (0, 0, 10, 10), robots=robots), maps="all").close()
    half_x, half_y = np.abs(places).max(axis=0) + 6.0
    assert_eye_sees_the_whole_map(blueprint_of(tmp_path / "grid.rrd"), half_x, 6.0, half_y=half_y)


def test_maps_the_run_does_not_have_are_one_line(tmp_path):
    where = endpoint()
    world = spawn(["world", THREE, "--listen", where, "--run-id", "maps", "--join-timeout", "20"])
    log = tmp_path / "record.log"
    try:
        recorder = spawn(
            ["record", "--connect", where, "--run-id", "maps", "--out", str(tmp_path / "x.rrd"), "--maps", "a,zz"],
            log=log,
        )
        assert recorder.wait(timeout=30) == 2
    finally:
        stop(world)
    text = log.read_text()
    assert (
        "--maps a,zz: no robot zz in run maps (robots: a, b, c); nothing recorded" in text and "Traceback" not in text
    )
    assert not (tmp_path / "x.rrd").exists()


def test_recording_is_readable_by_the_rerun_cli(tmp_path):
    rrd = tmp_path / "paper.rrd"
    run = spawn(
        [
            "run",
            str(ROOT / "scenarios" / "paper.toml"),
            "--moving-step",
            "0.4",
            "--max-ticks",
            "30",
            "--record",
            str(rrd),
        ]
    )
    try:
        assert run.wait(timeout=120) == 0
    finally:
        stop(run)
    result = rerun_cli(tmp_path, "rrd", "verify", str(rrd))
    assert result.returncode == 0 and "1 file verified" in result.stderr, result.stderr[-1000:]


def test_bench_record_has_fig7_and_fig8(tmp_path):
    rrd = tmp_path / "bench.rrd"
    result = subprocess.run(
        SWARM
        + [
            "bench",
            str(ROOT / "scenarios" / "paper.toml"),
            "--runs",
            "3",
            "--moving-step",
            "0.4",
            "--quiet",
            "--record",
            str(rrd),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    table = rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index=None, contents="/bench/**").to_arrow_table()
    assert len(table.column("/bench/trajectories/robots:LineStrips2D:strips").to_pylist()[0]) == 3  # one path per run
    labels = table.column("/bench/trajectories/bodies:LineStrips2D:labels").to_pylist()[0]
    assert "obstacle 1" in labels and any(label.startswith("target") for label in labels)  # one batch, labelled
    steps = table.column("/bench/steps:BarChart:values").to_pylist()[0][0]["buffer"]
    assert len(steps) == 3 and all(s > 0 for s in steps)


def test_viewer_without_a_display_still_writes_the_whole_file(tmp_path):
    rrd, log = tmp_path / "run.rrd", tmp_path / "run.log"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    run = spawn(
        ["run", str(ROOT / "scenarios" / "paper.toml"), "--max-ticks", "15", "--record", str(rrd), "--viewer"],
        log=log,
        env=env,
    )
    try:
        assert run.wait(timeout=120) == 0
    finally:
        stop(run)
    assert "--viewer: no display here" in log.read_text()
    result = rerun_cli(tmp_path, "rrd", "verify", str(rrd))
    assert result.returncode == 0 and "1 file verified" in result.stderr, result.stderr[-1000:]
    assert read(rrd)[["tick", "/world/trails:LineStrips2D:strips"]].dropna()["tick"].max() == 15  # to the last tick


def test_recorder_skips_hostile_debug_and_state_messages_and_keeps_recording(tmp_path, capsys):
    """Hostile debug data, on its own key or framed in a state's attachment, and broken framing: each skipped and
    named once per source; the recording goes on; a state that never arrived is a gap in the event log."""
    import random

    from swarm.protocol import Keys, encode, pack_debug_frames
    from swarm.recording.intake import Intake
    from swarm.recording.run_recording import RunRecorder
    from swarm.session.transport import Sample

    info = make_info("fuzz", (0, 0, 10, 10), targets=("t",))
    good_state = {
        "v": 1,
        "type": "state",
        "tick": 0,
        "time": 0.0,
        "events": [],
        "robots": [
            {
                "id": "a",
                "position": [1.0, 1.0],
                "radius": 0.5,
                "status": "active",
                "clearance": 2.0,
                "target_distance": 5.0,
            }
        ],
        "obstacles": [{"id": "o", "position": [5.0, 5.0], "radius": 1.0, "detected_by": []}],
        "targets": [{"id": "t", "position": [8.0, 8.0], "caught": False}],
    }
    good_debug = {
        "v": 1,
        "type": "debug",
        "tick": 0,
        "robot": "a",
        "position": [1.0, 1.0],
        "waypoint": [1.2, 1.1],
        "plan_ms": 0.5,
        "population": [[1.0, 1.1]],
        "trapped": False,
        "fitness": 3.0,
        "map": {"origin": [0.0, 0.0], "cell": 0.5, "cells": 2, "values": [1.0, 2.0, 3.0, 4.0]},
    }
    hostile = [
        b"",
        b"\xff\xfe",
        b"[]",
        b"{}",
        encode({**good_debug, "robot": "b"}),
        encode({**good_debug, "waypoint": "x"}),
        encode({**good_debug, "population": [[1, None]]}),
        encode({**good_debug, "map": {"cells": 3, "values": [1]}}),
        encode({**good_debug, "map": {"origin": [0, 0], "cell": 0.5, "cells": 2, "values": [1, 2, 3, "x"]}}),
        encode({**good_debug, "plan_ms": -1}),
        encode({**good_state, "robots": [{"id": "a", "position": [1]}]}),
        encode({**good_state, "obstacles": [{"id": "o", "position": [1, 2], "radius": "big", "detected_by": []}]}),
        encode({**good_state, "targets": "none"}),
        encode({**good_state, "tick": 1.5}),
        encode(good_debug).replace(b'"plan_ms":0.5', b'"plan_ms":1' + b"0" * 400),  # beyond float range
        encode(good_state).replace(b'"radius":0.5', b'"radius":' + b"9" * 400),
    ]
    rng = random.Random(0)
    for _ in range(300):  # random mutations of a good message: a field set to a random junk value
        base = dict(rng.choice([good_state, good_debug]))
        base[rng.choice(sorted(base))] = rng.choice([None, "x", -1, 1e308, [], {}, [1], [[1, 2]], True])
        hostile.append(encode(base))
    recorder = RunRecorder(str(tmp_path / "fuzz.rrd"), info)
    keys = Keys("fuzz")
    intake = Intake(recorder, keys, 2000, lambda text: print(f"[record] {text}", file=sys.stderr))

    def handle(kind, payload, attachment=None):
        key = keys.debug("a") if kind == "debug" else keys.state
        return intake.take(kind, Sample(key, payload, attachment))

    carrier = iter(range(1, 10**6))  # good states to carry framed junk: each after the last, as the world's are

    def good_state_at(tick):
        return encode({**good_state, "tick": tick})

    for k, payload in enumerate(hostile):
        if b'"state"' in payload:
            handle("state", payload)
        elif k % 2:
            handle("debug", payload)
        else:  # the same junk framed in the attachment of a good state
            handle("state", good_state_at(next(carrier)), pack_debug_frames({"a": payload}))
    for _ in range(30):  # broken framing
        handle("state", good_state_at(next(carrier)), rng.randbytes(rng.randrange(1, 40)))
    last = next(carrier)
    for tick in (last, last + 1, last + 2, last + 5):  # the recording goes on; two ticks never arrive
        frames = pack_debug_frames({"a": encode({**good_debug, "tick": tick})})
        assert handle("state", good_state_at(tick), frames) is not None
    # the world's own key only, ticks within the run and never going back
    for key, payload in (
        ("swarm/*/state", good_state_at(last + 6)),
        ("swarm/fuzz/state", good_state_at(last)),
        ("swarm/fuzz/state", good_state_at(5000)),
    ):
        assert intake.take("state", Sample(key, payload, None)) is None
    recorder.close()
    assert sum(intake.rejected.values()) >= 14 and "swarm/fuzz/state (attachment)" in intake.rejected
    assert capsys.readouterr().err.count("skipped a bad message") == len(intake.rejected)  # one line per source
    assert intake.ticks.missed == 2 and intake.ticks.last == last + 5
    assert {"swarm/*/state"} <= set(intake.rejected)
    frame = read(tmp_path / "fuzz.rrd")
    assert frame["/world/trails:LineStrips2D:strips"].notna().sum() >= 4
    assert len(class_rows(frame, "/world/robots/waypoints:Points2D:positions", 0)) >= 4  # from the attachments alone
    events = frame["/events:TextLog:text"].dropna().astype(str)
    assert events.str.contains(f"recorder missed the state of ticks {last + 3}-{last + 4}").any()


def test_a_killed_robot_loses_at_most_its_last_tick_of_planning_data(tmp_path):
    where, rrd, log = endpoint(), tmp_path / "kill.rrd", tmp_path / "world.log"
    world = spawn(
        [
            "world",
            THREE,
            "--listen",
            where,
            "--run-id",
            "kill",
            "--wait-for-recorder",
            "--moving-step",
            "0.01",  # ~2 000 ticks to the targets: b is still on its way when it is killed at tick 150
            "--max-ticks",
            "700",  # the others go on after b is lost, then the run ends (a timeout: exit 0), not 1 850 ticks later
            "--rejoin-timeout",
            "1",
        ],
        log=log,
    )
    recorder = spawn(["record", "--connect", where, "--run-id", "kill", "--out", str(rrd)])
    agents = {
        r: spawn(["agent", "--connect", where, "--run-id", "kill", "--robot", r, "--debug", "--map-every", "0"])
        for r in "abc"
    }
    try:
        assert wait_for_text(log, "running:", 60)
        # b plans for a while: 150 ticks, watched, not a fixed time, since the first plans wait for the SOMA kernel
        # to load and a loaded machine ran 1 tick in the 2 s this once slept
        with Tap(where, "kill", user="robot-b") as tap:
            deadline = time.monotonic() + 60
            while ((sense := tap.newest_sense("b")) is None or sense["tick"] < 150) and time.monotonic() < deadline:
                time.sleep(0.05)
        agents["b"].send_signal(signal.SIGKILL)
        assert world.wait(timeout=180) == 0
        assert recorder.wait(timeout=60) == 0
    finally:
        stop(world, recorder, *agents.values())
    # the world noticed at tick T (b's last command moved it to T): b planned ticks 0 … T-1
    lost_at = int(re.search(r"b lost \(its agent's session ended\) at tick (\d+)", log.read_text()).group(1))
    frame = read(rrd)
    waypoints = "/world/robots/waypoints:Points2D:positions"
    planned = sorted(t for t, points in class_rows(frame, waypoints, 1).items() if points)  # b's
    # no gap before the end (on a loaded machine the first plans, which load the SOMA kernel, can miss the first
    # ticks' step timeout: those commands, and their planning data, never reach the world)
    assert lost_at > 10 and planned == list(range(planned[0], planned[-1] + 1)) and planned[0] < 5
    assert planned[-1] >= lost_at - 2  # at most the last tick's planning data is missing
    events = frame[["tick", "/events:TextLog:text"]].dropna()
    assert events["/events:TextLog:text"].astype(str).str.contains("b lost").any()  # and the loss is in the event log
    assert max(t for t, points in class_rows(frame, waypoints, 0).items() if points) > lost_at  # the others went on


# -- headings, lidar scans, the occupancy map and the 3-D view's eye (issue 15, item 8) -------------------------------

LIDAR_AND_UNICYCLE = """
name = "lidar-and-unicycle"
bounds = [-10.0, -10.0, 20.0, 20.0]
max_ticks = 12
[robot_defaults]
radius = 0.4
sensor_range = 3.0
moving_step = 0.3
[[robots]]
id = "lid"
start = [0.0, 0.0]
target = "tl"
sensor = { kind = "lidar", beams = 90 }
[[robots]]
id = "uni"
start = [0.0, 12.0]
target = "tu"
kinematics = { kind = "unicycle" }
[[targets]]
id = "tl"
start = [15.0, 0.0]
[[targets]]
id = "tu"
start = [0.0, 19.0]
[[obstacles]]
id = "rock"
start = [2.5, 0.5]
radius = 1.0
"""
ROCK, ROCK_RADIUS = np.array([2.5, 0.5]), 1.0


def rows_of(frame, column) -> dict[int, list]:
    """tick -> the instances of one component at that tick (an empty list for a row with none)."""
    rows = frame[["tick", column]].dropna()
    return {
        int(tick): [np.asarray(item, dtype=float) for item in value] for tick, value in rows.itertuples(index=False)
    }


def events_of(path):
    """Every event log line (by log time: several lines logged at one tick are one row of a tick-indexed read)."""
    frame = rr.chunk.RrdReader(str(path)).stream().collect().reader(index="log_time", contents="/events").to_pandas()
    return frame["/events:TextLog:text"].dropna().map(lambda lines: lines[0]).astype(str)


def assert_eye_sees_the_whole_map(blueprint, half_width: float, height: float, half_y: float | None = None) -> None:
    """The 3-D view's eye looks at the middle of the imaginary maps' box (±half_width, ±half_y: the same by default)
    from 45-60° up, and every corner of the box is inside rerun's 55° field of view on both axes of the picture (a
    square view)."""
    half_y = half_width if half_y is None else half_y
    eye = np.array(next(v for k, v in blueprint.items() if k.endswith("EyeControls3D:position"))[0][0])
    target = np.array(next(v for k, v in blueprint.items() if k.endswith("EyeControls3D:look_target"))[0][0])
    up = np.array(next(v for k, v in blueprint.items() if k.endswith("EyeControls3D:eye_up"))[0][0])
    assert np.allclose(target, [0.0, 0.0, height / 2], atol=1e-6) and np.allclose(up, [0.0, 0.0, 1.0])
    forward = (target - eye) / np.linalg.norm(target - eye)
    elevation = np.degrees(np.arcsin(-forward[2]))
    assert 45.0 <= elevation <= 60.0, elevation
    right = np.cross(forward, up) / np.linalg.norm(np.cross(forward, up))
    picture_up = np.cross(right, forward)
    corners = np.array([[x, y, z] for x in (-half_width, half_width) for y in (-half_y, half_y) for z in (0, height)])
    depth = (corners - eye) @ forward
    assert (depth > 0).all()
    sideways = np.maximum(np.abs((corners - eye) @ right), np.abs((corners - eye) @ picture_up)) / depth
    assert sideways.max() <= np.tan(np.radians(55.0 / 2)), sideways.max()
    assert sideways.max() >= 0.7 * np.tan(np.radians(55.0 / 2))  # and the map fills most of the view, not a speck


def test_a_lidar_and_a_unicycle_robot_are_recorded_with_headings_and_scans(tmp_path):
    """A real run: every tick, each robot's heading as an arrow from its centre in its colour, and the lidar robot's
    returns as points, all on the rock's surface and within range (the other robot is out of reach)."""
    from swarm.recording.entities import PALETTE

    scenario, rrd = tmp_path / "lidar.toml", tmp_path / "lidar.rrd"
    scenario.write_text(LIDAR_AND_UNICYCLE)
    log = tmp_path / "run.log"
    run = spawn(["run", str(scenario), "--record", str(rrd), "--map-every", "4"], log=log)
    try:
        assert run.wait(timeout=120) == 0, log.read_text()
    finally:
        stop(run)
    frame = read(rrd)
    ticks = list(range(13))
    (classes,) = static_of(rrd)["/world/robots:AnnotationContext:context"]
    for k in (0, 1):  # class id k: the k-th robot, labelled with its id, in its colour
        info = classes[k]["class_description"]["info"]
        assert (info["id"], info["label"]) == (k, ["lid", "uni"][k])
        assert info["color"] == int.from_bytes(bytes((*PALETTE[k], 255)), "big")  # rerun packs RGBA in a u32
    for k in (0, 1):
        vectors = class_rows(frame, "/world/robots/headings:Arrows2D:vectors", k)
        origins = class_rows(frame, "/world/robots/headings:Arrows2D:origins", k)
        bodies = instance_rows(frame, "/world/robots/bodies:Ellipses2D:centers", k)
        assert sorted(vectors) == ticks
        for tick in ticks:
            assert np.allclose(origins[tick][0], bodies[tick])  # from the robot's centre
            assert np.isclose(np.linalg.norm(vectors[tick][0]), 0.6, atol=1e-5)  # 1.5 radii (0.4 m), at least 0.3 m
    # the unicycle starts facing +x and turns toward its target straight north of it
    turned = [
        np.arctan2(v[0][1], v[0][0])
        for _, v in sorted(class_rows(frame, "/world/robots/headings:Arrows2D:vectors", 1).items())
    ]
    assert abs(turned[0]) < 1e-6 and turned[-1] > 0.5
    scans = class_rows(frame, "/world/robots/scans:Points2D:positions", 0)
    bodies = instance_rows(frame, "/world/robots/bodies:Ellipses2D:centers", 0)
    assert sorted(scans) == ticks  # a row every tick, even one with no return
    returns = 0
    for tick, points in scans.items():
        if points:
            points = np.array(points)
            assert np.allclose(np.linalg.norm(points - ROCK, axis=1), ROCK_RADIUS, atol=1e-3)
            assert (np.linalg.norm(points - bodies[tick], axis=1) <= 3.0 + 1e-4).all()
            returns += len(points)
    assert returns > 0
    assert not any(class_rows(frame, "/world/robots/scans:Points2D:positions", 1).values())  # a disc sensor: none
    from swarm.recording.blueprint import map_places

    half_x, half_y = np.abs(list(map_places(["lid", "uni"], 6.0).values())).max(axis=0) + 6.0  # both maps, side by side
    assert_eye_sees_the_whole_map(blueprint_of(rrd), half_x, 6.0, half_y=half_y)


def test_each_tick_draws_exactly_the_scans_finite_returns(tmp_path):
    """In process, against the world's own scans: as many points as finite ranges, each at heading + angle_min +
    b * angle_increment and that range from the robot's centre; the states go through the wire format."""
    from swarm.core.scenario import parse_scenario
    from swarm.protocol import State, decode, encode
    from swarm.protocol.convert import state_from_world
    from swarm.recording.run_recording import RunRecorder
    from swarm.session.world_host import WorldHost, WorldSettings

    host = WorldHost(parse_scenario(LIDAR_AND_UNICYCLE), 0, WorldSettings("scan"), lambda *args, **kwargs: None)
    info, world = host.info_message(), host.world
    recorder = RunRecorder(str(tmp_path / "scan.rrd"), info)
    sensor = info.robots[0].sensor
    expected = {}
    for tick in range(10):
        if tick:
            world.step({"lid": np.array([15.0, 0.0]), "uni": np.array([0.0, 19.0])})
        ranges = world.scans[0].astype(float)
        hit = np.isfinite(ranges)
        angles = world.robot_headings[0] + sensor.angle_min + np.arange(sensor.beams) * sensor.angle_increment
        reach = ranges[hit]
        here = world.robot_positions[0]
        expected[tick] = here + np.stack([reach * np.cos(angles[hit]), reach * np.sin(angles[hit])], axis=1)
        recorder.log_state(decode(encode(state_from_world(world, [])), State))
    recorder.close()
    scans = class_rows(read(tmp_path / "scan.rrd"), "/world/robots/scans:Points2D:positions", 0)
    assert sorted(scans) == list(range(10))
    assert sum(len(points) for points in expected.values()) > 0
    for tick, points in expected.items():
        assert len(scans[tick]) == len(points)
        if len(points):
            assert np.allclose(np.array(scans[tick]), points, atol=1e-4)


def test_scans_that_do_not_fit_the_info_are_skipped_and_said_once(tmp_path):
    """A bad scan draws no points (a row with none, so the last good ones do not linger) and is said once per robot;
    the other robots' scans are drawn as usual."""
    from swarm.protocol import RobotState, State
    from swarm.protocol.codec import pack_f32
    from swarm.protocol.messages import Sensor
    from swarm.recording.run_recording import RunRecorder

    robots = ("a", "later", "wrong", "nan", "far", "blind", "disc")
    info = make_info("bad-scans", (-5, -5, 5, 5), robots=robots)
    for robot in info.robots[:-1]:
        robot.sensor = Sensor(kind="lidar", fov=2 * np.pi, beams=4, angle_min=-np.pi, angle_increment=np.pi / 2)
    good, short = pack_f32([1.0, np.inf, 2.0, np.inf]), pack_f32([1.0, 2.0, 3.0])
    scans = {
        "a": [good] * 3,
        "later": [good, short, short],  # good, then broken
        "wrong": [short] * 3,
        "nan": [pack_f32([1.0, np.nan, 2.0, 1.0])] * 3,
        "far": [pack_f32([1.0, 3.5, 2.0, 1.0])] * 3,  # its range is 3 m
        "blind": [good] * 3,  # but the state gives no heading
        "disc": [good] * 3,  # a robot whose info has no lidar
    }

    def robot(rid, tick):
        heading = {} if rid == "blind" else {"heading": 0.0}
        return RobotState(
            id=rid,
            position=(0.0, 0.0),
            radius=0.5,
            status="active",
            clearance=None,
            target_distance=None,
            scan_f32=scans[rid][tick],
            **heading,
        )

    recorder = RunRecorder(str(tmp_path / "bad.rrd"), info)
    for tick in range(3):
        state = State(
            tick=tick,
            time=float(tick),
            robots=[robot(rid, tick) for rid in robots],
            obstacles=[],
            targets=[],
            events=[],
        )
        recorder.log_state(state)
    recorder.close()
    frame = read(tmp_path / "bad.rrd")

    def drawn(rid):
        return {
            t: len(p) for t, p in class_rows(frame, "/world/robots/scans:Points2D:positions", robots.index(rid)).items()
        }

    points = class_rows(frame, "/world/robots/scans:Points2D:positions", 0)
    assert drawn("a") == {0: 2, 1: 2, 2: 2}
    assert np.allclose(np.array(points[0]), [[-1.0, 0.0], [2.0, 0.0]], atol=1e-6)  # beams at -π and 0 from heading 0
    assert drawn("later") == {0: 2, 1: 0, 2: 0}
    for rid in ("wrong", "nan", "far", "blind", "disc"):
        assert sum(drawn(rid).values()) == 0, rid
    events = events_of(tmp_path / "bad.rrd")
    for rid, reason in (
        ("later", "3 ranges for its 4 beams"),
        ("wrong", "3 ranges for its 4 beams"),
        ("nan", "neither within its range of 3 m nor +inf"),
        ("far", "neither within its range of 3 m nor +inf"),
        ("blind", "no heading"),
        ("disc", "no lidar beam layout"),
    ):
        said = events[events.str.contains(f"a scan of {rid} is not drawn")]
        assert len(said) == 1 and said.str.contains(reason, regex=False).all(), (rid, said.tolist())
    assert not any(class_rows(frame, "/world/robots/headings:Arrows2D:vectors", robots.index("blind")).values())


def test_a_map_scenario_draws_its_surface_and_its_occupied_cells_beneath_the_robots(tmp_path):
    from swarm.geometry.map_files import load_occupancy_map

    rrd = tmp_path / "maze.rrd"
    log = tmp_path / "maze.log"
    run = spawn(["run", str(ROOT / "scenarios" / "maze.toml"), "--max-ticks", "5", "--record", str(rrd)], log=log)
    try:
        assert run.wait(timeout=120) == 0, log.read_text()
    finally:
        stop(run)
    occupancy = load_occupancy_map(ROOT / "scenarios" / "maps" / "maze.yaml")
    table = (
        rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index=None, contents="/world/map/**").to_arrow_table()
    )
    static = {name: table.column(name).to_pylist()[0] for name in table.column_names if name.startswith("/")}
    strips = static["/world/map/surface:LineStrips2D:strips"]
    assert len(strips) == len(occupancy.segments)  # one strip per boundary segment
    assert np.allclose(np.array(strips, dtype=float), occupancy.segments, atol=1e-5)
    image_format = static["/world/map/occupied:Image:format"][0]
    height, width = occupancy.occupied.shape
    assert (image_format["width"], image_format["height"]) == (width, height)
    pixels = np.array(static["/world/map/occupied:Image:buffer"][0], dtype=np.uint8).reshape(height, width, 4)
    assert np.array_equal(pixels[..., 3] > 0, occupancy.occupied)  # row 0 at the bottom, as the grid's
    assert np.allclose(static["/world/map/occupied:Transform3D:translation"][0], [*occupancy.origin, 0.0])
    assert np.allclose(static["/world/map/occupied:Transform3D:scale"][0], [occupancy.resolution] * 2 + [1.0])
    fill, surface = (
        static["/world/map/occupied:Image:draw_order"][0],
        static["/world/map/surface:LineStrips2D:draw_order"][0],
    )
    assert fill < surface < 10.0  # both beneath the robots' discs (rerun draws 2-D shapes at 10 by default)
    frame = read(rrd)
    assert sorted(class_rows(frame, "/world/robots/headings:Arrows2D:vectors", 0)) == list(range(6))
    assert not events_of(rrd).str.contains("the map").any()  # nothing to complain of


def test_the_occupied_cells_follow_from_the_boundary_alone():
    """The recorder fills a map from its boundary segments (no image is sent): exact on random grids, including
    cells on the grid's edge, holes, and cells touching only at a corner."""
    from swarm.geometry.grid_map import OccupancyMap
    from swarm.recording.run_recording import occupied_cells

    rng = np.random.default_rng(7)
    for _ in range(40):
        height, width = (int(n) for n in rng.integers(1, 40, 2))
        grid = rng.random((height, width)) < rng.uniform(0.05, 0.8)
        resolution = float(rng.choice([0.05, 0.1, 0.25, 1.0]))
        origin = (float(rng.uniform(-100, 100)), float(rng.uniform(-100, 100)))
        occupancy = OccupancyMap(grid, resolution, origin, "random")
        segments = occupancy.segments.astype(np.float32)  # as they travel
        assert np.array_equal(occupied_cells(segments, origin, resolution, (width, height)), grid)
    with pytest.raises(ValueError):
        occupied_cells(np.array([[[0.0, 0.0], [1.0, 1.0]]]), (0.0, 0.0), 1.0, (2, 2))  # not axis-aligned


def test_a_large_map_is_drawn_coarser_and_a_broken_one_is_said_not_drawn(tmp_path):
    from swarm.geometry.grid_map import OccupancyMap
    from swarm.protocol.codec import pack_f32
    from swarm.protocol.convert import info_map
    from swarm.recording.run_recording import MAP_IMAGE_SIDE, RunRecorder

    wide = np.zeros((3, MAP_IMAGE_SIDE + 10), dtype=bool)
    wide[1, 5] = True  # one thin cell: still a wall when two cells share a pixel
    info = make_info("large", (0, 0, 300, 1))
    info.map = info_map(OccupancyMap(wide, 0.1, (0.0, 0.0), "wide"))
    RunRecorder(str(tmp_path / "large.rrd"), info).close()
    table = rr.chunk.RrdReader(str(tmp_path / "large.rrd")).stream().collect().reader(index=None).to_arrow_table()
    image_format = table.column("/world/map/occupied:Image:format").to_pylist()[0][0]
    assert (image_format["width"], image_format["height"]) == (-(-(MAP_IMAGE_SIDE + 10) // 2), 2)
    pixels = np.array(table.column("/world/map/occupied:Image:buffer").to_pylist()[0][0]).reshape(2, -1, 4)
    assert np.argwhere(pixels[..., 3] > 0).tolist() == [[0, 2]]  # cell (row 1, column 5) in pixel (0, 2)
    assert np.allclose(table.column("/world/map/occupied:Transform3D:scale").to_pylist()[0][0], [0.2, 0.2, 1.0])

    for name, segments, said in (
        ("off-grid", [0.05, 0.0, 0.05, 1.0], "boundary only"),  # half a cell off the grid's lines
        ("ragged", [0.0, 0.0, 1.0], "not whole segments"),
    ):
        info = make_info(name, (0, 0, 10, 10))
        info.map = info_map(OccupancyMap(np.ones((10, 10), dtype=bool), 0.1, (0.0, 0.0), name))
        info.map.segments_f32 = pack_f32(segments)
        RunRecorder(str(tmp_path / f"{name}.rrd"), info).close()
        assert events_of(tmp_path / f"{name}.rrd").str.contains(said).sum() == 1
        table = rr.chunk.RrdReader(str(tmp_path / f"{name}.rrd")).stream().collect().reader(index=None).to_arrow_table()
        assert not [column for column in table.column_names if column.startswith("/world/map/occupied")]


# -- entities per kind, whatever the number of robots (issue 31) ------------------------------------------------------


def record_swarm(path, robots: int, ticks: int, maps: str | None = None) -> dict[int, np.ndarray]:
    """In process: ``robots`` robots (``r0``…) wandering for ``ticks`` ticks, each with a target, a heading and
    planning data every tick (an imaginary map every other tick); tick -> every robot's position."""
    from swarm.protocol import RobotState, State, TargetState
    from swarm.protocol.convert import DebugData, DebugMapData
    from swarm.recording.run_recording import RunRecorder

    ids = [f"r{k}" for k in range(robots)]
    info = make_info("swarm", (-50, -50, 50, 50), robots=ids, targets=[f"t{k}" for k in range(robots)])
    recorder = RunRecorder(str(path), info, maps=maps)
    rng = np.random.default_rng(0)
    where = {}
    surface = DebugMapData((0.0, 0.0), 0.5, 3, np.arange(9, dtype=float))
    for tick in range(ticks):
        where[tick] = rng.uniform(-40, 40, (robots, 2))
        state = State(
            tick=tick,
            time=float(tick),
            obstacles=[],
            events=[],
            robots=[
                RobotState(
                    id=rid,
                    position=tuple(p),
                    radius=0.5,
                    status="active",
                    clearance=1.0,
                    target_distance=float(k),
                    heading=0.5,
                )
                for k, (rid, p) in enumerate(zip(ids, where[tick].tolist()))
            ],
            targets=[TargetState(id=f"t{k}", position=(0.0, 0.0), caught=False) for k in range(robots)],
        )
        recorder.log_state(state)
        for rid, p in zip(ids, where[tick].tolist()):
            population = rng.uniform(-1, 1, (4, 2))
            debug = DebugData(
                rid, tick, tuple(p), tuple(p), 0.2, None, False, population, surface if tick % 2 else None
            )
            recorder.log_debug(debug)
    recorder.close()
    return where


def entity_paths(home, path) -> tuple[int, list[str]]:
    """``rerun rrd stats``: the file's number of entity paths (its blueprint's included), and the recording's own."""
    stats = rerun_cli(home, "rrd", "stats", str(path))
    assert stats.returncode == 0, stats.stderr[-1000:]
    # rerun groups the digits with a narrow space ("1 125")
    total = int(re.sub(r"\D", "", re.search(r"^num_entity_paths = (.+)$", stats.stdout, re.M).group(1)))
    listed = re.findall(r"^(/\S+): \d+$", stats.stdout, re.M)
    return total, [p for p in listed if not p.startswith(("/view", "/container", "/viewport")) and "_panel" not in p]


def test_a_recording_has_as_many_entity_paths_for_a_thousand_robots_as_for_ten(tmp_path):
    """rerun rrd stats: the same entity paths at 10, 100 and 1 000 robots, at most 60 with the blueprint's; the
    default maps are the first 8 robots' (one path each)."""
    counts = {}
    for robots in (10, 100, 1000):
        record_swarm(tmp_path / f"s{robots}.rrd", robots, ticks=4)
        counts[robots] = entity_paths(tmp_path, tmp_path / f"s{robots}.rrd")
    assert counts[10] == counts[100] == counts[1000], counts
    total, paths = counts[1000]
    assert total <= 60, (total, paths)
    assert [p for p in paths if p.startswith("/map/")] == [f"/map/r{k}" for k in range(8)]
    assert not [p for p in paths if re.search(r"/r\d+(/|$)", p) and not p.startswith("/map/")]  # no path per robot


def test_one_robot_is_one_instance_of_every_robot_batch_for_the_whole_run(tmp_path):
    """Reading the recording back, robot k is instance k of the bodies at every tick (its label, colour and
    position) and class id k wherever points carry one; --maps names whose maps are kept."""
    from swarm.recording.entities import robot_colour

    rrd = tmp_path / "pick.rrd"
    where = record_swarm(rrd, 30, ticks=6, maps="r3,r17")
    static = static_of(rrd)
    frame = read(rrd)
    k = 17
    assert static["/world/robots/bodies:Ellipses2D:labels"][k] == "r17"
    colour = static["/world/robots/bodies:Ellipses2D:colors"][k]
    assert colour == int.from_bytes(bytes(robot_colour(k)), "big")
    (classes,) = static["/world/robots:AnnotationContext:context"]
    assert classes[k]["class_description"]["info"]["label"] == "r17"
    bodies = instance_rows(frame, "/world/robots/bodies:Ellipses2D:centers", k)
    assert sorted(bodies) == list(range(6))
    for tick, centre in bodies.items():
        assert np.allclose(centre, where[tick][k], atol=1e-4)
        assert np.allclose(class_rows(frame, "/world/robots/waypoints:Points2D:positions", k)[tick], [where[tick][k]])
    distances = instance_rows(frame, "/metrics/distance_to_target:Scalars:scalars", k)
    assert {float(d) for d in distances.values()} == {17.0}
    assert static["/metrics/plan_ms:SeriesLines:names"][k] == "r17"
    assert sorted(c.split(":")[0] for c in frame.columns if c.startswith("/map/") and "vertex_positions" in c) == [
        "/map/r17",
        "/map/r3",
    ]


def test_planning_data_that_comes_late_joins_its_ticks_row(tmp_path):
    """A robot's data of tick 1 that comes after the states of ticks 2-4 (its command was late): the row of tick 1
    is sent again with both robots', and the later row is the one the viewer shows."""
    from swarm.protocol.convert import DebugData
    from swarm.recording.run_recording import RunRecorder

    recorder = RunRecorder(str(tmp_path / "late.rrd"), make_info("late", (0, 0, 10, 10), robots=("a", "b")))

    def debug(rid, tick):
        return DebugData(
            rid, tick, (1.0, 1.0), (tick, 2.0 if rid == "b" else 1.0), 0.1, None, False, np.zeros((0, 2)), None
        )

    for tick in range(5):
        recorder.log_state(make_state(tick, [("a", (1.0, 1.0)), ("b", (2.0, 2.0))]))
        if tick:
            recorder.log_debug(debug("a", tick - 1))
            if tick - 1 != 1:
                recorder.log_debug(debug("b", tick - 1))
    recorder.log_debug(debug("b", 1))
    recorder.close()
    table = rr.chunk.RrdReader(str(tmp_path / "late.rrd")).stream().collect()
    rows = table.reader(index="tick", contents="/world/robots/waypoints").to_pandas()
    classes = dict(rows[["tick", "/world/robots/waypoints:Points2D:class_ids"]].itertuples(index=False))
    assert sorted(classes[1]) == [0, 1] and sorted(classes[3]) == [0, 1]


def test_maps_choose_whose_imaginary_maps_a_run_records(tmp_path):
    """swarm run --maps b: b's map only, and only b's agent computes one (the others are told --map-every 0)."""
    rrd, log = tmp_path / "maps.rrd", tmp_path / "maps.log"
    run = spawn(["run", THREE, "--max-ticks", "8", "--record", str(rrd), "--map-every", "2", "--maps", "b"], log=log)
    try:
        assert run.wait(timeout=120) == 0, log.read_text()
    finally:
        stop(run)
    frame = read(rrd)
    assert sorted({c.split(":")[0] for c in frame.columns if c.startswith("/map")}) == ["/map/b"]
    assert frame["/map/b:Mesh3D:vertex_positions"].notna().sum() >= 3
