"""The command line: ``pitsim run``, ``pitsim impact``, ``pitsim study ...`` and the rest.

Each command imports what it needs inside its function, so that ``pitsim --help`` and the
start of every command (where a Ctrl-C is handled, pitsim.__main__) load none of numba,
xarray, dask or matplotlib; a command parses its options, calls one function and prints.
"""

from __future__ import annotations

import _thread
import contextlib
import logging
import math
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from pitsim.config import (
    ConfigError,
    PursuerAfterContact,
    load_scenario,
    parse_assignment,
    scenario_help,
    to_toml,
)

__all__ = ["BAD_INPUT", "CANNOT_WRITE", "INVALID_PHYSICS", "NOT_CONVERGED", "NO_RESULT", "app",
           "main"]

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


def _table_format(value: str) -> str:
    """Check --format before anything runs (parquet needs the optional pyarrow)."""
    if value not in ("csv", "parquet"):
        raise typer.BadParameter(f"{value!r}: must be csv or parquet")
    if value == "parquet":
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise typer.BadParameter("parquet needs pyarrow: pip install 'pitsim[parquet]'")
    return value


StorageOption = Annotated[list[str] | None, typer.Option(
    "--storage-option", metavar="KEY=VALUE",
    help="an option of the object storage of an --out URL, e.g. endpoint_url=http://HOST:9000 "
         "or anon=true (repeatable; a VALUE is read as JSON where it is JSON); credentials "
         "otherwise come from the environment (AWS_ACCESS_KEY_ID, AWS_ENDPOINT_URL, ...)")]
_OUT_URL = ("; or an fsspec URL on object storage: s3://BUCKET/PREFIX, gs://..., file://... "
            "(pip install 'pitsim[s3]' for s3://)")

FormatOption = Annotated[str, typer.Option(
    "--format", metavar="csv|parquet", callback=_table_format,
    help="format of the tables (parquet needs pyarrow: pip install 'pitsim[parquet]')")]

_HELP_OPTIONS = {"help_option_names": ["-h", "--help"]}
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  context_settings=_HELP_OPTIONS,
                  help="Vehicle dynamics of the Precision Immobilization Technique (PIT).")


def _print_version(value: bool) -> None:
    if value:
        from pitsim import __version__

        print(f"pitsim {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: Annotated[bool, typer.Option(
        "--version", "-V", is_eager=True, callback=_print_version,
        help="print pitsim's version and exit")] = False) -> None:
    """Vehicle dynamics of the Precision Immobilization Technique (PIT)."""
    from pitsim.core import interpret

    try:
        interpret.mode()
    except ValueError as exc:
        _fail(str(exc))


BAD_INPUT = 2  # exit codes (docs/cli.md, "Exit codes")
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


def _quiet_shutdown() -> None:
    """None of the noise of an interrupted library at exit: dask's and asyncio's logs."""
    for name in ("distributed", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _settled_shutdown() -> None:
    """The quiet shutdown, after the I/O a Ctrl-C left running has finished
    (`pitsim.storage.settle_io`)."""
    _quiet_shutdown()
    if "pitsim.storage" in sys.modules:
        sys.modules["pitsim.storage"].settle_io()


def _reraise_swallowed_interrupt(unraisable) -> None:
    """sys.unraisablehook of the command line: a Ctrl-C that lands in a callback from C (numba's
    object-cache callback through ctypes, while the core compiles) cannot propagate and was
    printed as "Exception ignored ..." while the command went on; it is raised again in the
    main thread instead, silently, a moment later from another thread (raised from this
    hook, it would be swallowed again)."""
    if issubclass(unraisable.exc_type, KeyboardInterrupt):
        threading.Timer(0.02, _thread.interrupt_main).start()
        return
    sys.__unraisablehook__(unraisable)


def _interrupted(message: str) -> None:
    """End a study cut short by Ctrl-C: one line saying what is kept, exit code 130, and
    none of the shutdown noise of the libraries below (dask, zarr's asyncio loop)."""
    global _announced
    _settled_shutdown()
    print(f"interrupted: {message}", file=sys.stderr)
    _announced = True
    raise typer.Exit(_INTERRUPTED)


def _write_json(path: Path, data: dict) -> None:
    from pitsim.tables import write_json

    write_json(path, data)


def _json_text(data, indent: int | None = None) -> str:
    from pitsim.tables import json_text

    return json_text(data, indent=indent)


def _core_cache_index() -> Path | None:
    """numba's cache index of the compiled run (None where numba does not say)."""
    from pitsim.core import run as core_run

    try:  # a private attribute of the dispatcher: guarded
        return Path(core_run.run_maneuver._cache._cache_file._index_path)
    except AttributeError:
        return None


def _compile_record(index: Path) -> Path:
    """The file beside numba's cache of the core that says how long the last compile here
    took; it outlives the cache of older sources (pitsim.core.cache)."""
    from pitsim.core.cache import COMPILE_RECORD

    return COMPILE_RECORD or index.parent / "pitsim-compile-time.txt"


@contextlib.contextmanager
def _compiling_the_core(quiet: bool, always: bool = False):
    """Around a run that compiles the core (a cold numba cache, where the run is not
    interpreted: pitsim.core.interpret): say that the core compiles, how long the last
    compile on this machine took (recorded beside the cache), the seconds elapsed on a
    terminal, and at the end how long it took. Nothing when nothing compiles (unless
    ``always``), or quiet."""
    from pitsim.core import interpret
    from pitsim.core import run as core_run

    index = _core_cache_index()
    if quiet or index is None or not (always or interpret.will_compile(core_run.run_maneuver)):
        yield
        return
    record = _compile_record(index)
    try:
        last = f"; the last compile here took {record.read_text().strip()}"
    except OSError:
        last = ""
    text = f"compiling the core for this machine (once{last})"
    if not console.is_terminal:  # on a terminal the status line below says it
        console.print(f"{text} ...", style="dim", soft_wrap=True)
    start = time.monotonic()
    with console.status(f"{text} ...", spinner="dots") as status:
        stop = threading.Event()

        def tick() -> None:
            while not stop.wait(1.0):
                status.update(f"{text}: {time.monotonic() - start:.0f} s")

        ticker = threading.Thread(target=tick, daemon=True)
        ticker.start()
        try:
            yield
        finally:
            stop.set()
            ticker.join()
    took = time.monotonic() - start
    console.print(f"compiling the core for this machine: done in {took:.1f} s (kept in "
                  f"numba's cache for the next runs)", style="dim", soft_wrap=True)
    from pitsim.tables import write_atomic

    with contextlib.suppress(OSError):
        write_atomic(record, lambda tmp: tmp.write_text(
            f"{took:.0f} s ({time.strftime('%Y-%m-%d')})\n"))


def _small_study(run, *args, **kwargs) -> dict:
    """Run one of the small studies (esc, rollover, drivetrain): bad input or an output that
    cannot be written ends with one line; its warnings (late re-contacts) are printed."""
    try:
        made = run(*args, **kwargs)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    _print_warnings(made["warnings"])
    return made


def _print_warnings(warnings) -> None:
    """Warning lines (None entries skipped) on stderr, also with --quiet."""
    for warning in warnings:
        if warning:
            err_console.print(warning, style="yellow", markup=False, highlight=False,
                              soft_wrap=True)


def _rest_rows(m, car: str) -> list[tuple[str, str, str]]:
    """The summary table's rows of one car's rest: its pose at the end, and since when it
    is at rest."""
    v = {name: getattr(m, f"{car}_{name}") for name in
         ("rest_x_m", "rest_y_m", "rest_heading_rad", "at_rest", "rest_time_s")}
    return [(f"{car} at the end: X, Y", f"{v['rest_x_m']:.2f}, {v['rest_y_m']:.2f}", "m"),
            (f"{car} heading at the end (not wrapped)",
             f"{math.degrees(v['rest_heading_rad']):.1f}", "deg"),
            (f"{car} at rest (since)",
             f"yes ({v['rest_time_s']:.2f} s)" if v["at_rest"] else "no", "")]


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
        ("the hit's yaw rate (extreme within 1 s)",
         f"{deg(m.hit_yaw_rate_rad_s):.2f}", "deg/s"),
        ("target heading change at the end", f"{deg(m.heading_change_rad):.1f}", "deg"),
        ("peak J (Eq. 15)", f"{m.peak_j_m_s:.2f}", "m/s"),
        ("contact episodes / impulses", f"{m.n_episodes} / {m.n_impulses}", ""),
        ("last contact starts", f"{m.last_contact_time_s:.3f}", "s"),
        ("max outline overlap", f"{100 * m.max_overlap_m:.1f}", "cm"),
        ("spun out (|heading change| > 90 deg)", "yes" if m.spin_out else "no", ""),
        ("peak |load transfer ratio| (1: two-wheel lift)",
         f"{m.peak_load_transfer:.2f}" + (" LIFT" if m.wheel_lift else ""), ""),
        *(row for car in ("target", "pursuer") for row in _rest_rows(m, car)),
        ("physics valid (README: what valid means)",
         "yes" if m.valid else f"NO: {m.invalid_reasons}", ""),
    ]
    for row in rows:
        table.add_row(*row)
    return table


