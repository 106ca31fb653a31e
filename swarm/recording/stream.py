"""A recording stream that always writes its file and, when asked, also streams to a live viewer (best effort:
the file gets everything whatever happens to the viewer)."""

from __future__ import annotations

import importlib.util
import os
import socket
import sys
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

__all__ = ["RecordingFile", "rerun_executable"]


def rerun_executable() -> str:
    """The viewer and CLI binary inside the rerun-sdk wheel (the ``rerun`` script on PATH is a Python wrapper whose
    child outlives it when it is killed, and may not be on PATH at all)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise RuntimeError("the rerun CLI (rerun-sdk's rerun_cli) is not installed")
    return str(Path(spec.origin).parent / "rerun")


def _display_available() -> bool:
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _listening(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), 0.2).close()
        return True
    except OSError:
        return False


class RecordingFile:
    """``rec`` writes to ``path`` with ``blueprint`` as its default layout; with ``viewer_port`` it also streams to
    the viewer listening there, spawning one if none is and a display exists. ``viewer_error`` says why the live
    view failed, if it did."""

    def __init__(
        self,
        path: str,
        application_id: str,
        recording_id: str | None,
        blueprint: rrb.Blueprint,
        *,
        viewer_port: int | None = None,
    ):
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self.viewer_error: str | None = None
        sinks: list = [rr.FileSink(path)]
        if viewer_port is not None:
            if not _listening(viewer_port):
                if _display_available():
                    rr.spawn(port=viewer_port, connect=False, executable_path=rerun_executable(), recording=self.rec)
                else:
                    self.viewer_error = "no display here (DISPLAY and WAYLAND_DISPLAY unset)"
            if self.viewer_error is None and not _listening(viewer_port):
                self.viewer_error = f"no viewer is listening on port {viewer_port}"
            if self.viewer_error is None:
                sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{viewer_port}/proxy"))
        self.rec.set_sinks(*sinks, default_blueprint=blueprint)

    def flush(self) -> None:
        try:
            self.rec.flush(timeout_sec=10.0)
        except RuntimeError as exc:  # the viewer went away; the file sink still has everything
            self.viewer_error = self.viewer_error or str(exc)

    def close(self) -> None:
        """Flush and close: the file gets its footer (``rerun rrd verify`` needs it)."""
        self.flush()
        self.rec.disconnect()
