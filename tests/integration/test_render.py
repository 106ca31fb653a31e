"""``swarm render``, ``swarm run --gif`` and ``swarm bench --runs 1 --gif/--mp4`` from outside: the files read back
(frame count = ticks + 1, size, frames not blank, each robot's pixel where its trajectory says), a recording and an
in-process run drawing the same frames, and every one-line error."""

import itertools
import json
import subprocess

import imageio.v2 as imageio
import numpy as np
import pytest

import swarm
from swarm.cli import main
from swarm.recording import entities
from swarm.recording.picture import BACKGROUND, View, draw_frames
from swarm.recording.rrd_frames import read_frames
from swarm.recording.run_frames import frames_of_run
from tests.support.procs import ROOT, swarm_command

THREE = ROOT / "tests" / "scenarios" / "three.toml"
SIZE = 320  # robots of 0.5 m in a 35 m world: discs of 4.6 pixels' radius, their centres clear of the headings
COLOUR_SLACK = 12  # a GIF's palette may shift a colour a little


def swarm_cli(*args, cwd, timeout=120):
    return subprocess.run(swarm_command() + list(args), capture_output=True, text=True, timeout=timeout, cwd=cwd)


def frames_of(path):
    with imageio.get_reader(path) as reader:
        return np.stack([np.asarray(image)[..., :3] for image in reader])


def assert_robots_where_their_trajectories_say(images, trajectories, bounds):
    view = View(bounds, SIZE)
    for k, path in enumerate(trajectories.values()):
        for index, image in ((0, images[0]), (-1, images[-1])):
            column, row = np.floor(view.pixel(np.asarray(path[index], dtype=np.float32))).astype(int)
            seen = image[row, column].astype(int)
            expected = np.array(entities.robot_colour(k)[:3])
            assert np.abs(seen - expected).max() <= COLOUR_SLACK, (k, index, seen, expected)


def assert_not_blank(images):
    for image in images:
        drawn = (np.abs(image.astype(int) - BACKGROUND).max(axis=2) > COLOUR_SLACK).sum()
        assert drawn > 100  # bodies, obstacle, targets, trails, the tick
    assert all((a != b).any() for a, b in itertools.pairwise(images))  # the tick counter alone moves every frame


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A seeded in-process run of three.toml, recorded; its result and the recording's path."""
    folder = tmp_path_factory.mktemp("render")
    result = swarm.run(THREE, record=folder / "three.rrd")
    return folder, result


def test_render_gives_one_frame_per_tick_with_each_robot_where_it_was(recorded):
    folder, result = recorded
    done = swarm_cli("render", "three.rrd", "-o", "three.gif", "--size", str(SIZE), cwd=folder, timeout=60)
    assert done.returncode == 0, done.stderr
    images = frames_of(folder / "three.gif")
    assert images.shape == (result.ticks + 1, SIZE, SIZE, 3)
    assert f"three.gif ({result.ticks + 1} frames, {SIZE}x{SIZE} px" in done.stdout
    assert_not_blank(images)
    assert_robots_where_their_trajectories_say(images, result.trajectories, swarm.load(THREE).bounds)


@pytest.mark.parametrize(
    ("scenario", "max_ticks", "drawn"),
    [
        (THREE, None, lambda scene, frame: len(frame.obstacles)),  # to its end
        (ROOT / "scenarios" / "rooms.toml", 10, lambda scene, frame: frame.shapes),  # boxes and walls
        (ROOT / "scenarios" / "warehouse.toml", 10, lambda scene, frame: scene.map_cells.occupied.any()),
        (ROOT / "scenarios" / "paper-lidar.toml", 30, lambda scene, frame: len(frame.scan_points)),  # lidar rays
    ],
    ids=lambda value: getattr(value, "stem", None),
)
def test_a_recording_and_the_in_process_run_draw_the_same_frames(tmp_path, scenario, max_ticks, drawn):
    """Equal to the pixel: the in-process frames come from the messages the recorder logs, in float32 as it keeps
    them. (A recording lacks a state the recorder missed, and keeps a map over 2048 cells a side coarser: none of
    these scenarios has either.)"""
    loaded = swarm.load(scenario, max_ticks=max_ticks)
    result = swarm.run(loaded, record=tmp_path / "run.rrd")
    scene, frames = read_frames(tmp_path / "run.rrd")
    own_scene, own_frames, episode = frames_of_run(loaded)
    assert drawn(scene, frames[-1]) and drawn(own_scene, own_frames[-1])  # what the scenario is here to check
    assert [f.tick for f in frames] == [f.tick for f in own_frames] == list(range(result.ticks + 1))
    for k, path in enumerate(episode.trajectories.values()):
        np.testing.assert_array_equal(np.stack([f.robots[k] for f in own_frames]), path.astype(np.float32))
        np.testing.assert_array_equal(np.stack([f.robots[k] for f in frames]), path.astype(np.float32))
    theirs = list(draw_frames(scene, frames, size=160, lidar=True))
    own = list(draw_frames(own_scene, own_frames, size=160, lidar=True))
    assert len(theirs) == len(own) == result.ticks + 1
    assert all((a == b).all() for a, b in zip(theirs, own))


