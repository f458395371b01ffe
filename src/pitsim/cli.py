"""The command line: ``pitsim run`` and ``pitsim impact``."""

from __future__ import annotations

import csv
import logging
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from pitsim.config import ConfigError, load_scenario, parse_assignment, scenario_help

console = Console()
err_console = Console(stderr=True)


def _keys_epilog() -> str:
    lines = ["Scenario keys (TOML file or --set KEY=VALUE; a bare number is in the unit shown, "
             "a string may carry its own unit, e.g. --set speed='50 mph'):", ""]
    for name, unit, default, description in scenario_help():
        unit_text = f" [{unit}]" if unit else ""
        lines.append(f"  {name}{unit_text} = {default}: {description}")
    return "\n\n".join(lines)


SetOption = Annotated[list[str] | None, typer.Option(
    "--set", metavar="KEY=VALUE", help="a fixed scenario key (repeatable)")]

app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Vehicle dynamics of the Precision Immobilization Technique (PIT).")


BAD_INPUT = 2  # exit codes (README, "Exit codes")
NO_RESULT = 3  # the physics gave no answer: no contact, a failed collision solve, ...
INVALID_PHYSICS = 4  # results written, but the physics of the run is not valid
CANNOT_WRITE = 5  # an output cannot be written (permissions, a full disk, ...)


def _cannot_write(exc: OSError) -> None:
    """One line for an output that cannot be written, and exit CANNOT_WRITE."""
    from pitsim.config import shown_name

    where = f" {shown_name(exc.filename)}" if exc.filename else ""
    _fail(f"cannot write{where}: {exc.strerror or exc}", CANNOT_WRITE)


def _fail(message: str, code: int = BAD_INPUT) -> None:
    for line in str(message).splitlines():
        print(f"error: {line}", file=sys.stderr)  # unwrapped: one problem, one line
    raise typer.Exit(code)


_INTERRUPTED = 130  # the exit code shells expect after Ctrl-C
_announced = False


