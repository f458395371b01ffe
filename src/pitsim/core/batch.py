"""Many scenarios in parallel across cores: the same run_maneuver and run_summary as a single
run, over rows of packed inputs (the packing is defined here only).

A row is the fixed part (the NamedTuples of PARTS in order), then the number of points of
each input-table channel (N_CHANNELS), then each channel's times and values; rows of one batch
are padded with NaN to the longest (stack_rows)."""

import typing

import numpy as np
from numba import prange
from numba.extending import overload

from pitsim.core._jit import OVERLOAD_OPTIONS, core_njit
from pitsim.core.control import N_CHANNELS, InputTables
from pitsim.core.measures import METRIC_NAMES, load_transfer_series, run_summary
from pitsim.core.run import ManeuverParams, run_maneuver
from pitsim.core.types import (
    DriverParams,
    EscParams,
    ImpactCoefficients,
    ModelOptions,
    VehicleParams,
)

__all__ = [
    "FIXED_LENGTH",
    "N_SUMMARY",
    "PARTS",
    "PART_STARTS",
    "from_row",
    "pack_case",
    "run_batch",
    "stack_rows",
    "unpack_case",
]

PARTS = (ManeuverParams, ImpactCoefficients, VehicleParams, VehicleParams, ModelOptions,
          EscParams, DriverParams)
FIXED_LENGTH = sum(len(p._fields) for p in PARTS)
N_SUMMARY = len(METRIC_NAMES)  # the columns of a batch's summaries: the metrics in order


def pack_case(maneuver, coefficients, target, pursuer, options, esc, driver,
              tables) -> np.ndarray:
    """One case's core inputs as a float row (see the module docstring)."""
    row = np.concatenate([np.asarray(part, dtype=np.float64) for part in
                          (maneuver, coefficients, target, pursuer, options, esc, driver)])
    assert len(row) == FIXED_LENGTH
    parts = [row, tables.count.astype(np.float64)]
    for c in range(N_CHANNELS):
        n = int(tables.count[c])
        parts += [tables.time[c, :n], tables.value[c, :n]]
    return np.concatenate(parts)


def stack_rows(rows) -> np.ndarray:
    """Packed rows of different lengths (their tables) as one array, padded with NaN."""
    width = max(len(r) for r in rows)
    out = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out


def from_row(kind, row, start):
    """The NamedTuple ``kind`` from ``row[start:]``, each field converted to its declared type
    (float, int or bool): the inverse of packing it as floats (pack_case)."""
    convert = {bool: lambda v: bool(v != 0.0), int: int, float: float}
    hints = typing.get_type_hints(kind)
    return kind(*(convert[hints[name]](row[start + i]) for i, name in enumerate(kind._fields)))


# compiled into each caller and cached with it (a function made by exec has no file to cache in)
@overload(from_row, jit_options=OVERLOAD_OPTIONS)
def _from_row(kind, row, start):
    """from_row in compiled code: the constructor call written out from the NamedTuple's
    declaration (its fields and their types), compiled into the caller."""
    cls = kind.instance_class
    hints = typing.get_type_hints(cls)
    convert = {float: "row[start + {}]", int: "int(row[start + {}])",
               bool: "row[start + {}] != 0.0"}
    arguments = ", ".join(convert[hints[name]].format(i) for i, name in enumerate(cls._fields))
    scope = {"cls": cls}
    exec(f"def impl(kind, row, start):\n    return cls({arguments})\n", scope)
    return scope["impl"]


# where each part of PARTS starts in a row
PART_STARTS = tuple(int(o) for o in np.cumsum([0] + [len(p._fields) for p in PARTS]))


@core_njit()
def unpack_case(r):
    """The core inputs of a packed row, with the types of a single run."""
    maneuver = from_row(ManeuverParams, r, PART_STARTS[0])
    coefficients = from_row(ImpactCoefficients, r, PART_STARTS[1])
    target = from_row(VehicleParams, r, PART_STARTS[2])
    pursuer = from_row(VehicleParams, r, PART_STARTS[3])
    options = from_row(ModelOptions, r, PART_STARTS[4])
    esc = from_row(EscParams, r, PART_STARTS[5])
    driver = from_row(DriverParams, r, PART_STARTS[6])
    o = FIXED_LENGTH
    count = np.zeros(N_CHANNELS, dtype=np.int64)
    for c in range(N_CHANNELS):
        count[c] = int(r[o + c])
    o += N_CHANNELS
    width = max(1, count.max())
    time = np.zeros((N_CHANNELS, width))
    value = np.zeros((N_CHANNELS, width))
    for c in range(N_CHANNELS):
        n = count[c]
        time[c, :n] = r[o: o + n]
        value[c, :n] = r[o + n: o + 2 * n]
        o += 2 * n
    return (maneuver, coefficients, target, pursuer, options, esc, driver,
            InputTables(time, value, count))


@core_njit(parallel=True)
def run_batch(rows):
    """Run every packed case; returns (status (n,), summaries (n, N_SUMMARY)), a summary row
    being a RunSummary, columns in METRIC_NAMES order (NaN where the status is not OK)."""
    n = rows.shape[0]
    status = np.zeros(n, dtype=np.int64)
    summaries = np.full((n, N_SUMMARY), np.nan)
    for i in prange(n):
        maneuver, coefficients, target, pursuer, options, esc, driver, tables = \
            unpack_case(rows[i])
        raw = run_maneuver(maneuver, coefficients, target, pursuer, options, esc, driver,
                           tables)
        status[i] = raw.status
        if raw.status == 0:
            s = run_summary(raw, target, pursuer, load_transfer_series(raw, target, options))
            for j in range(N_SUMMARY):
                summaries[i, j] = s[j]
    return status, summaries
