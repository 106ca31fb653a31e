"""Every robot observed at once (issue 17): the world's views of all robots, found through a grid of who is near
whom, equal what the world gave robot by robot before (measured from each robot to every body and every peer,
densely), value for value and bit for bit; their ``sense`` bytes equal the message types' encoding; and the
clearances and contacts between robots, now counted over the grid's pairs, equal the dense count. On random worlds
of discs, peers, boxes, walls, moving shapes, fields of view, lidars, steering robots and a map."""

import dataclasses
import functools

import numpy as np
import pytest

import swarm.core.contacts as contacts_module
import swarm.geometry.pairs as pairs_module
from swarm.contracts import NO_SHAPES, Observation, Sensed, SensedShapes
from swarm.core.scenario import parse_scenario
from swarm.core.simulation import World
from swarm.geometry.outline import closest_points, signed_distances
from swarm.geometry.pairs import grid_pairs, nearest_pairs
from swarm.geometry.sweep import swept_disc_gaps
from swarm.protocol.codec import encode
from swarm.protocol.convert import sense_from_observation
from swarm.protocol.sense_codec import SenseEncoder
from tests.support.procs import ROOT

MAZE = ROOT / "scenarios" / "maps" / "maze.yaml"


# -- the reference: the world's observation before issue 17, robot by robot against everything --------------------


def _closest_on_segments(point, segments):
    start, edge = segments[:, 0], segments[:, 1] - segments[:, 0]
    length2 = (edge * edge).sum(axis=1)
    along = np.divide(((point - start) * edge).sum(axis=1), length2, out=np.zeros(len(edge)), where=length2 > 0)
    return start + np.clip(along, 0.0, 1.0)[:, None] * edge


def _within_view(here, heading, half_fov, points):
    offset = points - here
    bearing = np.arctan2(offset[:, 1], offset[:, 0]) - heading
    off_axis = np.abs((bearing + np.pi) % (2 * np.pi) - np.pi)
    return (off_axis <= half_fov + 1e-12) | (np.hypot(offset[:, 0], offset[:, 1]) < 1e-12)


def _gaps(a, b, ra, rb):
    if a.size == 0 or b.size == 0:
        return np.zeros((a.shape[0], b.shape[0]))
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return d - ra[:, None] - rb[None, :]


def dense_detection(w: World):
    """(robots, bodies) and (robots, robots): who detects what, every pair measured."""
    robots, radii, reach = w.robot_positions, w.robot_radii, w.sensor_ranges
    obstacles = w.obstacle_positions
    gap = _gaps(robots, obstacles, radii, w.obstacle_radii)
    outline = w.shape_outline()[0] if w.shape_ids else None
    if outline is not None:
        gap = np.hstack([gap, signed_distances(robots[:, 0], robots[:, 1], outline).T - radii[:, None]])
    if w.map is not None:
        gap = np.hstack([gap, (w.map.distance_at(robots) - radii)[:, None]])
    peer_gap = _gaps(robots, robots, radii, radii)
    np.fill_diagonal(peer_gap, np.inf)
    bodies = gap + radii[:, None] <= reach[:, None]
    peers = peer_gap + radii[:, None] <= reach[:, None]
    for i, spec in enumerate(w.scenario.robots):
        if spec.sensor.full_circle:
            continue
        half, here, heading = spec.sensor.fov / 2, robots[i], float(w.robot_headings[i])
        nearest = [obstacles]
        if outline is not None:
            nearest.append(closest_points(here[:1], here[1:], outline)[:, 0])
        if w.map is not None:
            near = w.map.segments_near(here, float(reach.max()))
            if not len(near):
                nearest.append(here[None, :].copy())
            else:
                candidates = _closest_on_segments(here, w.map.segments[near])
                nearest.append(candidates[np.argmin(np.hypot(*(candidates - here).T))][None, :])
        bodies[i] &= _within_view(here, heading, half, np.vstack(nearest))
        peers[i] &= _within_view(here, heading, half, robots)
    return bodies, peers, peer_gap


