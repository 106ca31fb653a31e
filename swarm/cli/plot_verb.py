"""``swarm plot``: a chart of a sweep's rows, a metric against a parameter with 95 % confidence intervals."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm.cli.common import UsageError, check_writable

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    plot = verbs.add_parser(
        "plot",
        help="a chart of a sweep's rows: a metric against a parameter, with 95 %% confidence intervals",
        description="Plot column Y of RESULTS (a swarm sweep's .parquet or .csv) against column X, one line per "
        "value of --hue, each point the mean over its runs with a 95 % confidence interval (docs/sweeps.md).",
    )
    plot.add_argument("results", metavar="RESULTS", help="rows file (.parquet or .csv)")
    plot.add_argument("--x", required=True, help="the column along the x axis (a parameter: moving_step, robots…)")
    plot.add_argument(
        "--y", required=True, help="the metric: success_rate, steps, collisions, min_clearance, path_length, …"
    )
    plot.add_argument("--hue", default=None, help="one line per value of this column (planner, scenario…)")
    plot.add_argument(
        "--where",
        metavar="COLUMN=VALUE",
        action="append",
        default=[],
        help="only the rows whose COLUMN is VALUE (repeatable)",
    )
    plot.add_argument("--title", default="", help="the chart's title (default: Y against X)")
    plot.add_argument(
        "-o", "--output", metavar="PATH", default=None, help="image, .png, .svg or .pdf (default: RESULTS-Y.png)"
    )
    plot.set_defaults(func=plot_verb)


def plot_verb(args: argparse.Namespace) -> int:
    from swarm.analysis.result_files import ResultFileError, read_table
    from swarm.analysis.result_plots import IMAGE_SUFFIXES, PlotError, draw, series_of

    results = Path(args.results)
    output = Path(args.output) if args.output else results.with_name(f"{results.stem}-{args.y}.png")
    if output.suffix not in IMAGE_SUFFIXES:
        raise UsageError(f"--output {output}: expected a {', '.join(IMAGE_SUFFIXES)} file")
    where = {}
    for condition in args.where:
        column, equals, value = condition.partition("=")
        if not equals or not column:
            raise UsageError(f"--where {condition!r}: expected COLUMN=VALUE")
        where[column] = value
    check_writable(str(output), "image")
    try:
        table = read_table(results)
        series = series_of(table.to_pylist(), table.column_names, args.x, args.y, args.hue, where, str(results))
    except (ResultFileError, PlotError) as exc:
        raise UsageError(str(exc)) from None
    draw(series, args.x, args.y, args.hue, output, args.title)
    points = sum(len(s.xs) for s in series)
    print(f"{output}: {args.y} against {args.x}, {len(series)} line(s), {points} points, {table.num_rows} rows")
    return 0
