"""Rerun archetypes and blueprints encoded straight to Arrow for ``rerun_bindings`` (rerun-sdk 0.41).

Why not ``import rerun``: here it costs ~0.6 s of CPU (it builds hundreds of attrs classes at import), which is
as long as a whole short run, and the recorder shares two cores with the robots it records. ``rerun_bindings`` and
``pyarrow`` load in ~0.1 s. Only the few archetypes the run recorder logs are spelt out below;
``tests/test_rerun_arrow.py`` checks each encoding (descriptor, Arrow type, values) and the blueprint against the
rerun SDK's own, so an upgrade that changes one fails there rather than in the viewer.
"""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
import rerun_bindings as bindings

__all__ = ["ARCHETYPES", "Container", "Recording", "View", "blueprint_messages", "component_batches"]


def _fixed(item: pa.DataType, size: int) -> pa.DataType:
    return pa.list_(pa.field("item", item, nullable=False), size)


VEC2 = _fixed(pa.float32(), 2)
VEC3 = _fixed(pa.float32(), 3)
TRIANGLE = _fixed(pa.uint32(), 3)
UUID = _fixed(pa.uint8(), 16)
STRIP2 = pa.list_(pa.field("item", VEC2, nullable=False))

# archetype -> field -> (component type, encoding); the component types are rerun's, below "rerun.".
ARCHETYPES: dict[str, dict[str, tuple[str, str]]] = {
    "Boxes2D": {
        "half_sizes": ("components.HalfSize2D", "vec2"),
        "centers": ("components.Position2D", "vec2"),
        "colors": ("components.Color", "color"),
    },
    "Ellipses2D": {
        "half_sizes": ("components.HalfSize2D", "vec2"),
        "centers": ("components.Position2D", "vec2"),
        "line_radii": ("components.Radius", "f32"),
        "colors": ("components.Color", "color"),
        "labels": ("components.Text", "text"),
    },
    "Points2D": {
        "positions": ("components.Position2D", "vec2"),
        "radii": ("components.Radius", "f32"),
        "colors": ("components.Color", "color"),
        "labels": ("components.Text", "text"),
    },
    "LineStrips2D": {
        "strips": ("components.LineStrip2D", "strip2"),
        "radii": ("components.Radius", "f32"),
        "colors": ("components.Color", "color"),
    },
    "Points3D": {
        "positions": ("components.Position3D", "vec3"),
        "radii": ("components.Radius", "f32"),
        "colors": ("components.Color", "color"),
    },
    "Mesh3D": {
        "vertex_positions": ("components.Position3D", "vec3"),
        "triangle_indices": ("components.TriangleIndices", "triangle"),
        "vertex_colors": ("components.Color", "color"),
    },
    "Scalars": {"scalars": ("components.Scalar", "f64")},
    "SeriesLines": {"colors": ("components.Color", "color"), "names": ("components.Name", "text")},
    "TextLog": {"text": ("components.Text", "text"), "level": ("components.TextLogLevel", "text")},
}

BLUEPRINT_ARCHETYPES: dict[str, dict[str, tuple[str, str]]] = {
    "ViewContents": {"query": ("blueprint.components.QueryExpression", "text")},
    "ViewBlueprint": {
        "class_identifier": ("blueprint.components.ViewClass", "text"),
        "display_name": ("components.Name", "text"),
        "space_origin": ("blueprint.components.ViewOrigin", "text"),
    },
    "ContainerBlueprint": {
        "container_kind": ("blueprint.components.ContainerKind", "u8"),
        "contents": ("blueprint.components.IncludedContent", "text"),
        "col_shares": ("blueprint.components.ColumnShare", "f32"),
        "row_shares": ("blueprint.components.RowShare", "f32"),
    },
    "ViewportBlueprint": {"root_container": ("blueprint.components.RootContainer", "uuid")},
    "PanelBlueprint": {"state": ("blueprint.components.PanelState", "u8")},
}

_DESCRIPTORS: dict[tuple[str, str], bindings.ComponentDescriptor] = {}


def _descriptor(archetype: str, name: str) -> tuple[bindings.ComponentDescriptor, str]:
    blueprint = archetype in BLUEPRINT_ARCHETYPES
    component_type, encoding = (BLUEPRINT_ARCHETYPES if blueprint else ARCHETYPES)[archetype][name]
    descriptor = _DESCRIPTORS.get((archetype, name))
    if descriptor is None:
        prefix = "rerun.blueprint.archetypes." if blueprint else "rerun.archetypes."
        descriptor = _DESCRIPTORS[(archetype, name)] = bindings.ComponentDescriptor(
            f"{archetype}:{name}", archetype=prefix + archetype, component_type="rerun." + component_type
        )
    return descriptor, encoding