def reference_observation(w: World, robot_id: str, detection) -> Observation:
    bodies, peers, _ = detection
    i = w.index_of(robot_id)
    here = w.robot_positions[i]
    obstacles, targets = w.obstacle_positions, w.target_positions
    t = w.robot_target[i]
    target = targets[t].copy() if t >= 0 and not w.target_caught[t] else None
    heading = float(w.robot_headings[i])
    if w.scenario.robots[i].sensor.is_lidar:
        return Observation(w.tick, w.time, robot_id, here.copy(), target, heading=heading, scan=w.scan_of(i))
    m, j = len(w.obstacle_ids), len(w.shape_ids)
    seen, peer = bodies[i, :m], peers[i]
    shapes = NO_SHAPES
    if bodies[i, m : m + j].any():
        vertices = w.shape_outline()[1]
        which = np.flatnonzero(bodies[i, m : m + j]).tolist()
        specs = w.scenario.shapes
        shapes = SensedShapes(
            tuple(w.shape_ids[k] for k in which),
            tuple(vertices[k].copy() for k in which),
            tuple(specs[k].closed for k in which),
            tuple(specs[k].thickness for k in which),
        )
    if w.map is not None and bodies[i, m + j]:
        reach = float(w.sensor_ranges[i])
        near = w.map.segments_near(here, reach)
        segments = w.map.segments[near]
        if len(segments):
            closest = _closest_on_segments(here, segments)
            keep = np.hypot(*(closest - here).T) <= reach
            spec = w.scenario.robots[i].sensor
            if not spec.full_circle:
                keep &= _within_view(here, heading, spec.fov / 2, closest)
            k = np.flatnonzero(keep).tolist()
            shapes = SensedShapes(
                shapes.ids + tuple(f"map.{int(near[q])}" for q in k),
                shapes.vertices + tuple(segments[q].copy() for q in k),
                shapes.closed + (False,) * len(k),
                shapes.thickness + (0.0,) * len(k),
            )
    return Observation(
        w.tick,
        w.time,
        robot_id,
        here.copy(),
        target,
        Sensed(
            tuple(w.obstacle_ids[k] for k in np.flatnonzero(seen)),
            obstacles[seen].copy(),
            w.obstacle_radii[seen],
            w.obstacle_velocities[seen],
        ),
        Sensed(
            tuple(w.robot_ids[k] for k in np.flatnonzero(peer)),
            w.robot_positions[peer].copy(),
            w.robot_radii[peer],
            w.robot_velocities[peer],
        ),
        shapes,
        heading,
    )


# -- random worlds ---------------------------------------------------------------------------------------------------


@functools.cache
def maze_map():
    robot = '[[robots]]\nid = "r"\nstart = [1.2, 1.2]\nradius = 0.3\nsensor_range = 1\nmoving_step = 0.3\n'
    return parse_scenario(f'map = "{MAZE}"\n{robot}').map


