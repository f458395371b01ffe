"""Monte Carlo studies: sampled scenario keys, the cases run as dask tasks into a case store
(`pitsim.studies.store`, `pitsim.studies.cluster`), and the statistics and plots of the
finished cases.

The samples of all N cases are drawn up front from one seeded generator and stored in SI, so a
study is reproducible from its seed whatever the chunking, the cluster or the interruptions,
and each case runs with exactly the stored values. Cases run in chunks, one dask task per
chunk, each on the compiled batch path; every task writes its chunk's region of the store and
then marks the chunk done. An interrupted study (Ctrl-C, a killed client) resumes from the
chunks not yet marked; a killed worker's task is rerun by dask and rewrites the same region,
so no case is lost or duplicated.

matplotlib is imported by the plots alone (it takes about 0.3 s and a backend).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import annotated_types
import numpy as np

from pitsim import storage
from pitsim.config import ConfigError, Scenario, load_scenario, unit_of
from pitsim.metrics import invalid_reasons
from pitsim.results import STATUS_TEXT, display_unit, open_study
from pitsim.simulation import simulate
from pitsim.studies.cluster import MAX_CASES, check_cluster_options, run_store
from pitsim.studies.store import (
    METRICS,
    case_scenario,
    input_files,
    model_fingerprint,
    open_store,
    store_cases,
)
from pitsim.tables import save_figure_atomic, write_json, write_table
from pitsim.units import to_si

__all__ = ["STORE", "MonteCarloOutput", "Sample", "StoreArrays", "allowed_values", "counted_cases",
           "draw_samples", "montecarlo_study", "plot_montecarlo", "run_montecarlo",
           "statistics", "wilson_interval", "within_bounds", "write_case_timeseries"]

STORE = "results.zarr"
_DISTRIBUTION = re.compile(r"^\s*(\w+)\s*\(([^)]*)\)\s*$")
_PARAMETERS = {"uniform": 2, "normal": 2, "lognormal": 2, "triangular": 3}


@dataclass(frozen=True)
class Sample:
    """One sampled scenario key: ``key=uniform(a,b)``, ``normal(mean,sd)``,
    ``lognormal(mu,sigma)`` (of the log) or ``triangular(low,mode,high)``, in the key's unit."""

    key: str
    distribution: str
    parameters: tuple[float, ...]

    @classmethod
    def parse(cls, text: str, where: str = "--sample") -> Sample:
        """``KEY=DIST(...)``; ``where`` starts each error line (the option, or a file's table)."""
        key, _, spec = text.partition("=")
        key = key.strip()
        cls.check_key(key, where)
        match = _DISTRIBUTION.match(spec)
        if not match or match.group(1) not in _PARAMETERS:
            raise ConfigError(f"{where} {text!r}: expected KEY=uniform(a,b), normal(mean,sd), "
                              "lognormal(mu,sigma) or triangular(low,mode,high)")
        name = match.group(1)
        try:
            parameters = tuple(float(p) for p in match.group(2).split(","))
        except ValueError:
            raise ConfigError(f"{where} {text!r}: the parameters must be numbers") from None
        if len(parameters) != _PARAMETERS[name]:
            raise ConfigError(f"{where} {text!r}: {name} takes {_PARAMETERS[name]} numbers")
        if not all(math.isfinite(p) for p in parameters):
            raise ConfigError(f"{where} {text!r}: the parameters must be finite numbers")
        if name == "uniform" and not parameters[0] < parameters[1]:
            raise ConfigError(f"{where} {text!r}: uniform(a,b) needs a < b")
        if name in ("normal", "lognormal") and parameters[1] <= 0:
            raise ConfigError(f"{where} {text!r}: the spread must be > 0")
        if name == "lognormal" and abs(parameters[0]) + 10 * parameters[1] > 700:
            raise ConfigError(f"{where} {text!r}: exp(mu + 10 sigma) overflows a float; "
                              "mu and sigma are of the logarithm of the value")
        if name == "triangular" and not (parameters[0] <= parameters[1] <= parameters[2]
                                         and parameters[0] < parameters[2]):
            raise ConfigError(f"{where} {text!r}: triangular needs low <= mode <= high and "
                              "low < high")
        if name in ("uniform", "triangular") and parameters[-1] - parameters[0] > 1e300:
            raise ConfigError(f"{where} {text!r}: the range is too wide for a float")
        return cls(key, name, parameters)

    @classmethod
    def check_key(cls, key: str, where: str) -> None:
        """Raise ConfigError unless ``key`` is a numeric scenario key."""
        if key not in Scenario.model_fields or unit_of(Scenario.model_fields[key]) is None:
            raise ConfigError(f"{where} {key}: not a numeric scenario key "
                              "(pitsim run --help lists the keys)")

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n values in the key's input unit."""
        p = self.parameters
        if self.distribution == "uniform":
            return rng.uniform(p[0], p[1], n)
        if self.distribution == "normal":
            return rng.normal(p[0], p[1], n)
        if self.distribution == "lognormal":
            return rng.lognormal(p[0], p[1], n)
        return rng.triangular(p[0], p[1], p[2], n)

    def unit(self):
        return unit_of(Scenario.model_fields[self.key])

    def allowed(self, si_values: np.ndarray) -> np.ndarray:
        """Which SI values the key accepts (its validated range)."""
        return allowed_values(self.key, si_values)

    def log_density(self, x: np.ndarray) -> np.ndarray:
        """The log of the density at x (in the key's unit) up to a constant, -inf where the
        density is 0; numpy only, cheap enough for every step of a sampler."""
        p = self.parameters
        x = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.distribution == "uniform":
                out = np.where((x >= p[0]) & (x <= p[1]), 0.0, -np.inf)
            elif self.distribution == "normal":
                out = -0.5 * ((x - p[0]) / p[1]) ** 2
            elif self.distribution == "lognormal":
                positive = np.where(x > 0, x, 1.0)
                out = np.where(x > 0, -np.log(positive)
                               - 0.5 * ((np.log(positive) - p[0]) / p[1]) ** 2, -np.inf)
            else:  # triangular: rising from low to the mode, falling to high
                low, mode, high = p
                rising = (x - low) / (mode - low) if mode > low else np.ones_like(x)
                falling = (high - x) / (high - mode) if high > mode else np.ones_like(x)
                density = np.where(x < mode, rising, falling)
                inside = (x >= low) & (x <= high) & (density > 0)
                out = np.where(inside, np.log(np.where(inside, density, 1.0)), -np.inf)
        return np.where(np.isnan(x), -np.inf, out)


