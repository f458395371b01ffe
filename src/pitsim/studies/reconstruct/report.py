"""What a reconstruction writes: reconstruction.json (the intervals, the evidence against the
predictions, the best fit, the diagnostics and the warnings), the corner plot (ArviZ), the
best fit's trajectories with the evidence drawn, and the best fit's scenario.toml, runnable
with ``pitsim run``. Every file is written atomically (`pitsim.tables`).
"""

from __future__ import annotations

import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np
import tomli_w

from pitsim.config import to_toml
from pitsim.crash import case_columns, simulate_crash
from pitsim.simulation import simulate
from pitsim.studies.reconstruct.diagnostics import arviz, identification, modes
from pitsim.studies.reconstruct.evidence import PRIOR_DRAWS, EvidenceFile
from pitsim.studies.reconstruct.sampler import STORE, Chain
from pitsim.tables import save_figure_atomic, write_atomic, write_json

__all__ = ["BEST_FIT", "BEST_FIT_CASE", "CORNER", "FIGURE", "REPORT", "summarize",
           "write_outputs"]

REPORT = "reconstruction.json"
CORNER = "corner.png"
FIGURE = "best_fit.png"
BEST_FIT = "best_fit/scenario.toml"  # pitsim run takes it
BEST_FIT_CASE = "best_fit/case.toml"  # a crash's: pitsim crash takes it
CI90 = (5.0, 95.0)
CI50 = (25.0, 75.0)


def _interval(x: np.ndarray, bounds: tuple[float, float]) -> list[float]:
    return [float(v) for v in np.percentile(x, bounds)]


def summarize(evidence: EvidenceFile, chain: Chain, include_invalid: bool) -> dict:
    """The content of reconstruction.json (SI), without its files' names."""
    keys = evidence.keys
    flat = chain.theta.reshape(-1, len(keys))
    predicted = chain.predicted.reshape(-1, len(evidence.names))
    prior = evidence.prior_draws(PRIOR_DRAWS, evidence.sampler.seed + 1)
    identified = identification(flat, prior, keys)
    found_modes = modes(chain.theta, keys, evidence.sampler.seed)
    best = int(np.argmax(chain.log_posterior.ravel()))
    best_theta = flat[best]
    unknowns = {}
    for j, p in enumerate(evidence.priors):
        x = flat[:, j]
        unknowns[p.key] = {
            "unit": p.unit, "listed_unit": p.listed_unit, "prior": p.text,
            "median": float(np.median(x)),
            "ci90": _interval(x, CI90), "ci50": _interval(x, CI50), "mean": float(x.mean()),
            "sd": float(x.std()), "best_fit": float(best_theta[j]), **identified[p.key],
            **chain.diagnostics[p.key]}
    items = {}
    for i, name in enumerate(evidence.names):
        given, sigma = float(evidence.values[i]), float(evidence.sigmas[i])
        fit = float(predicted[best, i])
        items[name] = {"given": given, "sigma": sigma, "best_fit": fit,
                       "z_best_fit": (fit - given) / sigma,
                       "posterior_median": float(np.median(predicted[:, i])),
                       "posterior_ci90": _interval(predicted[:, i], CI90)}
    warnings = []
    for key, u in unknowns.items():
        if u["verdict"] != "identified":
            warnings.append(f"{key}: {u['verdict']} by the evidence (posterior sd "
                            f"{u['sd_ratio']:.2f} of the prior's"
                            + (", posterior ~ prior" if u["verdict"] == "not identified"
                               else "") + ")")
    for key, m in found_modes.items():
        peaks = ", ".join(f"{mode['peak']:.4g} (weight {mode['weight']:.2f})"
                          for mode in m["modes"])
        warnings.append(f"{key}: {len(m['modes'])} modes, at {peaks}"
                        + ("; the walkers never moved between them: the weights are not "
                           "measured" if m["walkers_stuck"] else ""))
    if not chain.converged:
        worst = max(d["rhat"] for d in chain.diagnostics.values())
        warnings.append(f"not converged within {chain.runs:,} forward runs (largest R-hat "
                        f"{worst:.3f}, wanted < {evidence.sampler.rhat:g}): more --max-runs, "
                        "and --resume continues this one")
    return {
        "pitsim_version": version("pitsim"),
        "status": "converged" if chain.converged else "not converged",
        "unknowns": unknowns,
        "evidence": items,
        "best_fit": {"log_posterior": float(chain.log_posterior.ravel()[best]),
                     "unknowns": {k: float(v) for k, v in zip(keys, best_theta, strict=True)}},
        "convergence": {
            "rule": f"rank-normalised split R-hat < {evidence.sampler.rhat:g} and bulk and "
                    f"tail ESS > {evidence.sampler.ess:g} (ArviZ; the walkers as chains) "
                    "over the kept second half of the chain",
            "converged": chain.converged,
            "rhat_max": max(d["rhat"] for d in chain.diagnostics.values()),
            "ess_min": min(min(d["ess_bulk"], d["ess_tail"])
                           for d in chain.diagnostics.values()),
            "steps": chain.steps, "kept_steps": chain.theta.shape[1],
            "walkers": evidence.sampler.walkers, "forward_runs": chain.runs,
            "wall_s": chain.wall_s},
        "modes": found_modes,
        "runs_without_result": chain.counts["without_result"],
        "runs_invalid_physics": chain.counts["invalid_physics"],
        "proposals_outside_prior": chain.counts["outside_prior"],
        "include_invalid": include_invalid,
        "warnings": warnings,
        "sampler": {"name": "emcee", "version": version("emcee"),
                    "moves": evidence.sampler.moves, "seed": evidence.sampler.seed,
                    "walkers": evidence.sampler.walkers, "block": evidence.sampler.block},
    }


