"""Any collision from first contact to rest (``pitsim crash``), predicted, not fitted.

A case gives two cars (mass, yaw inertia, outline, axles) at their poses, speeds and yaw rates
at first contact, the road's friction and each car's wheels (rolling, braked, locked). Each
car is the big sedan of Table 1 scaled to the case's mass, axle loads and size
(``crash_vehicle``); the impact's restitution, tangential impulse and duration come from one
rule for every case (``IMPACT_RULE``, docs/validation.md "Predicted, not fitted"); then both
cars follow the 4-DOF model with successive contacts until both are at rest or the cap
(pitsim.core.run.crash). Car 1 (``v1_*``) is the core's target, car 2 (``v2_*``) its pursuer.

Case tables have the columns of pitsim/validation/staged_tests.csv (``CRASH_COLUMNS``, each
declared once); results.csv holds, for every ``ref_*`` column, the prediction under the same
name without ``ref_`` and its error ``err_*``. ``simulate_crash_batch`` runs many cases on the
compiled batch path (pitsim.core.crash_batch): the forward model of a reconstruction.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from pitsim.config import ConfigError, Unit, Vehicle, format_validation_error, load_vehicle
from pitsim.config.crash import CRASH_CARS, CrashCar, CrashCase
from pitsim.core import interpret
from pitsim.core.crash_batch import (
    CRASH_MOTION,
    IMPACT_USED,
    first_episode_delta_v,
    pack_crash,
    run_crash_batch,
)
from pitsim.core.impact import LINEAR_INCREMENT
from pitsim.core.measures import METRIC_NAMES, load_transfer_series
from pitsim.core.run import CONTACT_FIELDS, STATUS_OK
from pitsim.core.run.crash import CrashParams, ImpactRule, run_crash
from pitsim.core.tires import SLIP_BOUNDED
from pitsim.core.types import CONSISTENT, GRAVITY, ModelOptions
from pitsim.metrics import Metrics, metrics_of
from pitsim.tables import finite

__all__ = [
    "BASE_VEHICLE",
    "CASE_KEYS",
    "CRASH_COLUMNS",
    "CRASH_METRICS",
    "IMPACT_RULE",
    "LOCKED_DEMAND",
    "META_COLUMNS",
    "REFERENCE_COLUMNS",
    "ROLLING_RESISTANCE",
    "CrashResult",
    "case_columns",
    "case_rule",
    "case_with",
    "crash_case_from_row",
    "crash_inputs",
    "crash_key_field",
    "crash_outputs",
    "crash_unknown_unit",
    "crash_vehicle",
    "load_crash_case",
    "read_crash_table",
    "reference_comparison",
    "run_crash_rows",
    "simulate_crash",
    "simulate_crash_batch",
]

MPH = 0.44704  # [m/s]
# The one impact rule of every case (docs/validation.md, "Predicted, not fitted"): e = 0.3 up
# to a normal closing speed of 5 mph, 0.1 from 15 mph, linear between (Howard, Bomar & Bare,
# SAE 931842: e "in the 0.2 to 0.4 range" at low speeds, "approximately 0.1" at medium and
# high speeds); the contact points stop sliding (Brach's critical ratio mu_0, the full impact
# of Kudlich-Slibar) unless that needs more than mu_c = 0.6 Pn; Delta t = 0.1 s.
IMPACT_RULE = ImpactRule(restitution_slow=0.3, closing_slow=5 * MPH, restitution_fast=0.1,
                         closing_fast=15 * MPH, contact_friction=0.6, duration=0.1)
ROLLING_RESISTANCE = 0.015  # f_r: a rolling car decelerates at f_r g (Gillespie, 1992, ch. 4)
LOCKED_DEMAND = 5.0  # locked wheels: a brake demand of this x mu_R g locks every wheel
BASE_VEHICLE = "big_sedan"  # scaled to each case's car (crash_vehicle)
TIME_STEP = 2.5e-3  # [s] as a maneuver's
CONTROL_PERIOD = 0.01  # [s]
SEPARATION_DISTANCE = 0.02  # [m]
MAX_CONTACTS = 200
SLIDING_SPEED = 0.05  # [m/s]
COARSE_STEPS = 4
IMPULSIVE_RECONTACT = 0.01  # [s] a successive contact's duration when the rule's Delta t is 0

CASE_KEYS = ("case_id", "road_friction", "window_start_s", "window_end_s", "duration_s",
             "restitution")
META_COLUMNS = ("test", "source", "reading")
# the measured values a case may give (pitsim/validation/README.md); each has a prediction
REFERENCE_COLUMNS = ("ref_v2_speed_m_s", "ref_v2_yaw_rate_deg_s", "ref_v2_yaw_deg",
                     "ref_v2_dx_m", "ref_v2_dy_m", "ref_v1_dv_m_s", "ref_v2_dv_m_s",
                     "ref_v1_rest_x_m", "ref_v1_rest_y_m", "ref_v2_rest_x_m", "ref_v2_rest_y_m",
                     "ref_v1_dyaw_deg", "ref_v2_dyaw_deg")
# every column of a case table, declared once: the case, its two cars, the references
CRASH_COLUMNS = (*CASE_KEYS[:1], *META_COLUMNS, *CASE_KEYS[1:],
                 *(f"{prefix}_{key}" for prefix in CRASH_CARS for key in CrashCar.model_fields),
                 *REFERENCE_COLUMNS)
REQUIRED_COLUMNS = ("case_id", *(f"{prefix}_{key}" for prefix in CRASH_CARS
                                 for key, field in CrashCar.model_fields.items()
                                 if field.is_required()))


# --- the cars and the core's inputs --------------------------------------------------------

def crash_vehicle(car: CrashCar, label: str) -> Vehicle:
    """The big sedan of Table 1 scaled to a case's car: its mass (masses, roll inertia, roll
    stiffness and damping and brake gains in proportion, so the roll gradient and the
    deceleration per brake pressure stay), its axle positions (each axle's cornering
    stiffness in proportion to its static load: the same cornering compliance), its yaw
    inertia and its outline (overhangs from the CG-to-body lengths, half the width)."""
    base = load_vehicle(BASE_VEHICLE)
    a = car.cg_to_front_axle_m
    b = car.wheelbase_m - a
    scale = car.mass_kg / base.mass
    base_length = base.a + base.b
    data = base.model_dump()
    data.update(
        name=car.name or label, description=f"{BASE_VEHICLE} scaled to the case's car",
        a=a, b=b, yaw_inertia=car.yaw_inertia_kg_m2,
        mass_rolling=base.mass_rolling * scale, mass_nonrolling=base.mass_nonrolling * scale,
        roll_inertia=base.roll_inertia * scale, roll_stiffness=base.roll_stiffness * scale,
        roll_damping=base.roll_damping * scale,
        cornering_stiffness_front=base.cornering_stiffness_front * scale
        * (b / car.wheelbase_m) / (base.b / base_length),
        cornering_stiffness_rear=base.cornering_stiffness_rear * scale
        * (a / car.wheelbase_m) / (base.a / base_length),
        brake_gain_front=base.brake_gain_front * scale,
        brake_gain_rear=base.brake_gain_rear * scale,
        half_width=0.5 * car.width_m, front_overhang=car.cg_to_front_m - a,
        rear_overhang=car.cg_to_rear_m - b, unusual_inertia=True)
    try:
        vehicle = Vehicle.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, Vehicle, label, data)) from None
    vehicle.check_consistency(label)
    return vehicle


def _brake_demand(car: CrashCar, road_friction: float) -> float:
    """The constant deceleration demand [m/s^2] of a car's wheels after first contact."""
    if car.wheels == "locked":
        return LOCKED_DEMAND * road_friction * GRAVITY
    if car.wheels == "braked":
        return float(car.brake_m_s2)
    return ROLLING_RESISTANCE * GRAVITY