def test_every_k_ticks_and_an_mp4_read_back(recorded):
    folder, result = recorded
    done = swarm_cli("render", "three.rrd", "-o", "three.mp4", "--size", "160", "--every", "10", "--fps", "5",
                     cwd=folder, timeout=60)  # fmt: skip
    assert done.returncode == 0, done.stderr
    with imageio.get_reader(folder / "three.mp4") as reader:
        assert reader.get_meta_data()["fps"] == 5.0
        images = [np.asarray(image) for image in reader]
    assert len(images) == len(range(0, result.ticks + 1, 10)) + (result.ticks % 10 != 0)  # and the last tick
    assert {image.shape for image in images} == {(160, 160, 3)}


def test_swarm_run_draws_its_own_run(tmp_path):
    """A process run: drawn from a temporary recording, which is removed; the report's trajectories where the
    frames' robots are."""
    done = swarm_cli(
        "run", str(THREE), "--gif", "run.gif", "--size", str(SIZE), "--report", "report.json", "--trajectories",
        cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "report.json").read_text())
    images = frames_of(tmp_path / "run.gif")
    assert len(images) == report["ticks"] + 1
    assert "temporary and is now removed" in done.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json", "run.gif"]
    assert_robots_where_their_trajectories_say(images, report["trajectories"], swarm.load(THREE).bounds)


def test_a_bench_of_one_run_draws_it_as_the_in_process_run_does(tmp_path, recorded):
    _, result = recorded
    done = swarm_cli(
        "bench", str(THREE), "--runs", "1", "--quiet", "--gif", "bench.gif", "--mp4", "bench.mp4", "--size", str(SIZE),
        cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("picture: ") == 2
    gif = frames_of(tmp_path / "bench.gif")
    with imageio.get_reader(tmp_path / "bench.mp4") as reader:
        mp4 = [np.asarray(image) for image in reader]
    assert len(gif) == len(mp4) == result.ticks + 1
    assert mp4[0].shape == (SIZE, SIZE, 3)
    assert_robots_where_their_trajectories_say(gif, result.trajectories, swarm.load(THREE).bounds)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["render", "missing.rrd", "-o", "x.gif"], "swarm render: error: missing.rrd: no such recording"),
        (["render", "notes.txt", "-o", "x.gif"], "swarm render: error: notes.txt: not a Rerun recording ("),
        (["render", "bench.rrd", "-o", "x.gif"], "swarm render: error: bench.rrd: not a run's recording (no "),
        (["render", "three.rrd", "-o", "x.png"], "--output x.png: expected a .gif or .mp4 file, not .png"),
        (["render", "three.rrd", "-o", "x.gif", "--every", "0"], "argument --every: must be >= 1, got 0"),
        (["render", "three.rrd", "-o", "x.gif", "--size", "8"], "argument --size: must be 16-4096 pixels, got 8"),
        (["render", "three.rrd", "-o", "x.gif", "--fps", "-1"], "argument --fps: must be a finite number > 0"),
        (["bench", str(THREE), "--gif", "x.gif"], "swarm bench: error: --gif draws one run: add --runs 1"),
        (["bench", str(THREE), "--runs", "1", "--mp4", "x.gif"], "swarm bench: error: --mp4 x.gif: expected a .mp4"),
        (["run", str(THREE), "--lidar"], "swarm run: error: --lidar applies to a picture: add --gif PATH or --mp4"),
        (["run", str(THREE), "--gif", "x.mp4"], "swarm run: error: --gif x.mp4: expected a .gif file"),
    ],
    ids=lambda value: value[1] if isinstance(value, list) else None,
)
def test_bad_input_is_one_line(recorded, argv, message):
    folder, _ = recorded
    (folder / "notes.txt").write_text("not a recording\n")
    if not (folder / "bench.rrd").exists():
        swarm_cli("bench", str(THREE), "--runs", "2", "--quiet", "--record", "bench.rrd", cwd=folder, timeout=60)
    done = swarm_cli(*argv, cwd=folder, timeout=60)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not (folder / "x.gif").exists() and not (folder / "x.png").exists()


def test_a_missing_encoder_is_one_line(recorded, monkeypatch, capsys):
    """Without the media extra (imageio-ffmpeg not found): one line naming the file and the extra, before any
    work."""
    import importlib.util

    folder, _ = recorded
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "imageio_ffmpeg" else find_spec(name, *a)
    )
    monkeypatch.chdir(folder)
    assert main(["render", "three.rrd", "-o", "y.mp4"]) == 2
    error = capsys.readouterr().err.strip()
    assert (
        error
        == "swarm render: error: --output y.mp4: writing it needs imageio-ffmpeg (pip install 'swarm-soma[media]')"
    )
    assert not (folder / "y.mp4").exists()


def test_a_missing_reader_is_one_line(recorded, monkeypatch, capsys):
    """rerun's reader needs datafusion (the media extra brings it): without it, one line saying so."""
    folder, _ = recorded
    monkeypatch.setitem(__import__("sys").modules, "datafusion", None)  # import datafusion: ImportError
    monkeypatch.chdir(folder)
    assert main(["render", "three.rrd", "-o", "z.gif"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("swarm render: error: reading three.rrd needs rerun's reader (datafusion)")
    assert "pip install 'swarm-soma[media]'" in error