@app.command(epilog=_keys_epilog())
def run(
    scenario: Annotated[Path | None, typer.Argument(
        help="scenario TOML file (or a run's summary.json); omitted: the paper's nominal "
             "case")] = None,
    assignments: SetOption = None,
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-out"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
    animate: Annotated[bool, typer.Option(
        "--animate", help="also write animation.gif (a top view played at half speed)")] = False,
    table_format: FormatOption = "csv",
) -> None:
    """Simulate one PIT maneuver; write summary.json, scenario.toml, timeseries.csv (or
    .parquet), trajectory.png and states.png into --out."""
    from pitsim.plots import plot_states, plot_trajectory
    from pitsim.simulation import (
        SimulationError,
        cached_vehicle,
        late_recontact_warning,
        simulate,
    )
    from pitsim.studies import prepare_folder

    try:
        overrides = dict(parse_assignment(a) for a in assignments or [])
        chosen = load_scenario(scenario, overrides)
        for key in ("target_vehicle", "pursuer_vehicle"):  # bad input before a bad --out
            cached_vehicle(getattr(chosen, key), key)
        prepare_folder(out)  # before the run: an --out that cannot be written costs nothing
        with _compiling_the_core(quiet):
            result = simulate(chosen)
    except ConfigError as exc:
        _fail(str(exc))
    except SimulationError as exc:
        _fail(str(exc), NO_RESULT)
    try:
        from pitsim.tables import write_atomic, write_table

        _write_json(out / "summary.json", result.summary())
        write_atomic(out / "scenario.toml", lambda tmp: tmp.write_text(to_toml(result.scenario)))
        table = write_table(result.timeseries(), out / "timeseries", table_format)
        plot_trajectory(result, out / "trajectory.png")  # each written atomically
        plot_states(result, out / "states.png")
        if animate:
            from pitsim.animate import animate_run

            animate_run(result, out / "animation.gif", progress=not quiet)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if not quiet:
        console.print(_summary_table(result))
        console.print(f"wrote {out}/summary.json, scenario.toml, {table.name}, "
                      f"trajectory.png, states.png{', animation.gif' if animate else ''}",
                      soft_wrap=True)
    _print_warnings([late_recontact_warning(result.contacts)])
    if not result.metrics.valid:
        print(f"warning: the physics of this run is not valid ({result.metrics.invalid_reasons})"
              "; see README, 'What valid means'", file=sys.stderr)
        raise typer.Exit(INVALID_PHYSICS)