def case_rule(case: CrashCase, rule: ImpactRule = IMPACT_RULE) -> ImpactRule:
    """The impact rule of a case: ``rule``, with a constant e where the case gives its
    restitution."""
    if case.restitution is None:
        return rule
    return rule._replace(restitution_slow=case.restitution,
                         restitution_fast=case.restitution)


def crash_inputs(case: CrashCase, rule: ImpactRule = IMPACT_RULE,
                 vehicles: tuple[Vehicle, Vehicle] | None = None):
    """The core's inputs of a case: (CrashParams, ImpactRule, car 1's and car 2's
    VehicleParams, ModelOptions). ``vehicles``: both cars' crash_vehicle when already made
    (a reconstruction that varies no car body makes them once)."""
    rule = case_rule(case, rule)
    if vehicles is None:
        vehicles = tuple(crash_vehicle(getattr(case, p), p) for p in CRASH_CARS)
    state = {}
    for role, prefix in (("target", "v1"), ("pursuer", "v2")):
        car = getattr(case, prefix)
        state.update({f"{role}_X": car.x_m, f"{role}_Y": car.y_m,
                      f"{role}_heading": math.radians(car.heading_deg),
                      f"{role}_vx": car.speed_m_s, f"{role}_vy": 0.0,
                      f"{role}_yaw_rate": math.radians(car.yaw_rate_deg_s),
                      f"{role}_brake": _brake_demand(car, case.road_friction)})
    crash = CrashParams(**state, duration=case.duration_s, until_rest=True,
                        time_step=TIME_STEP, separation_distance=SEPARATION_DISTANCE,
                        max_contacts=MAX_CONTACTS,
                        recontact_duration=rule.duration or IMPULSIVE_RECONTACT,
                        sliding_speed=SLIDING_SPEED, control_period=CONTROL_PERIOD,
                        coarse_steps=COARSE_STEPS, target_roll_angle=0.0,
                        pursuer_roll_angle=0.0, target_steer=0.0, pursuer_steer=0.0)
    options = ModelOptions(case.road_friction, SLIP_BOUNDED, CONSISTENT, LINEAR_INCREMENT)
    return crash, rule, vehicles[0].params(), vehicles[1].params(), options