def write_outputs(out: Path, evidence: EvidenceFile, chain: Chain, summary: dict) -> dict:
    """Write every output into ``out``; returns the summary with its best-fit scenario and
    the names of the files."""
    best = evidence.scenario(list(summary["best_fit"]["unknowns"].values()))
    name = BEST_FIT_CASE if evidence.model == "crash" else BEST_FIT
    text = tomli_w.dumps(case_columns(best)) if evidence.model == "crash" else to_toml(best)
    (out / name).parent.mkdir(exist_ok=True)
    write_atomic(out / name, lambda tmp: tmp.write_text(text))
    summary = {**summary,
               "best_fit": {**summary["best_fit"], "scenario": best.model_dump(mode="json"),
                            "scenario_toml": name},
               "files": {"samples": STORE, "corner": CORNER, "best_fit": FIGURE}}
    _corner(out / CORNER, evidence, chain)
    _best_fit_figure(out / FIGURE, evidence, best, summary)
    write_json(out / REPORT, summary)  # last: its presence says the outputs are complete
    return summary


def _corner(path: Path, evidence: EvidenceFile, chain: Chain) -> None:
    """ArviZ's pair plot of the kept samples (a KDE of each pair, the marginals)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    az = arviz()
    keys = evidence.keys
    data = az.from_dict(posterior={f"{k} [{p.unit}]" if p.unit != "dimensionless" else k:
                                   chain.theta[:, :, j]
                                   for j, (k, p) in enumerate(zip(keys, evidence.priors,
                                                                  strict=True))})
    with warnings.catch_warnings():  # ArviZ 0.x calls matplotlib API deprecated in 3.11
        warnings.simplefilter("ignore", DeprecationWarning)
        if len(keys) == 1:
            axes = az.plot_posterior(data, hdi_prob=0.9, point_estimate="median")
        else:
            axes = az.plot_pair(data, kind="kde", marginals=True, point_estimate="median",
                                textsize=10,
                                kde_kwargs={"contourf_kwargs": {"cmap": "Blues"}})
    fig = np.ravel(axes)[0].get_figure()
    fig.suptitle(f"posterior of the unknowns ({chain.theta.shape[0]} walkers x "
                 f"{chain.theta.shape[1]} kept steps)")
    save_figure_atomic(fig, path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _paths(evidence: EvidenceFile, best) -> list[tuple]:
    """Both cars of the best fit: (evidence prefix, X path, Y path, outline at the end,
    colour); a crash's cars are v1 and v2 (car 1 drawn as the target)."""
    from pitsim.core import interpret
    from pitsim.core.contact import outline_corners
    from pitsim.plots import PURSUER_COLOR, TARGET_COLOR, outline_at

    if evidence.model == "crash":
        result = simulate_crash(best)
        out = []
        for prefix, states, color in (("v1", result.car_1, TARGET_COLOR),
                                      ("v2", result.car_2, PURSUER_COLOR)):
            car = getattr(best, prefix)
            end = states[-1]
            out.append((prefix, states[:, 0], states[:, 1],
                        interpret.call(outline_corners, end[0], end[1], end[2], car.cg_to_front_m,
                                       car.cg_to_rear_m, 0.5 * car.width_m), color))
        return out
    result = simulate(best)
    return [(car, track.X, track.Y, outline_at(track, vehicle, -1), color)
            for car, track, vehicle, color in (
                ("target", result.target, result.target_vehicle, TARGET_COLOR),
                ("pursuer", result.pursuer, result.pursuer_vehicle, PURSUER_COLOR))]


