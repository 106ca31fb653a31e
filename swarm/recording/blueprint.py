"""The viewer's layouts, for runs and benches, in one place."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

from swarm.recording.entities import (
    BENCH_STEPS,
    BENCH_TRAJECTORIES,
    EVENTS,
    MAPS,
    TRAILS,
    WORLD,
    metric,
    origin,
)

__all__ = ["bench_blueprint", "map_eye", "map_places", "run_blueprint"]

# The 3-D view's eye: the viewer's own vertical field of view (rerun's default eye, 55°), the elevation it looks down
# from (high enough that no hill hides the valley behind it, low enough that the heights still read as heights) and a
# margin around the surface's box. The horizontal field is taken as equal to the vertical one (a square view): the
# map's view is wider than tall in the run's layout, so the box fits whatever the panel's exact shape.
VIEWER_FOV_Y = np.radians(55.0)
EYE_ELEVATION = np.radians(55.0)
EYE_AZIMUTH = np.radians(225.0)  # from the south-west: +x to the right, +y away from the eye
EYE_MARGIN = 1.15
MAP_PITCH = 1.15  # map widths from one map's centre to the next one's: a gap between neighbours


def map_places(mapped: Sequence[str], half_width: float) -> dict[str, tuple[float, float]]:
    """Where each robot's imaginary map (drawn around the robot: x, y in ±half_width) sits in the one 3-D view: side
    by side in a square-ish grid, row by row from the top left, the grid centred on the origin."""
    columns = max(1, math.ceil(math.sqrt(len(mapped))))
    rows = max(1, math.ceil(len(mapped) / columns))
    pitch = 2 * half_width * MAP_PITCH
    return {
        rid: ((k % columns - (columns - 1) / 2) * pitch, ((rows - 1) / 2 - k // columns) * pitch)
        for k, rid in enumerate(mapped)
    }


def map_eye(half_x: float, half_y: float, height: float) -> rrb.EyeControls3D:
    """An orbital eye on the imaginary maps (a box around the origin: x in ±half_x, y in ±half_y, z in 0…height): it
    looks at the centre of that box from ``EYE_ELEVATION`` above the ground, from the south-west, standing back just
    far enough that all eight corners of the box are inside the viewer's field of view (with ``EYE_MARGIN``)."""
    target = np.array([0.0, 0.0, height / 2])
    towards_eye = np.array(
        [
            np.cos(EYE_ELEVATION) * np.cos(EYE_AZIMUTH),
            np.cos(EYE_ELEVATION) * np.sin(EYE_AZIMUTH),
            np.sin(EYE_ELEVATION),
        ]
    )
    forward = -towards_eye
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    corners = np.array([[x, y, z] for x in (-half_x, half_x) for y in (-half_y, half_y) for z in (0, height)])
    offsets = corners - target
    # a corner at offset p is in view from distance d when |p·axis| <= tan(fov/2) · (d + p·forward), on both axes
    tangent = np.tan(VIEWER_FOV_Y / 2)
    across = np.maximum(np.abs(offsets @ right), np.abs(offsets @ up))
    distance = EYE_MARGIN * float(np.max(across / tangent - offsets @ forward))
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=target + distance * towards_eye,
        look_target=target,
        eye_up=[0.0, 0.0, 1.0],
    )


def run_blueprint(mapped: Sequence[str], map_half_width: float) -> rrb.Blueprint:
    """The 2-D world on the left; on the right the imaginary maps of the ``mapped`` robots (one 3-D view, the maps
    side by side: :func:`map_places`), one tab per time series (their scales differ: metres to the target,
    centimetres of clearance, milliseconds of planning), and the events."""
    series = rrb.Tabs(
        rrb.TimeSeriesView(origin=origin(metric("distance_to_target")), name="Distance to target (m)"),
        rrb.TimeSeriesView(origin=origin(metric("clearance")), name="Clearance (m)"),
        rrb.TimeSeriesView(origin=origin(metric("plan_ms")), name="Plan time (ms)"),
    )
    right = [series, rrb.TextLogView(origin=origin(EVENTS), name="Events")]
    if mapped:
        places = np.array(list(map_places(mapped, map_half_width).values()))
        half_x, half_y = np.abs(places).max(axis=0) + map_half_width
        eye = map_eye(float(half_x), float(half_y), map_half_width)
        whose = mapped[0] if len(mapped) == 1 else f"{mapped[0]}…{mapped[-1]} ({len(mapped)})"
        name = f"Imaginary map{'s' if len(mapped) > 1 else ''} of {whose}"
        right.insert(0, rrb.Spatial3DView(origin=origin(MAPS), name=name, eye_controls=eye))
    # paths are drawn from every move up to the time cursor; everything else as it is at the cursor
    whole_paths = rrb.VisibleTimeRanges(
        timeline="tick", start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
    )
    top = rrb.Spatial2DView(origin=origin(WORLD), name="World (top view)", overrides={origin(TRAILS): whole_paths})
    layout = rrb.Horizontal(top, rrb.Vertical(*right), column_shares=[3, 2])
    return rrb.Blueprint(layout, collapse_panels=True)


def bench_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin=origin(BENCH_TRAJECTORIES), name="All runs (Fig. 7)"),
            rrb.BarChartView(origin=origin(BENCH_STEPS), name="Steps per run (Fig. 8)"),
        )
    )