@app.command()
def impact(
    case: Annotated[Path, typer.Argument(help=(
        "impact TOML file (one impact, see examples/impact_barrier.toml) or case table CSV "
        "(the columns of pitsim/validation/impact_tests.csv, one impact a row)"))],
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
    out: Annotated[Path, typer.Option("--out", help=(
        "case table: the folder for results.csv"))] = Path("pitsim-impact"),
) -> None:
    """Solve one impact, or every row of a case table, and report what it did to each car:
    velocity change, principal direction of force, yaw-rate change, impulse and energy.
    A case table writes DIR/results.csv; a bad row is reported by case and column, the others
    are still computed, and the exit code is then 2."""
    if case.suffix.lower() == ".csv":
        _impact_table(case, out, as_json)
        return
    from pitsim.config import load_impact_case
    from pitsim.reconstruction import solve_impact_case

    try:
        result = solve_impact_case(load_impact_case(case))
    except ConfigError as exc:
        _fail(str(exc))
    if as_json:
        print(_json_text(result, indent=2))
        return
    console.print(_impact_table_of(result, f"Impact: {case}"))
    r = result["ratio"]
    percent = r["percent_of_critical"]
    console.print(
        f"{result['model']}: Pn = {result['normal_impulse_N_s']:.1f} N s, Pt = "
        f"{result['tangential_impulse_N_s']:.1f} N s; impulse ratio {r['ratio_used']:.4g} "
        f"({r['branch']}; critical ratio mu0 = {_number(r['critical_ratio'], '.4g')}, "
        f"{_number(percent, '.1f')} % of it); energy dissipated "
        f"{result['energy_dissipated_J'] / 1000:.2f} kJ", highlight=False)
    if result["peak_force_N"] is not None:
        s = result["solver"]
        console.print(f"peak force (half-sine) = {result['peak_force_N'] / 1000:.2f} kN; "
                      f"Newton: {s['iterations']} iterations, residual {s['residual']:.1e}")


