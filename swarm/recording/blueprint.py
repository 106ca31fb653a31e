"""The viewer's layouts, for runs and benches, in one place."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

__all__ = ["TRAILS", "bench_blueprint", "map_eye", "run_blueprint"]

TRAILS = "world/trails"  # one segment per robot and target and tick: every path, drawn from its moves

# How far the 3-D view's eye stands from the imaginary map, in half-diagonals of the box the map fills: at 2.2 the
# whole surface was in view in the viewer, at 1.6 a corner was cut.
EYE_DISTANCE = 2.2


def map_eye(half_width: float, height: float) -> rrb.EyeControls3D:
    """An orbital eye that sees the whole map (drawn around the robot: x, y in ±half_width, z in 0…height), from
    the south-west and above."""
    centre = np.array([0.0, 0.0, height / 2])
    radius = 0.5 * float(np.linalg.norm([2 * half_width, 2 * half_width, height]))
    direction = np.array([-0.6, -0.6, 0.7])
    direction /= np.linalg.norm(direction)
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=centre + EYE_DISTANCE * radius * direction,
        look_target=centre,
        eye_up=[0.0, 0.0, 1.0],
    )


def run_blueprint(robots: Sequence[str], map_robot: str | None, map_half_width: float) -> rrb.Blueprint:
    """The 2-D world on the left; on the right the imaginary map of ``map_robot`` (default: the first robot), one
    tab per time series (their scales differ: metres to the target, centimetres of clearance, milliseconds of
    planning), and the events."""
    series = rrb.Tabs(
        rrb.TimeSeriesView(origin="/metrics/distance_to_target", name="Distance to target (m)"),
        rrb.TimeSeriesView(origin="/metrics/clearance", name="Clearance (m)"),
        rrb.TimeSeriesView(origin="/metrics/plan_ms", name="Plan time (ms)"),
    )
    right = [series, rrb.TextLogView(origin="/events", name="Events")]
    shown = map_robot if map_robot is not None else (robots[0] if robots else None)
    if shown is not None:
        eye = map_eye(map_half_width, map_half_width)
        right.insert(0, rrb.Spatial3DView(origin=f"/map/{shown}", name=f"Imaginary map of {shown}", eye_controls=eye))
    # paths are drawn from every move up to the time cursor; everything else as it is at the cursor
    whole_paths = rrb.VisibleTimeRanges(
        timeline="tick", start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
    )
    top = rrb.Spatial2DView(origin="/world", name="World (top view)", overrides={f"/{TRAILS}": whole_paths})
    layout = rrb.Horizontal(top, rrb.Vertical(*right), column_shares=[3, 2])
    return rrb.Blueprint(layout, collapse_panels=True)


def bench_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="/bench/trajectories", name="All runs (Fig. 7)"),
            rrb.BarChartView(origin="/bench/steps", name="Steps per run (Fig. 8)"),
        )
    )