# --- one crash -------------------------------------------------------------------------------

@dataclass(frozen=True)
class CrashResult:
    """One collision as run (SI): time from first contact, both cars' states (n x 8,
    VehicleState rows), the contact table, the metrics and what the impact rule chose."""

    case: CrashCase
    time: np.ndarray
    car_1: np.ndarray
    car_2: np.ndarray
    contacts: np.ndarray  # (n_contacts, len(CONTACT_FIELDS))
    metrics: Metrics
    restitution: float
    tangential_ratio: float
    critical_ratio: float
    contact_shift_s: float  # the first contact's time from the given poses


class CrashError(ConfigError):
    """A case that gives no result (the cars never touch, a solve fails)."""


def simulate_crash(case: CrashCase, rule: ImpactRule = IMPACT_RULE) -> CrashResult:
    """Run one collision from first contact until both cars are at rest (or duration_s).

    Raises ConfigError for a bad case, CrashError when the physics gives no result."""
    crash, rule, params_1, params_2, options = crash_inputs(case, rule)
    raw, coefficients, critical, shift = interpret.call(run_crash, crash, rule, params_1,
                                                        params_2, options)
    if raw.status != STATUS_OK:
        reasons = {1: "the outlines never touch within 2 s of the given poses, or the cars "
                      "move apart at their contact",
                   2: "the collision solve did not converge", 3: "a state became infinite",
                   4: f"more than {MAX_CONTACTS} contacts"}
        raise CrashError(f"case {case.case_id}: {reasons.get(raw.status, 'no result')}")
    n = raw.n_samples
    metrics = metrics_of(raw, params_1, params_2,
                         interpret.call(load_transfer_series, raw, params_1, options))
    return CrashResult(case, raw.time[:n].copy(), raw.target[:n].copy(),
                       raw.pursuer[:n].copy(), raw.contacts[: raw.n_contacts].copy(), metrics,
                       float(coefficients.restitution), float(coefficients.tangential_ratio),
                       float(critical), float(shift))