def _best_fit_figure(path: Path, evidence: EvidenceFile, best, summary: dict) -> None:
    """The best fit's top view (both cars' paths, their outlines at the end; rest poses given
    as evidence drawn with their sigma) beside each evidence item: given +- sigma, the
    posterior's 90 % interval of the prediction and the best fit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse, Polygon

    from pitsim.plots import PURSUER_COLOR, TARGET_COLOR

    fig, (top, items) = plt.subplots(1, 2, figsize=(15, 5.5), layout="constrained",
                                     gridspec_kw={"width_ratios": [1.6, 1]})
    for car, x_path, y_path, outline, color in _paths(evidence, best):
        top.plot(x_path, y_path, color=color, lw=1.2, label=f"{car} CG path (best fit)")
        top.add_patch(Polygon(outline, closed=True, fill=False, ec=color, lw=1.5))
        x, y = f"{car}_rest_x_m", f"{car}_rest_y_m"
        if x in evidence.names and y in evidence.names:
            ix, iy = evidence.names.index(x), evidence.names.index(y)
            top.add_patch(Ellipse((evidence.values[ix], evidence.values[iy]),
                                  4 * evidence.sigmas[ix], 4 * evidence.sigmas[iy],
                                  fc=color, alpha=0.25, ec=color, ls="--"))
            top.plot(evidence.values[ix], evidence.values[iy], "x", color=color, ms=10,
                     label=f"{car} rest position found (2 sigma)")
    top.set_aspect("equal")
    top.set_xlabel("X along the road [m]")
    top.set_ylabel("Y [m]")
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="best")
    top.set_title("best fit (SI): " + ", ".join(
        f"{k} = {v:.4g}" + ("" if p.unit == "dimensionless" else f" {p.unit}")
        for (k, v), p in zip(summary["best_fit"]["unknowns"].items(), evidence.priors,
                             strict=True)), fontsize=9)
    names = list(evidence.names)
    for row, name in enumerate(names):
        e = summary["evidence"][name]
        scale = e["sigma"]  # each item in its own sigmas, centred on the value given
        lo, hi = ((v - e["given"]) / scale for v in e["posterior_ci90"])
        items.errorbar(0, row, xerr=[[2], [2]], fmt="o", color="k", capsize=4,
                       label="given +- 2 sigma" if row == 0 else None)
        items.plot([lo, hi], [row + 0.2] * 2, color=TARGET_COLOR, lw=4, alpha=0.6,
                   label="posterior 90 % of the prediction" if row == 0 else None)
        items.plot(e["z_best_fit"], row + 0.2, "D", color=PURSUER_COLOR,
                   label="best fit" if row == 0 else None)
    items.set_yticks(range(len(names)),
                     [f"{n}\n{summary['evidence'][n]['given']:.4g} +- "
                      f"{summary['evidence'][n]['sigma']:.3g}" for n in names], fontsize=8)
    items.invert_yaxis()
    items.axvline(0, color="0.6", lw=0.8)
    items.set_xlabel("(prediction - given) / sigma")
    items.grid(alpha=0.3, axis="x")
    items.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3)
    items.set_title("the evidence against the model")
    save_figure_atomic(fig, path, dpi=110, bbox_inches="tight")
    plt.close(fig)
