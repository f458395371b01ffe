"""Parameter studies: grids over scenario keys, the paper's figures and the studies beyond it."""

from __future__ import annotations

from pathlib import Path


def write_cases(out: Path, name: str, summary: dict, table_format: str = "csv") -> None:
    """A small study's results: ``name``_summary.json (the whole summary) and ``name``.csv
    or .parquet (a row per entry of summary["cases"], a list of flat dicts with the same
    keys; pitsim.tables), each written atomically."""
    from pitsim.tables import write_json, write_table

    write_json(out / f"{name}_summary.json", summary)
    write_table(summary["cases"], out / name, table_format)