def crash_outputs(result: CrashResult) -> dict:
    """The predictions of a crash, named as the references without ``ref_`` (SI, angles in
    degrees), and what the impact rule chose.

    ``v*_speed_m_s``, ``v*_yaw_rate_deg_s``, ``v*_yaw_deg`` (heading change since first
    contact), ``v*_dx_m``, ``v*_dy_m`` (CG displacement, ground frame): means over the case's
    window; ``v*_dv_m_s``: |change of the CG velocity| (ground frame) over the first contact
    episode (the collision window and the compliant contacts that follow before the cars
    separate); ``v*_rest_x_m``, ``v*_rest_y_m``: the CG at rest (or at the end), ``v*_dyaw_deg``
    the heading change from first contact to then (not wrapped)."""
    m = result.metrics
    time = result.time
    case = result.case
    out: dict = {"restitution": result.restitution, "tangential_ratio": result.tangential_ratio,
                 "critical_ratio": result.critical_ratio,
                 "closing_speed_m_s": float(result.contacts[0, CONTACT_FIELDS.index(
                     "closing_speed")]),
                 "contact_shift_s": result.contact_shift_s, "n_impulses": m.n_impulses,
                 "validity": m.validity}
    for prefix, role, states in (("v1", "target", result.car_1), ("v2", "pursuer",
                                                                 result.car_2)):
        if case.window_start_s is not None:
            inside = (time >= case.window_start_s - 1e-9) & (time <= case.window_end_s + 1e-9)
            out.update({
                f"{prefix}_speed_m_s": float(np.mean(np.hypot(states[inside, 3],
                                                               states[inside, 4]))),
                f"{prefix}_yaw_rate_deg_s": math.degrees(float(np.mean(states[inside, 5]))),
                f"{prefix}_yaw_deg": math.degrees(float(np.mean(states[inside, 2]
                                                                - states[0, 2]))),
                f"{prefix}_dx_m": float(np.mean(states[inside, 0] - states[0, 0])),
                f"{prefix}_dy_m": float(np.mean(states[inside, 1] - states[0, 1])),
            })
        heading = getattr(m, f"{role}_rest_heading_rad")
        out.update({
            f"{prefix}_dv_m_s": float(interpret.call(
                first_episode_delta_v, time, states, result.contacts, len(time),
                len(result.contacts))),
            f"{prefix}_rest_x_m": getattr(m, f"{role}_rest_x_m"),
            f"{prefix}_rest_y_m": getattr(m, f"{role}_rest_y_m"),
            f"{prefix}_dyaw_deg": math.degrees(heading - states[0, 2]),
            f"{prefix}_at_rest": getattr(m, f"{role}_at_rest"),
            f"{prefix}_rest_time_s": getattr(m, f"{role}_rest_time_s"),
            f"{prefix}_contact_x_m": float(states[0, 0]),
            f"{prefix}_contact_y_m": float(states[0, 1]),
        })
    return out


def reference_comparison(row: dict, computed: dict) -> dict:
    """Each ``ref_*`` value a row gives next to its error ``err_*`` (prediction minus
    measurement); empty cells are skipped."""
    out: dict = {}
    for column in REFERENCE_COLUMNS:
        text = str(row.get(column) or "").strip()
        if not text:
            continue
        measured = float(text)
        name = column.removeprefix("ref_")
        out[column] = measured
        value = computed.get(name)
        out[f"err_{name}"] = None if value is None else value - measured
    return out


