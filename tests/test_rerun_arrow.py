"""The hand-written Arrow encodings of swarm.recording.rerun_arrow against the rerun SDK's own, archetype by "
"archetype."""

import re

import numpy as np
import pyarrow as pa
import pytest

from swarm.recording import rerun_arrow
from swarm.recording.run import layout

rr = pytest.importorskip("rerun")

SAMPLES = {
    "Boxes2D": dict(centers=[[1.0, 2.0]], half_sizes=[[3.0, 4.5]], colors=[(80, 81, 82, 255)]),
    "Ellipses2D": dict(
        centers=[[0.5, 1.0], [2.0, 3.0]],
        half_sizes=[[1.0, 1.0], [0.3, 0.3]],
        colors=[(220, 50, 47, 255), (1, 2, 3, 4)],
        labels=["o1", "o2"],
        line_radii=[0.05, 0.05],
    ),
    "Points2D": dict(
        positions=[[1.0, 2.0], [3.0, -4.0]],
        radii=[0.03, 0.5],
        colors=[(160, 160, 160, 255), (0, 0, 0, 0)],
        labels=["a", "b"],
    ),
    "LineStrips2D": dict(
        strips=[np.array([[0, 0], [1, 1], [2, 0]], np.float32), np.array([[5, 5], [6, 6]], np.float32)],
        radii=[0.05, 0.04],
        colors=[(31, 119, 180, 255), (240, 190, 20, 255)],
    ),
    "Points3D": dict(positions=[[1.0, 2.0, 3.0]], radii=[0.15], colors=[(0, 0, 0, 255)]),
    "Mesh3D": dict(
        vertex_positions=np.arange(12, dtype=np.float32).reshape(4, 3),
        triangle_indices=np.array([[0, 1, 2], [1, 3, 2]], np.uint32),
        vertex_colors=np.array([[60, 90, 200, 255]] * 4, np.uint8),
    ),
    "Scalars": dict(scalars=[1.25]),
    "SeriesLines": dict(colors=[(44, 160, 44, 255)], names=["a distance to target (m)"]),
    "TextLog": dict(text=["a detected obstacle 3"], level=["WARN"]),
}


def sdk_batches(archetype, fields):
    """What rerun's own archetype class produces for the same fields."""
    cls = getattr(rr, archetype)
    if archetype == "Mesh3D":
        obj = cls(**fields)
    elif archetype == "TextLog":
        obj = cls(fields["text"][0], level=fields["level"][0])
    elif archetype == "Scalars":
        obj = cls(fields["scalars"])
    else:
        obj = cls.from_fields(**fields)
    return {
        b.component_descriptor().component: (b.component_descriptor(), b.as_arrow_array())
        for b in obj.as_component_batches()
    }


@pytest.mark.parametrize("archetype", sorted(SAMPLES))
def test_every_archetype_encodes_as_the_sdk_does(archetype):
    assert set(rerun_arrow.ARCHETYPES[archetype]) >= set(SAMPLES[archetype])
    ours = {d.component: (d, a) for d, a in rerun_arrow.component_batches(archetype, SAMPLES[archetype]).items()}
    theirs = sdk_batches(archetype, SAMPLES[archetype])
    assert set(ours) == set(theirs)
    for name, (descriptor, array) in ours.items():
        sdk_descriptor, sdk_array = theirs[name]
        assert (descriptor.archetype, descriptor.component_type) == (
            sdk_descriptor.archetype,
            sdk_descriptor.component_type,
        ), name
        assert array.type == sdk_array.type, name
        assert (
            array.to_pylist() == pytest.approx(sdk_array.to_pylist())
            if array.type in (pa.float32(), pa.float64())
            else array.to_pylist() == sdk_array.to_pylist()
        ), name


