"""Many scenarios in parallel across cores: the same run_maneuver and run_summary as a single
run, over rows of packed inputs (the packing is defined here only).

A row is the fixed part (the NamedTuples of _PARTS in order), then the number of points of
each input-table channel (N_CHANNELS), then each channel's times and values; rows of one batch
are padded with NaN to the longest (stack_rows)."""

import numpy as np
from numba import njit, prange

from pitsim.core._jit import JIT_OPTIONS
from pitsim.core.control import N_CHANNELS, InputTables
from pitsim.core.engine import ManeuverParams, run_maneuver
from pitsim.core.measures import RunSummary, load_transfer_series, run_summary
from pitsim.core.types import (
    DriverParams,
    EscParams,
    ImpactCoefficients,
    ModelOptions,
    VehicleParams,
)

_PARTS = (ManeuverParams, ImpactCoefficients, VehicleParams, VehicleParams, ModelOptions,
          EscParams, DriverParams)
FIXED_LENGTH = sum(len(p._fields) for p in _PARTS)
N_SUMMARY = len(RunSummary._fields)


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


@njit(**JIT_OPTIONS)
def _vehicle(r, o):
    return VehicleParams(r[o], r[o + 1], r[o + 2], r[o + 3], r[o + 4], r[o + 5], r[o + 6],
                         r[o + 7], r[o + 8], r[o + 9], r[o + 10], r[o + 11], r[o + 12],
                         r[o + 13], r[o + 14], r[o + 15], r[o + 16], r[o + 17], r[o + 18],
                         r[o + 19], r[o + 20], r[o + 21], r[o + 22])


@njit(**JIT_OPTIONS)
def unpack_case(r):
    """The core inputs of a packed row, with the types of a single run."""
    maneuver = ManeuverParams(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], int(r[8]), r[9],
                              r[10], r[11], r[12], int(r[13]), r[14], r[15], r[16], r[17],
                              r[18], r[19], r[20], r[21], r[22], int(r[23]))
    o = 24
    coefficients = ImpactCoefficients(r[o], r[o + 1], r[o + 2])
    o += 3
    target = _vehicle(r, o)
    o += 23
    pursuer = _vehicle(r, o)
    o += 23
    options = ModelOptions(r[o], int(r[o + 1]), int(r[o + 2]), int(r[o + 3]))
    o += 4
    esc = EscParams(r[o] != 0.0, r[o + 1], r[o + 2], r[o + 3], r[o + 4], r[o + 5], r[o + 6],
                    r[o + 7], r[o + 8])
    o += 9
    driver = DriverParams(r[o] != 0.0, r[o + 1], r[o + 2], r[o + 3], r[o + 4], r[o + 5],
                          r[o + 6], r[o + 7])
    o += 8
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


@njit(parallel=True, **JIT_OPTIONS)
def run_batch(rows):
    """Run every packed case; returns (status (n,), summaries (n, N_SUMMARY)), a summary row
    being a RunSummary (NaN where the status is not OK)."""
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
