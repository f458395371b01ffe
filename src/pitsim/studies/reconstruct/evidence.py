"""The evidence file of ``pitsim reconstruct``: what is known, what is not (with its prior) and
what was found (with its error), validated once, before anything runs.

::

    [scenario]            # the known keys, as pitsim run takes them (a bare number in the
    target_vehicle = ...  # key's listed unit, or a string with its own unit)
    [unknowns]            # key = prior, in the Monte Carlo's syntax and the key's listed unit
    speed = "uniform(13,27)"
    [evidence]            # metric = { value = ..., sigma = ... }, SI (the unit ends the name)
    first_contact_time_s = { value = 2.55, sigma = 0.05 }
    [sampler]             # optional: seed, walkers, max_runs, moves ("de" or "stretch")

``model = "crash"`` (at the top) makes the forward model ``pitsim crash``'s: [scenario] then
names a case of a case table (``case_table``, ``case_id``, any other column replacing the
row's), the unknowns are numeric case-table columns (``v1_speed_m_s``, ``restitution``, ...,
in the column's unit) and the evidence any of `pitsim.crash.CRASH_METRICS`. A rest heading
is compared on the circle (WRAPPED; pitsim.studies.reconstruct.posterior).

The priors are the Monte Carlo's distributions (`pitsim.studies.montecarlo.Sample`, one
parser), truncated to each key's valid range as the Monte Carlo draws them; a uniform or
triangular prior must lie inside the range. Every evidence name is a metric of
`pitsim.core.measures.METRIC_FIELDS`; the errors are Gaussian with the given sigma.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pitsim.config import (
    ConfigError,
    InSI,
    Scenario,
    bounds_text,
    load_scenario,
    read_toml,
    resolve_file_keys,
    shown_name,
)
from pitsim.core.measures import METRIC_NAMES
from pitsim.crash import (
    CRASH_METRICS,
    crash_case_from_row,
    crash_key_field,
    crash_unknown_unit,
    read_crash_table,
)
from pitsim.studies.montecarlo import Sample, draw_samples, within_bounds
from pitsim.studies.store import input_files, model_fingerprint
from pitsim.units import from_si, to_si

__all__ = ["MODELS", "MOVES", "PRIOR_DRAWS", "WRAPPED", "CrashSample", "EvidenceFile",
           "Prior", "SamplerSettings", "load_evidence"]

TABLES = ("scenario", "unknowns", "evidence", "sampler")
MOVES = ("de", "stretch")  # differential evolution (+ snooker), or emcee's stretch move
PRIOR_DRAWS = 20_000  # draws that stand for a prior (its sd and quantiles, in the report)
MODELS = ("pit", "crash")  # the forward models: the PIT maneuver, or pitsim crash
CRASH_TABLE_KEYS = ("case_table", "case_id")  # [scenario] of a crash: the case to start from
SHIPPED_TABLES = Path(str(resources.files("pitsim") / "validation"))  # staged_tests.csv, ...
# evidence compared on the circle: a rest heading is a pose's angle, known only modulo 2 pi;
# a heading change (and every other metric) is compared as it is (a spin may exceed 2 pi)
WRAPPED = ("target_rest_heading_rad", "pursuer_rest_heading_rad", "v1_rest_heading_rad",
           "v2_rest_heading_rad")


@dataclass(frozen=True)
class CrashSample(Sample):
    """A sampled crash-case key (a case-table column: road_friction, v1_speed_m_s, ...) with
    the Monte Carlo's distributions, in the column's listed unit."""

    @classmethod
    def check_key(cls, key: str, where: str) -> None:
        if crash_unknown_unit(key) is None:
            raise ConfigError(f"{where} {key}: not a numeric crash-case key (the case "
                              "table's numeric columns: road_friction, restitution, "
                              "v1_speed_m_s, v2_heading_deg, ...; docs/validation.md)")

    def unit(self):
        return crash_unknown_unit(self.key)

    def allowed(self, si_values: np.ndarray) -> np.ndarray:
        unit = self.unit()
        listed = np.asarray(si_values, dtype=float) / to_si(1.0, unit.input, unit.si)
        return within_bounds(crash_key_field(self.key), listed)  # bounds: the listed unit


@dataclass(frozen=True)
class Prior:
    """One unknown: its Monte Carlo distribution, in the key's unit, truncated to its range."""

    sample: Sample
    text: str  # as the file gives it: "uniform(13,27)"

    @property
    def key(self) -> str:
        return self.sample.key

    @property
    def unit(self) -> str:
        """The key's SI unit."""
        return self.sample.unit().si

    @property
    def factor(self) -> float:
        """SI per unit of the key's listed unit (the units are linear)."""
        unit = self.sample.unit()
        return to_si(1.0, unit.input, unit.si)

    @property
    def listed_unit(self) -> str:
        """The key's listed unit (the prior's)."""
        return self.sample.unit().input

    def log_density(self, si: np.ndarray) -> np.ndarray:
        """log prior density of SI values up to a constant; -inf outside the key's range."""
        si = np.asarray(si, dtype=float)
        inside = self.sample.allowed(si)
        return np.where(inside, self.sample.log_density(si / self.factor), -np.inf)


