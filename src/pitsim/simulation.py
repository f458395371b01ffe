"""Scenario -> Result: resolve the configuration, call the compiled core, name the output."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from pitsim import results
from pitsim.config import (
    DRIVE_FRONT_SHARE,
    ConfigError,
    Scenario,
    Vehicle,
    check_controller_files,
    is_existing_file,
    load_driver,
    load_esc,
    load_vehicle,
)
from pitsim.core import interpret
from pitsim.core import run as core_run
from pitsim.core.batch import pack_case, run_batch, stack_rows
from pitsim.core.control import CHANNELS, InputTables, no_tables
from pitsim.core.impact import (
    CONSISTENT,
    LINEAR_INCREMENT,
    PAPER_LITERAL,
    SATURATED,
    compliant_damping_ratio,
)
from pitsim.core.measures import METRIC_NAMES, load_transfer_series
from pitsim.core.tires import SLIP_BOUNDED, SLIP_PAPER
from pitsim.core.types import NO_DRIVER, NO_ESC, ImpactCoefficients, ModelOptions
from pitsim.metrics import Metrics, index_j, metrics_of, validity_record, yaw_weight
from pitsim.reconstruction import contact_outputs
from pitsim.results import STATUS_CORE_ERROR, BatchResult, Contact, batch_inputs

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd  # imported where used (with xarray, about 0.5 s): a run needs neither
    import xarray as xr

__all__ = ["COARSE_STEPS", "CORE_INPUTS", "CORE_RECORDS", "LATE_RECONTACT", "MADE_WHOLE",
           "MAX_CONTACTS", "NOT_IN_CORE", "PURSUER_ACTIONS", "SLIDING_SPEED", "CasePacker",
           "CoreInput", "Result", "SimulationError", "Track", "cached_vehicle",
           "contact_counts", "core_inputs", "core_records", "input_tables",
           "late_recontact_warning", "pack_scenario", "simulate", "simulate_batch",
           "simulate_rows", "target_params"]

MAX_CONTACTS = 200
COARSE_STEPS = 4  # integration = "fast": steps of time_step merged at most (core.run)
SLIDING_SPEED = 0.05  # [m/s] regularisation of the compliant contact's friction (tanh)


class SimulationError(RuntimeError):
    """A run that cannot give a trustworthy answer; the message says why."""


@dataclass(frozen=True)
class Track:
    """Time series of one car: global pose, body-frame motion and steering (SI).

    Each field declares its unit (``fields(Track)[i].metadata["units"]``), which names the
    columns of timeseries.csv (``target_yaw_rate_rad_s``).
    """

    X: np.ndarray = field(metadata={"units": "m"})  # global, along the road
    Y: np.ndarray = field(metadata={"units": "m"})  # global, left positive
    heading: np.ndarray = field(metadata={"units": "rad"})
    vx: np.ndarray = field(metadata={"units": "m/s"})  # body frame
    vy: np.ndarray = field(metadata={"units": "m/s"})  # body frame
    yaw_rate: np.ndarray = field(metadata={"units": "rad/s"})
    roll_rate: np.ndarray = field(metadata={"units": "rad/s"})
    roll_angle: np.ndarray = field(metadata={"units": "rad"})
    steer: np.ndarray = field(metadata={"units": "rad"})  # front road-wheel angle

    def sample(self, index: int | slice | np.ndarray) -> Track:
        """Take some samples of every series.

        Parameters
        ----------
        index : int, slice or array of int
            Which samples.

        Returns
        -------
        Track
            The same car at those samples.
        """
        return Track(*(getattr(self, f.name)[index] for f in fields(self)))


@dataclass(frozen=True, repr=False)
class Result:
    """Everything one run computed: named time series, contacts and metrics (SI).

    ``to_xarray()`` and ``to_dataframe()`` give it labelled (pitsim.results); ``summary()``
    is the content of summary.json.
    """

    scenario: Scenario
    target_vehicle: Vehicle
    pursuer_vehicle: Vehicle
    time: np.ndarray  # [s]
    target: Track
    pursuer: Track
    gap: np.ndarray  # signed gap between the outlines [m] (< 0: overlap)
    contact_force: np.ndarray  # normal contact force on the target [N]
    brake_pressure: np.ndarray  # (n, 4) target brake pressures FL, FR, RL, RR [Pa]
    j: np.ndarray  # index J of the target (Eq. 15) [m/s]
    contacts: list[Contact]
    metrics: Metrics
    load_transfer: np.ndarray  # the target's lateral load transfer ratio LTR [-] (+-1: lift)

    def __repr__(self) -> str:
        return results.run_repr(self)

    def _repr_html_(self) -> str:
        return results.run_html(self)

    def to_xarray(self, interval: float = 0.0) -> xr.Dataset:
        """The run as a Dataset.

        Parameters
        ----------
        interval : float, optional
            Sampling of the time series [s]; 0 (the default) keeps every integration step.

        Returns
        -------
        xarray.Dataset
            Along ``time``: both cars' states, J, the load transfer ratio, the gap, the
            contact force and the brake pressures; along ``contact``: every field of each
            impulse (``contact_...``); every metric as a scalar. SI units, each with its
            ``units`` and ``long_name`` attributes; the scenario and both vehicles as JSON
            attributes.
        """
        return results.run_dataset(self, interval)

    def to_dataframe(self, interval: float = 0.0) -> pd.DataFrame:
        """The time series as a table indexed by time.

        Parameters
        ----------
        interval : float, optional
            Sampling [s]; 0 (the default) keeps every integration step.

        Returns
        -------
        pandas.DataFrame
            The columns of timeseries.csv (the unit ends each name), index ``time_s``.
        """
        import pandas as pd

        return pd.DataFrame(self.timeseries(interval)).set_index("time_s")

    def summary(self) -> dict:
        """The content of summary.json.

        Returns
        -------
        dict
            ``metrics``, ``scenario`` (SI, marked ``units = "SI"``: it reproduces this run),
            both vehicles and ``contacts``.
        """
        return {
            "pitsim_version": _version(),
            "metrics": self.metrics.as_dict(),
            "validity": validity_record(self.metrics),
            "scenario": self.scenario.model_dump(),
            "scenario_units": "SI (m, s, kg, rad); speeds m/s, rates rad/s",
            "target_vehicle": self.target_vehicle.model_dump(),
            "pursuer_vehicle": self.pursuer_vehicle.model_dump(),
            "contacts": [self._contact_dict(c) for c in self.contacts],
        }

    def _contact_dict(self, contact: Contact) -> dict:
        """Contact.as_dict, and for a collision-model contact what it did to each car
        (pitsim.reconstruction.contact_outputs: target_delta_v_m_s, ..., energy)."""
        out = contact.as_dict()
        if contact.model == "collision_model":
            outcome = contact_outputs(contact, self.target_vehicle, self.pursuer_vehicle)
            for car in ("target", "pursuer"):
                out.update({f"{car}_{k}": v for k, v in outcome[car].items()})
            out["energy_dissipated_J"] = outcome["energy_dissipated_J"]
        return out

    def timeseries(self, interval: float | None = None) -> dict[str, np.ndarray]:
        """Named columns of timeseries.csv.

        Parameters
        ----------
        interval : float or None, optional
            Sampling [s]; 0 keeps every integration step, None the scenario's
            ``output_interval``.

        Returns
        -------
        dict of str to numpy.ndarray
            Columns by name, the unit ending each name (``target_yaw_rate_rad_s``).
        """
        interval = self.scenario.output_interval if interval is None else interval
        index = _sample_index(self.time, interval)
        columns = {"time_s": self.time[index]}
        for car, track in (("target", self.target), ("pursuer", self.pursuer)):
            for f in fields(Track):
                name = results.with_unit(f.name, f.metadata["units"])
                columns[f"{car}_{name}"] = getattr(track, f.name)[index]
        columns["J_m_s"] = self.j[index]
        columns["target_load_transfer_ratio"] = self.load_transfer[index]
        columns["gap_m"] = self.gap[index]
        columns["contact_force_N"] = self.contact_force[index]
        for w, wheel in enumerate(("FL", "FR", "RL", "RR")):
            columns[f"target_brake_{wheel}_Pa"] = self.brake_pressure[index, w]
        return columns


LATE_RECONTACT = 1.0  # [s] after the first contact: a contact this late is worth a warning


def contact_counts(result: Result) -> dict:
    """Number of contacts (impulses) and the start of the last one, for study summaries."""
    return {"n_contacts": len(result.contacts),
            "last_contact_time_s": result.contacts[-1].time,
            "contact_times_s": [c.time for c in result.contacts]}


def late_recontact_warning(contacts: list, label: str = "") -> str | None:
    """One warning line when a contact starts more than LATE_RECONTACT after the first one
    (the pursuer running into the target again: the set-up may be unrealistic), else None."""
    late = [c for c in contacts[1:] if c.time - contacts[0].time > LATE_RECONTACT]
    if not late:
        return None
    times = ", ".join(f"{c.time:.2f}" for c in late)
    where = f"{label}: " if label else ""
    return (f"warning: {where}{len(late)} re-contact(s) more than {LATE_RECONTACT:g} s after "
            f"the first contact ({contacts[0].time:.2f} s) at t = {times} s; the pursuer "
            f"keeps running into the target (pursuer_after_contact = 'brake' stops that)")


def _version() -> str:
    """pitsim's version, read from the installed metadata on first use (pitsim.__getattr__)."""
    from pitsim import __version__

    return __version__


