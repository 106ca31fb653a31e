"""Charts of a sweep's rows: the points and their 95 % intervals, the files written, one-line errors."""

import math
import xml.etree.ElementTree as ET

import pytest

from swarm.analysis.result_plots import PlotError, draw, series_of

COLUMNS = ["config_hash", "planner", "moving_step", "seed", "caught", "steps", "collisions"]


def rows():
    found = []
    for planner, base in (("soma", 90), ("orca", 200)):
        for step in (0.3, 0.4):
            for seed in range(4):
                caught = not (planner == "orca" and seed == 3)
                steps = 400 if not caught else base + seed + int(10 * step)
                found.append(dict(zip(COLUMNS, ["h", planner, step, seed, caught, steps, seed % 2])))
    return found


def test_each_point_is_the_mean_over_seeds_with_a_t_interval_and_steps_count_caught_runs_only():
    soma, orca = sorted(series_of(rows(), COLUMNS, "moving_step", "steps", "planner"), key=lambda s: s.label[0] != "s")
    assert soma.label == "soma" and soma.xs == (0.3, 0.4) and soma.counts == (4, 4)
    assert soma.means == (94.5, 95.5)  # 90 + 3 + {0, 1, 2, 3}, mean 1.5
    half = 3.182446305284263 * math.sqrt(5 / 3) / 2  # t(0.975, 3) · s / √n
    assert soma.lows[0] == pytest.approx(94.5 - half) and soma.highs[0] == pytest.approx(94.5 + half)
    assert orca.counts == (3, 3) and orca.means == (204.0, 205.0)  # the uncaught run's 400 left out


def test_the_success_rate_is_the_share_caught_with_a_wilson_interval():
    series = {s.label: s for s in series_of(rows(), COLUMNS, "moving_step", "success_rate", "planner")}
    assert series["soma"].means == (1.0, 1.0) and series["orca"].means == (0.75, 0.75)
    # Wilson, n = 4, 3 successes: (0.3006, 0.9544)
    assert series["orca"].lows[0] == pytest.approx(0.30064, abs=1e-4)
    assert series["orca"].highs[0] == pytest.approx(0.95440, abs=1e-4)
    assert series["soma"].highs[0] == pytest.approx(1.0) and series["soma"].lows[0] == pytest.approx(0.5101, abs=1e-4)


def test_where_keeps_the_rows_asked_for_and_one_run_has_no_interval():
    (only,) = series_of(rows(), COLUMNS, "moving_step", "collisions", where={"planner": "soma", "seed": "1"})
    assert only.means == only.lows == only.highs == (1.0, 1.0) and only.counts == (1, 1)


@pytest.mark.parametrize(
    ("x", "y", "hue", "message"),
    [
        ("moving_stp", "steps", None, "rows.parquet: no column 'moving_stp' (columns: config_hash, planner, "),
        (
            "moving_step",
            "stepz",
            None,
            "no column 'stepz' (columns: config_hash, planner, moving_step, seed, caught, "
            "steps, collisions, success_rate)",
        ),
        ("moving_step", "steps", "planer", "no column 'planer'"),
        ("moving_step", "planner", None, "column 'planner' holds text ('soma'), not numbers"),
    ],
)
def test_a_column_that_is_not_there_is_one_line_listing_the_columns(x, y, hue, message):
    with pytest.raises(PlotError) as caught:
        series_of(rows(), COLUMNS, x, y, hue, source="rows.parquet")
    assert "\n" not in str(caught.value) and message in str(caught.value)


def test_draw_writes_a_png_and_an_svg_with_something_in_them(tmp_path):
    series = series_of(rows(), COLUMNS, "moving_step", "steps", "planner")
    draw(series, "moving_step", "steps", "planner", tmp_path / "fig.png")
    data = (tmp_path / "fig.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    draw(series, "moving_step", "steps", "planner", tmp_path / "fig.svg")
    svg = ET.parse(tmp_path / "fig.svg").getroot()
    assert svg.tag.endswith("svg") and (tmp_path / "fig.svg").stat().st_size > 10_000
    assert "soma" in (tmp_path / "fig.svg").read_text()  # the legend


def test_a_parameter_of_text_is_drawn_as_categories(tmp_path):
    series = series_of(rows(), COLUMNS, "planner", "steps")
    assert series[0].xs == ("orca", "soma")
    draw(series, "planner", "steps", None, tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 5_000