def random_world(
    seed: int,
    *,
    with_map: bool = False,
    robots: int | None = None,
    size: float | None = None,
    clusters: int = 0,
    obstacles: int | None = None,
) -> World:
    """``clusters``: the robots stand in that many tight groups (and a few alone) scattered over the world;
    ``obstacles``: that many discs (default: up to 5)."""
    rng = np.random.default_rng(seed)
    n = int(robots or rng.integers(2, 40))
    size = 13.0 if with_map else size or float(rng.uniform(8, 40))
    lines = ["max_ticks = 1000", f"bounds = [0, 0, {size}, {size}]"]
    if with_map:
        lines.insert(0, f'map = "{MAZE}"')
    targets = int(rng.integers(0, 4))
    for k in range(targets):
        x, y = rng.uniform(0.5, size - 0.5, 2)
        lines += ["[[targets]]", f'id = "t{k}"', f"start = [{x}, {y}]"]
    for k in range(int(rng.integers(0, 6)) if obstacles is None else obstacles):
        x, y = rng.uniform(0, size, 2)
        lines += ["[[obstacles]]", f'id = "o{k}"', f"start = [{x}, {y}]", f"radius = {rng.uniform(0.2, 1.5)}"]
        if rng.random() < 0.5:
            lines.append(f'motion = {{ type = "expr", x = "{rng.uniform(-0.2, 0.2)}*t", y = "sin(t/7)" }}')
    if not with_map:
        for k in range(int(rng.integers(0, 4))):
            x, y = rng.uniform(2, size - 2, 2)
            kind = rng.integers(0, 3)
            lines += ["[[obstacles]]", f'id = "s{k}"']
            if kind == 0:
                lines += ['shape = "box"', f"start = [{x}, {y}]", "size = [1.5, 0.7]", f"angle = {rng.uniform(0, 90)}"]
                if rng.random() < 0.5:
                    lines.append('motion = { type = "expr", x = "0.1*t", y = "0" }')
            elif kind == 1:
                lines += ['shape = "wall"', f"points = [[{x}, {y}], [{x + 2}, {y}], [{x + 2}, {y + 1.5}]]"]
                lines.append("thickness = 0.2")
            else:
                lines += ['shape = "polygon"', f"points = [[{x}, {y}], [{x + 1.2}, {y}], [{x + 0.4}, {y + 1}]]"]
    occupancy = maze_map() if with_map else None
    centres = rng.uniform(0.7, size - 0.7, (max(clusters, 1), 2))
    for k in range(n):
        radius = rng.uniform(0.1, 0.5)
        x, y = rng.uniform(0.7, size - 0.7, 2)
        if clusters and k % 5:
            x, y = np.clip(centres[k % clusters] + rng.normal(0, 1.5, 2), 0.7, size - 0.7)
        while occupancy is not None and occupancy.distance_at(np.array([[x, y]]))[0] <= radius + 0.05:
            x, y = rng.uniform(0.7, size - 0.7, 2)
        lines += ["[[robots]]", f'id = "r{k}"', f"start = [{x}, {y}]", f"radius = {radius}"]
        lines += [f"sensor_range = {rng.uniform(0.5, 6.0)}", f"moving_step = {rng.uniform(0.1, 1.5)}"]
        if targets:
            lines.append(f'target = "t{rng.integers(0, targets)}"')
        sensor = rng.integers(0, 5)
        if sensor == 1:
            lines.append(f"sensor = {{ fov = {rng.uniform(30, 300)} }}")
        elif sensor == 2:
            lines.append(f'sensor = {{ kind = "lidar", beams = {rng.integers(4, 40)} }}')
        if rng.random() < 0.2:
            lines.append('kinematics = { kind = "unicycle" }')
        lines.append(f"heading = {rng.uniform(-180, 180)}")
    return World(parse_scenario("\n".join(lines) + "\n"))


def random_commands(w: World, rng: np.random.Generator) -> dict:
    commands = {}
    for i, rid in enumerate(w.robot_ids):
        if rng.random() < 0.1:
            continue  # holds
        commands[rid] = w.robot_positions[i] + rng.normal(0, 1.0, 2)
    return commands


def assert_same(a: Observation, b: Observation) -> None:
    assert (a.tick, a.time, a.robot_id, a.heading) == (b.tick, b.time, b.robot_id, b.heading)
    assert a.position.tobytes() == b.position.tobytes()
    assert (a.target is None) == (b.target is None)
    if a.target is not None:
        assert a.target.tobytes() == b.target.tobytes()
    for x, y in ((a.obstacles, b.obstacles), (a.peers, b.peers)):
        assert x.ids == y.ids
        assert x.positions.tobytes() == y.positions.tobytes() and x.radii.tobytes() == y.radii.tobytes()
        assert (x.velocities is None) == (y.velocities is None)
        if x.velocities is not None:
            assert x.velocities.tobytes() == y.velocities.tobytes()
    assert a.shapes.ids == b.shapes.ids and a.shapes.closed == b.shapes.closed
    assert a.shapes.thickness == b.shapes.thickness
    assert [v.tobytes() for v in a.shapes.vertices] == [v.tobytes() for v in b.shapes.vertices]
    assert (a.scan is None) == (b.scan is None)
    if a.scan is not None:
        assert a.scan.ranges.tobytes() == b.scan.ranges.tobytes()


