"""Finished studies for the app: a grid (``pitsim study grid``) or a Monte Carlo
(``pitsim study montecarlo``) folder, read as a table of cases whose scenario can be loaded
into the live view.

A case's scenario is rebuilt from the study's own records so that the live run is the study's
case: a grid's SI coordinates and a Monte Carlo case's SI inputs are passed with their SI unit
(exact, as the study's case runner takes them: pitsim.studies.store.case_scenario).

zarr and xarray are imported when a study is opened, not with the app's page.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pitsim.config import ConfigError, Scenario, parse_assignment, unit_of
from pitsim.metrics import Metrics
from pitsim.results import display_unit, status_text

__all__ = ["MAX_ROWS", "METRIC_NAMES", "RESULTS", "SHOWN", "Study", "open_study",
           "study_folders"]


RESULTS = "results.zarr"
METRIC_NAMES = tuple(Metrics.__dataclass_fields__)

# (metric, label, factor from SI) shown in the table and as histograms
SHOWN = (("yaw_rate_index_rad_s", "yaw-rate index [deg/s]", math.degrees(1.0)),
         ("peak_yaw_rate_rad_s", "peak |yaw rate| [deg/s]", math.degrees(1.0)),
         ("peak_j_m_s", "peak J [m/s]", 1.0),
         ("heading_change_rad", "heading change at the end [deg]", math.degrees(1.0)))
MAX_ROWS = 100_000  # cases listed in the table (a larger study lists its first ones)


def study_folders(folder: Path | None) -> list[Path]:
    """The folder and its subfolders (two levels) that hold a finished study, each inside
    the folder also with symlinks followed."""
    if folder is None:
        return []
    folder = folder.resolve()
    found = [p.parent for p in [folder / RESULTS, *folder.glob(f"*/{RESULTS}"),
                                *folder.glob(f"*/*/{RESULTS}")]
             if p.is_dir() and p.resolve().is_relative_to(folder)]  # no symlink out of it
    return sorted(set(found))


@dataclass
class Study:
    """A finished study: its kind, varied keys, and a row of inputs and metrics per case."""

    path: Path
    kind: str  # "grid" or "montecarlo"
    keys: list[str]  # varied or sampled keys
    inputs: dict[str, np.ndarray]  # per key: display values (input unit) or choice names
    metrics: dict[str, np.ndarray]  # per metric: SI values, NaN without result
    error: np.ndarray  # why a case has no result ("" if it has one)
    base: dict  # the study's --set overrides
    statistics: dict | None  # statistics.json of a Monte Carlo study
    _overrides: list  # per case: the varied keys' values as the study passed them

    @property
    def n(self) -> int:
        return len(self.error)

    def case_overrides(self, case: int) -> dict:
        """The overrides (``--set``) that reproduce case ``case`` of the study."""
        if not 0 <= case < self.n:
            raise ConfigError(f"case {case}: the study has cases 0 to {self.n - 1}")
        return {**self.base, **self._overrides[case]}

    def spin_out_probability(self, kx: str, ky: str, bins: int = 12):
        """Share of the cases that spin out per cell of two keys: (x cells, y cells, P), the
        cells of a key being its values (a grid's, or the names of a choice) or the edges of
        ``bins`` equal bins of a Monte Carlo's numeric samples."""
        ok = ~np.isnan(self.metrics["spin_out"])
        spin = self.metrics["spin_out"][ok]
        (xv, xi), (yv, yi) = (self._cells(k, ok, bins) for k in (kx, ky))
        shape = (len(xv) - 1 if self.binned(kx) else len(xv),
                 len(yv) - 1 if self.binned(ky) else len(yv))
        hits = np.zeros(shape)
        count = np.zeros(shape)
        np.add.at(hits, (xi, yi), spin)
        np.add.at(count, (xi, yi), 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return xv, yv, np.where(count > 0, hits / count, np.nan)

    def binned(self, key: str) -> bool:
        """Whether the risk map bins the key (a Monte Carlo's numeric samples)."""
        return self.kind == "montecarlo" and self.inputs[key].dtype.kind in "fi"

    def _cells(self, key: str, ok: np.ndarray, bins: int):
        """(cells, the cell of each case in ``ok``): the key's values, or the edges of equal
        bins (the last one closed) where it is binned."""
        values = self.inputs[key][ok]
        if not self.binned(key):
            return np.unique(values, return_inverse=True)
        edges = np.linspace(values.min(), values.max(), bins + 1)
        return edges, np.clip(np.searchsorted(edges, values, side="right") - 1, 0, bins - 1)

def _si_string(key: str, value):
    """A key's SI value as an exact override: the float with its SI unit."""
    unit = unit_of(Scenario.model_fields[key]) if key in Scenario.model_fields else None
    if unit is None or not isinstance(value, float):
        return value
    return value if unit.input == unit.si else f"{value!r} {unit.si}"


def _display(key: str, values: np.ndarray) -> np.ndarray:
    """A key's SI values in the unit shown in the table (names as they are)."""
    if key not in Scenario.model_fields or values.dtype.kind not in "fi":
        return values
    return values * display_unit(key)[1]


def open_study(path: Path) -> Study:
    """Read a finished grid or Monte Carlo folder (raises ConfigError if it is neither)."""
    import zarr

    store = Path(path) / RESULTS
    if not store.is_dir():
        raise ConfigError(f"{path}: no {RESULTS} (not a finished pitsim study folder)")
    try:
        group = zarr.open_group(str(store), mode="r")
        attrs = dict(group.attrs)
    except Exception as exc:  # zarr raises several kinds for a damaged store
        raise ConfigError(f"{store}: cannot be read ({exc})") from None
    if "spec" in attrs:
        return _montecarlo(Path(path), group, attrs)
    if attrs.get("title") == "pitsim grid study":
        return _grid(Path(path), store)
    raise ConfigError(f"{store}: neither a grid nor a Monte Carlo study")


def _grid(path: Path, store: Path) -> Study:
    import xarray as xr

    with xr.open_zarr(store) as ds:
        ds = ds.load()
    keys = [str(d) for d in ds["error"].dims]
    base = json.loads(ds.attrs.get("base_overrides", "{}"))
    cases = list(itertools.product(*(range(ds.sizes[k]) for k in keys)))
    inputs = {k: _display(k, np.array([ds[k].values[c[d]] for c in cases]))
              for d, k in enumerate(keys)}
    metrics = {name: np.array([float(ds[name].values[c]) for c in cases])
               for name in METRIC_NAMES}
    error = np.array([str(ds["error"].values[c]) for c in cases])
    overrides = [{k: _si_string(k, ds[k].values[c[d]].item()) for d, k in enumerate(keys)}
                 for c in cases]
    return Study(path, "grid", keys, inputs, metrics, error, base, None, overrides)


def _montecarlo(path: Path, group, attrs) -> Study:
    spec = json.loads(attrs["spec"])
    keys = json.loads(attrs["keys"])
    choices = json.loads(attrs["choices"])
    base = dict(parse_assignment(f"{k}={v}") for k, v in spec["base"].items())
    status = group["status"][:MAX_ROWS]
    finished = status >= 0
    raw = {k: group[f"input_{k}"][:MAX_ROWS] for k in keys}
    inputs, overrides = {}, [{} for _ in status]
    for key in keys:
        if key in choices:
            names = np.array(choices[key])[raw[key].astype(int)]
            inputs[key] = names
            for i, name in enumerate(names):
                overrides[i][key] = str(name)
        else:
            inputs[key] = _display(key, raw[key])
            for i, value in enumerate(raw[key]):
                overrides[i][key] = _si_string(key, float(value))
    metrics = {}
    for name in METRIC_NAMES:
        values = group[name][:MAX_ROWS].astype(float)
        values[status != 0] = np.nan
        metrics[name] = values
    error = np.array(["not run" if not finished[i] else status_text(int(status[i]))
                      for i in range(len(status))])
    stats_path = path / "statistics.json"
    statistics = json.loads(stats_path.read_text()) if stats_path.is_file() else None
    return Study(path, "montecarlo", keys, inputs, metrics, error, base, statistics, overrides)