def allowed_values(key: str, si_values: np.ndarray) -> np.ndarray:
    """Which SI values the scenario key accepts (its validated range)."""
    return within_bounds(Scenario.model_fields[key], si_values)


def within_bounds(field, values: np.ndarray) -> np.ndarray:
    """Which values (finite, in the unit the field's bounds are in) a pydantic field's
    bounds (gt, ge, lt, le) accept."""
    ok = np.isfinite(values)
    for item in field.metadata:
        if isinstance(item, annotated_types.Gt):
            ok &= values > item.gt
        elif isinstance(item, annotated_types.Ge):
            ok &= values >= item.ge
        elif isinstance(item, annotated_types.Lt):
            ok &= values < item.lt
        elif isinstance(item, annotated_types.Le):
            ok &= values <= item.le
    return ok


def draw_samples(samples: list[Sample], n: int, seed: int) -> dict[str, np.ndarray]:
    """SI values of every sampled key for n cases, reproducible from the seed. Values outside
    a key's valid range are redrawn (the distributions are truncated to it)."""
    rng = np.random.default_rng(seed)
    out = {}
    for sample in samples:
        unit = sample.unit()
        factor = to_si(1.0, unit.input, unit.si)
        values = sample.draw(rng, n) * factor
        for _ in range(1000):
            bad = ~sample.allowed(values)
            if not bad.any():
                break
            values[bad] = sample.draw(rng, int(bad.sum())) * factor
        else:
            raise ConfigError(f"--sample {sample.key}: the distribution lies almost entirely "
                              "outside the key's valid range")
        out[sample.key] = values
    return out


def _spec(samples, base, n, seed, chunk):
    """What makes a Monte Carlo study: a store is resumed only by the study with this spec
    (the content of every file its cases read included)."""
    return {"samples": [[s.key, s.distribution, list(s.parameters)] for s in samples],
            "base": {k: str(v) for k, v in sorted(base.items())}, "n": n, "seed": seed,
            "chunk": chunk, "files": input_files(load_scenario(None, base)),
            "model": model_fingerprint()}


