"""Parameter studies: grids over scenario keys, the paper's figures and the studies beyond it."""

from __future__ import annotations

import csv
import json
from pathlib import Path


def write_cases(out: Path, name: str, summary: dict) -> None:
    """A small study's results: ``name``_summary.json (the whole summary) and ``name``.csv
    (a row per entry of summary["cases"], a list of flat dicts with the same keys)."""
    (out / f"{name}_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    write_rows(out / f"{name}.csv", summary["cases"])


def write_rows(path: Path, rows: list[dict]) -> None:
    """A CSV file of flat dicts: the columns of the first row, then those only later rows
    have; an absent or None value is an empty cell."""
    fields = list(dict.fromkeys(key for row in rows for key in row))
    with Path(path).open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
