"""Parameter studies: grids over scenario keys, the paper's figures and the studies beyond it."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np


def finite_json(value):
    """``value`` with every NaN or infinite float replaced by None (JSON null) and numpy
    scalars and arrays made plain: the JSON that pitsim writes holds only finite numbers."""
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [finite_json(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(data) -> str:
    """Indented JSON of ``data`` (finite_json), refusing anything non-finite left over."""
    return json.dumps(finite_json(data), indent=2, allow_nan=False) + "\n"


def validity_columns(metrics) -> dict:
    """The validity of one run as the columns of a study row (pitsim.metrics.Metrics)."""
    return {"valid": metrics.valid, "invalid_reasons": metrics.invalid_reasons}


def count_invalid(cases: list[dict]) -> dict:
    """How many of a small study's cases have invalid physics (README, 'What valid
    means'); they are reported like the others, with their reasons."""
    return {"invalid_cases": sum(1 for c in cases if not c["valid"]),
            "invalid_note": "cases with valid = false carry their invalid_reasons; their "
                            "numbers are not physical"}


def write_cases(out: Path, name: str, summary: dict) -> None:
    """A small study's results: ``name``_summary.json (the whole summary) and ``name``.csv
    (a row per entry of summary["cases"], a list of flat dicts with the same keys)."""
    (out / f"{name}_summary.json").write_text(json_text(summary))
    cases = summary["cases"]
    with (out / f"{name}.csv").open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(cases[0]))
        writer.writeheader()
        writer.writerows(cases)