def _number(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _impact_table_of(result: dict, title: str) -> Table:
    """Pre/post motion and what the impact did, for both cars."""
    t, p = result["target"], result["pursuer"]
    table = Table(title=title)
    table.add_column("quantity")
    table.add_column(f"car 1: {t['name']}", justify="right")
    table.add_column(f"car 2: {p['name']}", justify="right")
    table.add_column("unit")
    deg = 180 / math.pi
    for key, label, unit, scale in (
            ("vx", "vx", "m/s", 1.0), ("vy", "vy", "m/s", 1.0),
            ("yaw_rate", "yaw rate", "deg/s", deg), ("roll_rate", "roll rate", "deg/s", deg)):
        for when in ("pre", "post"):
            table.add_row(f"{when:<4} {label}", f"{t[when][key] * scale:.4f}",
                          f"{p[when][key] * scale:.4f}", unit)
    rows = (("delta-V x (car frame)", "delta_v_x_m_s", ".3f", "m/s"),
            ("delta-V y (car frame)", "delta_v_y_m_s", ".3f", "m/s"),
            ("|delta-V|", "delta_v_m_s", ".3f", "m/s"),
            ("delta-V direction (ccw from +x)", "delta_v_direction_deg", ".1f", "deg"),
            ("PDOF (clockwise from ahead)", "pdof_deg", ".1f", "deg"),
            ("PDOF clock", "pdof_clock", "d", "o'clock"),
            ("yaw-rate change", "delta_yaw_rate_deg_s", ".2f", "deg/s"),
            ("impulse x (own frame)", "impulse_x_N_s", ".1f", "N s"),
            ("impulse y (own frame)", "impulse_y_N_s", ".1f", "N s"),
            ("kinetic energy before", "kinetic_energy_before_J", ".0f", "J"),
            ("kinetic energy after", "kinetic_energy_after_J", ".0f", "J"),
            ("share of energy dissipated", "energy_dissipated_share_J", ".0f", "J"))
    for label, key, spec, unit in rows:
        table.add_row(label, _number(t[key], spec), _number(p[key], spec), unit)
    return table


IMPACT_BATCH = 1000  # rows of a case table solved, written and let go at a time


@contextlib.contextmanager
def _interrupt_held():
    """A Ctrl-C in the block is held until its end, then raised (in the main thread with
    Python's own handler; elsewhere nothing is held)."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    held = []
    signal.signal(signal.SIGINT, lambda *_: held.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if held:
        raise KeyboardInterrupt


def _impact_table(path: Path, out: Path, as_json: bool) -> None:
    """pitsim impact CASES.csv: every row, results.csv, errors by case and column. A table
    longer than IMPACT_BATCH rows is streamed (_impact_stream)."""
    from pitsim.reconstruction import case_table_length, iter_solved_table, solve_case_table

    total = case_table_length(path)
    try:
        if total > IMPACT_BATCH:
            solved = iter_solved_table(path)
            first = next(solved)  # the file's own problems are raised here
        else:
            rows, errors = solve_case_table(path)
    except ConfigError as exc:
        _fail(str(exc))
    from pitsim.storage import prepare_folder

    try:
        prepare_folder(out)
    except ConfigError as exc:
        _fail(str(exc))
    if total > IMPACT_BATCH:
        _impact_stream(path, out, as_json, total, first, solved)
        return
    from pitsim.tables import write_table

    write_table(rows, out / "results.csv")
    if as_json:
        print(_json_text(rows, indent=2))
    else:
        table = Table(title=f"Impacts of {path} (car 2 \"-\": a barrier)")
        for column in ("case", "|dV1| m/s", "PDOF1 deg", "clock", "dyaw1 deg/s",
                       "|dV2| m/s", "dyaw2 deg/s", "energy kJ"):
            table.add_column(column, justify="left" if column == "case" else "right",
                             no_wrap=column == "case")
        for row in rows:
            if row["error"]:
                table.add_row(row["case_id"], "error", "", "", "", "", "", "")
                continue
            barrier = row["v2_name"] == "barrier"
            table.add_row(row["case_id"], f"{row['v1_dv_m_s']:.3f}",
                          _number(row["v1_pdof_deg"], ".1f"), _number(row["v1_pdof_clock"], "d"),
                          f"{row['v1_dyaw_rate_deg_s']:.2f}",
                          "-" if barrier else f"{row['v2_dv_m_s']:.3f}",
                          "" if barrier else f"{row['v2_dyaw_rate_deg_s']:.2f}",
                          f"{row['energy_dissipated_J'] / 1000:.1f}")
        console.print(table)
        console.print(f"wrote {out}/results.csv ({len(rows) - _failed(rows)} of {len(rows)} "
                      f"cases computed)")
    if errors:
        _fail("\n".join(errors))


def _impact_stream(path: Path, out: Path, as_json: bool, total: int, first, solved) -> None:
    """A long case table, IMPACT_BATCH rows at a time: each batch solved is appended to
    results.csv (growing in results.csv.partial, renamed at the end or on Ctrl-C), with a
    progress bar on stderr and, with --json, its rows printed; memory holds one batch. No
    table of the cases is printed (results.csv holds them)."""
    import itertools

    from pitsim.progress import CasesProgress
    from pitsim.reconstruction import case_table_header, result_columns
    from pitsim.tables import TableAppender, write_table

    header = case_table_header(path)
    results = out / "results.csv"
    table, batch, errors = None, [], []
    computed = 0
    printed = False

    def flush():
        nonlocal batch, printed, computed
        if table is not None and batch:
            with _interrupt_held():  # a batch is written whole, or not at all
                table.append(batch)
                computed += sum(not row["error"] for row in batch)
                if as_json:
                    print((",\n" if printed else "[\n") + ",\n".join(
                        "  " + _json_text(row, indent=2).replace("\n", "\n  ")
                        for row in batch), end="", flush=True)
                    printed = True
                batch = []

    def end(interrupted: bool, failure: Exception | None = None):
        """Keep what is solved (results.csv), close --json's array and stop: Ctrl-C, or a
        file that cannot be read on (a broken line)."""
        flush()
        if table is not None:
            table.close()
        elif batch:  # no row computed yet: the errors so far
            write_table(batch, results)
        if as_json and printed:
            print("\n]")
        written = table.rows if table else len(batch)
        if interrupted:
            _interrupted(f"{results} holds the {computed} cases computed of the first "
                         f"{written} of {total} (the rest not run)")
        _fail(f"{failure}; {results} holds the {written} cases before it")

    try:
        with CasesProgress(total, 0, stderr=True) as bar:
            for row, lines in itertools.chain([first], solved):
                batch.append(row)
                errors += lines
                bar.advance(1)
                if table is None and not row["error"]:
                    table = TableAppender(results, result_columns(header, row))
                if len(batch) >= IMPACT_BATCH:
                    flush()
        flush()
    except Exception as exc:  # noqa: BLE001 - an interrupt a library wrapped, or the file
        if not isinstance(exc, ConfigError) and not _caused_by_interrupt(exc):
            raise
        end(interrupted=_caused_by_interrupt(exc), failure=exc)
    except KeyboardInterrupt:
        end(interrupted=True)
    if table is None:  # no row computed: the errors only, as a short table writes them
        write_table(batch, results)
        if as_json:
            print(_json_text(batch, indent=2))
    else:
        table.close()
        if as_json:
            print("\n]")
    if not as_json:
        console.print(f"wrote {results} ({computed} of {total} cases computed)",
                      soft_wrap=True, highlight=False)
    if errors:
        _fail("\n".join(errors))


@app.command()
def crash(
    case: Annotated[Path, typer.Argument(help=(
        "case table CSV (the columns of pitsim/validation/staged_tests.csv, one collision a "
        "row) or a TOML file of the same keys (one collision)"))],
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-crash"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Any collision from first contact to rest: both cars at the given poses and speeds, the
    impact by the collision model with the impact parameters of one rule for every case
    (docs/validation.md, "Predicted, not fitted"), then both cars' 4-DOF motion with
    successive contacts until both are at rest. Writes DIR/results.csv (for every ref_*
    column the prediction without ref_ and its error err_*) and DIR/paths.png. A bad row is
    reported by case and column, the others are still computed, and the exit code is then 2
    (3 if a case gave no result)."""
    from pitsim.crash import (
        CrashError,
        load_crash_case,
        plot_crash_paths,
        read_crash_table,
        result_row,
        simulate_crash,
    )
    from pitsim.storage import prepare_folder
    from pitsim.tables import write_table

    try:
        if case.suffix.lower() == ".csv":
            items = read_crash_table(case)
        else:
            one, keys = load_crash_case(case)
            items = [(one.case_id, keys, one, ())]
        prepare_folder(out)
    except ConfigError as exc:
        _fail(str(exc))
    rows, errors, done, code = [], [], [], BAD_INPUT
    for case_id, row, parsed, problems in items:
        lines = list(problems)
        if parsed is not None:
            try:
                result = simulate_crash(parsed)
            except CrashError as exc:
                lines, code = [str(exc)], NO_RESULT
            except ConfigError as exc:
                lines = [f"{case}: case {case_id}: {line}" for line in str(exc).splitlines()]
            else:
                rows.append(result_row(result, row))
                done.append((result, row))
                continue
        errors += lines
        rows.append({"case_id": case_id, "test": row.get("test", ""),
                     "error": " ".join(line.split(": ", 2)[-1] for line in lines)})
    try:
        write_table(rows, out / "results.csv")
        if done:
            plot_crash_paths(done, out)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    if not quiet:
        table = Table(title=f"Collisions of {case}: predicted (measured)")
        for column in ("case", "e", "mu", "|dV1| m/s", "|dV2| m/s", "v1 rest x, y m",
                       "v2 rest x, y m", "at rest"):
            table.add_column(column, justify="left" if column == "case" else "right",
                             no_wrap=column == "case")
        for row in rows:
            if row["error"]:
                table.add_row(row["case_id"], "error", "", "", "", "", "", "")
                continue

            def shown(name, spec=".2f", r=row):
                ref = r.get(f"ref_{name}")
                text = _number(r.get(name), spec)
                return text if ref is None else f"{text} ({ref:{spec}})"

            table.add_row(row["case_id"], f"{row['restitution']:.2f}",
                          f"{row['tangential_ratio']:.2f}", shown("v1_dv_m_s"),
                          shown("v2_dv_m_s"),
                          f"{shown('v1_rest_x_m', '.1f')}, {shown('v1_rest_y_m', '.1f')}",
                          f"{shown('v2_rest_x_m', '.1f')}, {shown('v2_rest_y_m', '.1f')}",
                          "yes" if row["v1_at_rest"] and row["v2_at_rest"] else "no")
        console.print(table)
        console.print(f"wrote {out}/results.csv and paths.png ({len(done)} of {len(rows)} "
                      f"cases computed)")
    if errors:
        _fail("\n".join(errors), code)


def _failed(rows: list[dict]) -> int:
    return sum(1 for row in rows if row["error"])


@app.command()
def validate(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path(
        "pitsim-validation"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
) -> None:
    """Run the published crash tests shipped with pitsim (pitsim/validation/impact_tests.csv)
    and compare: results.csv, validation.csv and .md (published vs computed |delta-V|, its
    direction and the yaw-rate change, with errors), validation.png/svg and
    validation_summary.json (median and largest errors, IIHS tests and analyses apart)."""
    from pitsim.storage import prepare_folder
    from pitsim.validation import run_validation

    try:
        prepare_folder(out)
    except ConfigError as exc:
        _fail(str(exc))
    made = run_validation(out)
    if quiet:
        return
    table = Table(title="pitsim vs published impacts (car: 1 or 2; dyaw: magnitudes where "
                        "the source gives magnitudes only)")
    for column in ("test", "car", "kind", "|dV| pub.", "|dV| pitsim", "err %", "dir. err deg",
                   "dyaw pub.", "dyaw pitsim", "err deg/s"):
        table.add_column(column, justify="left" if column in ("test", "kind") else "right",
                         no_wrap=column == "test")
    for r in made["comparison"]:
        table.add_row(r["test"], r["car"], "IIHS" if "measured" in r["reference_kind"]
                      else "analysis", f"{r['published_dv_m_s']:.2f}",
                      f"{r['computed_dv_m_s']:.2f}", f"{r['error_dv_pct']:+.1f}",
                      _number(r["error_dv_direction_deg"], "+.1f"),
                      f"{r['published_dyaw_rate_deg_s']:.1f}",
                      f"{r['computed_dyaw_rate_deg_s']:.1f}",
                      f"{r['error_dyaw_rate_deg_s']:+.1f}")
    Console(width=max(console.width, 120)).print(table)  # the numbers, never truncated
    for group, stats in made["summary"]["groups"].items():
        console.print(
            f"{group} ({stats['cases']} cars): |delta-V| error median "
            f"{stats['dv_pct']['median']:.2f} %, largest {stats['dv_pct']['largest']:.2f} %; "
            f"yaw-rate change error median {stats['dyaw_rate_deg_s']['median']:.2f} deg/s, "
            f"largest {stats['dyaw_rate_deg_s']['largest']:.2f} deg/s"
            + (f"; delta-V direction error median {stats['direction_deg']['median']:.2f} deg, "
               f"largest {stats['direction_deg']['largest']:.2f} deg"
               if stats.get("direction_deg") else ""), highlight=False)
    console.print(f"wrote results.csv, validation.csv, validation.md, validation.png/svg and "
                  f"validation_summary.json into {out}/")


study_app = typer.Typer(no_args_is_help=True, context_settings=_HELP_OPTIONS,
                        help="Parameter studies over scenario keys.")
app.add_typer(study_app, name="study")


@study_app.command("grid")
def study_grid(
    vary: Annotated[list[str], typer.Option(
        "--vary", metavar="KEY=V1,V2,...",
        help="a varied scenario key (1 to 3 of them); a unit on the last value applies to "
             "all, e.g. steering_rate=100,180,260,340deg/s")],
    assignments: SetOption = None,
    out: Annotated[str, typer.Option("--out", help="study folder" + _OUT_URL)] = "pitsim-study",
    storage_option: StorageOption = None,
    distributed: Annotated[bool, typer.Option(
        "--distributed", help="run on a local dask cluster of --workers processes")] = False,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="run on a running dask scheduler, tcp://HOST:PORT")] = None,
    workers: Annotated[int, typer.Option("--workers", help="local cluster size")] = 2,
    chunk: Annotated[int, typer.Option("--chunk", help="cases per dask task")] = 200,
    fresh: Annotated[bool, typer.Option(
        "--fresh", help="discard the finished cases in --out and start afresh")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
    table_format: FormatOption = "csv",
) -> None:
    """Run a grid of scenarios (resumable: a rerun into the same --out reuses finished cases).
    Writes results.zarr (xarray) and results.csv (or .parquet), with cases.jsonl (in this
    process) or cases.zarr (dask; always on object storage) as the log of finished cases."""
    from pitsim import storage
    from pitsim.simulation import LATE_RECONTACT
    from pitsim.studies.grid import Axis, run_grid

    try:
        axes = [Axis.parse(v) for v in vary]
        base = dict(parse_assignment(a) for a in assignments or [])
        where = storage.location(out, storage_option)
        dataset = run_grid(axes, base, where, progress=not quiet, distributed=distributed,
                           scheduler=scheduler, workers=workers, chunk=chunk, fresh=fresh,
                           table_format=table_format)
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
                      f"results.{table_format}", highlight=False)
    late = int((dataset["last_contact_time_s"] - dataset["first_contact_time_s"]
                > LATE_RECONTACT).sum())
    if late:
        _print_warnings([f"warning: {late} case(s) re-contact more than {LATE_RECONTACT:g} s "
                         f"after the first contact (see n_impulses, last_contact_time_s in "
                         f"results.csv); pursuer_after_contact = 'brake' stops that"])