@dataclass(frozen=True)
class SamplerSettings:
    """[sampler]: the defaults unless the file or the command line says otherwise."""

    seed: int = 1
    walkers: int = 16
    max_runs: int = 400_000  # forward runs at most; then the result is written, not converged
    moves: str = "de"
    block: int = 100  # steps between two commits of the store (and two convergence checks)
    rhat: float = 1.01  # converged: every unknown's R-hat below this ...
    ess: float = 400.0  # ... and its bulk and tail effective sample sizes above this


@dataclass(frozen=True)
class EvidenceFile:
    """A validated evidence file: the known keys, the priors and the evidence (SI)."""

    path: Path
    known: dict[str, Any]  # [scenario] as given, file keys resolved from the file's folder
    priors: tuple[Prior, ...]
    names: tuple[str, ...]  # the evidence metrics
    values: np.ndarray  # [SI]
    sigmas: np.ndarray  # [SI]
    sampler: SamplerSettings
    model: str = "pit"  # the forward model (MODELS)
    case_row: dict | None = None  # crash: the case table's row of case_id, [scenario] put in

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.priors]

    @property
    def metric_names(self) -> tuple[str, ...]:
        """The metrics the forward model reports, in its order (evidence is any of them)."""
        return METRIC_NAMES if self.model == "pit" else tuple(CRASH_METRICS)

    @property
    def wrapped(self) -> np.ndarray:
        """Which evidence items are compared on the circle (WRAPPED: rest headings)."""
        return np.array([name in WRAPPED for name in self.names])

    def scenario(self, si: np.ndarray | list[float]):
        """The validated scenario (a crash: the CrashCase) of the known keys and the unknowns
        at ``si``."""
        if self.model == "crash":
            listed = {p.key: from_si(float(v), p.sample.unit().input, p.sample.unit().si)
                      for p, v in zip(self.priors, si, strict=True)}
            return crash_case_from_row({**self.case_row, **listed}, shown_name(self.path))
        values = {key: InSI(float(v)) for key, v in zip(self.keys, si, strict=True)}
        return load_scenario(None, {**self.known, **values})

    def prior_draws(self, n: int, seed: int) -> np.ndarray:
        """(n, unknowns) SI draws of the priors (the Monte Carlo's, reproducible)."""
        drawn = draw_samples([p.sample for p in self.priors], n, seed)
        return np.column_stack([drawn[k] for k in self.keys])

    def log_prior(self, theta: np.ndarray) -> np.ndarray:
        """log prior of rows of SI unknowns, up to a constant."""
        return sum(p.log_density(theta[:, j]) for j, p in enumerate(self.priors))

    def spec(self) -> dict:
        """What the reconstruction is (a store is resumed only by the same one)."""
        return {"known": {k: str(v) for k, v in sorted(self.known.items())},
                "unknowns": {p.key: p.text for p in self.priors},
                "evidence": {n: [float(v), float(s)]
                             for n, v, s in zip(self.names, self.values, self.sigmas,
                                                strict=True)},
                "sampler": {"seed": self.sampler.seed, "walkers": self.sampler.walkers,
                            "moves": self.sampler.moves, "block": self.sampler.block},
                "files": self._files(),
                "model": model_fingerprint(),
                **({"forward": self.model} if self.model != "pit" else {})}

    def _files(self) -> dict[str, str]:
        if self.model == "crash":
            table = Path(self.known["case_table"])
            return {"case_table": hashlib.sha256(table.read_bytes()).hexdigest()}
        return input_files(self.scenario(self.medians()))

    def medians(self) -> np.ndarray:
        """The priors' medians (SI): where the known scenario is checked and packed."""
        return np.median(self.prior_draws(1001, 0), axis=0)


