"""Parameter studies: grids over scenario keys, the paper's figures and the studies beyond it."""

from __future__ import annotations

import csv
import json
import math
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pitsim.config import ConfigError

LOCK_FILE = ".pitsim.lock"


@contextmanager
def study_lock(out: Path):
    """Hold ``out``/.pitsim.lock (an OS file lock, released even when the process is killed)
    while a study writes into ``out``: a second study into the same folder stops at once with
    a clear error instead of mixing its cases into the first one's."""
    from filelock import FileLock, Timeout

    prepare_folder(out)
    lock = FileLock(str(out / LOCK_FILE), timeout=0, thread_local=False)
    try:
        lock.acquire()
    except Timeout:
        raise ConfigError(f"--out {out}: another pitsim study is writing into this folder "
                          f"(it holds {out / LOCK_FILE}): wait for it to end, or choose "
                          "another --out") from None
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot lock the folder ({exc.strerror})") from None
    try:
        yield
    finally:
        lock.release()


def prepare_folder(out: Path) -> None:
    """Make the output folder ``out``, or say in one line why it cannot be."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ConfigError(f"--out {out}: a file of that name exists; an output folder is "
                          "needed") from None
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create the folder ({exc.strerror})") from None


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