@study_app.command("montecarlo")
def study_montecarlo(
    sample: Annotated[list[str], typer.Option(
        "--sample", metavar="KEY=DIST(...)",
        help="a sampled scenario key: uniform(a,b), normal(mean,sd), lognormal(mu,sigma) or "
             "triangular(low,mode,high), in the key's unit (repeatable)")],
    n: Annotated[int, typer.Option("--n", help="number of cases")] = 1000,
    seed: Annotated[int, typer.Option("--seed", help="random seed")] = 1,
    assignments: SetOption = None,
    out: Annotated[str, typer.Option("--out", help="study folder" + _OUT_URL)] = "pitsim-mc",
    storage_option: StorageOption = None,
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
    table_format: FormatOption = "csv",
) -> None:
    """A Monte Carlo study: metrics of every case in DIR/results.zarr (written as the cases
    finish) and results.csv (or .parquet), statistics.json with confidence intervals,
    histograms and a risk map. --out may be on object storage (an fsspec URL)."""
    from pitsim import storage
    from pitsim.studies.montecarlo import Sample, montecarlo_study

    try:
        samples = [Sample.parse(text) for text in sample]
        base = dict(parse_assignment(a) for a in assignments or [])
        risk_keys = tuple(k.strip() for k in risk_map.split(",")) if risk_map else None
        made = montecarlo_study(
            samples, n, seed, storage.location(out, storage_option), base, chunk=chunk,
            scheduler=scheduler, resume=resume, fresh=fresh, workers=workers,
            progress=not quiet, j_threshold=j_threshold, risk_keys=risk_keys,
            include_invalid=include_invalid, timeseries=timeseries, table_format=table_format)
    except ConfigError as exc:
        _fail(str(exc))
    except OSError as exc:
        _cannot_write(exc)
    except KeyboardInterrupt:
        _interrupted(_montecarlo_kept(out, storage_option))
    stats = made.statistics
    if not stats["succeeded"]:
        reasons = ", ".join(f"{why}: {count}" for why, count in stats["failed_reasons"].items())
        _fail(f"none of the {stats['cases']} cases gave a result ({reasons})", NO_RESULT)
    if not quiet:
        _print_montecarlo(made, out, include_invalid, timeseries, table_format)


