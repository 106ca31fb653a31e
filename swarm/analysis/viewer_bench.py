"""Frames per second of rerun's web viewer in a headless Chromium, drawing one recording (``swarm perf viewer``).

The recording is served by the rerun binary of the rerun-sdk wheel (``rerun FILE --web-viewer``, on loopback) and
opened in a Chromium that the caller's Playwright launched (SwiftShader renders WebGL there). The viewer's own state
(its Viewer Control API: ``viewer_state``, ``viewer_control``) says when the whole recording is in: the tick timeline
has stopped growing and nothing is loading. Once the viewer is idle (it repaints only when something changes), the
time cursor is moved to the next tick on every frame it paints, so every frame draws a new tick, as when scrubbing or
playing, and ``requestAnimationFrame`` callbacks are counted. Playwright is never imported here: the caller passes
its driver in.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from swarm.process.endpoints import accepts_connections, free_port

__all__ = ["CHROMIUM_ARGS", "as_seconds", "line", "measure", "summary"]

SETTLED_FRAMES = 10  # frames without a new tick: the recording is in
IDLE_FRAMES = 30  # animation frames in a second: the viewer paints nothing of its own
CHROMIUM_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
# counts the browser's frames; installed before the viewer's own scripts
FRAME_COUNTER = (
    "window.__swarm_frames = 0; (function tick() { window.__swarm_frames++; requestAnimationFrame(tick); })();"
)
# every frame, the next tick under the time cursor: viewer_control resolves once the viewer has painted a frame
SCRUB = """async ([seconds, requests]) => {
  const handle = window._handle;
  const start = performance.now(), frames0 = window.__swarm_frames;
  let k = 0, sets = 0;
  while (performance.now() - start < seconds * 1000) {
    await handle.viewer_control(new Uint8Array(requests[k]));
    k = (k + 1) % requests.length;
    sets++;
  }
  return [window.__swarm_frames - frames0, (performance.now() - start) / 1000, sets];
}"""


def measure(
    playwright,
    path: str,
    chromium: str,
    seconds: float,
    wait: float,
    size: tuple[int, int],
    shot: str | None = None,
    args: list[str] = CHROMIUM_ARGS,
) -> dict[str, Any]:
    """One recording in a fresh rerun server and a fresh browser: how long until the viewer has it (``load_s``), its
    last tick, frames/s while every frame draws the next tick (``fps``). Both processes are stopped either way."""
    from swarm.recording.stream import rerun_executable

    web, grpc = free_port(), free_port()
    home = tempfile.mkdtemp(prefix="swarm-perf-viewer-home-")
    server = subprocess.Popen(
        [rerun_executable(), path, "--web-viewer", "--bind", "127.0.0.1"]
        + ["--web-viewer-port", str(web), "--port", str(grpc)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "HOME": home},  # rerun writes its analytics config under $HOME
        start_new_session=True,
    )
    browser = None
    try:
        deadline = time.monotonic() + 30
        while not (accepts_connections(web) and accepts_connections(grpc)):
            if server.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"rerun did not serve {path} (exit {server.poll()})")
            time.sleep(0.1)
        browser = playwright.chromium.launch(executable_path=chromium, args=args, timeout=60_000)
        page = browser.new_page(viewport={"width": size[0], "height": size[1]})
        page.set_default_timeout(wait * 1000)
        page.add_init_script(FRAME_COUNTER)
        opened = time.monotonic()
        page.goto(f"http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{grpc}/proxy&persist=0")
        first, last, load_s = _wait_for_data(page, opened, wait)
        result: dict[str, Any] = {"load_s": load_s, "first_tick": first, "last_tick": last}
        if last is None:
            return result | {"fps": 0.0, "frames": 0, "seconds": 0.0, "idle_s": None}
        result["idle_s"] = _wait_for_idle(page, wait)
        requests = [list(_set_tick(t)) for t in range(first, last + 1)]
        before = _browser_cpu(server.pid)
        frames, elapsed, _ = page.evaluate(SCRUB, [seconds, requests])
        after = _browser_cpu(server.pid)
        cpu = {kind: after.get(kind, 0.0) - before.get(kind, 0.0) for kind in after}
        result |= {
            "fps": frames / elapsed,
            "frames": frames,
            "seconds": elapsed,
            # CPU the browser spent per frame, by process type (the GPU process rasterizes: SwiftShader): far less
            # sensitive than frames/s to other work on the machine
            "cpu_ms_per_frame": {kind: 1000 * s / max(frames, 1) for kind, s in sorted(cpu.items())},
        }
        if shot:
            page.screenshot(path=shot)
        return result
    finally:
        if browser is not None:
            try:
                browser.close()
            except Exception:  # a browser that died is gone already
                pass
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGTERM)
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
                server.wait(10)
        shutil.rmtree(home, ignore_errors=True)


def _browser_cpu(server: int) -> dict[str, float]:
    """CPU seconds (user + system) of this process's descendants but the rerun server's, by Chromium's process
    ``--type`` (browser, gpu-process, renderer, utility...); empty where /proc is not there."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir() if Path("/proc/self/stat").exists() else ():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat[stat.rindex(")") + 2 :].split()[1])
    mine: set[int] = {os.getpid()}
    changed = True
    while changed:
        changed = False
        for pid, parent in parents.items():
            if parent in mine and pid not in mine and pid != server:
                mine.add(pid)
                changed = True
    mine.discard(os.getpid())
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[str, float] = {}
    for pid in mine:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
            command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        kind = re.search(r"--type=(\S+)", command)  # Chromium may rewrite its argv into one string
        if kind is None and "chrom" not in command.split(" ", 1)[0]:
            continue  # Playwright's driver
        fields = stat[stat.rindex(")") + 2 :].split()
        name = kind.group(1) if kind else "browser"
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def _wait_for_data(page, opened: float, wait: float) -> tuple[int, int | None, float]:
    """Polls the viewer's state until nothing is loading and the recording's tick range has not grown for
    ``SETTLED_FRAMES`` painted frames and 2 s (the viewer takes in data between frames, a budget each, so a range that
    holds over many frames is the whole file): (first tick, last tick, seconds since the page was opened until the
    range was whole); last tick None if that never came within ``wait``."""
    seen, since, frames_then = None, time.monotonic(), 0
    while time.monotonic() - opened < wait:
        state, frames = page.evaluate(
            "[window._handle ? Array.from(window._handle.viewer_state()) : null, window.__swarm_frames]"
        )
        ticks = _tick_range(bytes(state)) if state else None
        now = time.monotonic()
        if ticks != seen:
            seen, since, frames_then = ticks, now, frames
        elif ticks is not None and now - since >= 2.0 and frames - frames_then >= SETTLED_FRAMES:
            return ticks[0], ticks[1], since - opened
        time.sleep(0.25)
    return 0, None, time.monotonic() - opened