def _flat(values: np.ndarray, arrow_type: pa.DataType) -> pa.Array:
    """A numeric array without ``pa.array``, which imports pandas (0.8 s, measured) to inspect its argument."""
    values = np.ascontiguousarray(values).reshape(-1)
    return pa.Array.from_buffers(arrow_type, len(values), [None, pa.py_buffer(values)])


def _strings(values) -> pa.Array:
    encoded = [str(v).encode() for v in values]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
    np.cumsum([len(e) for e in encoded], out=offsets[1:])
    return pa.Array.from_buffers(
        pa.string(), len(encoded), [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
    )


def _offsets(lengths) -> pa.Array:
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return _flat(offsets, pa.int32())


def _pack_colours(values) -> np.ndarray:
    rgba = np.asarray(values, dtype=np.uint32).reshape(-1, 4)
    return (rgba[:, 0] << 24) | (rgba[:, 1] << 16) | (rgba[:, 2] << 8) | rgba[:, 3]


def _vectors(values, dtype, arrow_type: pa.DataType) -> pa.Array:
    flat = _flat(np.asarray(values, dtype=dtype), arrow_type.value_type)
    return pa.FixedSizeListArray.from_arrays(flat, type=arrow_type)


def _encode(encoding: str, values) -> pa.Array:
    """One component batch: ``values`` holds one item per instance."""
    if encoding == "vec2":
        return _vectors(values, np.float32, VEC2)
    if encoding == "vec3":
        return _vectors(values, np.float32, VEC3)
    if encoding == "triangle":
        return _vectors(values, np.uint32, TRIANGLE)
    if encoding == "uuid":
        return _vectors(values, np.uint8, UUID)
    if encoding == "color":
        return _flat(_pack_colours(values), pa.uint32())
    if encoding == "f32":
        return _flat(np.asarray(values, dtype=np.float32), pa.float32())
    if encoding == "f64":
        return _flat(np.asarray(values, dtype=np.float64), pa.float64())
    if encoding == "u8":
        return _flat(np.asarray(values, dtype=np.uint8), pa.uint8())
    if encoding == "text":
        return _strings(values)
    if encoding == "strip2":
        strips = [np.asarray(s, dtype=np.float32).reshape(-1, 2) for s in values]
        points = np.concatenate(strips) if strips else np.zeros((0, 2), np.float32)
        return pa.ListArray.from_arrays(
            _offsets([len(s) for s in strips]), _vectors(points, np.float32, VEC2), type=STRIP2
        )
    raise ValueError(f"unknown encoding {encoding!r}")


def component_batches(archetype: str, fields: dict[str, Any]) -> dict[bindings.ComponentDescriptor, pa.Array]:
    """One row of an archetype: descriptor -> batch, in the order given."""
    out = {}
    for name, values in fields.items():
        descriptor, encoding = _descriptor(archetype, name)
        out[descriptor] = _encode(encoding, values)
    return out


def _rows(batch: pa.Array, lengths: Sequence[int]) -> pa.Array:
    return pa.ListArray.from_arrays(_offsets(lengths), batch)


@dataclass(frozen=True)
class View:
    """A view of the blueprint: ``kind`` is rerun's view class ("2D", "3D", "TimeSeries", "TextLog", ...)."""

    kind: str
    origin: str
    name: str
    id: uuid.UUID = field(default_factory=uuid.uuid4)

    @property
    def path(self) -> str:
        return f"view/{self.id}"


@dataclass(frozen=True)
class Container:
    """A container of views or containers: ``kind`` "horizontal", "vertical", "tabs" or "grid"."""

    kind: str
    contents: Sequence[View | Container]
    column_shares: Sequence[float] | None = None
    row_shares: Sequence[float] | None = None
    id: uuid.UUID = field(default_factory=uuid.uuid4)

    @property
    def path(self) -> str:
        return f"container/{self.id}"


_CONTAINER_KINDS = {"tabs": 1, "horizontal": 2, "vertical": 3, "grid": 4}
_PANEL_COLLAPSED = 2


def blueprint_messages(root: Container, *, collapse_side_panels: bool = True) -> list[tuple[str, str, dict[str, Any]]]:
    """The blueprint as (entity path, archetype, fields), in the order rerun's own ``Blueprint`` logs them."""
    messages: list[tuple[str, str, dict[str, Any]]] = []

    def walk(node: View | Container) -> None:
        if isinstance(node, View):
            messages.append((node.path + "/ViewContents", "ViewContents", {"query": ["$origin/**"]}))
            messages.append(
                (
                    node.path,
                    "ViewBlueprint",
                    {"class_identifier": [node.kind], "display_name": [node.name], "space_origin": [node.origin]},
                )
            )
            return
        for child in node.contents:
            walk(child)
        fields: dict[str, Any] = {
            "container_kind": [_CONTAINER_KINDS[node.kind]],
            "contents": [child.path for child in node.contents],
        }
        if node.column_shares is not None:
            fields["col_shares"] = list(node.column_shares)
        if node.row_shares is not None:
            fields["row_shares"] = list(node.row_shares)
        messages.append((node.path, "ContainerBlueprint", fields))

    walk(root)
    messages.append(
        ("viewport", "ViewportBlueprint", {"root_container": [np.frombuffer(root.id.bytes, dtype=np.uint8)]})
    )
    if collapse_side_panels:
        for panel in ("blueprint_panel", "selection_panel"):
            messages.append((panel, "PanelBlueprint", {"state": [_PANEL_COLLAPSED]}))
    return messages


def _blueprint_storage(application_id: str, root: Container):
    stream = bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False, default_enabled=True
    )
    bindings.set_time_sequence("blueprint", 0, recording=stream)
    for entity, archetype, fields in blueprint_messages(root):
        bindings.log_arrow_msg(entity, components=component_batches(archetype, fields), static_=False, recording=stream)
    return bindings.memory_recording(stream)