def run_montecarlo(samples: list[Sample], n: int, seed: int, out,
                   base: dict | None = None, chunk: int = 1000, scheduler: str | None = None,
                   resume: bool = False, progress: bool = True, workers: int = 2,
                   fresh: bool = False):
    """Run (or resume) a Monte Carlo study; returns the store: a Path for a local ``out``,
    a `pitsim.storage.Location` for one on object storage (``out`` a folder, an fsspec URL
    or a Location). ``scheduler``: the address of a running dask scheduler
    (tcp://HOST:PORT); None starts a local cluster of ``workers`` processes. ``fresh``
    discards an existing store in ``out`` first."""
    if not 1 <= n <= MAX_CASES:
        raise ConfigError(f"--n {n}: must be between 1 and {MAX_CASES:,}")
    if not 0 <= seed < 2**63:
        raise ConfigError(f"--seed {seed}: must be between 0 and 2^63 - 1")
    check_cluster_options(workers, chunk, scheduler)
    keys = [s.key for s in samples]
    for key in keys:
        if keys.count(key) > 1:
            raise ConfigError(f"--sample {key}: sampled twice; give each key one distribution")
    out = storage.location(out)
    base = dict(base or {})
    if set(base) & set(keys):
        raise ConfigError(f"a key is both sampled and set: {sorted(set(base) & set(keys))}")
    load_scenario(None, base)  # a bad --set fails here, before anything runs
    store = out / STORE
    with storage.study_lock(out):
        open_store(store, _spec(samples, base, n, seed, chunk),
                   lambda: (draw_samples(samples, n, seed), {}), chunk, resume, fresh)
        run_store(store, base, chunk, scheduler, progress, workers)
    return store.path if store.is_local else store


@dataclass(frozen=True)
class MonteCarloOutput:
    """What `montecarlo_study` made: the case store, the statistics and the files written."""

    store: Path | storage.Location  # the case store (a Location on object storage)
    statistics: dict  # the content of statistics.json
    plots: list[Path]  # the histograms and the risk map (none when no case counts)
    timeseries: list[Path]  # the time series of the cases asked for that have a result


def montecarlo_study(samples: list[Sample], n: int, seed: int, out, base: dict | None = None,
                     *, chunk: int = 1000, scheduler: str | None = None, resume: bool = False,
                     fresh: bool = False, workers: int = 2, progress: bool = True,
                     j_threshold: float = 15.0, risk_keys: tuple[str, ...] | None = None,
                     include_invalid: bool = False, timeseries: int = 0,
                     table_format: str = "csv") -> MonteCarloOutput:
    """Run (or resume) a Monte Carlo study and write its folder ``out``, as ``pitsim study
    montecarlo`` does: the case store results.zarr (`run_montecarlo`), results.csv (or
    .parquet), statistics.json (`statistics`, P(peak J > ``j_threshold``) among them), the
    histograms and the risk map over ``risk_keys`` (two sampled keys; None: the first two)
    and the time series of the first ``timeseries`` cases. Every option is checked before
    any case runs. On object storage the small files are written locally and uploaded
    (`pitsim.storage.local_folder`); a ``resume`` of a finished store writes them again."""
    keys = [s.key for s in samples]
    if risk_keys is None:
        risk_keys = tuple(keys[:2]) if len(keys) >= 2 else None
    elif len(risk_keys) != 2 or not set(risk_keys) <= set(keys):
        raise ConfigError(f"--risk-map {','.join(risk_keys)!r}: name two of the sampled keys "
                          f"({', '.join(keys)})")
    if not math.isfinite(j_threshold):
        raise ConfigError(f"--j-threshold {j_threshold}: must be a finite speed in m/s")
    if timeseries < 0:
        raise ConfigError(f"--timeseries {timeseries}: must be 0 or more cases")
    where = storage.location(out)
    store = run_montecarlo(samples, n, seed, where, base, chunk, scheduler, resume,
                           progress=progress, workers=workers, fresh=fresh)
    arrays = StoreArrays(store)  # read once for the statistics and the plots
    stats = statistics(arrays, j_threshold, include_invalid)
    with storage.local_folder(where) as folder:
        write_json(folder / "statistics.json", stats)
        write_table(open_study(where).to_xarray(), folder / "results", table_format)
        plots = plot_montecarlo(arrays, folder, risk_keys, include_invalid=include_invalid)
        written = write_case_timeseries(store, dict(base or {}), timeseries, folder,
                                        table_format) if timeseries > 0 else []
    return MonteCarloOutput(store, stats, plots, written)