def _sample_index(time: np.ndarray, interval: float) -> np.ndarray:
    if interval <= 0:
        return np.arange(len(time))
    grid = np.arange(time[0], time[-1] + 0.5 * interval, interval)
    index = np.unique(np.clip(np.searchsorted(time, grid - 1e-9), 0, len(time) - 1))
    if index[-1] != len(time) - 1:
        index = np.append(index, len(time) - 1)
    return index


PURSUER_ACTIONS = {"continue": core_run.AFTER_CONTINUE, "hold": core_run.AFTER_HOLD,
                   "release": core_run.AFTER_RELEASE, "brake": core_run.AFTER_BRAKE,
                   "evade": core_run.AFTER_EVADE}


# --- how a scenario reaches the core ---------------------------------------------------------

class CoreInput(NamedTuple):
    """One field of one of the core's scenario records, and how it is made from a scenario."""

    record: str  # "maneuver" (ManeuverParams), "coefficients" (ImpactCoefficients), "options"
    field: str  # the record's field
    keys: tuple[str, ...]  # the scenario keys (and vehicles) it is made from
    value: Callable[[Scenario, Vehicle, Vehicle], Any]  # (scenario, target, pursuer) -> value


CORE_RECORDS = {"maneuver": core_run.ManeuverParams, "coefficients": ImpactCoefficients,
                "options": ModelOptions}