def _montecarlo_kept(out: str, storage_option) -> str:
    """What an interrupted Monte Carlo kept: its case store (continue with --resume), or
    nothing yet when the Ctrl-C came before the store was made."""
    from pitsim import storage

    try:
        made = storage.kind(storage.location(out, storage_option) / "results.zarr") == "zarr"
    except Exception:  # noqa: BLE001 - what is there cannot be told: say the general case
        made = True
    if made:
        return (f"the finished cases are kept in {out}/results.zarr; continue with the same "
                "command and --resume")
    return f"before any case was stored in {out}/; run the same command again to start"


def _print_montecarlo(made, out: str, include_invalid: bool, timeseries: int,
                      table_format: str) -> None:
    """What a Monte Carlo study found and wrote, in a few lines."""
    stats = made.statistics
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
    console.print(f"wrote {out}/results.zarr, results.{table_format}, statistics.json"
                  + "".join(f", {p.name}" for p in made.plots if p.suffix == ".png"))
    if timeseries > 0:
        console.print(f"time series of {len(made.timeseries)} of the first {timeseries} cases "
                      f"in {out}/timeseries/ (cases without a result have none)",
                      highlight=False)


def _probability(label: str, p: dict) -> str:
    return (f"{label} = {p['estimate']:.4f} (95 % CI {p['ci95'][0]:.4f}-"
            f"{p['ci95'][1]:.4f})")


NOT_CONVERGED = 4  # pitsim reconstruct: the outputs are written, the chain is not converged


@app.command()
def reconstruct(
    evidence: Annotated[Path, typer.Argument(
        help="the evidence file: [scenario] (known keys), [unknowns] (key = prior), "
             "[evidence] (metric = { value, sigma }, SI), optional [sampler]")],
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-recon"),
    resume: Annotated[bool, typer.Option(
        "--resume", help="continue the reconstruction in --out (after a Ctrl-C, or with "
                         "a larger --max-runs)")] = False,
    fresh: Annotated[bool, typer.Option(
        "--fresh", help="discard the reconstruction in --out and start afresh")] = False,
    seed: Annotated[int | None, typer.Option(
        "--seed", help="random seed (default: [sampler] seed, else 1)")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", help="run the forward runs on a local dask cluster of N processes "
                          "(default: all cores of this process)")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="run the forward runs on a running dask scheduler, "
                            "tcp://HOST:PORT")] = None,
    max_runs: Annotated[int | None, typer.Option(
        "--max-runs", help="stop after about this many forward runs, converged or not "
                           "(default: [sampler] max_runs, else 400000)")] = None,
    include_invalid: Annotated[bool, typer.Option(
        "--include-invalid", help="let runs whose physics is not valid count (default: "
                                  "likelihood 0)")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress, no table")] = False,
) -> None:
    """The posterior of the unknown scenario keys given what was found (docs/reconstruction.md):
    DIR/reconstruction.json (median, ci90, ci50 of each unknown in SI; the best fit; each
    evidence item against its prediction; R-hat, ESS; warnings), corner.png, best_fit.png,
    best_fit/scenario.toml (pitsim run takes it) and samples.zarr. Exit 0: converged; 4:
    written but not converged (--resume with more --max-runs continues)."""
    from pitsim.studies.reconstruct.run import reconstruct as run_reconstruction
    from pitsim.studies.reconstruct.sampler import NoResultError

    def show(p: dict) -> None:
        err_console.print(f"steps {p['steps']:6d}  runs {p['runs']:9,d} of {p['max_runs']:,}  "
                          f"R-hat {p['rhat']:.3f}  ESS {p['ess']:6.0f}  {p['seconds']:6.1f} s",
                          highlight=False)

    try:
        made = run_reconstruction(evidence, out, resume=resume, fresh=fresh, seed=seed,
                                  max_runs=max_runs, workers=workers, scheduler=scheduler,
                                  include_invalid=include_invalid,
                                  progress=None if quiet else show)
    except ConfigError as exc:
        _fail(str(exc))
    except NoResultError as exc:
        _fail(str(exc), NO_RESULT)
    except OSError as exc:
        _cannot_write(exc)
    except KeyboardInterrupt:
        _interrupted(f"the samples of every finished block are kept in {out}/samples.zarr; "
                     "continue with the same command and --resume")
    if not quiet:
        _print_reconstruction(made.summary, out)
    _print_warnings(f"warning: {w}" for w in made.summary["warnings"])
    if not made.converged:
        raise typer.Exit(NOT_CONVERGED)