# --- statistics and plots ----------------------------------------------------------------

def wilson_interval(successes: int, trials: int, z: float = 1.959964
                    ) -> tuple[float, float] | tuple[None, None]:
    """95 % Wilson score interval of a binomial proportion (Wilson, JASA 22, 1927); (None,
    None) without trials (JSON null: there is no estimate)."""
    if trials == 0:
        return (None, None)
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) \
        / (1 + z * z / trials)
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends, where
    high = 1.0 if successes == trials else min(1.0, centre + half)  # rounding leaves 1e-19
    return (low, high)


class StoreArrays:
    """The arrays of a finished case store, each read once and kept in memory: the
    statistics and the plots read the same ones, and a read of 10^5 cases costs Zarr about
    50 ms an array (a chunk file per 1000 cases)."""

    def __init__(self, store):
        self._group = storage.open_group(store, mode="r")
        self._read: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._read:
            self._read[name] = self._group[name][:]
        return self._read[name]


def _arrays(store) -> StoreArrays:
    return store if isinstance(store, StoreArrays) else StoreArrays(store)


def counted_cases(group, include_invalid: bool = False) -> np.ndarray:
    """Which cases of a case store enter the statistics: those that succeeded and, unless
    ``include_invalid``, whose physics is valid (metrics.Metrics.validity == 0)."""
    ok = group["status"][:] == 0
    if not include_invalid:
        ok &= group["validity"][:] == 0
    return ok


def statistics(store, j_threshold: float, include_invalid: bool = False) -> dict:
    """Distribution of every metric, the probability of spin-out, of two-wheel lift and of J
    above a threshold [m/s], with 95 % confidence intervals, over the finished cases whose
    physics is valid (all that succeeded with ``include_invalid``). Without any counted case
    the estimates are None (null in JSON)."""
    if not math.isfinite(j_threshold):
        raise ConfigError(f"--j-threshold {j_threshold}: must be a finite number of m/s")
    group = _arrays(store)
    status = group["status"][:]
    succeeded = status == 0
    validity = group["validity"][:]
    invalid = succeeded & (validity != 0)
    reasons: dict[str, int] = {}
    for mask in validity[invalid]:
        for reason in invalid_reasons(int(mask)).split("; "):
            reasons[reason] = reasons.get(reason, 0) + 1
    failed_reasons: dict[str, int] = {}
    for code in status[status > 0]:
        why = STATUS_TEXT.get(int(code), f"status {int(code)}")
        failed_reasons[why] = failed_reasons.get(why, 0) + 1
    ok = counted_cases(group, include_invalid)
    n_ok = int(ok.sum())
    result = {"cases": int(len(status)), "finished": int((status >= 0).sum()),
              "succeeded": int(succeeded.sum()), "failed": int((status > 0).sum()),
              "failed_reasons": failed_reasons,
              "invalid": int(invalid.sum()), "invalid_reasons": reasons,
              "include_invalid": include_invalid, "counted": n_ok,
              "counted_cases": ("every case that succeeded, valid physics or not"
                                if include_invalid else
                                "the cases that succeeded with valid physics (README, "
                                "'What valid means'); --include-invalid counts the others"),
              "metrics": {}}
    for name in METRICS:
        values = group[name][:][ok]
        if not len(values):
            continue
        q = np.percentile(values, [5, 25, 50, 75, 95])
        result["metrics"][name] = {
            "mean": float(values.mean()), "std": float(values.std(ddof=1)) if n_ok > 1 else 0.0,
            "min": float(values.min()), "p5": float(q[0]), "p25": float(q[1]),
            "median": float(q[2]), "p75": float(q[3]), "p95": float(q[4]),
            "max": float(values.max())}
    for flag in ("spin_out", "wheel_lift"):
        count = int(group[flag][:][ok].sum())
        result[f"p_{flag}"] = {"estimate": count / n_ok if n_ok else None,
                               "ci95": wilson_interval(count, n_ok)}
    above = int((group["peak_j_m_s"][:][ok] > j_threshold).sum())
    result["p_peak_j_above"] = {"threshold_m_s": j_threshold,
                                "estimate": above / n_ok if n_ok else None,
                                "ci95": wilson_interval(above, n_ok)}
    return result