def pairs_by(seed: int, monkeypatch) -> None:
    """Seeds 4-7, 12-15, ...: robot pairs from the grids even among few robots (below DENSE_PAIRS a distance matrix
    finds them), so that both ways are checked on every layout."""
    if (seed // 4) % 2:
        monkeypatch.setattr(pairs_module, "DENSE_PAIRS", 0)


@pytest.mark.parametrize("seed", range(24))
def test_every_robots_view_and_sense_bytes_equal_the_per_robot_dense_ones(seed, monkeypatch):
    pairs_by(seed, monkeypatch)
    w = random_world(seed, with_map=seed % 4 == 3)
    rng = np.random.default_rng(1000 + seed)
    encoder = SenseEncoder(w.robot_ids, [r.target for r in w.scenario.robots], w.obstacle_ids)
    for _ in range(12):
        detection = dense_detection(w)
        expected = [reference_observation(w, rid, detection) for rid in w.robot_ids]
        for rid, reference in zip(w.robot_ids, expected):
            assert_same(w.observe(rid), reference)
        robots = list(range(len(w.robot_ids)))
        deadline = [2.0, None, 0.25][seed % 3]
        senses = encoder.encode(w.views(), robots, deadline)
        for i, payload in zip(robots, senses):
            target_id = w.scenario.robots[i].target
            assert payload == encode(sense_from_observation(expected[i], target_id=target_id, deadline=deadline))
        if w.done:
            break
        w.step(random_commands(w, rng))


@pytest.mark.parametrize("seed", range(16))
def test_clearances_and_contacts_between_robots_equal_the_dense_count(seed, monkeypatch):
    """Crowded: robots overlap, touch during the tick, and some stand apart from everybody (their clearance is to
    a far peer, beyond the grid's cells, found in wider and wider grids); sparse (every fourth): most do; in groups
    kilometres apart (every fourth but one): the loners' nearest peers are many grid widths away."""
    pairs_by(seed, monkeypatch)
    layout = {3: {"size": 300.0}, 2: {"size": 5000.0, "clusters": 4}}.get(seed % 4, {})
    w = random_world(500 + seed, robots=30, **layout)
    rng = np.random.default_rng(seed)
    n = len(w.robot_ids)
    min_robot = np.full(n, np.inf)
    _, _, gap = dense_detection(w)
    min_robot = np.minimum(min_robot, gap.min(axis=1))
    overlap = gap < 0
    contacts = overlap.sum(axis=1)  # robots that start overlapping count a contact at tick 0
    assert [w.stats[r].collisions_robot for r in w.robot_ids] == contacts.tolist()
    for _ in range(15):
        if w.done:
            break
        before = w.robot_positions.copy()
        w.step(random_commands(w, rng))
        _, _, gap = dense_detection(w)
        swept = swept_disc_gaps(before, w.robot_positions, w.robot_radii, before, w.robot_positions, w.robot_radii)
        np.fill_diagonal(swept, np.inf)
        contacts += ((swept < 0) & ~overlap).sum(axis=1)
        overlap = gap < 0
        min_robot = np.minimum(min_robot, swept.min(axis=1))
        disc_gap = _gaps(w.robot_positions, w.obstacle_positions, w.robot_radii, w.obstacle_radii)
        clearance = np.minimum(disc_gap.min(axis=1) if disc_gap.shape[1] else np.inf, gap.min(axis=1))
        if not w.shape_ids and w.map is None:
            assert w.clearance_now.tobytes() == clearance.tobytes()
        assert [w.stats[r].min_clearance_robot for r in w.robot_ids] == min_robot.tolist()
        assert [w.stats[r].collisions_robot for r in w.robot_ids] == contacts.tolist()


def crowded_discs_world(seed: int) -> World:
    """Robots and discs of every size packed close (every robot senses as far, the discs are as large as 2.5 m and
    half of them move fast), a few far from everybody: pairs on the edge of being seen, touched or nearest."""
    rng = np.random.default_rng(seed)
    size = 40.0
    lines = ["max_ticks = 1000", f"bounds = [-500, -500, {size + 500}, {size + 500}]"]
    for k in range(70):
        x, y = rng.uniform(0, size, 2)
        lines += ["[[obstacles]]", f'id = "o{k}"', f"start = [{x}, {y}]", f"radius = {rng.uniform(0.05, 2.5)}"]
        if k % 2:
            lines.append(
                f'motion = {{ type = "expr", x = "{rng.uniform(-0.9, 0.9)}*t", y = "{rng.uniform(-2, 2)}*sin(t)" }}'
            )
    for k in range(40):
        x, y = rng.uniform(0, size, 2) if k % 4 else rng.uniform(-450, size + 450, 2)
        lines += ["[[robots]]", f'id = "r{k}"', f"start = [{x}, {y}]", f"radius = {rng.uniform(0.1, 0.6)}"]
        lines += ["sensor_range = 3.0", f"moving_step = {rng.uniform(0.3, 1.5)}"]
        if k % 4 == 0:  # alone: its nearest disc is small, a big one a little farther is nearer by their gaps
            away = rng.uniform(5, 60)
            for name, radius, distance in (("near", 0.05, away), ("big", 2.5, away + rng.uniform(0, 2.4))):
                a = rng.uniform(0, 2 * np.pi)
                centre = (x + distance * np.cos(a), y + distance * np.sin(a))
                lines += ["[[obstacles]]", f'id = "{name}{k}"', f"start = [{centre[0]}, {centre[1]}]"]
                lines.append(f"radius = {radius}")
    return World(parse_scenario("\n".join(lines) + "\n"))


@pytest.mark.parametrize("seed", range(6))
def test_the_grid_of_robot_obstacle_pairs_gives_what_the_dense_matrices_give(seed, monkeypatch):
    """Beyond contacts.SPARSE_PAIRS robot-obstacle pairs only those that may matter are measured: every view, clearance,
    smallest clearance, contact and event stays the same, bit for bit (forced on here; against the dense matrices)."""

    grids = []

    def counted(*args):
        grids.append(len(args) == 4)  # a grid of robot-obstacle pairs (others given), not of peers
        return nearest_pairs(*args)

    monkeypatch.setattr(contacts_module, "nearest_pairs", counted)

    def run(sparse_from: int) -> list:
        monkeypatch.setattr(contacts_module, "SPARSE_PAIRS", sparse_from)
        monkeypatch.setattr(contacts_module, "SPARSE_OBSTACLES", min(sparse_from, 10**6))
        w = crowded_discs_world(seed)
        rng = np.random.default_rng(seed)
        records = []
        for _ in range(25):
            records.append(
                (
                    [w.observe(rid) for rid in w.robot_ids],
                    w.clearance_now.tobytes(),
                    [dataclasses.astuple(w.stats[rid]) for rid in w.robot_ids],
                    list(w.events),
                )
            )
            w.step(random_commands(w, rng))
        return records

    sparse = run(1)
    assert sum(grids) == 26  # every evaluation (reset, 25 steps) took the grid's pairs
    dense = run(10**12)
    for (views_a, *rest_a), (views_b, *rest_b) in zip(sparse, dense, strict=True):
        for a, b in zip(views_a, views_b, strict=True):
            assert_same(a, b)
        assert rest_a == rest_b


def crowded_shapes_world(seed: int) -> World:
    """Robots among walls (thin and thick, of one to three segments) and polygons, packed close; a third of the
    robots fast enough to cross a thin wall within one tick (a contact neither end of the tick shows), a few far
    from every shape (their smallest distance is to a shape kilometres away)."""
    rng = np.random.default_rng(seed)
    size = 30.0
    lines = ["max_ticks = 1000", f"bounds = [-3000, -3000, {size + 3000}, {size + 3000}]"]
    for k in range(45):
        x, y = rng.uniform(0, size, 2)
        lines += ["[[obstacles]]", f'id = "s{k}"']
        if k % 3 == 2:
            m = int(rng.integers(3, 6))
            angles = rng.uniform(0, 2 * np.pi) + 2 * np.pi * (np.arange(m) + rng.uniform(0, 0.5, m)) / m
            reach = rng.uniform(0.3, 2.5, m)  # around (x, y) in order: a simple polygon
            points = np.c_[x + reach * np.cos(angles), y + reach * np.sin(angles)]
            lines += ['shape = "polygon"', f"points = {points.tolist()}"]
        else:
            steps = int(rng.integers(2, 5))  # forward in x at every vertex: never crosses itself
            points = np.array([x, y]) + np.cumsum(np.c_[rng.uniform(0.3, 2, steps), rng.normal(0, 1.5, steps)], axis=0)
            lines += ['shape = "wall"', f"points = {points.tolist()}", f"thickness = {rng.choice([0.01, 0.1, 0.6])}"]
    for k in range(40):
        x, y = rng.uniform(0, size, 2) if k % 8 else rng.uniform(-2500, size + 2500, 2)
        lines += ["[[robots]]", f'id = "r{k}"', f"start = [{x}, {y}]", f"radius = {rng.uniform(0.05, 0.5)}"]
        lines += ["sensor_range = 3.0", f"moving_step = {3.0 if k % 3 == 0 else rng.uniform(0.2, 1.0)}"]
    return World(parse_scenario("\n".join(lines) + "\n"))


@pytest.mark.parametrize("seed", range(6))
def test_swept_distances_to_shapes_from_the_pairs_that_matter_give_what_the_matrices_give(seed, monkeypatch):
    """Beyond contacts.SPARSE_SHAPE_PAIRS robot-shape pairs, the distances now and along each robot's move are measured
    only for the pairs that may decide a detection, an overlap, a contact or a robot's nearest or smallest value:
    every view, clearance, smallest clearance, contact (with its depth) and event stays the same, bit for bit
    (forced on here; against the matrices)."""
    import swarm.geometry.outline as outline_module
    import swarm.geometry.sweep as sweep

    measured = []

    def counted(measure):
        def count(*args):
            measured.append(len(args[-1]))  # the pairs' shapes
            return measure(*args)

        return count

    monkeypatch.setattr(contacts_module, "swept_shape_pair_distances", counted(sweep.swept_shape_pair_distances))
    monkeypatch.setattr(contacts_module, "pair_signed_distances", counted(outline_module.pair_signed_distances))

    def run(sparse_from: int) -> tuple[list, int]:
        monkeypatch.setattr(contacts_module, "SPARSE_SHAPE_PAIRS", sparse_from)
        w = crowded_shapes_world(seed)
        rng = np.random.default_rng(seed)
        records = []
        for _ in range(20):
            w.step({rid: w.robot_positions[i] + rng.normal(0, 2.0, 2) for i, rid in enumerate(w.robot_ids)})
            records.append(
                (
                    [w.observe(rid) for rid in w.robot_ids],
                    w.clearance_now.tobytes(),
                    [dataclasses.astuple(w.stats[rid]) for rid in w.robot_ids],
                    list(w.events),
                )
            )
        return records, sum(s.collisions_obstacle for s in w.stats.values())

    sparse, contacts = run(0)
    every = 40 * 45  # robots x shapes
    assert len(measured) == 41 and all(pairs < every / 3 for pairs in measured), (
        measured
    )  # now (reset, 20 steps), swept
    dense, dense_contacts = run(10**12)
    assert len(measured) == 41 and contacts == dense_contacts and contacts > 20
    for (views_a, *rest_a), (views_b, *rest_b) in zip(sparse, dense, strict=True):
        for a, b in zip(views_a, views_b, strict=True):
            assert_same(a, b)
        assert rest_a == rest_b


def test_a_robots_nearest_wall_far_from_the_origin_is_measured(monkeypatch):
    """At 5e8 m a wall's widened box corner rounds by 3e-8 m, more than 1e-6 of a gap of 0.5 mm: the sparse bounds
    have room for the coordinates' rounding too (a review found the robot's nearest wall left unmeasured)."""
    x, thickness, short = 5e8, 0.0009509590593626759, 0.0009493827938486421
    text = f"""max_ticks = 10
bounds = [{x - 10.0!r}, -10.0, {x + 10.0!r}, 10.0]
[[obstacles]]
id = "wall"
shape = "wall"
points = [[{x!r}, 0.0], [{x + 1.0!r}, 0.0]]
thickness = {thickness!r}
[[robots]]
id = "r0"
start = [{x - short!r}, 0.0]
radius = 0.0001
sensor_range = 0.0
moving_step = 0.1
"""
    results = []
    for sparse_from in (0, 10**12):
        monkeypatch.setattr(contacts_module, "SPARSE_SHAPE_PAIRS", sparse_from)
        w = World(parse_scenario(text))
        w.step({})
        results.append((w.clearance_now.tobytes(), dataclasses.astuple(w.stats["r0"])))
    assert results[0] == results[1] and np.isfinite(np.frombuffer(results[0][0])).all()


@pytest.mark.parametrize("only_some", [False, True])
def test_the_grid_finds_every_pair_within_reach_and_no_robot_with_itself(only_some):
    rng = np.random.default_rng(7)
    for n in (1, 2, 5, 60, 300):
        points = rng.uniform(-30, 30, (n, 2))
        reach = float(rng.uniform(0.5, 12))
        of = np.sort(rng.choice(n, size=n // 3, replace=False)) if only_some else None
        for r in (reach, np.inf):
            i, j = grid_pairs(points, r, of)
            distance = np.hypot(*(points[:, None] - points[None]).transpose(2, 0, 1))
            np.fill_diagonal(distance, np.inf)
            if of is not None:
                distance[np.setdiff1d(np.arange(n), of)] = np.inf
            found = set(zip(i.tolist(), j.tolist()))
            assert set(zip(*(a.tolist() for a in np.nonzero(np.isfinite(distance) & (distance <= r))))) <= found
            assert len(found) == len(i) and not any(a == b for a, b in found)
            assert of is None or set(i.tolist()) <= set(of.tolist())
            assert (np.lexsort((j, i)) == np.arange(len(i))).all()


@pytest.mark.parametrize("between", [False, True])
@pytest.mark.parametrize("dense", [False, True])
def test_nearest_pairs_hold_every_pair_within_reach_and_each_points_nearest_plus_slack(between, dense, monkeypatch):
    """Points in groups and alone over kilometres (each alone one found in wider and wider grids, or all in one
    distance matrix): whatever the reach and slack, every pair within reach is there, and for every point each j at
    most ``slack`` farther than its nearest."""
    monkeypatch.setattr(pairs_module, "DENSE_PAIRS", 10**9 if dense else 0)
    rng = np.random.default_rng(11)
    for trial in range(40):
        groups = rng.uniform(-3000, 3000, (3, 2))
        n, m = int(rng.integers(1, 80)), int(rng.integers(1, 80))

        def scatter(count, groups=groups):
            near = groups[rng.integers(0, 3, count)] + rng.normal(0, 4, (count, 2))
            return np.where(rng.random((count, 1)) < 0.3, rng.uniform(-3000, 3000, (count, 2)), near)

        points = scatter(n)
        others = scatter(m) if between else None
        target = points if others is None else others
        reach, slack = float(rng.uniform(0.5, 10)), float(rng.choice([0.0, rng.uniform(0, 30)]))
        i, j = nearest_pairs(points, reach, slack, others)
        distance = np.hypot(*(points[:, None] - target[None]).transpose(2, 0, 1))
        if not between:
            np.fill_diagonal(distance, np.inf)
        nearest = distance.min(axis=1, keepdims=True)
        wanted = (distance <= reach) | (distance <= nearest + slack)
        wanted &= np.isfinite(distance)
        found = set(zip(i.tolist(), j.tolist()))
        assert set(zip(*(a.tolist() for a in np.nonzero(wanted)))) <= found, trial
        assert len(found) == len(i) and (between or not any(a == b for a, b in found))
        assert (np.lexsort((j, i)) == np.arange(len(i))).all()


def test_nearest_pairs_of_points_not_finite_or_all_at_one_place_are_every_pair():
    apart = np.array([[0.0, 0.0], [np.nan, 1.0], [50.0, 0.0]])
    assert [a.tolist() for a in nearest_pairs(apart, 1.0, 5.0)] == [[0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]]
    others = np.array([[np.inf, 0.0], [3.0, 3.0]])
    assert [a.tolist() for a in nearest_pairs(apart, 1.0, 5.0, others)] == [[0, 0, 1, 1, 2, 2], [0, 1, 0, 1, 0, 1]]
    together = np.zeros((3, 2))
    assert [a.tolist() for a in nearest_pairs(together, 1.0, 5.0)] == [[0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]]
    finite = np.array([[0.0, 0.0], [1.0, 0.0], [50.0, 0.0]])
    for reach in (-1.0, -np.inf, np.nan):  # (a negative reach once made the wider-grid search go on forever)
        assert [a.tolist() for a in nearest_pairs(finite, reach, 0.0)] == [[0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]]


def test_the_grid_keeps_pairs_within_reach_far_from_the_origin():
    """At 1e9 m a coordinate rounds by 1.2e-7 m: two points 0.00999999 m apart whose cells of 0.010000011 m, counted
    from a point at -1e9, round 2 cells apart must still be paired (the cells are a few ulps wider than asked)."""
    reach, low, a, b = 0.01 * (1 + 1e-6) + 1e-9, -1e9, 990000000.2675921, 990000000.2775921
    assert b - a <= reach and np.floor((b - low) / reach) - np.floor((a - low) / reach) == 2
    points = np.array([[low, 0.0], [a, 0.0], [b, 0.0]])
    assert (1, 2) in set(zip(*(x.tolist() for x in grid_pairs(points, reach))))
    assert (1, 1) in set(zip(*(x.tolist() for x in grid_pairs(points[:2], reach, others=points[[0, 2]]))))
    # the far point that sets the cells' origin need not be one of those asked about
    queries, others = np.array([[-1.9e9, 0.0], [69.65209417585537, 0.0]]), np.array([[69.66309416385538, 0.0]])
    assert grid_pairs(queries, 0.011, np.array([1]), others)[0].tolist() == [1]
