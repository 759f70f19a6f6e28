"""Streaming, atomic writers of the trajectory table (CSV and Parquet).

Rows arrive frame by frame as columns of equal length; the schema is fixed up front (see
:mod:`mtvideo.outputs.schema`), so a CSV's columns never change after the header. Each file is
written under a temporary name and renamed only by :meth:`close`; :meth:`abort` removes it.
"""

from __future__ import annotations

import contextlib
import csv
import math
from pathlib import Path

import numpy as np

from mtvideo.io_utils import PendingFile
from mtvideo.outputs.schema import csv_decimals


class _AtomicSink:
    def __init__(self, path: Path, schema: tuple[tuple[str, str], ...]) -> None:
        self.path = Path(path)
        self.schema = schema
        self.names = [name for name, _ in schema]
        self._file = PendingFile(self.path)
        self._tmp = self._file.temp
        self.rows = 0
        self._done = False

    def _check(self, cols: dict[str, np.ndarray]) -> int:
        missing = [n for n in self.names if n not in cols]
        if missing:
            raise KeyError(f"rows lack columns {missing}")
        lengths = {len(cols[n]) for n in self.names}
        if len(lengths) != 1:
            raise ValueError(f"columns of unequal length {sorted(lengths)}")
        return lengths.pop()

    @property
    def temp_path(self) -> Path:
        """Where the table is written until :meth:`commit`."""
        return self._tmp

    def close(self) -> None:
        """Finish the file and move it into place."""
        self.finish()
        self.commit()

    def finish(self) -> None:
        """Write what is pending and close the temporary file (not yet renamed)."""
        if self._done:
            return
        self._done = True
        self._finish()

    def commit(self) -> None:
        self._file.commit()

    def abort(self) -> None:
        """Discard the file, also when finished but not committed."""
        if not self._done:
            self._done = True
            with contextlib.suppress(Exception):
                self._finish()
        self._file.discard()

    def _finish(self) -> None:
        raise NotImplementedError


class CsvSink(_AtomicSink):
    """CSV with a header, no index column, empty cells for missing values."""

    def __init__(self, path: Path, schema: tuple[tuple[str, str], ...]) -> None:
        super().__init__(path, schema)
        self._fh = open(self._tmp, "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._writer = csv.writer(self._fh, lineterminator="\n")
        self._writer.writerow(self.names)
        self._formats = []
        for name, dtype in schema:
            if dtype.startswith("int"):
                self._formats.append(None)
            else:
                self._formats.append(f"{{:.{csv_decimals(name)}f}}")

    def write(self, cols: dict[str, np.ndarray]) -> None:
        n = self._check(cols)
        if n == 0:
            return
        rendered = []
        for name, fmt in zip(self.names, self._formats, strict=True):
            values = np.asarray(cols[name])
            if fmt is None:
                rendered.append([str(int(v)) for v in values])
            else:
                rendered.append(["" if not math.isfinite(v) else fmt.format(v) for v in values])
        self._writer.writerows(zip(*rendered, strict=True))
        self.rows += n

    def _finish(self) -> None:
        self._fh.close()


class ParquetSink(_AtomicSink):
    """Parquet with the same columns; NaN becomes null. Row groups are flushed as they fill."""

    def __init__(
        self,
        path: Path,
        schema: tuple[tuple[str, str], ...],
        metadata: dict[str, str] | None = None,
        row_group_rows: int = 50_000,
    ) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        super().__init__(path, schema)
        self._pa = pa
        fields = [pa.field(name, pa.from_numpy_dtype(np.dtype(dtype))) for name, dtype in schema]
        self._schema = pa.schema(fields, metadata=metadata or {})
        self._writer = pq.ParquetWriter(str(self._tmp), self._schema, compression="zstd")
        self._pending: list[dict[str, np.ndarray]] = []
        self._pending_rows = 0
        self._row_group_rows = row_group_rows

    def write(self, cols: dict[str, np.ndarray]) -> None:
        n = self._check(cols)
        if n == 0:
            return
        self._pending.append({name: np.asarray(cols[name]) for name in self.names})
        self._pending_rows += n
        self.rows += n
        if self._pending_rows >= self._row_group_rows:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        pa = self._pa
        arrays = []
        for (name, dtype), field in zip(self.schema, self._schema, strict=True):
            values = np.concatenate([chunk[name] for chunk in self._pending]).astype(dtype)
            mask = np.isnan(values) if values.dtype.kind == "f" else None
            arrays.append(pa.array(values, type=field.type, mask=mask))
        self._writer.write_table(pa.Table.from_arrays(arrays, schema=self._schema))
        self._pending.clear()
        self._pending_rows = 0

    def _finish(self) -> None:
        try:
            self._flush()
        finally:
            self._writer.close()