def plot_montecarlo(store, out: str | Path, risk_keys: tuple[str, str] | None,
                    bins: int = 12, include_invalid: bool = False) -> list[Path]:
    """Histograms of the main metrics and a risk map (probability of spin-out) over two
    sampled inputs, of the counted cases (``counted_cases``); none when no case counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    group = _arrays(store)
    ok = counted_cases(group, include_invalid)
    out = Path(out)
    paths = []
    if not ok.any():
        return paths
    shown = (("yaw_rate_index_rad_s", "yaw-rate index [deg/s]", math.degrees(1.0)),
             ("peak_yaw_rate_rad_s", "peak |yaw rate| [deg/s]", math.degrees(1.0)),
             ("peak_j_m_s", "peak J [m/s]", 1.0),
             ("heading_change_rad", "heading change at the end [deg]", math.degrees(1.0)))
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), layout="constrained")
    for ax, (name, label, scale) in zip(axes.flat, shown, strict=True):
        values = group[name][:][ok] * scale
        ax.hist(values, bins=60, color="#4c72b0", alpha=0.85)
        ax.set_xlabel(label)
        ax.set_ylabel("cases")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Monte Carlo: {int(ok.sum())} cases"
                 + (" (invalid physics included)" if include_invalid else
                    " with valid physics"), fontsize=11)
    for suffix in ("png", "svg"):
        paths.append(save_figure_atomic(fig, out / f"histograms.{suffix}", dpi=120))
    plt.close(fig)
    if risk_keys:
        kx, ky = risk_keys
        (x_unit, x_factor), (y_unit, y_factor) = display_unit(kx), display_unit(ky)
        x = group[f"input_{kx}"][:][ok] * x_factor
        y = group[f"input_{ky}"][:][ok] * y_factor
        spin = group["spin_out"][:][ok]
        ex = np.linspace(x.min(), x.max(), bins + 1)
        ey = np.linspace(y.min(), y.max(), bins + 1)
        count, _, _ = np.histogram2d(x, y, [ex, ey])
        hits, _, _ = np.histogram2d(x, y, [ex, ey], weights=spin)
        with np.errstate(invalid="ignore", divide="ignore"):
            probability = np.where(count > 0, hits / count, np.nan)
        fig, ax = plt.subplots(figsize=(7, 5.5), layout="constrained")
        mesh = ax.pcolormesh(ex, ey, probability.T, cmap="magma_r", vmin=0, vmax=1)
        fig.colorbar(mesh, ax=ax, label="probability of spin-out")
        ax.set_xlabel(f"{kx} [{x_unit or '-'}]")
        ax.set_ylabel(f"{ky} [{y_unit or '-'}]")
        ax.set_title("Risk map: share of cases that spin out, per bin", fontsize=10)
        for suffix in ("png", "svg"):
            paths.append(save_figure_atomic(fig, out / f"risk_map.{suffix}", dpi=120))
        plt.close(fig)
    return paths


def write_case_timeseries(store, base: dict, count: int, out: str | Path,
                          table_format: str = "csv") -> list[Path]:
    """Full time series of the first ``count`` cases of a case store, re-simulated one by one
    (the Monte Carlo itself keeps only metrics): ``out/timeseries/case_NNNNNN.csv``; cases
    without a result are skipped."""
    group = storage.open_group(store, mode="r")
    folder = Path(out) / "timeseries"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    status = group["status"][:]
    count = min(count, len(status))
    for i, values in enumerate(store_cases(group, 0, count)):
        if status[i] != 0:
            continue  # a case without a result has no time series: its status says why
        columns = simulate(case_scenario(base, values)).timeseries()
        path = write_table(columns, folder / f"case_{i:06d}", table_format)
        paths.append(path)
    return paths