def test_columns_are_laid_out_as_send_columns_lays_them_out():
    captured = {}

    def capture(entity_path, timelines, components, recording=None):
        captured[entity_path] = (timelines, {d.component: a for d, a in components.items()})

    ticks = np.array([3, 4, 5])
    original = rerun_arrow.bindings.send_arrow_chunk
    rerun_arrow.bindings.send_arrow_chunk = capture
    try:
        rec = rerun_arrow.Recording("test", "r")
        rec.send_columns(
            "ours", "Ellipses2D", ticks, 0.5, [1, 2, 0], centers=np.ones((3, 2)), half_sizes=np.ones((3, 2))
        )
        rec.send_columns(
            "strips", "LineStrips2D", ticks, 0.5, [1, 1, 1], strips=[np.zeros((k + 1, 2), np.float32) for k in range(3)]
        )
    finally:
        rerun_arrow.bindings.send_arrow_chunk = original
    import rerun._send_columns as sdk_columns

    def sdk(columns):
        return sdk_columns.build_column_args(
            [rr.TimeColumn("tick", sequence=ticks), rr.TimeColumn("sim_time", duration=ticks * 0.5)], columns
        )

    sdk_timelines, sdk_ellipses = sdk(
        rr.Ellipses2D.columns(centers=np.ones((3, 2)), half_sizes=np.ones((3, 2))).partition([1, 2, 0])
    )
    _, sdk_strips = sdk(
        rr.LineStrips2D.columns(strips=[np.zeros((k + 1, 2), np.float32) for k in range(3)]).partition([1, 1, 1])
    )
    timelines, _ellipses = captured["ours"]
    for name in ("tick", "sim_time"):
        assert (
            timelines[name].type == sdk_timelines[name].type
            and timelines[name].to_pylist() == sdk_timelines[name].to_pylist()
        )
    for expected, (_, got) in ((sdk_ellipses, captured["ours"]), (sdk_strips, captured["strips"])):
        expected = {d.component: a for d, a in expected.items()}
        assert set(expected) == set(got)
        for name, array in expected.items():
            assert got[name].type == array.type and got[name].to_pylist() == array.to_pylist(), name


def _canonical(messages):
    """Blueprint messages with their random ids replaced by their order of appearance."""
    ids: dict[str, str] = {}

    def rename(text):
        return re.sub(
            r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}",
            lambda m: ids.setdefault(m.group(0), f"#{len(ids)}"),
            text,
        )

    out = []
    for entity, components in messages:
        entity = rename(entity)
        fields = {}
        for name, values in sorted(components.items()):
            if name == "ViewportBlueprint:root_container":
                import uuid

                values = [rename(str(uuid.UUID(bytes=bytes(v)))) for v in values]
            else:
                values = [rename(v) if isinstance(v, str) else v for v in values]
            fields[name] = values
        out.append((entity, fields))
    return out


def test_blueprint_is_the_one_rerun_blueprint_would_write():
    import rerun.blueprint as rrb
    from rerun.blueprint.api import create_in_memory_blueprint

    sdk_messages = []
    import rerun._log as sdk_log

    original = sdk_log.bindings.log_arrow_msg

    def capture(entity_path, components, static_, recording=None):
        sdk_messages.append((entity_path, {d.component: a.to_pylist() for d, a in components.items()}))

    def to_sdk(node):
        if isinstance(node, rerun_arrow.View):
            cls = {
                "2D": rrb.Spatial2DView,
                "3D": rrb.Spatial3DView,
                "TimeSeries": rrb.TimeSeriesView,
                "TextLog": rrb.TextLogView,
            }[node.kind]
            return cls(origin=node.origin, name=node.name)
        cls = {"horizontal": rrb.Horizontal, "vertical": rrb.Vertical, "tabs": rrb.Tabs}[node.kind]
        shares = {
            k: v for k, v in (("column_shares", node.column_shares), ("row_shares", node.row_shares)) if v is not None
        }
        return cls(*[to_sdk(c) for c in node.contents], **shares)

    root = layout(["a", "b"])
    sdk_log.bindings.log_arrow_msg = capture
    try:
        sdk_root = to_sdk(root)
        create_in_memory_blueprint(
            application_id="swarm",
            blueprint=rrb.Blueprint(
                sdk_root, rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")
            ),
        )
    finally:
        sdk_log.bindings.log_arrow_msg = original
    ours = [
        (entity, {d.component: a.to_pylist() for d, a in rerun_arrow.component_batches(archetype, fields).items()})
        for entity, archetype, fields in rerun_arrow.blueprint_messages(root)
    ]
    assert _canonical(ours) == _canonical(sdk_messages)