def load_evidence(path: str | Path, seed: int | None = None, max_runs: int | None = None
                  ) -> EvidenceFile:
    """Read and validate an evidence file; ``seed``, ``max_runs`` override its [sampler].
    Raises ConfigError with one line naming the table, the key and what is allowed."""
    path = Path(path)
    data = read_toml(path)
    where = shown_name(path)
    model = data.pop("model", "pit")
    if model not in MODELS:
        raise ConfigError(f"{where}: model = {model!r}: must be one of "
                          f"{', '.join(repr(m) for m in MODELS)}")
    for table in data:
        if table not in TABLES:
            raise ConfigError(f"{where}: unknown table [{table}]: the tables are "
                              f"{', '.join(f'[{t}]' for t in TABLES)}")
    for table in TABLES:
        if not isinstance(data.get(table, {}), dict):
            raise ConfigError(f"{where}: {table} must be a table [{table}]")
    case_row = None
    if model == "crash":
        known, case_row = _crash_case(dict(data.get("scenario", {})), path, where)
        metrics = tuple(CRASH_METRICS)
    else:
        known = resolve_file_keys(Scenario, dict(data.get("scenario", {})), path.parent)
        metrics = METRIC_NAMES
    priors = _priors(data.get("unknowns", {}), known, where, model)
    names, values, sigmas = _evidence(data.get("evidence", {}), where, metrics)
    settings = _sampler(data.get("sampler", {}), where, seed, max_runs)
    evidence = EvidenceFile(path, known, priors, names, values, sigmas, settings, model,
                            case_row)
    _check_scenario(evidence, where)
    return evidence


def _crash_case(known: dict, path: Path, where: str) -> tuple[dict, dict]:
    """[scenario] of a crash: case_table (a CSV as pitsim crash takes it, found from the
    evidence file's folder, else among the tables shipped with pitsim), case_id, and any
    other case-table column, which replaces the row's value. Returns (known, the row)."""
    label = f"{where} [scenario]"
    for key in CRASH_TABLE_KEYS:
        if not isinstance(known.get(key), str) or not known[key]:
            raise ConfigError(f"{label} {key}: missing; a crash reconstruction starts from a "
                              "case of a case table: case_table = \"staged_tests.csv\", "
                              "case_id = \"ricsac_1\"")
    table = path.parent / known["case_table"]
    if not table.is_file() and (SHIPPED_TABLES / known["case_table"]).is_file():
        table = SHIPPED_TABLES / known["case_table"]
    if not table.is_file():
        raise ConfigError(f"{label} case_table = {known['case_table']!r}: no such file (from "
                          f"the evidence file's folder, or one shipped with pitsim: "
                          f"{', '.join(sorted(p.name for p in SHIPPED_TABLES.glob('*.csv')))})")
    rows = {case_id: row for case_id, row, _, _ in read_crash_table(table)}
    if known["case_id"] not in rows:
        raise ConfigError(f"{label} case_id = {known['case_id']!r}: not a case of {table.name} "
                          f"(its cases: {', '.join(rows)})")
    row = {**rows[known["case_id"]],
           **{k: str(v) if isinstance(v, int | float) and not isinstance(v, bool) else v
              for k, v in known.items() if k not in CRASH_TABLE_KEYS}}
    return {**known, "case_table": str(table.resolve())}, row


def _priors(table: dict, known: dict, where: str, model: str = "pit") -> tuple[Prior, ...]:
    if not table:
        raise ConfigError(f"{where}: [unknowns] is empty: name at least one scenario key with "
                          "its prior, e.g. speed = \"uniform(13,27)\"")
    priors = []
    for key, text in table.items():
        label = f"{where} [unknowns]"
        if not isinstance(text, str):
            raise ConfigError(f"{label} {key} = {text!r}: a prior is a string, e.g. "
                              "\"uniform(13,27)\" or \"normal(0.8,0.1)\"")
        if key in known:
            raise ConfigError(f"{label} {key}: also given in [scenario]; a key is known or "
                              "unknown, not both")
        kind = CrashSample if model == "crash" else Sample
        sample = kind.parse(f"{key}={text}", where=label)
        prior = Prior(sample, text)
        field = crash_key_field(key) if model == "crash" else Scenario.model_fields[key]
        if sample.distribution in ("uniform", "triangular"):  # a bounded prior: inside
            ends = np.array([sample.parameters[0], sample.parameters[-1]]) * prior.factor
            if not sample.allowed(ends).all():
                raise ConfigError(f"{label} {key} = {text!r}: the prior reaches outside the "
                                  f"key's range ({bounds_text(field)})")
        try:  # an unbounded one is truncated to the range, as the Monte Carlo draws it
            draw_samples([sample], 1000, 0)
        except ConfigError:
            raise ConfigError(f"{label} {key} = {text!r}: the prior lies almost entirely "
                              f"outside the key's range ({bounds_text(field)})") from None
        priors.append(prior)
    return tuple(priors)


