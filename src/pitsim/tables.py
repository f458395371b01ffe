"""The one table writer of pitsim: every CSV or Parquet file any command writes.

Conventions, the same for every table:

- values in SI; the unit ends each column name (``steering_rate_rad_s``, ``peak_j_m_s``,
  ``time_s``), taken from a Dataset's ``units`` attributes where the name lacks it;
- flags are ``true`` / ``false`` in CSV (native booleans in Parquet); a missing value (a case
  without result) is an empty CSV field (null in Parquet);
- floats with all their digits (they read back to the same number);
- written to a temporary file in the same folder and renamed into place, so that a reader
  never sees half a table and an interrupted write leaves the old file; a table too long to
  hold (`TableAppender`) grows in ``NAME.partial``, batch by batch, and is renamed when it
  ends, also by an interrupt.

Parquet needs pyarrow (``pip install "pitsim[parquet]"``).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pitsim.config import ConfigError
from pitsim.results import dataframe_of, with_unit

if typing.TYPE_CHECKING:  # pragma: no cover
    # pandas, xarray and pyarrow are imported by the writers (together about 0.5 s): a command
    # that writes JSON only does not load them
    import pandas as pd
    import xarray as xr

FORMATS = ("csv", "parquet")

__all__ = ["FORMATS", "TableAppender", "finite", "json_text", "save_figure_atomic", "table_frame",
           "write_atomic", "write_json", "write_table"]


def write_atomic(path: Path, writer: Callable[[Path], object]) -> None:
    """Call ``writer(tmp)`` on a temporary file beside ``path``, then rename it to ``path``
    (atomic on one file system); the temporary file is removed if the writer fails."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        writer(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save_figure_atomic(fig, path: Path, **options) -> Path:
    """Save a matplotlib figure through ``write_atomic`` (the format from the suffix of
    ``path``: png, svg, ...); ``options`` go to ``Figure.savefig``."""
    path = Path(path)
    write_atomic(path, lambda tmp: fig.savefig(tmp, format=path.suffix[1:], **options))
    return path


def finite(value):
    """The same structure with every non-finite float replaced by None (JSON has no inf)."""
    kind = type(value)
    if kind is str or kind is int or kind is bool or value is None:  # most leaves, at once
        return value
    if kind is float:
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [finite(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def json_text(data, indent: int | None = 2) -> str:
    """Strict JSON of ``data``: a non-finite number becomes null (JSON has no Infinity or
    NaN); numpy scalars become Python numbers."""
    return json.dumps(finite(data), indent=indent, allow_nan=False)


def write_json(path: Path, data) -> None:
    """``data`` as strict JSON (``json_text``) in ``path``, written atomically."""
    write_atomic(Path(path), lambda tmp: tmp.write_text(json_text(data) + "\n"))


def table_frame(data) -> pd.DataFrame:
    """The rows of a table as a DataFrame, the unit ending each column name.

    ``data``: an xarray Dataset (its dimensions become columns; units from the ``units``
    attributes), a DataFrame, a mapping of column name to values, or a list of flat dicts.
    """
    import pandas as pd
    import xarray as xr

    if isinstance(data, xr.Dataset):
        units = {str(name): data[name].attrs.get("units", "") for name in data.variables}
        frame = dataframe_of(data).reset_index()
        return frame.rename(columns={c: with_unit(str(c), units.get(str(c), ""))
                                     for c in frame.columns})
    if isinstance(data, pd.DataFrame):
        return data.reset_index(drop=all(name is None for name in data.index.names))
    if isinstance(data, Mapping):
        return pd.DataFrame(dict(data))
    return pd.DataFrame(list(data))


def write_table(data: xr.Dataset | pd.DataFrame | Mapping[str, Any] | list[dict],
                path: str | Path, format: str = "csv") -> Path:
    """Write a table by the conventions above.

    Parameters
    ----------
    data : xarray.Dataset, pandas.DataFrame, mapping or list of dict
        The rows (see `table_frame`).
    path : str or pathlib.Path
        The file, without or with its suffix (``DIR/results`` or ``DIR/results.csv``).
    format : {"csv", "parquet"}, optional
        The file format.

    Returns
    -------
    pathlib.Path
        The file written, ending in ``.csv`` or ``.parquet``.

    Raises
    ------
    ConfigError
        For an unknown format, or Parquet without pyarrow.
    """
    if format not in FORMATS:
        raise ConfigError(f"--format {format!r}: must be one of {', '.join(FORMATS)}")
    path = Path(path)
    if path.suffix in (".csv", ".parquet"):
        path = path.with_suffix("")
    path = path.parent / f"{path.name}.{format}"
    frame = table_frame(data)
    if format == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise ConfigError("--format parquet needs pyarrow: pip install 'pitsim[parquet]'"
                              ) from None
        write_atomic(path, lambda tmp: frame.to_parquet(tmp, index=False))
        return path
    write_atomic(path, lambda tmp: _csv_frame(frame).to_csv(tmp, index=False))
    return path


def _csv_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """Flags as ``true``/``false``, missing ones empty (pandas would write True, <NA>)."""
    frame = frame.copy()
    for name in frame.columns:
        column = frame[name]
        if column.dtype == bool or str(column.dtype) == "boolean":
            text = column.astype("boolean").map({True: "true", False: "false"},
                                                na_action="ignore")
            frame[name] = text.astype(object).where(column.notna(), "")
    return frame


class TableAppender:
    """A CSV table written as its rows come, for a table too long to hold in memory.

    The header (``columns``) and each batch of rows (``append``) go to ``PATH.partial`` and
    are flushed at once, so a crash keeps every batch appended; ``close()`` renames it to
    ``PATH`` (call it also after an interrupt: the rows so far are the table). Values are
    written as ``write_table`` writes them, except that a column of whole numbers stays
    whole in a batch with gaps (pandas would write 3.0 there and 3 in the next batch)."""

    def __init__(self, path: str | Path, columns: list[str]):
        import pandas as pd

        self.path = Path(path)
        self.columns = list(columns)
        self.partial = self.path.with_name(f"{self.path.name}.partial")
        self.rows = 0
        self._stream = self.partial.open("w", newline="")
        pd.DataFrame(columns=self.columns).to_csv(self._stream, index=False)
        self._stream.flush()

    def append(self, rows: list[dict]) -> None:
        """Write these rows (flat dicts; a column a row lacks is empty)."""
        import pandas as pd

        frame = pd.DataFrame(rows, columns=self.columns)
        for name in self.columns:
            values = [row[name] for row in rows if row.get(name) is not None]
            if values and all(type(v) is int for v in values):
                frame[name] = frame[name].astype("Int64")
        _csv_frame(frame).to_csv(self._stream, header=False, index=False)
        self._stream.flush()
        self.rows += len(rows)

    def close(self) -> Path:
        """End the table: PATH holds every row appended."""
        self._stream.close()
        os.replace(self.partial, self.path)
        return self.path
