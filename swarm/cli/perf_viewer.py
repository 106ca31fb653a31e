"""``swarm perf viewer``: frames per second of rerun's web viewer in headless Chromium, drawing recordings (the
measurement: swarm/analysis/viewer_bench.py). Playwright (the ``viewer`` extra) is imported here only, when run."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any

from swarm.cli.common import UsageError, positive_int

__all__ = ["register"]

CHROMIUM_CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def register(perf_verbs: argparse._SubParsersAction) -> None:
    viewer = perf_verbs.add_parser(
        "viewer",
        help="frames/s of rerun's web viewer in headless Chromium, per recording (needs the viewer extra)",
        description="Each recording (a .rrd file, or a robot count: a circle swap of that many robots recorded "
        "first) served by rerun's web viewer and opened in headless Chromium (SwiftShader); once the viewer has the "
        "whole recording, the time cursor moves to the next tick every frame and requestAnimationFrame callbacks "
        "are counted for --seconds. --repeat rounds, the recordings alternated: the median frames/s of each, and "
        "each against the first's. Needs Playwright (pip install 'swarm-soma[viewer]') and a Chromium.",
    )
    viewer.add_argument("recordings", nargs="+", metavar="FILE|N", help="a .rrd file, or a robot count to record")
    viewer.add_argument("--ticks", type=positive_int, default=60, help="ticks of a recorded count (default 60)")
    viewer.add_argument(
        "--in-process",
        action="store_true",
        help="record counts in-process (fast; no planning data) instead of swarm run's agent processes",
    )
    viewer.add_argument("--seconds", type=float, default=8.0, help="seconds to count frames (default 8)")
    viewer.add_argument("--repeat", type=positive_int, default=3, help="rounds over the recordings (default 3)")
    viewer.add_argument(
        "--wait", type=float, default=240.0, help="seconds the viewer may take to have the data (default 240)"
    )
    viewer.add_argument("--size", default="1280x800", help="the browser window, WIDTHxHEIGHT (default 1280x800)")
    viewer.add_argument("--chromium", metavar="PATH", default=None, help="the Chromium binary (default: on PATH)")
    viewer.add_argument("--keep", metavar="DIR", default=None, help="keep the recorded counts' .rrd files here")
    viewer.add_argument("--screenshot", metavar="DIR", default=None, help="a PNG of each recording after counting")
    viewer.add_argument("--json", action="store_true", help="print JSON")
    viewer.set_defaults(func=perf_viewer)


def perf_viewer(args: argparse.Namespace) -> int:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("swarm perf viewer: needs Playwright: pip install 'swarm-soma[viewer]'", file=sys.stderr)
        return 2
    chromium = _chromium(args.chromium)
    if chromium is None:
        where = args.chromium or "on PATH (" + ", ".join(CHROMIUM_CANDIDATES) + ")"
        print(f"swarm perf viewer: no Chromium {where}: install one (apt-get install chromium)", file=sys.stderr)
        return 2
    try:
        width, height = (int(n) for n in args.size.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size: expected WIDTHxHEIGHT, got {args.size!r}") from None
    if not args.seconds > 0 or not args.wait > 0:
        raise UsageError("--seconds and --wait must be > 0")
    files = [a for a in args.recordings if not a.isdigit()]
    missing = [f for f in files if not Path(f).is_file()]
    if missing:
        raise UsageError(f"no such recording: {missing[0]}")
    # a SIGTERM (timeout, a CI job's end) unwinds: every rerun server and browser started is stopped on the way
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    try:
        return _measure_all(args, sync_playwright, chromium, (width, height))
    finally:
        signal.signal(signal.SIGTERM, previous)


def _measure_all(args: argparse.Namespace, sync_playwright, chromium: str, size: tuple[int, int]) -> int:
    from swarm.analysis.viewer_bench import CHROMIUM_ARGS, as_seconds, line, measure, summary

    with tempfile.TemporaryDirectory(prefix="swarm-perf-viewer-") as tmp:
        folder = Path(args.keep) if args.keep else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        paths = [_record(int(a), args.ticks, folder, args.in_process) if a.isdigit() else a for a in args.recordings]
        shots = Path(args.screenshot) if args.screenshot else None
        if shots:
            shots.mkdir(parents=True, exist_ok=True)
        rounds: list[list[dict[str, Any]]] = []
        with sync_playwright() as playwright:
            for k in range(args.repeat):
                order = list(range(len(paths))) if k % 2 == 0 else list(reversed(range(len(paths))))
                row: list[dict[str, Any]] = [{}] * len(paths)
                for i in order:
                    shot = str(shots / f"{Path(paths[i]).stem}-{k}.png") if shots else None
                    row[i] = measure(playwright, paths[i], chromium, args.seconds, args.wait, size, shot, CHROMIUM_ARGS)
                    if not args.json:
                        print(f"  round {k + 1}: {line(paths[i], row[i])}", file=sys.stderr, flush=True)
                rounds.append(row)
    result = summary(args.recordings, paths, rounds)
    if args.json:
        print(json.dumps(result))
    else:
        first = result["recordings"][0]
        for entry in result["recordings"]:
            each = ", ".join(f"{f:.1f}" for f in entry["fps_each"])
            ratio = entry["fps"] / first["fps"] if first["fps"] else float("nan")
            print(
                f"{entry['name']}: {entry['fps']:.1f} frames/s (median of {each}), × {ratio:.2f} of {first['name']}; "
                f"{entry['cpu_ms_per_frame']:.0f} ms of CPU a frame ({entry['gpu_ms_per_frame']:.0f} in the GPU "
                f"process); data in after {entry['load_s']:.1f} s, idle {as_seconds(entry['idle_s'])} later, "
                f"last tick {entry['last_tick']}"
            )
    return 0 if all(e["last_tick"] is not None for e in result["recordings"]) else 1


def _chromium(given: str | None) -> str | None:
    if given:
        return given if Path(given).is_file() and os.access(given, os.X_OK) else None
    for name in CHROMIUM_CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


def _record(robots: int, ticks: int, folder: Path, in_process: bool) -> str:
    import swarm
    from swarm.core.circle_swap import circle_swap_toml

    path = folder / f"swap-{robots}.rrd"
    if robots < 2:
        raise UsageError(f"{robots}: a circle swap needs at least 2 robots")
    print(f"recording a circle swap of {robots} robots, {ticks} ticks: {path}", file=sys.stderr, flush=True)
    swarm.run(circle_swap_toml(robots), max_ticks=ticks, record=path, processes=not in_process, timeout=1800.0)
    return str(path)