def _evidence(table: dict, where: str, metrics: tuple[str, ...] = METRIC_NAMES
              ) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    if not table:
        raise ConfigError(f"{where}: [evidence] is empty: give at least one metric, e.g. "
                          "first_contact_time_s = { value = 2.55, sigma = 0.05 }")
    values, sigmas = [], []
    for name, item in table.items():
        label = f"{where} [evidence] {name}"
        if name not in metrics:
            raise ConfigError(f"{label}: not a metric pitsim reports (the metrics"
                              + (" of a crash" if metrics != METRIC_NAMES else "")
                              + f": {', '.join(metrics)})")
        if not isinstance(item, dict) or set(item) != {"value", "sigma"}:
            raise ConfigError(f"{label}: expected {{ value = ..., sigma = ... }} in SI")
        value, sigma = item["value"], item["sigma"]
        for part, number in (("value", value), ("sigma", sigma)):
            if isinstance(number, bool) or not isinstance(number, int | float) \
                    or not math.isfinite(number):
                raise ConfigError(f"{label}: {part} = {number!r}: must be a finite number")
        if not sigma > 0:
            raise ConfigError(f"{label}: sigma = {sigma!r}: must be > 0")
        values.append(float(value))
        sigmas.append(float(sigma))
    return tuple(table), np.array(values), np.array(sigmas)


def _sampler(table: dict, where: str, seed: int | None, max_runs: int | None
             ) -> SamplerSettings:
    defaults = SamplerSettings()
    allowed = {"seed": (0, 2**63 - 1), "walkers": (8, 10_000), "max_runs": (1, 10**10),
               "block": (1, 100_000)}
    values: dict[str, Any] = {}
    given = {**table, **{k: v for k, v in (("seed", seed), ("max_runs", max_runs))
                         if v is not None}}
    for key, value in given.items():
        label = f"{where} [sampler] {key}" if key in table else f"--{key.replace('_', '-')}"
        if key == "moves":
            if value not in MOVES:
                raise ConfigError(f"{label} = {value!r}: must be one of {', '.join(MOVES)}")
        elif key in ("rhat", "ess"):
            lo, hi = (1.0, 2.0) if key == "rhat" else (10.0, 1e6)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not lo < value <= hi:
                raise ConfigError(f"{label} = {value!r}: must be a number > {lo:g} and "
                                  f"<= {hi:g}")
            value = float(value)
        elif key in allowed:
            lo, hi = allowed[key]
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ConfigError(f"{label} = {value!r}: must be an integer between {lo:,} "
                                  f"and {hi:,}")
        else:
            raise ConfigError(f"{label}: unknown setting (known: seed, walkers, max_runs, "
                              "moves, block, rhat, ess)")
        values[key] = value
    settings = SamplerSettings(**{**defaults.__dict__, **values})
    if settings.walkers % 2:
        raise ConfigError(f"{where} [sampler] walkers = {settings.walkers}: must be even "
                          "(emcee moves half the walkers at a time)")
    return settings


def _check_scenario(evidence: EvidenceFile, where: str) -> None:
    """The known keys alone, and with the unknowns at their priors' medians, make a valid
    scenario (a bad [scenario] key fails here with the scenario's own line)."""
    theta = evidence.medians()
    try:
        evidence.scenario(theta)
    except ConfigError as exc:
        medians = ", ".join(f"{k} = {v:.4g}" for k, v in zip(evidence.keys, theta, strict=True))
        first = str(exc).splitlines()[0].removeprefix("--set: ").removeprefix(f"{where}: ")
        raise ConfigError(f"{where} [scenario] with the unknowns at their priors' medians "
                          f"({medians}, SI): {first}") from None
