"""``swarm perf world`` (issue 17): the real world process and one load process answering for every robot, over
Zenoh on loopback; and the load's answers, which must be commands the world accepts as they are."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from swarm.analysis.perf import circle_swap_toml
from swarm.core.scenario import parse_scenario
from swarm.protocol import Cmd, Keys, decode, encode
from swarm.protocol.messages import JoinOk, RobotConfig, Sense
from swarm.session.swarm_load import STEP_SHARE, SwarmLoad
from tests.support.procs import ROOT, swarm_command


def _perf_world_processes() -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        try:
            text = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if b"perf-world" in text and (b"swarm.agents.load_agent" in text or b" world " in text):
            found.append(int(entry))
    return found


@pytest.mark.parametrize("layout", [[], ["--spacing", "7", "--obstacles", "60", "--walls", "40"]])
def test_a_small_perf_world_run_completes_and_reports(layout):
    before = set(_perf_world_processes())
    result = subprocess.run(
        [*swarm_command(), "perf", "world", "--robots", "20", "--ticks", "10", "--json", *layout],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout)
    assert report["robots"] == 20 and report["ticks"] == 10 and report["outcome"] == "timeout"
    assert report["missed_ticks"] == 0  # every sense was answered in time
    assert report["ticks_per_s"] > 0 and report["tick_ms"]["p50"] > 0
    assert report["world_cpu_us_per_robot_tick"] > 0
    assert (report["spacing_m"], report["obstacles"], report["walls"]) == ((7.0, 60, 40) if layout else (None, 0, 0))
    assert set(_perf_world_processes()) <= before  # neither the world nor the load outlives the benchmark


def test_the_circle_swaps_spacing_and_obstacles_are_as_asked():
    for robots, spacing, obstacles, walls in ((20, None, 0, 0), (50, 6.0, 30, 20), (300, 2.5, 500, 100)):
        text = circle_swap_toml(robots, 100, spacing=spacing, obstacles=obstacles, walls=walls)
        scenario = parse_scenario(text)
        starts = np.array([r.start for r in scenario.robots])
        apart = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1)) + np.eye(robots) * 1e9
        ring = float(np.hypot(*starts[0]))
        assert len(scenario.robots) == robots and ring * 2 * np.pi / robots >= (spacing or 2.5) - 1e-9  # the arc
        assert abs(apart.min() - 2 * ring * np.sin(np.pi / robots)) < 1e-6  # evenly: the chord of that arc
        assert len(scenario.obstacles) == obstacles and len(scenario.shapes) == walls
        for o in scenario.obstacles:
            assert abs(abs(float(np.hypot(*o.motion.start)) - ring) - 4.0) < 1e-9 and o.radius == 0.4
        for wall in scenario.shapes:  # across the circle's radius, its middle 4 m off the circle
            middle = float(np.hypot(*(np.array(wall.motion.start) + np.mean(wall.local, axis=0))))
            assert wall.kind == "wall" and abs(abs(middle - ring) - 4.0) < 1e-9 and wall.thickness == 0.1


@pytest.mark.parametrize(
    ("options", "said"),
    [
        (["--scenario", "scenarios/paper.toml", "--obstacles", "3"], "not with --scenario"),
        (["--obstacles", "20000"], "--obstacles and --walls: at most 10000 together (a scenario's limit), got 20000"),
        (["--obstacles", "6000", "--walls", "5000"], "at most 10000 together (a scenario's limit), got 11000"),
        (["--scenario", "scenarios/paper.toml", "--walls", "3"], "not with --scenario"),
    ],
)
def test_spacing_and_obstacles_are_refused_with_a_scenario_file_or_beyond_a_scenarios_limit(options, said):
    result = subprocess.run(
        [*swarm_command(), "perf", "world", *options], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.strip().endswith(said)


def test_the_load_answers_every_sense_with_a_waypoint_within_the_moving_step():
    load = SwarmLoad("bench")
    keys = Keys("bench")
    rng = np.random.default_rng(3)
    senses = []
    for k in range(30):
        robot = f"r{k}"
        step = float(rng.uniform(0.1, 2.0))
        config = RobotConfig(id=robot, start=(0.0, 0.0), radius=0.3, sensor_range=2.0, moving_step=step,
                             target=None, catch_radius=0.3, planner={"name": "soma"})  # fmt: skip
        ok = JoinOk(run_id="bench", token=f"token-{k}", seed=0, tick=0, dt=1.0, bounds=(-50.0, -50.0, 50.0, 50.0),
                    max_ticks=10, mode="lockstep", step_timeout=2.0, tick_period=0.1, robot=config)  # fmt: skip
        assert load.joined(robot, encode(ok))
        here = tuple(rng.uniform(-10, 10, 2).tolist())
        target = None if k % 5 == 0 else tuple(rng.uniform(-10, 10, 2).tolist())
        sense = Sense(tick=7, time=7.0, robot=robot, position=here, target=target, target_id=None, obstacles=[],
                      peers=[], deadline=2.0)  # fmt: skip
        senses.append((keys.sense(robot), encode(sense), here, target, step))
    senses.append((keys.sense("stranger"), senses[0][1], None, None, None))  # a robot it did not join: no answer
    answers = load.answer([(key, payload) for key, payload, *_ in senses])
    assert [key for key, _ in answers] == [keys.cmd(f"r{k}") for k in range(30)]
    for (_, payload), (_, _, here, target, step) in zip(answers, senses):
        cmd = decode(payload, Cmd)
        assert cmd.tick == 7 and cmd.token.startswith("token-")
        reach = float(np.hypot(*(np.array(cmd.waypoint) - here)))
        if target is None:
            assert reach == 0.0
        else:
            assert reach <= STEP_SHARE * step + 1e-9  # never clipped by the world
            assert abs(reach - min(STEP_SHARE * step, float(np.hypot(*(np.array(target) - here))))) < 1e-9
