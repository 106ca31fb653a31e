"""Images of a run written as a GIF (imageio, with Pillow's encoder) or an MP4 (imageio-ffmpeg's bundled ffmpeg,
H.264): the media extra, ``pip install 'swarm-soma[media]'``, imported only when a file is written."""

from __future__ import annotations

import importlib.util
from collections.abc import Iterable
from pathlib import Path

import numpy as np

__all__ = ["SUFFIXES", "MediaError", "check_encoder", "check_suffix", "write_video"]

SUFFIXES = (".gif", ".mp4")
EXTRA = "pip install 'swarm-soma[media]'"


class MediaError(Exception):
    """A file that cannot be written (its suffix, a missing extra, the encoder): the message says why."""


def check_suffix(path: str | Path) -> str:
    """The file's suffix, if it is one of ``SUFFIXES``; MediaError if not."""
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise MediaError(f"{path}: expected a .gif or .mp4 file, not {suffix or 'no suffix'}")
    return suffix


def check_encoder(path: str | Path) -> None:
    """MediaError, before any work, when the encoder this file needs is not installed."""
    modules = ["imageio"] + (["imageio_ffmpeg"] if check_suffix(path) == ".mp4" else [])
    for module in modules:
        if importlib.util.find_spec(module) is None:
            raise MediaError(f"{path}: writing it needs {module.replace('_', '-')} ({EXTRA})")


def write_video(path: str | Path, images: Iterable[np.ndarray], fps: float) -> int:
    """Write ``images`` (H, W, 3) uint8, all of one size, to ``path`` (.gif: every frame kept, looping; .mp4:
    H.264 at ``fps``); the number of frames written."""
    check_encoder(path)
    import imageio.v2 as imageio

    if check_suffix(path) == ".gif":
        # a GIF counts time in hundredths of a second; loop=0: forever. Pillow merges a frame identical to the one
        # before it (the picture's tick counter keeps every frame distinct). Pillow holds every frame until the file
        # is closed: bits=8 holds each as its 256-colour palette image, a third of its RGB (the picture has fewer
        # colours, kept exact: measured on warehouse.toml's 125 frames)
        writer = imageio.get_writer(path, mode="I", duration=1000 / fps, loop=0, bits=8)
    else:
        # macro_block_size=2: the picture's sides are even (yuv420p needs it), so ffmpeg resizes nothing
        writer = imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=2, quality=7)
    count = 0
    try:
        with writer:
            for image in images:
                writer.append_data(image)
                count += 1
    except OSError as exc:
        raise MediaError(f"cannot write {path}: {exc.strerror or exc}") from None
    return count