def _print_reconstruction(summary: dict, out: Path) -> None:
    """The unknowns' intervals (in each key's listed unit) and the evidence against the fit."""
    from pitsim.config import Unit
    from pitsim.units import from_si

    table = Table(title="posterior of the unknowns", show_header=True)
    for column in ("unknown", "median", "90 % interval", "50 % interval", "unit", "R-hat"):
        table.add_column(column, justify="left" if column in ("unknown", "unit") else "right")
    for key, u in summary["unknowns"].items():
        unit = Unit(u["listed_unit"], u["unit"])
        shown = unit.input if unit.input != "dimensionless" else ""

        def listed(value: float, unit=unit) -> str:
            return f"{from_si(value, unit.input, unit.si):.4g}"

        table.add_row(key, listed(u["median"]),
                      f"{listed(u['ci90'][0])} - {listed(u['ci90'][1])}",
                      f"{listed(u['ci50'][0])} - {listed(u['ci50'][1])}", shown,
                      f"{u['rhat']:.3f}")
    console.print(table)
    fit = Table(title="the evidence against the best fit (SI)", show_header=True)
    for column in ("evidence", "given", "sigma", "best fit", "z"):
        fit.add_column(column, justify="left" if column == "evidence" else "right")
    for name, e in summary["evidence"].items():
        fit.add_row(name, f"{e['given']:.4g}", f"{e['sigma']:.3g}", f"{e['best_fit']:.4g}",
                    f"{e['z_best_fit']:+.2f}")
    console.print(fit)
    c = summary["convergence"]
    console.print(f"{summary['status']}: {c['forward_runs']:,} forward runs, {c['steps']} steps "
                  f"of {c['walkers']} walkers, largest R-hat {c['rhat_max']:.3f}, smallest "
                  f"ESS {c['ess_min']:.0f}, {c['wall_s']:.1f} s", highlight=False)
    console.print(f"wrote {out}/reconstruction.json, corner.png, best_fit.png, "
                  f"{summary['best_fit']['scenario_toml']}, samples.zarr", highlight=False)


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
        "--animate", help="also a GIF of each case (a progress bar counts its frames)")] = False,
    table_format: FormatOption = "csv",
    pursuer: Annotated[PursuerAfterContact, typer.Option(
        "--pursuer", help="the pursuer after the hit (release: the study's first version)")
    ] = "brake",
) -> None:
    """The ESC study of figures 10-13: a mild and a severe PIT at 50 mph, target ESC on and
    off, skilled driver, the pursuer braking away after the hit. Writes the figures and
    esc_summary.json."""
    from pitsim.studies.esc import esc_study

    made = _small_study(esc_study, out, animate=animate, pursuer=pursuer,
                         table_format=table_format, progress=not quiet)
    if quiet:
        return
    table = Table(title="PIT against an ESC-equipped target (50 mph, skilled driver)")
    for column in ("case", "spins out", "heading change [deg]", "hit's yaw rate [deg/s]",
                   "peak yaw rate [deg/s] at [s]", "peak sideslip [deg]", "contacts",
                   "last contact [s]", "physics"):
        table.add_column(escape(column))  # "[deg]" is not rich markup
    for name, case in made["summary"].items():
        table.add_row(name, "yes" if case["spin_out"] else "no",
                      f"{math.degrees(case['heading_change_rad']):.0f}",
                      f"{math.degrees(case['hit_yaw_rate_rad_s']):.0f}",
                      f"{math.degrees(case['peak_yaw_rate_rad_s']):.0f} at "
                      f"{case['peak_yaw_rate_time_s']:.2f}",
                      f"{math.degrees(case['peak_sideslip_rad']):.0f}",
                      str(case["n_contacts"]), f"{case['last_contact_time_s']:.2f}",
                      "valid" if case["valid"] else f"INVALID: {case['invalid_reasons']}")
    console.print(table)
    gifs = ", the four GIFs (mild_esc_on.gif, ...)" if animate else ""
    console.print(f"wrote Figs. 10-13, esc_summary.json, {made['table'].name}{gifs} into "
                  f"{out}/", soft_wrap=True)


@app.command()
def rollover(
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("pitsim-rollover"),
    quiet: Annotated[bool, typer.Option("--quiet", help="print nothing on success")] = False,
    table_format: FormatOption = "csv",
) -> None:
    """Rollover of a high-CG target (the paper's future work): the peak lateral load transfer
    ratio of the big sedan and an SUV under the nominal PIT, 40-70 mph, road adhesion 0.8 and
    1.0. Writes rollover.png/svg, rollover_timeseries.png/svg, rollover.csv and
    rollover_summary.json."""
    from pitsim.studies.rollover import rollover_study

    summary = _small_study(rollover_study, out, table_format=table_format)
    if quiet:
        return
    table = Table(title="Peak |load transfer ratio| of the target (1 = two-wheel lift)")
    table.add_column("target (SSF)")
    table.add_column("road adhesion")
    from pitsim.units import from_si

    speeds = sorted({c["speed_m_s"] for c in summary["cases"]})  # SI in the summary
    for speed in speeds:
        table.add_column(f"{from_si(speed, 'mph', 'm/s'):.0f} mph", justify="right")
    ssf = summary["static_stability_factor"]
    for vehicle in ssf:
        for mu in sorted({c["road_friction"] for c in summary["cases"]}):
            cells = []
            for speed in speeds:
                case = next(c for c in summary["cases"] if c["target_vehicle"] == vehicle
                            and c["road_friction"] == mu and c["speed_m_s"] == speed)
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
    table_format: FormatOption = "csv",
) -> None:
    """Front- vs rear-wheel drive (the paper's future work): the mild and severe PIT at 50 mph
    with the target's throttle held after the hit, front, all or rear wheels driven. Writes
    drivetrain.png/svg, drivetrain_timeseries.png/svg, drivetrain.csv and
    drivetrain_summary.json."""
    from pitsim.studies.drivetrain import DRIVETRAINS, drivetrain_study

    summary = _small_study(drivetrain_study, out, table_format=table_format)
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
            math.degrees(case["heading_change_rad"])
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