def _key(record: str, key: str, field: str | None = None) -> CoreInput:
    """A field that is the scenario's value of ``key`` as it is (SI)."""
    return CoreInput(record, field or key, (key,), lambda s, target, pursuer: getattr(s, key))


def _target_impact_offset(s: Scenario, target: Vehicle, pursuer: Vehicle) -> float:
    if s.target_impact_offset > target.rear_overhang:
        raise ConfigError(
            f"target_impact_offset = {s.target_impact_offset:g} m lies behind the target's "
            f"body: must be between 0 and its rear_overhang {target.rear_overhang:g} m")
    return s.target_impact_offset


def _pursuer_impact_offset(s: Scenario, target: Vehicle, pursuer: Vehicle) -> float:
    if s.pursuer_impact_offset > pursuer.front_overhang:
        raise ConfigError(
            f"pursuer_impact_offset = {s.pursuer_impact_offset:g} m lies ahead of the "
            f"pursuer's body: must be between 0 and its front_overhang "
            f"{pursuer.front_overhang:g} m")
    return s.pursuer_impact_offset


# The one declaration of how the scenario keys reach the core's ManeuverParams,
# ImpactCoefficients and ModelOptions: every field of the three, once, with the keys it is made
# from. core_inputs makes the records from it; CasePacker remakes only the fields of the keys
# a study varies. The keys that reach the core through whole records instead are MADE_WHOLE's.
CORE_INPUTS = (
    _key("maneuver", "speed"),
    _key("maneuver", "lateral_clearance"),
    _key("maneuver", "steering_rate"),
    _key("maneuver", "steer_start"),
    CoreInput("maneuver", "target_impact_offset", ("target_impact_offset", "target_vehicle"),
              _target_impact_offset),
    CoreInput("maneuver", "pursuer_impact_offset", ("pursuer_impact_offset", "pursuer_vehicle"),
              _pursuer_impact_offset),
    _key("maneuver", "impact_height"),
    CoreInput("maneuver", "side", ("side",),
              lambda s, target, pursuer: 1.0 if s.side == "right" else -1.0),
    CoreInput("maneuver", "pursuer_action", ("pursuer_after_contact",),
              lambda s, target, pursuer: PURSUER_ACTIONS[s.pursuer_after_contact]),
    _key("maneuver", "duration_after_contact"),
    _key("maneuver", "time_step"),
    _key("maneuver", "separation_distance"),
    _key("maneuver", "max_time_to_contact"),
    CoreInput("maneuver", "max_contacts", (), lambda s, target, pursuer: MAX_CONTACTS),
    CoreInput("maneuver", "recontact_duration", ("recontact_duration", "collision_duration"),
              lambda s, target, pursuer: s.resolved_recontact_duration()),
    CoreInput("maneuver", "recontact_damping_ratio", ("restitution",),
              lambda s, target, pursuer: interpret.call(compliant_damping_ratio, s.restitution)),
    CoreInput("maneuver", "sliding_speed", (), lambda s, target, pursuer: SLIDING_SPEED),
    CoreInput("maneuver", "control_period", ("control_period", "time_step"),
              lambda s, target, pursuer: max(s.control_period, s.time_step)),
    CoreInput("maneuver", "target_drive_force", ("target_throttle", "target_vehicle"),
              lambda s, target, pursuer: target.mass * s.target_throttle),
    CoreInput("maneuver", "pursuer_speed", ("pursuer_speed", "speed"),
              lambda s, target, pursuer: s.speed if s.pursuer_speed is None
              else s.pursuer_speed),
    CoreInput("maneuver", "pursuer_start_x", ("pursuer_start_x",),
              lambda s, target, pursuer: math.nan if s.pursuer_start_x is None
              else s.pursuer_start_x),
    _key("maneuver", "pursuer_reaction_delay", "reaction_delay"),
    _key("maneuver", "pursuer_evade_angle", "evade_angle"),
    CoreInput("maneuver", "coarse_steps", ("integration",),
              lambda s, target, pursuer: COARSE_STEPS if s.integration == "fast" else 1),
    CoreInput("maneuver", "until_rest", ("until_rest",),
              lambda s, target, pursuer: s.until_rest == "on"),
    _key("coefficients", "restitution"),
    _key("coefficients", "tangential_ratio"),
    _key("coefficients", "collision_duration", "duration"),
    _key("options", "road_friction"),
    CoreInput("options", "slip_model", ("slip_model",),
              lambda s, target, pursuer: SLIP_PAPER if s.slip_model == "paper"
              else SLIP_BOUNDED),
    CoreInput("options", "collision_model", ("collision_model",),
              lambda s, target, pursuer: PAPER_LITERAL if s.collision_model == "paper_literal"
              else CONSISTENT),
    CoreInput("options", "impact_tire_law", ("impact_tire_law",),
              lambda s, target, pursuer: SATURATED if s.impact_tire_law == "saturated"
              else LINEAR_INCREMENT),
)