# --- many crashes on the compiled batch path ------------------------------------------------

def simulate_crash_batch(cases, rule: ImpactRule = IMPACT_RULE,
                         vehicles: tuple[Vehicle, Vehicle] | None = None):
    """Run many cases in parallel (the compiled batch path, no time series): the forward
    model of a reconstruction. ``vehicles``: both cars' crash_vehicle, when every case has
    the same two car bodies (crash_inputs).

    Returns
    -------
    status : numpy.ndarray
        (n,) the core's status (0: OK).
    metrics : dict of numpy.ndarray
        Every metric (METRIC_NAMES: rest poses, ...) and each car's motion (CRASH_MOTION:
        Delta V over the first contact episode, heading change to rest) of each case, NaN
        where it failed.
    impacts : dict of numpy.ndarray
        The first contact's row of the contact table (CONTACT_FIELDS) and what the rule
        chose (restitution, tangential_ratio, critical_ratio, contact_shift_s).
    """
    return run_crash_rows(np.stack([pack_crash(*crash_inputs(case, rule, vehicles))
                                    for case in cases]))


def run_crash_rows(rows: np.ndarray):
    """simulate_crash_batch of packed rows (pitsim.core.crash_batch.pack_crash)."""
    status, summaries, contacts, used, motion = run_crash_batch(rows)
    metrics = {name: summaries[:, j] for j, name in enumerate(METRIC_NAMES)}
    metrics.update({name: motion[:, j] for j, name in enumerate(CRASH_MOTION)})
    impacts = {name: contacts[:, j] for j, name in enumerate(CONTACT_FIELDS)}
    impacts.update({name: used[:, j] for j, name in enumerate(IMPACT_USED)})
    return status, metrics, impacts


# The metrics of a crash that a reconstruction takes as evidence (SI; v1: car 1, v2: car 2),
# name -> the batch's metric it is (simulate_crash_batch); pitsim crash's results.csv gives
# the same numbers (its v*_dyaw_deg is v*_heading_change_rad in degrees)
CRASH_METRICS = {
    **{f"{prefix}_{name}": f"{role}_{source}"
       for prefix, role in (("v1", "target"), ("v2", "pursuer"))
       for name, source in (("rest_x_m", "rest_x_m"), ("rest_y_m", "rest_y_m"),
                            ("rest_heading_rad", "rest_heading_rad"),
                            ("at_rest", "at_rest"), ("rest_time_s", "rest_time_s"))},
    **{name: name for name in CRASH_MOTION},
    "n_impulses": "n_impulses", "max_overlap_m": "max_overlap_m",
    "last_contact_end_s": "last_contact_end_s", "validity": "validity",
}


def crash_unknown_unit(key: str):
    """The Unit (listed, SI) of a numeric crash-case key (a case-table column: road_friction,
    restitution, v1_speed_m_s, v2_heading_deg, ...), None for any other key. Headings and yaw
    rates are listed in degrees, everything else in SI, as the column's name says."""
    if key in ("road_friction", "restitution"):
        return Unit("dimensionless", "dimensionless")
    if key in ("window_start_s", "window_end_s", "duration_s"):
        return Unit("s", "s")
    prefix, _, field = key.partition("_")
    if prefix not in CRASH_CARS or field not in CrashCar.model_fields \
            or field in ("name", "wheels"):
        return None
    for suffix, unit in (("_deg_s", Unit("deg/s", "rad/s")), ("_deg", Unit("deg", "rad")),
                         ("_kg_m2", Unit("kg*m^2", "kg*m^2")), ("_kg", Unit("kg", "kg")),
                         ("_m_s2", Unit("m/s^2", "m/s^2")), ("_m_s", Unit("m/s", "m/s")),
                         ("_m", Unit("m", "m"))):
        if field.endswith(suffix):
            return unit
    return None