class Recording:
    """One recording stream written to a file (and, optionally, streamed to a spawned viewer)."""

    def __init__(self, application_id: str, recording_id: str | None):
        self.application_id = application_id
        self.viewer_error: str | None = None
        self.native = bindings.new_recording(
            application_id=application_id, recording_id=recording_id, make_default=False, make_thread_default=False
        )

    def open(self, path: str, layout: Container | None, *, viewer_port: int | None = None) -> None:
        """Write to ``path``; with ``viewer_port`` also spawn a viewer there and stream to it."""
        storage = _blueprint_storage(self.application_id, layout) if layout is not None else None
        sinks: list[Any] = [bindings.FileSink(path)]
        if viewer_port is not None:
            bindings.spawn(port=viewer_port, extra_env=[("RERUN_APP_ONLY", "true")])
            sinks.append(bindings.GrpcSink(f"rerun+http://127.0.0.1:{viewer_port}/proxy"))
        bindings.set_sinks(sinks, default_blueprint=storage, recording=self.native)

    def set_time(self, tick: int, dt: float) -> None:
        bindings.set_time_sequence("tick", int(tick), recording=self.native)
        bindings.set_time_duration_nanos("sim_time", round(tick * dt * 1e9), recording=self.native)

    def log(self, entity: str, archetype: str, *, static: bool = False, **fields) -> None:
        bindings.log_arrow_msg(
            entity, components=component_batches(archetype, fields), static_=static, recording=self.native
        )

    def send_columns(
        self, entity: str, archetype: str, ticks: np.ndarray, dt: float, lengths: Sequence[int], **fields
    ) -> None:
        """Rows at ``ticks``, row k holding ``lengths[k]`` instances of every field (flattened across rows)."""
        ticks = np.asarray(ticks, dtype=np.int64)
        timelines = {
            "tick": _flat(ticks, pa.int64()),
            "sim_time": _flat(np.round(ticks * dt * 1e9).astype(np.int64), pa.duration("ns")),
        }
        columns = {
            descriptor: _rows(batch, lengths) for descriptor, batch in component_batches(archetype, fields).items()
        }
        bindings.send_arrow_chunk(entity, timelines=timelines, components=columns, recording=self.native)

    def flush(self) -> None:
        try:
            bindings.flush(recording=self.native)
        except RuntimeError as exc:  # a viewer that went away; the file sink still has everything
            self.viewer_error = str(exc)

    def close(self) -> None:
        self.flush()
        bindings.disconnect(recording=self.native)