@app.command("compile")
def compile_command(quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="print nothing")] = False) -> None:
    """Compile the core for this machine now, into numba's cache: single runs, the batch of
    the studies and the crashes of reconstructions. Nothing needs it (a single run is
    interpreted until the core is compiled, the first study compiles it); it is for a
    container image or a cluster's workers, so that no later process compiles."""
    from pitsim.config import Scenario
    from pitsim.config.crash import CrashCase
    from pitsim.core import interpret
    from pitsim.core.batch import run_batch, stack_rows
    from pitsim.core.crash_batch import run_crash_batch
    from pitsim.core.run import run_maneuver
    from pitsim.core.run.crash import run_crash
    from pitsim.crash import simulate_crash, simulate_crash_batch
    from pitsim.simulation import pack_scenario, simulate, simulate_rows

    case = CrashCase.model_validate(_COMPILE_CRASH)
    entries = (run_maneuver, run_batch, run_crash, run_crash_batch)
    ready = all(interpret.compiled_ready(entry) for entry in entries)
    start = time.monotonic()
    with _compiling_the_core(quiet, always=not ready), interpret.using("compiled"):
        simulate()
        simulate_rows(stack_rows([pack_scenario(Scenario(duration_after_contact=0.2))]))
        simulate_crash(case)
        simulate_crash_batch([case])
    if ready and not quiet:
        console.print(f"the core is compiled for this machine already (numba's cache): "
                      f"loaded in {time.monotonic() - start:.1f} s", style="dim")


# two cars of the staged tests' size in an offset side impact: what `pitsim compile` runs
_COMPILE_CRASH = {
    "case_id": "compile", "road_friction": 0.8, "duration_s": 1.0,
    **{car: {"name": car, "mass_kg": 1500.0, "yaw_inertia_kg_m2": 2800.0,
             "cg_to_front_m": 2.0, "cg_to_rear_m": 2.6, "width_m": 1.8, "wheelbase_m": 2.7,
             "cg_to_front_axle_m": 1.1, "wheels": "locked", **pose}
       for car, pose in (("v1", {"x_m": -3.0, "y_m": -1.5, "heading_deg": 0.0,
                                 "speed_m_s": 15.0}),
                         ("v2", {"x_m": 0.0, "y_m": 0.0, "heading_deg": 90.0,
                                 "speed_m_s": 5.0}))}}


@app.command("app")
def app_command(
    port: Annotated[int, typer.Option("--port", help="port to listen on")] = 5006,
    host: Annotated[str, typer.Option(
        "--host", help="address to listen on; anything but 127.0.0.1 exposes the app, which "
                       "has no login, to the network")] = "127.0.0.1",
    no_browser: Annotated[bool, typer.Option(
        "--no-browser", help="do not open a browser tab")] = False,
    folder: Annotated[Path | None, typer.Option(
        "--folder", help="the only folder the app reads: studies to open, vehicle and "
                         "controller TOML files")] = None,
) -> None:
    """Explore a PIT live in the browser: every scenario key as a control, the top view, the
    time series and the metrics, compare, load/save, studies. Ctrl-C stops the server.
    Needs the app extra: pip install "pitsim[app]"."""
    try:
        from pitsim.app.server import LOCAL, serve
    except ImportError as exc:
        _fail(f"pitsim app needs the app extra: pip install \"pitsim[app]\" ({exc.name} is "
              "missing)")
    if folder is not None and not folder.is_dir():
        _fail(f"--folder {folder}: no such folder")
    if not 0 <= port <= 65535:
        _fail(f"--port {port}: must be between 0 and 65535")
    if host not in LOCAL:
        print(f"warning: --host {host}: the app has no login; anyone who reaches this "
              "address can use it and read the --folder", file=sys.stderr)
    try:
        serve(host, port, folder, open_browser=not no_browser, announce=console.print)
    except OSError as exc:
        _fail(f"--host {host} --port {port}: cannot listen ({exc.strerror or exc})")
    console.print("pitsim app stopped")


def main() -> None:
    """Entry point: no traceback for an interrupt; exit code 130 as shells expect."""
    sys.unraisablehook = _reraise_swallowed_interrupt
    # a Ctrl-C while zarr waits for its event loop leaves zarr's coroutine unawaited, and
    # Python warns about it as the interrupt unwinds, before any handler here
    warnings.filterwarnings("ignore", message="coroutine .* was never awaited",
                            category=RuntimeWarning)
    try:
        app()
    except KeyboardInterrupt:  # outside typer's own handling (it exits with 130 silently)
        _settled_shutdown()
        print("interrupted", file=sys.stderr)
        sys.exit(_INTERRUPTED)
    except Exception as exc:
        if not _caused_by_interrupt(exc):
            raise
        _settled_shutdown()
        print("interrupted", file=sys.stderr)
        sys.exit(_INTERRUPTED)
    except SystemExit as exc:
        if exc.code == _INTERRUPTED and not _announced:
            print("interrupted", file=sys.stderr)
        raise


def _caused_by_interrupt(exc: BaseException) -> bool:
    """Whether an error was raised because a Ctrl-C interrupted a library: pydantic-core,
    for one, turns a KeyboardInterrupt raised while it builds a validator into a
    SchemaError whose message or cause chain names it."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt) or "KeyboardInterrupt" in str(exc):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


if __name__ == "__main__":
    main()
