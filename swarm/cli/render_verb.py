"""``swarm render``: a run's top view as a GIF or an MP4, from its recording; and the ``--gif``/``--mp4`` flags
that ``swarm run`` and ``swarm bench --runs 1`` share with it (docs/render.md)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from swarm.cli.common import UsageError, check_writable, positive_float, positive_int

if TYPE_CHECKING:
    from swarm.recording.picture import Frame, Scene

__all__ = ["PictureOptions", "add_picture_flags", "picture_options", "register", "render_recording", "write_pictures"]

FPS = 10.0
SIZE = 480
MIN_SIZE, MAX_SIZE = 16, 4096


def register(verbs: argparse._SubParsersAction) -> None:
    render = verbs.add_parser(
        "render",
        help="a run's top view as a GIF or an MP4, from its recording",
        description="Draw the top view of the run recorded in RECORDING (swarm run --record): bodies with their "
        "headings, trails, targets, obstacles, shapes, the map, lidar rays with --lidar; one frame per tick.",
    )
    render.add_argument("recording", metavar="RECORDING", help="a run's recording (.rrd)")
    render.add_argument("-o", "--output", metavar="PATH", required=True, help="the picture: a .gif or an .mp4 file")
    _add_drawing_flags(render)
    render.set_defaults(func=render_verb)


def _size(text: str) -> int:
    value = positive_int(text)
    if not MIN_SIZE <= value <= MAX_SIZE:
        raise argparse.ArgumentTypeError(f"must be {MIN_SIZE}-{MAX_SIZE} pixels, got {value}")
    return value


def _add_drawing_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fps", metavar="F", type=positive_float, default=None, help=f"frames per second (default {FPS:g})"
    )
    parser.add_argument(
        "--size", metavar="N", type=_size, default=None, help=f"pixels of the picture's longer side (default {SIZE})"
    )
    parser.add_argument("--lidar", action="store_true", help="draw the lidar robots' rays to their returns")
    parser.add_argument(
        "--every",
        metavar="K",
        type=positive_int,
        default=None,
        help="a frame every K ticks, and the last (default 1: every tick)",
    )


def add_picture_flags(parser: argparse.ArgumentParser) -> None:
    """``--gif PATH``, ``--mp4 PATH`` and how to draw them, for a verb that makes a run."""
    group = parser.add_argument_group("picture of the run (docs/render.md)")
    group.add_argument("--gif", metavar="PATH", default=None, help="also draw the run's top view to this .gif")
    group.add_argument("--mp4", metavar="PATH", default=None, help="also draw the run's top view to this .mp4")
    _add_drawing_flags(group)


@dataclass(frozen=True)
class PictureOptions:
    outputs: tuple[str, ...]
    fps: float = FPS
    size: int = SIZE
    lidar: bool = False
    every: int = 1


def _checked(paths: Sequence[tuple[str, str]]) -> None:
    """Each (flag, path): its suffix, its encoder (the media extra), its folder; UsageError before any work."""
    from swarm.recording.media import MediaError, check_encoder

    for flag, path in paths:
        try:
            check_encoder(path)
        except MediaError as exc:
            raise UsageError(f"{flag} {exc}") from None
        check_writable(path, "picture")


def _drawing(args: argparse.Namespace, outputs: tuple[str, ...]) -> PictureOptions:
    return PictureOptions(
        outputs=outputs,
        fps=FPS if args.fps is None else args.fps,
        size=SIZE if args.size is None else args.size,
        lidar=args.lidar,
        every=1 if args.every is None else args.every,
    )


def picture_options(args: argparse.Namespace) -> PictureOptions | None:
    """The pictures ``--gif``/``--mp4`` ask for, checked (None: none asked for); UsageError for a drawing flag
    without either, or a path of the wrong kind."""
    asked = (("--gif", args.gif, ".gif"), ("--mp4", args.mp4, ".mp4"))
    outputs = [(flag, path) for flag, path, _ in asked if path is not None]
    if not outputs:
        drawing = {"--fps": args.fps, "--size": args.size, "--lidar": args.lidar, "--every": args.every}
        for flag, value in drawing.items():
            if value not in (None, False):
                raise UsageError(f"{flag} applies to a picture: add --gif PATH or --mp4 PATH")
        return None
    for flag, path, suffix in asked:
        if path is not None and not path.lower().endswith(suffix):
            raise UsageError(f"{flag} {path}: expected a {suffix} file")
    _checked(outputs)
    return _drawing(args, tuple(path for _, path in outputs))


def write_pictures(scene: Scene, frames: Sequence[Frame], options: PictureOptions) -> None:
    """Draw the frames to every output, saying where each went."""
    from swarm.recording.media import MediaError, write_video
    from swarm.recording.picture import View, draw_frames

    height, width = View(scene.bounds, options.size).shape
    for path in options.outputs:
        images = draw_frames(scene, frames, size=options.size, lidar=options.lidar, every=options.every)
        try:
            count = write_video(path, images, options.fps)
        except MediaError as exc:
            raise UsageError(str(exc)) from None
        print(f"picture: {path} ({count} frames, {width}x{height} px, {options.fps:g} frames/s)")


def render_recording(recording: str, options: PictureOptions) -> None:
    """Read a run's recording and draw it to every output."""
    from swarm.recording.rrd_frames import RecordingError, read_frames

    try:
        scene, frames = read_frames(recording)
    except RecordingError as exc:
        raise UsageError(str(exc)) from None
    write_pictures(scene, frames, options)


def render_verb(args: argparse.Namespace) -> int:
    _checked([("--output", args.output)])
    render_recording(args.recording, _drawing(args, (args.output,)))
    return 0
