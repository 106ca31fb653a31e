"""A sweep's rows on disk, Parquet or CSV by the file's suffix; the rows already there are the runs a resumed sweep
skips.

CSV rows are appended (and flushed) one by one as runs end. A Parquet file cannot be appended to, and one cut off
mid-write cannot be read at all; so its new rows go first to a journal beside it (``results.parquet.journal``,
one JSON line per row, flushed as each run ends), and :meth:`RowFile.close` writes the file anew — old rows and
new, in the sweep's order — to a temporary file that then replaces it. A sweep killed before that leaves the
journal, which the next one merges in first: no finished run is lost, whatever stopped the sweep.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["SUFFIXES", "ResultFileError", "RowFile", "read_table"]

SUFFIXES = (".parquet", ".csv")


class ResultFileError(ValueError):
    """A results file that cannot be read or written; the message is one line naming it."""


def read_table(path: str | Path):
    """The rows of a results file as a ``pyarrow.Table`` (CSV: column types inferred)."""
    import pyarrow as pa
    import pyarrow.csv
    import pyarrow.parquet

    path = Path(path)
    _check_suffix(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: no such file")
    try:
        if path.suffix == ".parquet":
            return pyarrow.parquet.read_table(path)
        return pyarrow.csv.read_csv(path)
    except (pa.ArrowException, OSError) as exc:
        raise ResultFileError(f"{path}: not a readable {path.suffix[1:]} file: {exc}".splitlines()[0]) from None


def _check_suffix(path: Path) -> None:
    if path.suffix not in SUFFIXES:
        raise ResultFileError(f"{path}: expected a .parquet or .csv file (the suffix chooses the format)")


class RowFile:
    """The rows file of a sweep with these ``columns``: :attr:`done` holds the (config hash, seed) of every row in
    it; :meth:`append` adds one; :meth:`close` (always call it) leaves a complete file."""

    def __init__(self, path: str | Path, columns: Sequence[str], order: Sequence[str] = ()):
        self.path = Path(path)
        _check_suffix(self.path)
        self.columns = tuple(columns)
        self.order = {config_hash: i for i, config_hash in enumerate(order)}  # the sweep's configs
        self.journal_path = self.path.with_name(self.path.name + ".journal")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultFileError(f"{self.path}: cannot create its folder: {exc.strerror}") from None
        if self.path.suffix == ".parquet":
            self.rows = self._parquet_rows() + _journal_rows(self.journal_path)
            self.out = self._open(self.journal_path, "a")
        else:
            _drop_cut_off_line(self.path)
            self.rows = self._csv_rows()
            fresh = not self.path.exists() or self.path.stat().st_size == 0
            self.out = self._open(self.path, "a", newline="")
            self.writer = csv.DictWriter(self.out, self.columns)
            if fresh:
                self.writer.writeheader()
                self.out.flush()
        self.done = {(row["config_hash"], int(row["seed"])) for row in self.rows}
        self.added = 0

    def _open(self, path: Path, mode: str, **options: Any):
        try:
            return open(path, mode, encoding="utf-8", **options)
        except OSError as exc:
            raise ResultFileError(f"{path}: cannot write: {exc.strerror}") from None

    def _check_columns(self, found: Sequence[str]) -> None:
        if tuple(found) != self.columns:
            raise ResultFileError(
                f"{self.path}: its columns are not this sweep's (it has {', '.join(found)}; this sweep writes "
                f"{', '.join(self.columns)}): write to another file"
            )

    def _parquet_rows(self) -> list[dict[str, Any]]:
        if not self.path.exists():
            return []
        table = read_table(self.path)
        self._check_columns(table.column_names)
        return table.to_pylist()

    def _csv_rows(self) -> list[dict[str, Any]]:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return []
        try:
            with open(self.path, encoding="utf-8", newline="") as file:
                reader = csv.DictReader(file)
                self._check_columns(reader.fieldnames or ())
                return list(reader)
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ResultFileError(f"{self.path}: not a readable CSV file: {exc}") from None

    def append(self, row: dict[str, Any]) -> None:
        if self.path.suffix == ".parquet":
            self.out.write(json.dumps(row, allow_nan=False) + "\n")
        else:
            self.writer.writerow({k: _csv_value(v) for k, v in row.items()})
        self.out.flush()
        self.rows.append(row)
        self.done.add((row["config_hash"], int(row["seed"])))
        self.added += 1

    def close(self) -> None:
        self.out.close()
        if self.path.suffix == ".parquet":
            self._write_parquet()

    def _write_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet

        if self.rows:
            # this sweep's rows in its order (config, then seed); rows of other configs, if any, first as they were
            ordered = sorted(self.rows, key=lambda r: (self.order.get(r["config_hash"], -1), int(r["seed"])))
            scratch = self.path.with_name(self.path.name + ".tmp")
            pyarrow.parquet.write_table(pa.Table.from_pylist(ordered, schema=_schema(ordered, self.columns)), scratch)
            os.replace(scratch, self.path)
        self.journal_path.unlink(missing_ok=True)


def _drop_cut_off_line(path: Path) -> None:
    """A CSV whose last row was cut off (its sweep killed while writing it) loses that row: its run is run again,
    and the next row starts on a line of its own."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with open(path, "rb+") as file:
        data = file.read()
        if not data.endswith(b"\n"):
            file.truncate(data.rfind(b"\n") + 1)


def _journal_rows(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rows.append(json.loads(line))
        except ValueError:
            pass  # the last line of a sweep killed while writing it: that run is simply run again
    return rows


def _schema(rows: Iterable[dict[str, Any]], columns: Sequence[str]):
    """One type per column, from its values: numbers that are all whole stay integers, a column never set (all
    null) is a number column, so that a later sweep's rows fit it."""
    import pyarrow as pa

    rows = list(rows)
    fields = []
    for name in columns:
        values = [row[name] for row in rows if row[name] is not None]
        if not values or all(isinstance(v, float) for v in values):
            kind = pa.float64()
        elif all(isinstance(v, bool) for v in values):
            kind = pa.bool_()
        elif all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            kind = pa.int64()
        elif all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            kind = pa.float64()
        else:
            kind = pa.string()
        fields.append(pa.field(name, kind))
    return pa.schema(fields)


def _csv_value(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return value  # str(float) is its shortest repr: a CSV value reads back as the same float
