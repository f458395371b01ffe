"""Forward models of a reconstruction: the unknowns in, each run's status and metrics out.

A forward model is called with rows of SI unknowns (emcee hands it half an ensemble at a time)
and returns the core status of each run and its metrics (`pitsim.core.measures.METRIC_NAMES`,
in order). `ManeuverForward` is the PIT maneuver on the compiled batch engine
(`pitsim.simulation.simulate_rows`), all cores; `DaskForward` maps the same rows onto a
dask cluster (`pitsim.studies.cluster`). `CrashForward` is ``pitsim crash``'s collision
from first contact to rest (`pitsim.crash.simulate_crash_batch`'s compiled batch, all cores),
its metrics `pitsim.crash.CRASH_METRICS`.

Packing: the row of the known scenario (with the unknowns at their priors' medians) is packed
once (`pitsim.simulation.pack_scenario`); a case remakes only the core fields that
`pitsim.simulation.CORE_INPUTS` makes from the unknowns, from the base scenario with the
case's values put in (no validation per case: the prior keeps each unknown inside its key's
range, and the rules across keys of `Scenario` are checked at the priors' medians). A case
the packing refuses (an impact offset beyond the car's body) gets STATUS_BAD_INPUT. A crash
case is the base case with the unknowns put in (`pitsim.crash.case_with`, unvalidated as
above); both cars' vehicles are made once unless an unknown is a car's body key (mass, yaw
inertia, sizes, axles), then per case.
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from pitsim.config import ConfigError
from pitsim.core.batch import PART_STARTS, PARTS
from pitsim.core.crash_batch import pack_crash
from pitsim.core.measures import METRIC_NAMES
from pitsim.crash import (
    CRASH_METRICS,
    IMPACT_RULE,
    case_with,
    crash_inputs,
    crash_vehicle,
    run_crash_rows,
)
from pitsim.results import STATUS_BAD_INPUT
from pitsim.simulation import (
    CORE_INPUTS,
    CORE_RECORDS,
    cached_vehicle,
    core_records,
    pack_scenario,
    simulate_rows,
)
from pitsim.studies.reconstruct.evidence import EvidenceFile

__all__ = ["BODY_KEYS", "CrashForward", "DaskForward", "ForwardModel", "ManeuverForward",
           "forward_model"]

# the crash-case keys crash_vehicle makes a car's body from (an unknown among them: the
# vehicles are made per case)
BODY_KEYS = ("mass_kg", "yaw_inertia_kg_m2", "cg_to_front_m", "cg_to_rear_m", "width_m",
             "wheelbase_m", "cg_to_front_axle_m")


class ForwardModel(Protocol):
    """theta (n, unknowns) SI -> (status (n,) int, metrics (n, metrics) SI): the metrics of
    the evidence file's model (EvidenceFile.metric_names), in its order."""

    keys: list[str]
    runs: int  # forward runs made so far
    physics_s: float  # wall time spent in them

    def __call__(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class ManeuverForward:
    """The PIT maneuver of an evidence file as a function of its unknowns, on the batch
    engine (all cores of this machine)."""

    def __init__(self, evidence: EvidenceFile):
        self.keys = evidence.keys
        self.base = evidence.scenario(evidence.medians())
        self.row = pack_scenario(self.base)
        self.vehicles = (cached_vehicle(self.base.target_vehicle, "target_vehicle"),
                         cached_vehicle(self.base.pursuer_vehicle, "pursuer_vehicle"))
        self.inputs = tuple(row for row in CORE_INPUTS if set(row.keys) & set(self.keys))
        self.columns = [PART_STARTS[PARTS.index(CORE_RECORDS[row.record])]
                        + CORE_RECORDS[row.record]._fields.index(row.field)
                        for row in self.inputs]
        self.runs = 0
        self.physics_s = 0.0
        self.packing_s = 0.0

    def rows(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The packed rows of theta's cases and which of them could be packed."""
        rows = np.repeat(self.row[None, :], len(theta), axis=0)
        packed = np.ones(len(theta), dtype=bool)
        for i, point in enumerate(theta):
            case = self.base.model_copy(update=dict(zip(self.keys, map(float, point),
                                                        strict=True)))
            try:
                values = core_records(case, *self.vehicles, rows=self.inputs)
            except ConfigError:
                packed[i] = False
                continue
            rows[i, self.columns] = [values[row.record][row.field] for row in self.inputs]
        return rows, packed

    def __call__(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        start = time.perf_counter()
        rows, packed = self.rows(theta)
        middle = time.perf_counter()
        status = np.full(len(theta), STATUS_BAD_INPUT, dtype=np.int64)
        metrics = np.full((len(theta), len(METRIC_NAMES)), np.nan)
        if packed.any():
            batch = simulate_rows(rows[packed])
            status[packed], metrics[packed] = batch.status, batch.summaries
        self.packing_s += middle - start
        self.physics_s += time.perf_counter() - middle
        self.runs += len(theta)
        return status, metrics


class CrashForward:
    """The collision of an evidence file (``model = "crash"``: a case of a case table, as
    pitsim crash runs it) as a function of its unknowns, on the compiled crash batch (all
    cores of this machine)."""

    def __init__(self, evidence: EvidenceFile):
        self.keys = evidence.keys
        self.base = evidence.scenario(evidence.medians())
        self.factors = np.array([p.factor for p in evidence.priors])
        body = any(key.partition("_")[2] in BODY_KEYS for key in self.keys)
        self.vehicles = None if body else tuple(crash_vehicle(getattr(self.base, p), p)
                                                for p in ("v1", "v2"))
        self.sources = list(CRASH_METRICS.values())
        self.runs = 0
        self.physics_s = 0.0
        self.packing_s = 0.0

    def case(self, point: np.ndarray):
        """The (unvalidated) case of one row of SI unknowns."""
        return case_with(self.base, dict(zip(self.keys, point / self.factors, strict=True)))

    def __call__(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        start = time.perf_counter()
        rows, packed = [], np.ones(len(theta), dtype=bool)
        for i, point in enumerate(theta):
            try:
                rows.append(pack_crash(*crash_inputs(self.case(point), IMPACT_RULE,
                                                     self.vehicles)))
            except ConfigError:  # a car body the scaled sedan cannot be made into
                packed[i] = False
        middle = time.perf_counter()
        status = np.full(len(theta), STATUS_BAD_INPUT, dtype=np.int64)
        metrics = np.full((len(theta), len(self.sources)), np.nan)
        if rows:
            done, values, _ = run_crash_rows(np.stack(rows))
            status[packed] = done
            metrics[packed] = np.column_stack([values[name] for name in self.sources])
        self.packing_s += middle - start
        self.physics_s += time.perf_counter() - middle
        self.runs += len(theta)
        return status, metrics


def forward_model(evidence: EvidenceFile) -> ManeuverForward | CrashForward:
    """The forward model of an evidence file's ``model``."""
    return CrashForward(evidence) if evidence.model == "crash" else ManeuverForward(evidence)


class DaskForward:
    """A forward model whose runs go to a dask cluster: each call is cut into ``parts``
    chunks, one task each; the model is sent to the workers once. Use it with many walkers:
    half an ensemble is one round trip."""

    def __init__(self, forward: ManeuverForward | CrashForward, client, parts: int):
        self.forward = forward
        self.keys = forward.keys
        self.client = client
        self.parts = max(1, parts)
        self.remote = client.scatter(forward, broadcast=True)
        self.runs = 0
        self.physics_s = 0.0

    def __call__(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        start = time.perf_counter()
        chunks = [c for c in np.array_split(theta, self.parts) if len(c)]
        futures = self.client.map(_remote_call, [self.remote] * len(chunks), chunks,
                                  pure=False)
        parts = self.client.gather(futures)
        self.physics_s += time.perf_counter() - start
        self.runs += len(theta)
        return (np.concatenate([p[0] for p in parts]),
                np.concatenate([p[1] for p in parts]))


def _remote_call(forward: ManeuverForward | CrashForward, theta: np.ndarray):
    """One dask task: the forward runs of one chunk on a worker."""
    import numba

    numba.set_num_threads(1)  # dask spreads the chunks over the worker's threads
    return forward(theta)