def crash_key_field(key: str):
    """The pydantic field of a numeric crash-case key (its range is the field's)."""
    if key in CrashCase.model_fields:
        return CrashCase.model_fields[key]
    return CrashCar.model_fields[key.partition("_")[2]]


def case_with(case: CrashCase, values: dict) -> CrashCase:
    """The case with some of its keys (case-table columns, in their listed units) replaced,
    unvalidated: a reconstruction's forward runs (the priors keep each key in its range)."""
    update: dict = {key: float(v) for key, v in values.items() if key in CrashCase.model_fields}
    for prefix in CRASH_CARS:
        car = {key.partition("_")[2]: float(v) for key, v in values.items()
               if key.startswith(f"{prefix}_")}
        if car:
            update[prefix] = getattr(case, prefix).model_copy(update=car)
    return case.model_copy(update=update)


# --- case tables and files -------------------------------------------------------------------

def crash_case_from_row(row: dict, where: str) -> CrashCase:
    """A CrashCase from a case-table row or a flat TOML table (the columns of
    CRASH_COLUMNS; empty cells are absent). Raises ConfigError with one line per problem
    naming the column."""
    def cell(column):
        value = row.get(column)
        if isinstance(value, str):
            value = value.strip()
            if value == "":
                return None
            if column.endswith(("_name", "_wheels")) or column == "case_id":
                return value
            try:
                return float(value)
            except ValueError:
                return value
        return value

    unknown = [c for c in row if c not in CRASH_COLUMNS and row[c] not in (None, "")]
    if unknown:
        raise ConfigError(f"{where}: unknown column(s) {', '.join(unknown)} (the columns of "
                          "pitsim/validation/staged_tests.csv: docs/validation.md)")
    lines: list[str] = []
    cars = {}
    for prefix in CRASH_CARS:
        data = {key: cell(f"{prefix}_{key}") for key in CrashCar.model_fields
                if cell(f"{prefix}_{key}") is not None}
        names = {key: f"column {prefix}_{key}" for key in CrashCar.model_fields}
        try:
            cars[prefix] = CrashCar.model_validate(data)
        except ValidationError as exc:
            lines += [line.replace(f"{where}: ", f"{where}: {prefix}: ", 1)
                      if "column" not in line else line for line in
                      format_validation_error(exc, CrashCar, where, data, names).splitlines()]
    if lines:
        raise ConfigError("\n".join(lines))
    data = {key: cell(key) for key in CASE_KEYS if cell(key) is not None}
    try:
        return CrashCase.model_validate({**data, **cars})
    except ValidationError as exc:
        names = {key: f"column {key}" for key in CASE_KEYS}
        raise ConfigError(format_validation_error(exc, CrashCase, where, data, names)) from None


def case_columns(case: CrashCase) -> dict:
    """A case as a case table's columns (absent values left out), crash_case_from_row's
    inverse: a TOML file of them is a case pitsim crash runs."""
    out = {key: getattr(case, key) for key in CASE_KEYS if getattr(case, key) is not None}
    for prefix in CRASH_CARS:
        out.update({f"{prefix}_{key}": value
                    for key, value in getattr(case, prefix).model_dump().items()
                    if value is not None and value != ""
                    and f"{prefix}_{key}" in CRASH_COLUMNS})
    return out