# The core's other inputs, each made whole from these keys (core_inputs, target_params).
MADE_WHOLE = {"target": ("target_vehicle", "target_drivetrain"), "pursuer": ("pursuer_vehicle",),
              "esc": ("target_esc", "esc_file"), "driver": ("target_driver", "driver_file"),
              "tables": ("target_inputs", "pursuer_inputs")}
NOT_IN_CORE = ("output_interval",)  # the sampling of timeseries.csv, after the run


def core_records(scenario: Scenario, target: Vehicle, pursuer: Vehicle,
                 rows=CORE_INPUTS) -> dict[str, dict[str, Any]]:
    """The values of the fields ``rows`` declare, by record: {record: {field: value}}."""
    values: dict[str, dict[str, Any]] = {name: {} for name in CORE_RECORDS}
    for row in rows:
        values[row.record][row.field] = row.value(scenario, target, pursuer)
    return values


def core_inputs(scenario: Scenario, target: Vehicle, pursuer: Vehicle):
    """The core's named inputs for a validated scenario: (ManeuverParams, ImpactCoefficients,
    ModelOptions, EscParams, DriverParams, InputTables)."""
    values = core_records(scenario, target, pursuer)
    maneuver, coefficients, options = (kind(**values[name])
                                       for name, kind in CORE_RECORDS.items())
    check_controller_files(scenario.esc_file if scenario.target_esc == "off" else "default",
                           scenario.driver_file if scenario.target_driver == "none"
                           else "default")
    esc = load_esc(scenario.esc_file).params() if scenario.target_esc == "on" else NO_ESC
    driver = NO_DRIVER if scenario.target_driver == "none" else \
        load_driver(scenario.target_driver, scenario.driver_file).params()
    return maneuver, coefficients, options, esc, driver, input_tables(scenario)


