"""One reconstruction from its evidence file to its outputs: validate everything, sample (or
resume), then write the report. Nothing is written before the evidence file, the options and
the output folder are known to be good."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pitsim import storage
from pitsim.config import ConfigError
from pitsim.studies.cluster import check_cluster_options, dask_client
from pitsim.studies.reconstruct.evidence import load_evidence
from pitsim.studies.reconstruct.forward import (
    CrashForward,
    DaskForward,
    ManeuverForward,
    forward_model,
)
from pitsim.studies.reconstruct.posterior import Posterior
from pitsim.studies.reconstruct.report import REPORT, summarize, write_outputs
from pitsim.studies.reconstruct.sampler import STORE, sample

__all__ = ["Reconstruction", "reconstruct"]


@dataclass(frozen=True)
class Reconstruction:
    """What `reconstruct` made: the content of reconstruction.json and where it is."""

    summary: dict
    out: Path

    @property
    def converged(self) -> bool:
        return self.summary["status"] == "converged"


def reconstruct(evidence_file: str | Path, out: str | Path, *, resume: bool = False,
                fresh: bool = False, seed: int | None = None, max_runs: int | None = None,
                workers: int | None = None, scheduler: str | None = None,
                include_invalid: bool = False,
                progress: Callable[[dict], None] | None = None) -> Reconstruction:
    """The posterior of an evidence file's unknowns, written into the folder ``out``.

    ``workers``/``scheduler``: the forward runs on a local dask cluster of that many
    processes or on a running scheduler; neither: on all cores of this process. Raises
    ConfigError (bad input, one line), sampler.NoResultError (no prior draw gives a result)
    or KeyboardInterrupt (the store keeps every committed block: ``resume`` continues)."""
    if resume and fresh:
        raise ConfigError("--resume and --fresh: give one of them")
    if workers is not None or scheduler is not None:
        check_cluster_options(workers or 2, 1, scheduler)
    evidence = load_evidence(evidence_file, seed, max_runs)
    out = Path(out)
    if storage.location(out).is_local is False:
        raise ConfigError(f"--out {out}: a URL; pitsim reconstruct writes a local folder")
    if not resume and not fresh and (out / STORE).exists():
        raise ConfigError(f"--out {out}: holds a reconstruction ({STORE}): --resume continues "
                          "it, --fresh starts afresh, or choose another --out")
    if resume and not (out / STORE).exists():
        raise ConfigError(f"--resume: {out} holds no reconstruction to continue")
    forward = forward_model(evidence)
    with storage.study_lock(out):
        if fresh:
            (out / REPORT).unlink(missing_ok=True)
        with _forward_on(forward, workers, scheduler, evidence.sampler.walkers) as model:
            posterior = Posterior(evidence, model, include_invalid)
            chain = sample(posterior, out, resume=resume, fresh=fresh, progress=progress)
        summary = summarize(evidence, chain, include_invalid)
        summary["convergence"]["physics_s"] = getattr(forward, "physics_s", None)
        summary["convergence"]["packing_s"] = getattr(forward, "packing_s", None)
        summary = write_outputs(out, evidence, chain, summary)
    return Reconstruction(summary, out)


@contextlib.contextmanager
def _forward_on(forward: ManeuverForward | CrashForward, workers: int | None, scheduler: str | None,
                walkers: int):
    """The forward model in this process, or on a dask cluster."""
    if workers is None and scheduler is None:
        yield forward
        return
    with dask_client(scheduler, workers or 2) as client:
        parts = len(client.scheduler_info()["workers"]) or 1
        yield DaskForward(forward, client, min(parts, walkers // 2))