def _interrupted(message: str) -> None:
    """End a study cut short by Ctrl-C: one line saying what is kept, exit code 130, and
    none of the shutdown noise of the libraries below (dask, zarr's asyncio loop)."""
    global _announced
    for name in ("distributed", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    print(f"interrupted: {message}", file=sys.stderr)
    _announced = True
    raise typer.Exit(_INTERRUPTED)


def _write_atomic(path: Path, writer) -> None:
    """Write through a temporary file in the same folder, so no half-written file is left."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        writer(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _write_json(path: Path, data: dict) -> None:
    from pitsim.studies import json_text

    def write(tmp: Path) -> None:
        tmp.write_text(json_text(data))

    _write_atomic(path, write)


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as stream:
            w = csv.writer(stream)
            w.writerow(columns)
            for row in zip(*columns.values(), strict=True):
                w.writerow(f"{v:.9g}" for v in row)

    _write_atomic(path, write)


def _summary_table(result) -> Table:
    m = result.metrics
    deg = math.degrees
    table = Table(title="PIT maneuver: target response", show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    rows = [
        ("first contact", f"{m.first_contact_time_s:.4f}", "s"),
        ("yaw-rate index (post-impact target yaw rate)", f"{deg(m.yaw_rate_index_rad_s):.2f}",
         "deg/s"),
        ("peak |target yaw rate|", f"{deg(m.peak_yaw_rate_rad_s):.2f}", "deg/s"),
        ("target heading change at the end", f"{deg(m.heading_change_rad):.1f}", "deg"),
        ("peak J (Eq. 15)", f"{m.peak_j_m_s:.2f}", "m/s"),
        ("contact episodes / impulses", f"{m.n_episodes} / {m.n_impulses}", ""),
        ("max outline overlap", f"{100 * m.max_overlap_m:.1f}", "cm"),
        ("spun out (|heading change| > 90 deg)", "yes" if m.spin_out else "no", ""),
        ("peak |load transfer ratio| (1: two-wheel lift)",
         f"{m.peak_load_transfer:.2f}" + (" LIFT" if m.wheel_lift else ""), ""),
        ("physics valid (README: what valid means)",
         "yes" if m.valid else f"NO: {m.invalid_reasons}", ""),
    ]
    for row in rows:
        table.add_row(*row)
    return table


@app.command(epilog=_keys_epilog())
def run(
    scenario: Annotated[Path | None, typer.Argument(
        help="scenario TOML file; omitted: the paper's nominal case")] = None,
    assignments: SetOption = None,
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-out"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
    animate: Annotated[bool, typer.Option(
        "--animate", help="also write animation.gif (a top view played at half speed)")] = False,
) -> None:
    """Simulate one PIT maneuver; write summary.json, timeseries.csv, trajectory.png and
    states.png into --out."""
    from pitsim.plots import plot_states, plot_trajectory
    from pitsim.simulate import SimulationError, simulate

    try:
        overrides = dict(parse_assignment(a) for a in assignments or [])
        chosen = load_scenario(scenario, overrides)
        if not quiet:
            console.print("simulating (the first run compiles the core, ~20 s) ...",
                          style="dim")
        result = simulate(chosen)
    except ConfigError as exc:
        _fail(str(exc))
    except SimulationError as exc:
        _fail(str(exc), NO_RESULT)
    from pitsim.studies import prepare_folder

    try:
        prepare_folder(out)
        _write_json(out / "summary.json", result.summary())
        _write_csv(out / "timeseries.csv", result.timeseries())
        _write_atomic(out / "trajectory.png", lambda tmp: plot_trajectory(result, tmp))
        _write_atomic(out / "states.png", lambda tmp: plot_states(result, tmp))
        if animate:
            from pitsim.animate import animate_run

            _write_atomic(out / "animation.gif", lambda tmp: animate_run(result, tmp))
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if not quiet:
        console.print(_summary_table(result))
        console.print(f"wrote {out}/summary.json, timeseries.csv, trajectory.png, states.png")
    if not result.metrics.valid:
        print(f"warning: the physics of this run is not valid ({result.metrics.invalid_reasons})"
              "; see README, 'What valid means'", file=sys.stderr)
        raise typer.Exit(INVALID_PHYSICS)


@app.command()
def impact(
    case: Annotated[Path, typer.Argument(help="impact TOML file (see examples/impact.toml)")],
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
) -> None:
    """Solve the collision model of equations 7-14 alone for given pre-impact states."""
    from pitsim.config import load_impact_case
    from pitsim.simulate import solve_impact_case

    try:
        result = solve_impact_case(load_impact_case(case))
    except ConfigError as exc:
        _fail(str(exc))
    if as_json:
        from pitsim.studies import json_text

        console.print_json(json_text(result))
        return
    table = Table(title=f"Collision model: {case}")
    table.add_column("quantity")
    table.add_column("target", justify="right")
    table.add_column("pursuer", justify="right")
    table.add_column("unit")
    t, p = result["target"], result["pursuer"]
    for key, label, unit, scale in (
            ("vx", "vx", "m/s", 1.0), ("vy", "vy", "m/s", 1.0),
            ("yaw_rate", "yaw rate", "deg/s", 180 / math.pi),
            ("roll_rate", "roll rate", "deg/s", 180 / math.pi)):
        table.add_row(f"pre  {label}", f"{t['pre'][key] * scale:.4f}",
                      f"{p['pre'][key] * scale:.4f}", unit)
        table.add_row(f"post {label}", f"{t['post'][key] * scale:.4f}",
                      f"{p['post'][key] * scale:.4f}", unit)
    table.add_row("impulse x (own frame)", f"{t['impulse_x_N_s']:.2f}",
                  f"{p['impulse_x_N_s']:.2f}", "N s")
    table.add_row("impulse y (own frame)", f"{t['impulse_y_N_s']:.2f}",
                  f"{p['impulse_y_N_s']:.2f}", "N s")
    console.print(table)
    s = result["solver"]
    console.print(
        f"Pn = {result['normal_impulse_N_s']:.2f} N s, Pt = "
        f"{result['tangential_impulse_N_s']:.2f} N s, peak force (half-sine) = "
        f"{result['peak_force_N'] / 1000:.2f} kN; Newton: {s['iterations']} iterations, "
        f"residual {s['residual']:.1e}")


study_app = typer.Typer(no_args_is_help=True, help="Parameter studies over scenario keys.")
app.add_typer(study_app, name="study")


@study_app.command("grid")
def study_grid(
    vary: Annotated[list[str], typer.Option(
        "--vary", metavar="KEY=V1,V2,...",
        help="a varied scenario key (1 to 3 of them); a unit on the last value applies to "
             "all, e.g. steering_rate=100,180,260,340deg/s")],
    assignments: SetOption = None,
    out: Annotated[Path, typer.Option("--out", help="study folder")] = Path("pitsim-study"),
    distributed: Annotated[bool, typer.Option(
        "--distributed", help="run on a local dask cluster of --workers processes")] = False,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="run on a running dask scheduler, tcp://HOST:PORT")] = None,
    workers: Annotated[int, typer.Option("--workers", help="local cluster size")] = 2,
    chunk: Annotated[int, typer.Option("--chunk", help="cases per dask task")] = 200,
    fresh: Annotated[bool, typer.Option(
        "--fresh", help="discard the finished cases in --out and start afresh")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
) -> None:
    """Run a grid of scenarios (resumable: a rerun into the same --out reuses finished cases).
    Writes results.zarr (xarray) and results.csv, with cases.jsonl (in this process) or
    cases.zarr (dask) as the log of finished cases."""
    from pitsim.studies.grid import Axis, run_grid

    try:
        axes = [Axis.parse(v) for v in vary]
        base = dict(parse_assignment(a) for a in assignments or [])
        dataset = run_grid(axes, base, out, progress=not quiet, distributed=distributed,
                           scheduler=scheduler, workers=workers, chunk=chunk, fresh=fresh)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    except KeyboardInterrupt:
        _interrupted(f"the finished cases are kept in {out}/; run the same command again "
                     "to continue")
    failed = int((dataset["error"].values != "").sum())
    invalid = int((dataset["invalid_reasons"].values != "").sum())
    if not quiet:
        console.print(f"{dataset['error'].size} cases ({failed} without result, {invalid} "
                      f"with invalid physics: see invalid_reasons) in {out}/: results.zarr, "
                      "results.csv", highlight=False)


@study_app.command("montecarlo")
def study_montecarlo(
    sample: Annotated[list[str], typer.Option(
        "--sample", metavar="KEY=DIST(...)",
        help="a sampled scenario key: uniform(a,b), normal(mean,sd), lognormal(mu,sigma) or "
             "triangular(low,mode,high), in the key's unit (repeatable)")],
    n: Annotated[int, typer.Option("--n", help="number of cases")] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="random seed")] = 1,
    assignments: SetOption = None,
    out: Annotated[Path, typer.Option("--out", help="study folder")] = Path("pitsim-mc"),
    chunk: Annotated[int, typer.Option("--chunk", help="cases per task")] = 1000,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="a running dask scheduler, tcp://HOST:PORT (default: a local "
                            "cluster)")] = None,
    workers: Annotated[int, typer.Option("--workers", help="local cluster size")] = 2,
    resume: Annotated[bool, typer.Option("--resume", help="continue an interrupted study")] =
    False,
    fresh: Annotated[bool, typer.Option(
        "--fresh", help="discard the study in --out and start afresh")] = False,
    j_threshold: Annotated[float, typer.Option(
        "--j-threshold", help="report P(peak J above this) [m/s]")] = 15.0,
    risk_map: Annotated[str | None, typer.Option(
        "--risk-map", metavar="KEY1,KEY2", help="two sampled keys for the risk map "
                                                "(default: the first two)")] = None,
    timeseries: Annotated[int, typer.Option(
        "--timeseries", metavar="N",
        help="also write the full time series of the first N cases (DIR/timeseries/)")] = 0,
    include_invalid: Annotated[bool, typer.Option(
        "--include-invalid", help="count the cases whose physics is not valid in the "
                                  "statistics and plots too (default: left out)")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar or table")] = False,
) -> None:
    """A Monte Carlo study: metrics of every case in DIR/results.zarr (written as the cases
    finish), statistics.json with confidence intervals, histograms and a risk map."""
    from pitsim.studies.montecarlo import (
        Sample,
        plot_montecarlo,
        run_montecarlo,
        statistics,
        write_case_timeseries,
    )

    try:
        samples = [Sample.parse(text) for text in sample]
        base = dict(parse_assignment(a) for a in assignments or [])
        keys = [s.key for s in samples]
        if risk_map:
            chosen = tuple(k.strip() for k in risk_map.split(","))
            if len(chosen) != 2 or not set(chosen) <= set(keys):
                raise ConfigError(f"--risk-map {risk_map!r}: name two of the sampled keys "
                                  f"({', '.join(keys)})")
        else:
            chosen = tuple(keys[:2]) if len(keys) >= 2 else None
        if not math.isfinite(j_threshold):
            raise ConfigError(f"--j-threshold {j_threshold}: must be a finite speed in m/s")
        if timeseries < 0:
            raise ConfigError(f"--timeseries {timeseries}: must be 0 or more cases")
        store = run_montecarlo(samples, n, seed, out, base, chunk, scheduler, resume,
                               progress=not quiet, workers=workers, fresh=fresh)
        # --resume of a finished store redoes these
        stats = statistics(store, j_threshold, include_invalid)
        _write_json(out / "statistics.json", stats)
        plotted = plot_montecarlo(store, out, chosen, include_invalid=include_invalid)
        written = write_case_timeseries(store, base, timeseries, out) if timeseries > 0 else []
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    except KeyboardInterrupt:
        _interrupted(f"the finished cases are kept in {out}/results.zarr; continue with the "
                     "same command and --resume")
    if not stats["succeeded"]:
        reasons = ", ".join(f"{why}: {count}" for why, count in stats["failed_reasons"].items())
        _fail(f"none of the {stats['cases']} cases gave a result ({reasons})", NO_RESULT)
    if quiet:
        return
    console.print(f"{stats['succeeded']} of {stats['cases']} cases succeeded "
                  f"({stats['failed']} without result); {stats['invalid']} with invalid "
                  "physics, " + ("counted" if include_invalid else
                                 "left out of the probabilities (--include-invalid counts "
                                 "them)"), highlight=False)
    if stats["invalid_reasons"]:
        console.print("invalid: " + ", ".join(f"{reason} {count}" for reason, count in
                                              stats["invalid_reasons"].items()),
                      highlight=False)
    if not stats["counted"]:
        console.print("no case to count: no probabilities, no plots", highlight=False)
    else:
        console.print(f"over {stats['counted']} cases: "
                      f"{_probability('P(spin-out)', stats['p_spin_out'])}; "
                      + _probability(f"P(peak J > {stats['p_peak_j_above']['threshold_m_s']:g} "
                                     "m/s)", stats["p_peak_j_above"]), highlight=False)
        console.print(_probability("P(two-wheel lift)", stats["p_wheel_lift"]),
                      highlight=False)
    console.print(f"wrote {out}/results.zarr, statistics.json"
                  + "".join(f", {p.name}" for p in plotted if p.suffix == ".png"))
    if timeseries > 0:
        console.print(f"time series of {len(written)} of the first {timeseries} cases in "
                      f"{out}/timeseries/ (cases without a result have none)", highlight=False)


def _probability(label: str, p: dict) -> str:
    return (f"{label} = {p['estimate']:.4f} (95 % CI {p['ci95'][0]:.4f}-"
            f"{p['ci95'][1]:.4f})")


@app.command()
def figures(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-figures"),
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bars")] = False,
) -> None:
    """Regenerate the paper's figures 6-9 (PNG and SVG, with the data behind them)."""
    from pitsim.studies.paper import paper_figures

    try:
        made = paper_figures(out, progress=not quiet)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if not quiet:
        console.print(f"wrote Figs. 6-9 into {out}/ (fig6..fig9 .png/.svg, tables.md, data "
                      f"folders fig6/, fig7/, fig8/, fig9_timeseries.csv)")
        console.print(made["tables"].read_text(), markup=False, highlight=False)


@app.command()
def esc(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-esc"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
    animate: Annotated[bool, typer.Option(
        "--animate", help="also a GIF of each case (about a minute)")] = False,
) -> None:
    """The ESC study of figures 10-13: a mild and a severe PIT at 50 mph, target ESC on and
    off, skilled driver. Writes the figures and esc_summary.json."""
    from pitsim.studies.esc import esc_study

    try:
        made = esc_study(out, animate=animate)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if quiet:
        return
    table = Table(title="PIT against an ESC-equipped target (50 mph, skilled driver)")
    for column in ("case", "spins out", "heading change [deg]", "peak yaw rate [deg/s]",
                   "peak sideslip [deg]", "physics"):
        table.add_column(escape(column))  # "[deg]" is not rich markup
    for name, case in made["summary"].items():
        table.add_row(name, "yes" if case["spin_out"] else "no",
                      f"{case['heading_change_end_deg']:.0f}",
                      f"{case['peak_yaw_rate_deg_s']:.0f}", f"{case['peak_sideslip_deg']:.0f}",
                      "valid" if case["valid"] else f"INVALID: {case['invalid_reasons']}")
    console.print(table)
    console.print(f"wrote Figs. 10-13 and esc_summary.json into {out}/")


@app.command()
def rollover(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-rollover"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Rollover of a high-CG target (the paper's future work): the peak lateral load transfer
    ratio of the big sedan and an SUV under the nominal PIT, 40-70 mph, road adhesion 0.8 and
    1.0. Writes rollover.png/svg, rollover_timeseries.png/svg, rollover.csv and
    rollover_summary.json."""
    from pitsim.studies.rollover import rollover_study

    try:
        summary = rollover_study(out)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if quiet:
        return
    table = Table(title="Peak |load transfer ratio| of the target (1 = two-wheel lift)")
    table.add_column("target (SSF)")
    table.add_column("road adhesion")
    speeds = sorted({c["speed_mph"] for c in summary["cases"]})
    for mph in speeds:
        table.add_column(f"{mph} mph", justify="right")
    ssf = summary["static_stability_factor"]
    for vehicle in ssf:
        for mu in sorted({c["road_friction"] for c in summary["cases"]}):
            cells = []
            for mph in speeds:
                case = next(c for c in summary["cases"] if c["target_vehicle"] == vehicle
                            and c["road_friction"] == mu and c["speed_mph"] == mph)
                cells.append(f"{case['peak_load_transfer']:.2f}"
                             + (" LIFT" if case["wheel_lift"] else ""))
            table.add_row(f"{vehicle} ({ssf[vehicle]:.2f})", f"{mu:g}", *cells)
    console.print(table)
    _invalid_line(summary, "rollover.csv")
    console.print(f"wrote rollover.png, rollover_timeseries.png, rollover.csv and "
                  f"rollover_summary.json into {out}/")


@app.command()
def drivetrain(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path(
        "pitsim-drivetrain"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Front- vs rear-wheel drive (the paper's future work): the mild and severe PIT at 50 mph
    with the target's throttle held after the hit, front, all or rear wheels driven. Writes
    drivetrain.png/svg, drivetrain_timeseries.png/svg, drivetrain.csv and
    drivetrain_summary.json."""
    from pitsim.studies.drivetrain import DRIVETRAINS, drivetrain_study

    try:
        summary = drivetrain_study(out)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if quiet:
        return
    table = Table(title=escape("Target heading change after 5 s [deg] (spin-out beyond 90)"))
    table.add_column("PIT")
    table.add_column(escape("throttle [m/s^2]"), justify="right")
    for name in DRIVETRAINS:
        table.add_column(name.upper(), justify="right")
    rows: dict = {}
    for case in summary["cases"]:
        rows.setdefault((case["severity"], case["throttle_m_s2"]), {})[case["drivetrain"]] = \
            case["heading_change_end_deg"]
    for (severity, throttle), values in rows.items():
        table.add_row(severity, f"{throttle:g}", *(f"{values[d]:.0f}" for d in DRIVETRAINS))
    console.print(table)
    _invalid_line(summary, "drivetrain.csv")
    console.print(f"wrote drivetrain.png, drivetrain_timeseries.png, drivetrain.csv and "
                  f"drivetrain_summary.json into {out}/")


def _invalid_line(summary: dict, table: str) -> None:
    """How many of a small study's cases have invalid physics, if any."""
    if summary["invalid_cases"]:
        console.print(f"{summary['invalid_cases']} of {len(summary['cases'])} cases have "
                      f"invalid physics (invalid_reasons in {table}; README, 'What valid "
                      "means')", highlight=False)


def main() -> None:
    """Entry point: no traceback for an interrupt; exit code 130 as shells expect."""
    try:
        app()
    except KeyboardInterrupt:  # outside typer's own handling (it exits with 130 silently)
        print("interrupted", file=sys.stderr)
        sys.exit(_INTERRUPTED)
    except SystemExit as exc:
        if exc.code == _INTERRUPTED and not _announced:
            print("interrupted", file=sys.stderr)
        raise


if __name__ == "__main__":
    main()