def input_tables(scenario: Scenario) -> InputTables:
    """Both cars' input tables as the core's arrays (pitsim.core.control.InputTables)."""
    channels = {}
    for car in ("target", "pursuer"):
        table = getattr(scenario, f"{car}_inputs")
        if table is not None:
            for column, (time, values) in table.channels().items():
                name = "steer" if column == "steering_wheel_angle" else column
                channels[CHANNELS.index(f"{car}_{name}")] = (time, values)
    if not channels:
        return no_tables()
    width = max(len(t) for t, _ in channels.values())
    time = np.zeros((len(CHANNELS), width))
    value = np.zeros((len(CHANNELS), width))
    count = np.zeros(len(CHANNELS), dtype=np.int64)
    for c, (t, v) in channels.items():
        time[c, : len(t)] = t
        value[c, : len(v)] = v
        count[c] = len(t)
    return InputTables(time, value, count)


def simulate(scenario: Scenario | None = None) -> Result:
    """Simulate one PIT maneuver.

    From the start of the pursuer's steering until ``duration_after_contact`` after the
    first contact.

    Parameters
    ----------
    scenario : Scenario, optional
        The maneuver; None is the paper's nominal case (``Scenario()``).

    Returns
    -------
    Result
        Time series, contacts and metrics (SI); ``.to_xarray()``, ``.to_dataframe()``.

    Raises
    ------
    ConfigError
        If the scenario is inconsistent with its vehicles.
    SimulationError
        If the physics cannot give an answer (no contact, a collision solve that does not
        converge, ...).
    """
    scenario = scenario or Scenario()
    target = cached_vehicle(scenario.target_vehicle, "target_vehicle")
    pursuer = cached_vehicle(scenario.pursuer_vehicle, "pursuer_vehicle")
    inputs = core_inputs(scenario, target, pursuer)
    params = target_params(scenario, target)
    interpret.mode()  # a bad PITSIM_CORE raises its own ValueError, not a physics error
    try:
        raw = interpret.call(core_run.run_maneuver, inputs[0], inputs[1], params,
                             pursuer.params(), *inputs[2:])
    except Exception as exc:  # a numerical breakdown in the compiled core (a singular solve)
        raise SimulationError(f"the physics broke down for this scenario ({_core_error(exc)})"
                              ) from None
    _check_status(raw, scenario)
    n = raw.n_samples
    time = raw.time[:n].copy()
    target_track = _track(raw.target[:n], raw.target_steer[:n])
    pursuer_track = _track(raw.pursuer[:n], raw.pursuer_steer[:n])
    contacts = [Contact.from_row(row) for row in raw.contacts[: raw.n_contacts]]
    j = index_j(target_track.vy, target_track.yaw_rate,
                yaw_weight(target_track.vx, params))
    gap = raw.gap[:n].copy()
    options = inputs[2]
    load_transfer = interpret.call(load_transfer_series, raw, params, options)
    metrics = metrics_of(raw, params, pursuer.params(), load_transfer)
    return Result(scenario, target, pursuer, time, target_track, pursuer_track, gap,
                  raw.contact_force[:n].copy(), raw.brake_pressure[:n].copy(), j, contacts,
                  metrics, load_transfer)


