"""The public API of pitsim in one place: ``from pitsim.api import simulate, Scenario``.

This module sits above everything it names (the layers of ``pyproject.toml``): it re-exports
the public objects of the modules below and defines the entry points that need the
studies, `grid`, `monte_carlo` and `reconstruct`. Nothing in pitsim imports it; ``import
pitsim`` gives the same names, each loaded on first use from its defining module
(``pitsim/__init__.pyi``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from pitsim import storage
from pitsim.config import ConfigError, Scenario, Vehicle, load_scenario, load_vehicle
from pitsim.metrics import Metrics
from pitsim.results import BatchResult, Contact, StudyResult, open_study
from pitsim.simulation import Result, SimulationError, Track, simulate, simulate_batch
from pitsim.studies.grid import Axis, run_grid
from pitsim.studies.montecarlo import Sample, run_montecarlo
from pitsim.studies.reconstruct.run import reconstruct as run_reconstruction

__all__ = ["BatchResult", "ConfigError", "Contact", "Metrics", "Result", "Scenario",
           "SimulationError", "StudyResult", "Track", "Vehicle", "grid", "load_scenario",
           "load_vehicle", "monte_carlo", "open_study", "reconstruct", "simulate",
           "simulate_batch"]


def grid(vary: dict[str, list], fixed: dict[str, Any] | None = None,
         out: str | Path = "pitsim-study", progress: bool = False,
         storage_options: dict[str, Any] | None = None) -> StudyResult:
    """Run (or resume) a grid study, as ``pitsim study grid`` does.

    Parameters
    ----------
    vary : dict
        One to three scenario keys and their values, ``{"lateral_clearance": [0.2, 0.8],
        "steering_rate": ["180 deg/s", "340 deg/s"]}``: a bare number in the key's listed
        unit (``pitsim run --help``), a string with its own unit.
    fixed : dict, optional
        Other scenario keys, as ``--set`` gives them.
    out : str or pathlib.Path, optional
        The study folder (a rerun reuses its finished cases), or an fsspec URL on object
        storage (``s3://bucket/prefix``; the cases then run on a local dask cluster).
    progress : bool, optional
        Show a progress bar.
    storage_options : dict, optional
        Options of the object storage of an ``out`` URL (``{"endpoint_url": ...}``), as
        ``--storage-option`` gives them; credentials otherwise come from the environment.

    Returns
    -------
    StudyResult
        The grid: dimensions the varied keys (SI coordinates).

    Raises
    ------
    ConfigError
        For an unknown key or a value out of range.
    """
    axes = [Axis(key, tuple(values)) for key, values in vary.items()]
    where = storage.location(out, storage_options)
    run_grid(axes, dict(fixed or {}), where, progress=progress)
    return open_study(where)


def monte_carlo(sample: dict[str, str], n: int, seed: int = 1,
                fixed: dict[str, Any] | None = None, out: str | Path = "pitsim-mc",
                workers: int = 2, chunk: int = 1000, resume: bool = False,
                progress: bool = False,
                storage_options: dict[str, Any] | None = None) -> StudyResult:
    """Run (or resume) a Monte Carlo study on a local dask cluster.

    As ``pitsim study montecarlo`` does.

    Parameters
    ----------
    sample : dict
        Sampled scenario keys and their distributions in the key's unit, ``{"restitution":
        "uniform(0.1,0.6)", "road_friction": "normal(0.8,0.1)"}``.
    n : int
        Number of cases.
    seed : int, optional
        Seed of the one generator all samples are drawn from.
    fixed : dict, optional
        Other scenario keys, as ``--set`` gives them.
    out : str or pathlib.Path, optional
        The study folder, or an fsspec URL on object storage (``s3://bucket/prefix``).
    workers : int, optional
        Processes of the local cluster.
    chunk : int, optional
        Cases per dask task.
    resume : bool, optional
        Continue an interrupted study in ``out``.
    progress : bool, optional
        Show a progress bar.
    storage_options : dict, optional
        Options of the object storage of an ``out`` URL (``{"endpoint_url": ...}``), as
        ``--storage-option`` gives them; credentials otherwise come from the environment.

    Returns
    -------
    StudyResult
        The cases along ``case``, the sampled keys (SI) as coordinates.

    Raises
    ------
    ConfigError
        For a bad distribution, key or value, or an existing study without ``resume``.

    Notes
    -----
    The cluster's workers are new processes that import the calling script: in a script, call
    this under ``if __name__ == "__main__":`` (a notebook needs nothing).
    """
    samples = [Sample.parse(f"{key}={spec}") for key, spec in sample.items()]
    where = storage.location(out, storage_options)
    run_montecarlo(samples, n, seed, where, dict(fixed or {}), chunk=chunk, resume=resume,
                   progress=progress, workers=workers)
    return open_study(where)


def reconstruct(evidence_file: str | Path, out: str | Path = "pitsim-recon", *,
                resume: bool = False, fresh: bool = False, seed: int | None = None,
                max_runs: int | None = None, workers: int | None = None,
                scheduler: str | None = None, include_invalid: bool = False,
                progress: bool = False) -> dict:
    """Reconstruct the unknowns of an evidence file, as ``pitsim reconstruct`` does.

    The posterior of the unknown scenario keys (or crash-case keys, ``model = "crash"``)
    given what was found (docs/reconstruction.md), sampled with emcee over the batch engine
    until converged or ``max_runs`` forward runs; writes ``out``/reconstruction.json,
    corner.png, best_fit.png, the best fit's scenario and samples.zarr.

    Parameters
    ----------
    evidence_file : str or pathlib.Path
        The evidence file: ``[scenario]`` (the known keys), ``[unknowns]`` (key = prior),
        ``[evidence]`` (metric = ``{ value, sigma }``, SI), optional ``[sampler]``.
    out : str or pathlib.Path, optional
        The output folder (local).
    resume : bool, optional
        Continue the reconstruction in ``out`` (after a Ctrl-C, or with a larger
        ``max_runs``).
    fresh : bool, optional
        Discard the reconstruction in ``out`` and start afresh.
    seed : int, optional
        Random seed (default: the file's ``[sampler] seed``, else 1).
    max_runs : int, optional
        Stop after about this many forward runs, converged or not (default: ``[sampler]
        max_runs``, else 400,000).
    workers : int, optional
        Run the forward runs on a local dask cluster of this many processes (default: all
        cores of this process).
    scheduler : str, optional
        Run them on a running dask scheduler, ``tcp://HOST:PORT``.
    include_invalid : bool, optional
        Let runs whose physics is not valid count (default: likelihood 0).
    progress : bool, optional
        Print one line per block of steps (runs, R-hat, ESS) to standard error.

    Returns
    -------
    dict
        The content of reconstruction.json: ``"status"`` ("converged" or "not converged"),
        per unknown its median, ``ci90`` and ``ci50`` in SI, the evidence against the best
        fit, the diagnostics and the warnings.

    Raises
    ------
    ConfigError
        For a bad evidence file or option (one line naming the table, key and range).
    RuntimeError
        When no prior draw gives a run that counts (the command's exit code 3).

    Examples
    --------
    >>> import pitsim
    >>> made = pitsim.reconstruct("examples/reconstruct_pit.toml", out="recon")  # doctest: +SKIP
    >>> made["status"], made["unknowns"]["speed"]["ci90"]  # doctest: +SKIP
    ('converged', [17.99..., 21.94...])
    """
    def show(p: dict) -> None:
        print(f"steps {p['steps']}, runs {p['runs']:,} of {p['max_runs']:,}, R-hat "
              f"{p['rhat']:.3f}, ESS {p['ess']:.0f}, {p['seconds']:.1f} s", file=sys.stderr)

    made = run_reconstruction(evidence_file, out, resume=resume, fresh=fresh, seed=seed,
                              max_runs=max_runs, workers=workers, scheduler=scheduler,
                              include_invalid=include_invalid,
                              progress=show if progress else None)
    return made.summary
