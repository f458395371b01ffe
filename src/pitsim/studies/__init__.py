"""Parameter studies: grids over scenario keys, the paper's figures and the studies beyond it."""

from __future__ import annotations

import csv
import json
from pathlib import Path


def write_cases(out: Path, name: str, summary: dict) -> None:
    """A small study's results: ``name``_summary.json (the whole summary) and ``name``.csv
    (a row per entry of summary["cases"], a list of flat dicts with the same keys)."""
    (out / f"{name}_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    cases = summary["cases"]
    with (out / f"{name}.csv").open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(cases[0]))
        writer.writeheader()
        writer.writerows(cases)