def _track(states: np.ndarray, steer: np.ndarray) -> Track:
    return Track(*(states[:, i].copy() for i in range(8)), steer.copy())


def _check_status(raw, scenario: Scenario) -> None:
    if raw.status == core_run.STATUS_OK:
        return
    if raw.status == core_run.STATUS_NO_CONTACT:
        raise SimulationError(
            f"the pursuer never reached the target within max_time_to_contact = "
            f"{scenario.max_time_to_contact:g} s of steering (lateral_clearance = "
            f"{scenario.lateral_clearance:g} m, steering_rate = "
            f"{math.degrees(scenario.steering_rate):g} deg/s)")
    if raw.status == core_run.STATUS_NOT_CONVERGED:
        row = Contact.from_row(raw.contacts[raw.n_contacts - 1])
        hints = []  # only the changes that apply to this scenario
        if scenario.collision_model != "consistent":
            hints.append("collision_model = 'consistent'")
        if scenario.collision_duration > 0:
            hints.append("a shorter collision_duration (0: the impulsive limit)")
        if scenario.slip_model == "paper":
            hints.append("slip_model = 'bounded'")
        raise SimulationError(
            f"the collision model did not converge for contact {raw.n_contacts - 1} at "
            f"t = {row.time:.4f} s (Newton: {row.iterations} iterations, residual "
            f"{row.residual:.2e})" + (f"; try {' or '.join(hints)}" if hints else ""))
    if raw.status == core_run.STATUS_NOT_FINITE:
        why = ("; with slip_model = 'paper' this happens when a car's vx reaches 0 (the "
               "paper's slip divides by vx): use slip_model = 'bounded'"
               if scenario.slip_model == "paper" else "")
        raise SimulationError(
            f"a state became infinite or NaN at t = {raw.time[raw.n_samples - 1]:.4f} s{why}")
    if raw.status == core_run.STATUS_TOO_MANY_CONTACTS:
        raise SimulationError(
            f"more than {MAX_CONTACTS} contacts: the cars stay locked together; shorten "
            f"duration_after_contact or use pursuer_after_contact = 'brake'")
    raise SimulationError(f"the core returned an unknown status {raw.status}")




def pack_scenario(scenario: Scenario) -> np.ndarray:
    """The packed core inputs of one scenario (pitsim.core.batch)."""
    target = cached_vehicle(scenario.target_vehicle, "target_vehicle")
    pursuer = cached_vehicle(scenario.pursuer_vehicle, "pursuer_vehicle")
    inputs = core_inputs(scenario, target, pursuer)
    return pack_case(inputs[0], inputs[1], target_params(scenario, target), pursuer.params(),
                     *inputs[2:])


