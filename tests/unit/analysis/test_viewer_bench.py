"""The few Viewer Control API messages (rerun 0.46's protobuf) that ``swarm perf viewer`` reads and writes."""

from swarm.analysis import viewer_bench


def _message(*fields: tuple[int, bytes]) -> bytes:
    return b"".join(viewer_bench._bytes_field(number, payload) for number, payload in fields)


def test_the_tick_range_is_read_from_the_viewer_state():
    def timeline(name: bytes, start: int | None, end: int) -> bytes:
        span = (viewer_bench._encode_varint(1 << 3) + viewer_bench._encode_varint(start) if start else b"") + (
            viewer_bench._encode_varint(2 << 3) + viewer_bench._encode_varint(end)
        )
        return _message((1, _message((1, name))), (3, span))

    recording = _message((1, b"Recording:swarm:x"), (2, timeline(b"log_time", 5, 9)), (2, timeline(b"tick", None, 60)))
    state = _message((1, b"about:recording"), (3, recording))
    assert viewer_bench._tick_range(state) == (0, 60)
    loading = _message((1, b"x"), (2, b"Loading x"))
    assert viewer_bench._tick_range(state + _message((7, loading))) is None  # still loading
    assert viewer_bench._tick_range(_message((1, b"about:welcome"))) is None


def test_a_time_cursor_request_names_the_tick_timeline_and_the_tick():
    request = viewer_bench._set_tick(300)
    ((number, body),) = viewer_bench._fields(request)
    assert number == 6  # set_time_cursor
    fields = dict(viewer_bench._fields(body))
    assert viewer_bench._field(fields[2], 1) == [b"tick"]
    assert viewer_bench._field(fields[3], 1) == [300]
    assert 4 not in fields  # paused