def _wait_for_idle(page, wait: float) -> float | None:
    """Seconds until the viewer, with the whole recording in, stops painting frames of its own: a second in which
    the browser ran ``IDLE_FRAMES`` animation frames (the viewer repaints only when something changed). None if it
    kept painting for ``wait`` seconds."""
    start = time.monotonic()
    while time.monotonic() - start < wait:
        frames = page.evaluate(
            "() => new Promise(done => { const f0 = window.__swarm_frames;"
            " setTimeout(() => done(window.__swarm_frames - f0), 1000); })"
        )
        if frames >= IDLE_FRAMES:
            return time.monotonic() - start - 1.0
    return None


# -- the few protobuf fields of rerun's Viewer Control API that this needs (viewer_control.proto, rerun 0.46) -------


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _fields(data: bytes) -> list[tuple[int, Any]]:
    out, i = [], 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 2:
            n, i = _varint(data, i)
            value, i = data[i : i + n], i + n
        elif wire in (1, 5):
            n = 8 if wire == 1 else 4
            value, i = data[i : i + n], i + n
        else:
            raise ValueError(f"protobuf wire type {wire}")
        out.append((number, value))
    return out


def _field(data: bytes, number: int) -> list[Any]:
    return [v for n, v in _fields(data) if n == number]


def _signed(value: int) -> int:
    return value - (1 << 64) if value >= 1 << 63 else value


def _tick_range(state: bytes) -> tuple[int, int] | None:
    """GetViewerStateResponse: the active recording's ``tick`` range, None while it has none or anything is
    loading (field 7)."""
    if _field(state, 7):
        return None
    for recording in _field(state, 3):  # ViewerRecording
        for timeline in _field(recording, 2):  # ViewerTimeline: timeline {name}, time_type, time_range {start, end}
            names = [_field(t, 1) for t in _field(timeline, 1)]
            ranges = _field(timeline, 3)
            if names and names[0] == [b"tick"] and ranges:
                start = _field(ranges[0], 1)
                end = _field(ranges[0], 2)
                return _signed(start[0]) if start else 0, _signed(end[0]) if end else 0
    return None


def _bytes_field(number: int, payload: bytes) -> bytes:
    return _encode_varint(number << 3 | 2) + _encode_varint(len(payload)) + payload


def _encode_varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _set_tick(tick: int) -> bytes:
    """ViewerControlRequest{set_time_cursor: {timeline: {name: "tick"}, time: {time: tick}}} (paused)."""
    timeline = _bytes_field(1, b"tick")
    time_value = _encode_varint(1 << 3) + _encode_varint(tick & ((1 << 64) - 1))
    return _bytes_field(6, _bytes_field(2, timeline) + _bytes_field(3, time_value))


def _median_or_none(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return statistics.median(known) if len(known) == len(values) else None


def as_seconds(value: float | None) -> str:
    return "never" if value is None else f"{value:.1f} s"


def line(path: str, m: dict[str, Any]) -> str:
    cpu = sum(m.get("cpu_ms_per_frame", {}).values())
    return (
        f"{Path(path).name}: {m['fps']:.1f} frames/s, {cpu:.0f} ms CPU/frame, data in after {m['load_s']:.1f} s, "
        f"idle {as_seconds(m.get('idle_s'))} later, last tick {m['last_tick']}"
    )


def summary(names: list[str], paths: list[str], rounds: list[list[dict[str, Any]]]) -> dict[str, Any]:
    entries = []
    for i, (name, path) in enumerate(zip(names, paths)):
        runs = [row[i] for row in rounds]
        fps = [r["fps"] for r in runs]
        lasts = {r["last_tick"] for r in runs}
        entries.append(
            {
                "name": f"{name} robots" if name.isdigit() else Path(name).name,
                "path": path,
                "fps": statistics.median(fps),
                "fps_each": fps,
                "load_s": statistics.median(r["load_s"] for r in runs),
                # from the data in until the viewer stopped painting on its own (None: it never did)
                "idle_s": _median_or_none([r.get("idle_s") for r in runs]),
                # the browser's CPU per frame, all its processes: the machine's other work barely moves it
                "cpu_ms_per_frame": statistics.median(sum(r.get("cpu_ms_per_frame", {}).values()) for r in runs),
                "gpu_ms_per_frame": statistics.median(
                    r.get("cpu_ms_per_frame", {}).get("gpu-process", 0.0) for r in runs
                ),
                "last_tick": lasts.pop() if len(lasts) == 1 else None,
            }
        )
    base = entries[0]["fps"]
    for entry in entries:
        entry["ratio_to_first"] = entry["fps"] / base if base else None
    return {"repeat": len(rounds), "recordings": entries}
