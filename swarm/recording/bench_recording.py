"""A bench's recording: the paper's Fig. 7 (every run's path overlaid, with the obstacles' and target's paths) and
Fig. 8 (steps per run)."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from swarm.recording import entities
from swarm.recording.blueprint import bench_blueprint
from swarm.recording.stream import RecordingFile

__all__ = ["record_bench"]


def record_bench(
    path: str,
    summary: dict[str, Any],
    trajectories: dict[int, dict[str, np.ndarray]],
    bodies: dict[str, np.ndarray] | None = None,
) -> None:
    recording_id = f"bench-{summary['scenario']}-{summary['base_seed']}"
    file = RecordingFile(path, "swarm-bench", recording_id, bench_blueprint())
    rec = file.rec
    strips, colours = [], []
    for k, (_seed, paths) in enumerate(sorted(trajectories.items())):
        for path_xy in paths.values():
            strips.append(np.asarray(path_xy, dtype=np.float32))
            colours.append(entities.robot_colour(k))
    if strips:
        rec.log(entities.BENCH_ROBOTS, rr.LineStrips2D(strips, colors=colours, radii=[0.03]), static=True)
    if bodies:  # the obstacles' and targets' paths: one batch, each strip labelled (one entity each would not scale)
        names = list(bodies)
        rec.log(
            entities.BENCH_BODIES,
            rr.LineStrips2D(
                [np.asarray(bodies[name], dtype=np.float32) for name in names],
                colors=[entities.Colour.TARGET if n.startswith("target") else entities.Colour.OBSTACLE for n in names],
                radii=[0.05],
                labels=names,
            ),
            static=True,
        )
    records = summary["per_run"]
    steps = np.array([r["steps"] if r["caught"] else 0 for r in records], dtype=np.float64)
    seeds = np.array([r["seed"] for r in records], dtype=np.float64)
    rec.log(entities.BENCH_STEPS, rr.BarChart(steps, abscissa=seeds), static=True)
    text = (
        f"{summary['caught']}/{summary['runs']} caught, median steps {summary['steps']['median']}, "
        f"collisions {summary['collisions']}"
    )
    rec.log(entities.BENCH_SUMMARY, rr.TextLog(text), static=True)
    file.close()