class CasePacker:
    """Packs validated scenarios that differ from one base scenario in ``keys`` only, the same
    rows as ``pack_scenario`` bit for bit. When no key is one of MADE_WHOLE's, the core inputs
    of the base are made once and each case remakes only the fields that CORE_INPUTS makes
    from its keys (about 0.02 ms instead of 0.07 ms a case); otherwise, or without a base
    (None), each case is packed in full."""

    def __init__(self, base: Scenario | None, keys):
        self.keys = tuple(keys)
        self._inputs = None
        whole = {key for keys in MADE_WHOLE.values() for key in keys}
        if base is None or set(self.keys) & whole:
            return
        target = cached_vehicle(base.target_vehicle, "target_vehicle")
        pursuer = cached_vehicle(base.pursuer_vehicle, "pursuer_vehicle")
        try:
            maneuver, coefficients, options, esc, driver, tables = \
                core_inputs(base, target, pursuer)
        except ConfigError:  # every case says so itself, packed in full
            return
        self._vehicles = (target, pursuer)
        self._rows = tuple(row for row in CORE_INPUTS if set(row.keys) & set(self.keys))
        self._inputs = {"maneuver": maneuver, "coefficients": coefficients,
                        "target": target_params(base, target), "pursuer": pursuer.params(),
                        "options": options, "esc": esc, "driver": driver, "tables": tables}

    def pack(self, scenario: Scenario) -> np.ndarray:
        """The packed row of one scenario (pack_scenario)."""
        if self._inputs is None:
            return pack_scenario(scenario)
        inputs = dict(self._inputs)
        for name, values in core_records(scenario, *self._vehicles, rows=self._rows).items():
            if values:
                inputs[name] = inputs[name]._replace(**values)
        return pack_case(**inputs)


def target_params(scenario: Scenario, target: Vehicle):
    """The target's core parameters, with the scenario's drivetrain if it names one."""
    params = target.params()
    if scenario.target_drivetrain != "vehicle":
        params = params._replace(drive_front_share=DRIVE_FRONT_SHARE[scenario.target_drivetrain])
    return params


_VEHICLES: dict[tuple, Vehicle] = {}


def cached_vehicle(name: str, label: str) -> Vehicle:
    """load_vehicle, remembered per preset name or per file and its modification time."""
    path = Path(name)
    stamp = path.stat().st_mtime_ns if is_existing_file(path) else None
    key = (name, label, stamp)
    if key not in _VEHICLES:
        _VEHICLES[key] = load_vehicle(name, label)
    return _VEHICLES[key]


def simulate_batch(scenarios: Iterable[Scenario]) -> BatchResult:
    """Run many scenarios in parallel on all cores.

    The physics and metrics are those of ``simulate``, bit for bit.

    Parameters
    ----------
    scenarios : iterable of Scenario
        The cases, in order.

    Returns
    -------
    BatchResult
        Every case's metrics (no time series); the keys in which the scenarios differ are
        its coordinates (``to_xarray()``, ``to_dataframe()``).

    Raises
    ------
    ConfigError
        If a scenario is inconsistent with its vehicles (as ``simulate`` would).
    """
    scenarios = list(scenarios)
    rows = stack_rows([pack_scenario(s) for s in scenarios])
    batch = simulate_rows(rows)
    inputs, constants = batch_inputs(scenarios)
    return BatchResult(batch.status, batch.summaries, inputs, constants)


def simulate_rows(rows: np.ndarray) -> BatchResult:
    """Run packed rows (pack_scenario) in parallel."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    try:
        status, summaries = run_batch(rows)
    except Exception:  # one case broke the core down, and with it the parallel batch:
        # run the cases one by one, so that the others keep their results
        status = np.full(len(rows), STATUS_CORE_ERROR, dtype=np.int64)
        summaries = np.full((len(rows), len(METRIC_NAMES)), np.nan)
        for i in range(len(rows)):
            try:
                one_status, one_summary = run_batch(rows[i:i + 1])
            except Exception:
                continue
            status[i], summaries[i] = one_status[0], one_summary[0]
    return BatchResult(status, summaries)


def _core_error(exc: BaseException) -> str:
    """The innermost cause of an error the compiled core raised, in one line."""
    while exc.__cause__ is not None:
        exc = exc.__cause__
    return f"{type(exc).__name__}: {str(exc)[:160]}"