def load_crash_case(path) -> tuple[CrashCase, dict]:
    """A CrashCase from a TOML file whose keys are a case table's columns (one case); returns
    (the case, the file's keys, for its references)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read as TOML ({exc})") from None
    row = {key: str(value) if isinstance(value, int | float) and not isinstance(value, bool)
           else value for key, value in data.items()}
    row.setdefault("case_id", path.stem)
    return crash_case_from_row(row, str(path)), row


def read_crash_table(path) -> list[tuple[str, dict, CrashCase | None, tuple[str, ...]]]:
    """The rows of a case table: (case_id, row, the case or None, its error lines). Raises
    ConfigError when the file itself is unusable."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.DictReader(stream)
            columns = reader.fieldnames or []
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(f"{path}: cannot be read as a CSV file ({exc})") from None
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    unknown = [c for c in columns if c not in CRASH_COLUMNS]
    if missing or unknown:
        problems = ([f"missing column(s) {', '.join(missing)}"] if missing else []) + \
            ([f"unknown column(s) {', '.join(unknown)}"] if unknown else [])
        raise ConfigError(f"{path}: {'; '.join(problems)} (the columns of "
                          f"pitsim/validation/staged_tests.csv: docs/validation.md)")
    if not rows:
        raise ConfigError(f"{path}: no cases (only a header)")
    out = []
    seen: set[str] = set()
    for number, row in enumerate(rows, start=2):
        case_id = (row.get("case_id") or "").strip() or f"line {number}"
        where = f"{path}: case {case_id}"
        if case_id in seen:
            out.append((case_id, row, None, (f"{where}: column case_id: used twice",)))
            continue
        seen.add(case_id)
        try:
            out.append((case_id, row, crash_case_from_row({**row, "case_id": case_id}, where),
                        ()))
        except ConfigError as exc:
            out.append((case_id, row, None, tuple(str(exc).splitlines())))
    return out


def result_row(result: CrashResult, row: dict) -> dict:
    """One results.csv row: the case, the predictions, the references and their errors."""
    computed = crash_outputs(result)
    meta = {"case_id": result.case.case_id, "test": row.get("test", ""), "error": ""}
    return finite({**meta, **computed, **reference_comparison(row, computed)})


# --- figures ---------------------------------------------------------------------------------

def plot_crash_paths(results: list[tuple[CrashResult, dict]], out: Path, name: str = "paths"):
    """Both cars' CG paths of each case from first contact to rest, their outlines at first
    contact (thin) and at the end (filled), and the measured rest positions (crosses) where
    the case gives them; one panel per case. Writes out/name.png and .svg."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from pitsim.core.contact import outline_corners
    from pitsim.plots import PURSUER_COLOR, TARGET_COLOR, save_figure

    n = len(results)
    columns = min(n, 3)
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5.0 * columns, 4.6 * rows),
                             squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax, (result, row) in zip(axes.flat, results, strict=False):
        for prefix, states, color in (("v1", result.car_1, TARGET_COLOR),
                                      ("v2", result.car_2, PURSUER_COLOR)):
            car = getattr(result.case, prefix)
            a = car.cg_to_front_axle_m
            ax.plot(states[:, 0], states[:, 1], color=color, lw=1.4,
                    label=f"{prefix} {car.name or ''} (predicted)".replace("  ", " "))
            for k, fill in ((0, False), (len(states) - 1, True)):
                corners = interpret.call(outline_corners, states[k, 0], states[k, 1], states[k, 2],
                                         car.cg_to_front_m, car.cg_to_rear_m,
                                         0.5 * car.width_m)
                ax.add_patch(Polygon(corners, closed=True, fill=fill, alpha=0.35 if fill
                                     else 1.0, facecolor=color, edgecolor=color, lw=0.8))
            del a
            x, y = (str(row.get(f"ref_{prefix}_rest_{c}_m") or "").strip() for c in "xy")
            if x and y:
                ax.plot(float(x), float(y), "x", color=color, ms=10, mew=2.5,
                        label=f"{prefix} measured rest")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        m = result.metrics
        rest = "both at rest" if m.target_at_rest and m.pursuer_at_rest else \
            f"not at rest at {result.time[-1]:.1f} s"
        ax.set_title(f"{result.case.case_id}: e = {result.restitution:.2f}, "
                     f"mu = {result.tangential_ratio:.2f}; {rest}", fontsize=9)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("pitsim crash: predicted paths from first contact (outline) to rest "
                 "(filled); crosses: measured rest", fontsize=10)
    return save_figure(fig, out, name)
