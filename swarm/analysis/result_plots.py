"""Charts of a sweep's rows (``swarm plot``): a metric against a parameter, one line per value of another, each
point the mean over the seeds with its 95 % confidence interval.

The intervals: for ``success_rate`` (the share of runs with ``caught``), the Wilson score interval; for every other
column, Student's t interval of the mean, mean ± t(0.975, n − 1) · s / √n over the n runs (none for n = 1).
``steps`` counts only the runs that caught their target (the others ran into the scenario's max ticks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["DERIVED", "IMAGE_SUFFIXES", "PlotError", "Series", "draw", "series_of"]

DERIVED = {"success_rate": "caught"}  # a y that is not a column: the share of rows where this column is true
IMAGE_SUFFIXES = (".png", ".svg", ".pdf")
Z_95 = 1.959963984540054  # the standard normal's 97.5th percentile


class PlotError(ValueError):
    """Rows that cannot be plotted as asked; the message is one line."""


@dataclass(frozen=True)
class Series:
    label: str  # the hue's value ("" without a hue)
    xs: tuple[Any, ...]
    means: tuple[float, ...]
    lows: tuple[float, ...]  # the 95 % interval
    highs: tuple[float, ...]
    counts: tuple[int, ...]  # runs behind each point


def series_of(
    rows: Sequence[Mapping[str, Any]],
    columns: Sequence[str],
    x: str,
    y: str,
    hue: str | None = None,
    where: Mapping[str, str] | None = None,
    source: str = "rows",
) -> list[Series]:
    """The points of the chart of ``y`` against ``x``, one series per value of ``hue``, over the rows whose
    columns equal ``where``'s values (compared as text)."""
    where = dict(where or {})
    for name in (x, hue, *where):
        if name is not None and name not in columns:
            raise PlotError(f"{source}: no column {name!r} (columns: {', '.join(columns)})")
    if y not in columns and y not in DERIVED:
        raise PlotError(f"{source}: no column {y!r} (columns: {', '.join([*columns, *DERIVED])})")
    rows = [r for r in rows if all(_text(r[k]) == v for k, v in where.items())]
    if not rows:
        raise PlotError(f"{source}: no row with {', '.join(f'{k}={v}' for k, v in where.items())}")
    groups: dict[Any, dict[Any, list[float]]] = {}
    for row in rows:
        value = _y_value(row, y, source)
        if value is not None and row[x] is not None:
            groups.setdefault(row[hue] if hue else "", {}).setdefault(row[x], []).append(value)
    if not groups:
        raise PlotError(f"{source}: no row has a value of {y!r}")
    series = []
    for label in sorted(groups, key=_order):
        points = groups[label]
        xs = tuple(sorted(points, key=_order))
        stats = [_wilson(points[v]) if y in DERIVED else _t_interval(points[v]) for v in xs]
        series.append(
            Series(
                _text(label),
                xs,
                *(tuple(s[i] for s in stats) for i in range(3)),
                tuple(len(points[v]) for v in xs),
            )
        )
    return series


def _y_value(row: Mapping[str, Any], y: str, source: str) -> float | None:
    if y in DERIVED:
        return 1.0 if _truthy(row[DERIVED[y]]) else 0.0
    value = row[y]
    if y == "steps" and "caught" in row and not _truthy(row["caught"]):
        return None
    if value is None:
        return None
    if isinstance(value, str):
        raise PlotError(f"{source}: column {y!r} holds text ({value!r}), not numbers: plot it as --x or --hue"[:300])
    return float(value)


def _truthy(value: Any) -> bool:
    return value is True or (isinstance(value, str) and value.lower() == "true")


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _order(value: Any) -> tuple:
    return (0, value, "") if isinstance(value, int | float) else (1, 0, str(value))


def _t_interval(values: list[float]) -> tuple[float, float, float]:
    from scipy.stats import t

    n = len(values)
    mean = math.fsum(values) / n
    if n < 2:
        return mean, mean, mean
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def _wilson(values: list[float]) -> tuple[float, float, float]:
    n, share = len(values), math.fsum(values) / len(values)
    centre = (share + Z_95**2 / (2 * n)) / (1 + Z_95**2 / n)
    half = Z_95 * math.sqrt(share * (1 - share) / n + Z_95**2 / (4 * n * n)) / (1 + Z_95**2 / n)
    return share, centre - half, centre + half


def draw(series: Sequence[Series], x: str, y: str, hue: str | None, path: str | Path, title: str = "") -> None:
    """Write the chart to ``path`` (PNG, SVG or PDF, by its suffix): one line per series with its interval as a
    band; a numeric x on a numeric axis, any other as categories in order."""
    import matplotlib

    matplotlib.use("Agg")  # no display: a file, on any machine
    import matplotlib.pyplot as plt

    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for s in series for v in s.xs)
    categories = [] if numeric else sorted({v for s in series for v in s.xs}, key=_order)
    figure, axes = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    try:
        for s in series:
            xs = list(s.xs) if numeric else [categories.index(v) for v in s.xs]
            label = f"{hue} = {s.label}" if hue else None
            (line,) = axes.plot(xs, s.means, marker="o", label=label)
            axes.fill_between(xs, s.lows, s.highs, color=line.get_color(), alpha=0.2, linewidth=0)
        if not numeric:
            axes.set_xticks(range(len(categories)), [_text(c) for c in categories])
        axes.set_xlabel(x)
        axes.set_ylabel(f"{y} (mean, 95 % CI)")
        axes.set_title(title or f"{y} against {x}")
        axes.grid(alpha=0.3)
        if hue:
            axes.legend()
        figure.savefig(path)
    finally:
        plt.close(figure)
