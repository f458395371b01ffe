"""Parameter studies: grids over scenario keys, the paper's figures and the studies beyond it."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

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


def validity_columns(metrics) -> dict:
    """The validity of one run as the columns of a study row (pitsim.metrics.Metrics)."""
    return {"valid": metrics.valid, "invalid_reasons": metrics.invalid_reasons}


def count_invalid(cases: list[dict]) -> dict:
    """How many of a small study's cases have invalid physics (README, 'What valid
    means'); they are reported like the others, with their reasons."""
    return {"invalid_cases": sum(1 for c in cases if not c["valid"]),
            "invalid_note": "cases with valid = false carry their invalid_reasons; their "
                            "numbers are not physical"}


def write_cases(out: Path, name: str, summary: dict, table_format: str = "csv") -> None:
    """A small study's results: ``name``_summary.json (the whole summary) and ``name``.csv
    or .parquet (a row per entry of summary["cases"], a list of flat dicts with the same
    keys; pitsim.tables), each written atomically."""
    from pitsim.tables import write_json, write_table

    write_json(out / f"{name}_summary.json", summary)
    write_table(summary["cases"], out / name, table_format)
