"""Scenario -> Result: resolve the configuration, call the compiled core, name the output."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from pitsim.config import (
    DRIVE_FRONT_SHARE,
    ConfigError,
    Scenario,
    Vehicle,
    is_existing_file,
    load_driver,
    load_esc,
    load_vehicle,
)
from pitsim.core import engine
from pitsim.core.impact import (
    CONSISTENT,
    LINEAR_INCREMENT,
    PAPER_LITERAL,
    SATURATED,
    compliant_damping_ratio,
)
from pitsim.core.measures import load_transfer_series
from pitsim.core.tires import SLIP_BOUNDED, SLIP_PAPER
from pitsim.core.types import NO_DRIVER, NO_ESC, ImpactCoefficients, ModelOptions
from pitsim.metrics import Metrics, index_j, metrics_of, validity_record, yaw_weight

MAX_CONTACTS = 200


class SimulationError(RuntimeError):
    """A run that cannot give a trustworthy answer; the message says why."""


@dataclass(frozen=True)
class Track:
    """Time series of one car: global pose, body-frame motion and steering (SI)."""

    X: np.ndarray  # [m]
    Y: np.ndarray  # [m]
    heading: np.ndarray  # [rad]
    vx: np.ndarray  # [m/s]
    vy: np.ndarray  # [m/s]
    yaw_rate: np.ndarray  # [rad/s]
    roll_rate: np.ndarray  # [rad/s]
    roll_angle: np.ndarray  # [rad]
    steer: np.ndarray  # front road-wheel angle [rad]

    def sample(self, index) -> Track:
        return Track(*(getattr(self, f.name)[index] for f in fields(self)))


@dataclass(frozen=True)
class Contact:
    """One impulse: the first collision (collision model) or a successive compliant contact."""

    time: float
    episode: int
    model: str  # "collision_model" or "compliant"
    duration: float
    gamma: float
    theta2: float
    closing_speed: float
    impulse_x: float
    impulse_y: float
    pursuer_impulse_x: float
    pursuer_impulse_y: float
    peak_force: float
    target_point_x: float
    target_point_y: float
    target_point_z: float
    pursuer_point_x: float
    pursuer_point_y: float
    pursuer_point_z: float
    target_pre_vx: float
    target_pre_vy: float
    target_pre_yaw_rate: float
    target_pre_roll_rate: float
    target_post_vx: float
    target_post_vy: float
    target_post_yaw_rate: float
    target_post_roll_rate: float
    pursuer_pre_vx: float
    pursuer_pre_vy: float
    pursuer_pre_yaw_rate: float
    pursuer_pre_roll_rate: float
    pursuer_post_vx: float
    pursuer_post_vy: float
    pursuer_post_yaw_rate: float
    pursuer_post_roll_rate: float
    iterations: int
    residual: float

    @classmethod
    def from_row(cls, row: np.ndarray) -> Contact:
        values = dict(zip(engine.CONTACT_FIELDS, (float(v) for v in row), strict=True))
        values["episode"] = int(values["episode"])
        values["iterations"] = int(values["iterations"])
        values["model"] = ("collision_model" if values["model"] == engine.MODEL_COLLISION
                           else "compliant")
        return cls(**values)

    def as_dict(self) -> dict:
        """JSON-friendly, units in the key names."""
        d = asdict(self)
        units = {"time": "s", "duration": "s", "gamma": "rad", "theta2": "rad",
                 "closing_speed": "m/s", "peak_force": "N"}
        out = {}
        for key, value in d.items():
            if key in units:
                out[f"{key}_{units[key].replace('/', '_')}"] = value
            elif "impulse" in key:
                out[f"{key}_N_s"] = value
            elif "point" in key:
                out[f"{key}_m"] = value
            elif key.endswith(("_vx", "_vy")):
                out[f"{key}_m_s"] = value
            elif key.endswith("_rate"):
                out[f"{key}_rad_s"] = value
            else:
                out[key] = value
        return out


@dataclass(frozen=True)
class Result:
    """Everything one run computed: named time series, contacts and metrics."""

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

    def summary(self) -> dict:
        """The content of summary.json."""
        return {
            "pitsim_version": _version(),
            "metrics": self.metrics.as_dict(),
            "validity": validity_record(self.metrics),
            "scenario": self.scenario.model_dump(),
            "scenario_units": "SI (m, s, kg, rad); speeds m/s, rates rad/s",
            "target_vehicle": self.target_vehicle.model_dump(),
            "pursuer_vehicle": self.pursuer_vehicle.model_dump(),
            "contacts": [c.as_dict() for c in self.contacts],
        }

    def timeseries(self, interval: float | None = None) -> dict[str, np.ndarray]:
        """Named columns for timeseries.csv, sampled every ``interval`` seconds (0: all)."""
        interval = self.scenario.output_interval if interval is None else interval
        index = _sample_index(self.time, interval)
        columns = {"time_s": self.time[index]}
        names = {"X": "X_m", "Y": "Y_m", "heading": "heading_rad", "vx": "vx_m_s",
                 "vy": "vy_m_s", "yaw_rate": "yaw_rate_rad_s", "roll_rate": "roll_rate_rad_s",
                 "roll_angle": "roll_angle_rad", "steer": "steer_rad"}
        for car, track in (("target", self.target), ("pursuer", self.pursuer)):
            for name, column in names.items():
                columns[f"{car}_{column}"] = getattr(track, name)[index]
        columns["J_m_s"] = self.j[index]
        columns["target_load_transfer_ratio"] = self.load_transfer[index]
        columns["gap_m"] = self.gap[index]
        columns["contact_force_N"] = self.contact_force[index]
        for w, wheel in enumerate(("FL", "FR", "RL", "RR")):
            columns[f"target_brake_{wheel}_Pa"] = self.brake_pressure[index, w]
        return columns


def _version() -> str:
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


def core_inputs(scenario: Scenario, target: Vehicle, pursuer: Vehicle):
    """The core's named inputs for a validated scenario: (ManeuverParams, ImpactCoefficients,
    ModelOptions, EscParams, DriverParams)."""
    if scenario.target_impact_offset > target.rear_overhang:
        raise ConfigError(
            f"target_impact_offset = {scenario.target_impact_offset:g} m lies behind the "
            f"target's body: must be between 0 and its rear_overhang {target.rear_overhang:g} m")
    if scenario.pursuer_impact_offset > pursuer.front_overhang:
        raise ConfigError(
            f"pursuer_impact_offset = {scenario.pursuer_impact_offset:g} m lies ahead of the "
            f"pursuer's body: must be between 0 and its front_overhang "
            f"{pursuer.front_overhang:g} m")
    maneuver = engine.ManeuverParams(
        speed=scenario.speed, lateral_clearance=scenario.lateral_clearance,
        steering_rate=scenario.steering_rate, steer_start=scenario.steer_start,
        target_impact_offset=scenario.target_impact_offset,
        pursuer_impact_offset=scenario.pursuer_impact_offset,
        impact_height=scenario.impact_height, side=1.0 if scenario.side == "right" else -1.0,
        steering_mode={"continue": engine.STEER_CONTINUE, "hold": engine.STEER_HOLD,
                       "release": engine.STEER_RELEASE}[scenario.pursuer_steering_after_contact],
        duration_after_contact=scenario.duration_after_contact, time_step=scenario.time_step,
        separation_distance=scenario.separation_distance,
        max_time_to_contact=scenario.max_time_to_contact, max_contacts=MAX_CONTACTS,
        recontact_duration=scenario.resolved_recontact_duration(),
        recontact_damping_ratio=compliant_damping_ratio(scenario.restitution),
        sliding_speed=0.05, control_period=max(scenario.control_period, scenario.time_step),
        target_drive_force=target.mass * scenario.target_throttle)
    coefficients = ImpactCoefficients(scenario.restitution, scenario.tangential_ratio,
                                      scenario.collision_duration)
    options = ModelOptions(
        road_friction=scenario.road_friction,
        slip_model=SLIP_PAPER if scenario.slip_model == "paper" else SLIP_BOUNDED,
        collision_model=PAPER_LITERAL if scenario.collision_model == "paper_literal"
        else CONSISTENT,
        impact_tire_law=SATURATED if scenario.impact_tire_law == "saturated"
        else LINEAR_INCREMENT)
    esc = load_esc(scenario.esc_file).params() if scenario.target_esc == "on" else NO_ESC
    driver = NO_DRIVER if scenario.target_driver == "none" else \
        load_driver(scenario.target_driver, scenario.driver_file).params()
    return maneuver, coefficients, options, esc, driver


def simulate(scenario: Scenario | None = None) -> Result:
    """Simulate one PIT maneuver from steering onset until ``duration_after_contact`` after
    the first contact. Raises ConfigError for inconsistent input and SimulationError when the
    physics cannot give an answer (no contact, a collision solve that does not converge)."""
    scenario = scenario or Scenario()
    target = _cached_vehicle(scenario.target_vehicle, "target_vehicle")
    pursuer = _cached_vehicle(scenario.pursuer_vehicle, "pursuer_vehicle")
    inputs = core_inputs(scenario, target, pursuer)
    params = target_params(scenario, target)
    try:
        raw = engine.run_maneuver(inputs[0], inputs[1], params, pursuer.params(), *inputs[2:])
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
    load_transfer = load_transfer_series(raw, params, options)
    metrics = metrics_of(raw, params, pursuer.params(), load_transfer)
    return Result(scenario, target, pursuer, time, target_track, pursuer_track, gap,
                  raw.contact_force[:n].copy(), raw.brake_pressure[:n].copy(), j, contacts,
                  metrics, load_transfer)


def _track(states: np.ndarray, steer: np.ndarray) -> Track:
    return Track(*(states[:, i].copy() for i in range(8)), steer.copy())


def _check_status(raw, scenario: Scenario) -> None:
    if raw.status == engine.STATUS_OK:
        return
    if raw.status == engine.STATUS_NO_CONTACT:
        raise SimulationError(
            f"the pursuer never reached the target within max_time_to_contact = "
            f"{scenario.max_time_to_contact:g} s of steering (lateral_clearance = "
            f"{scenario.lateral_clearance:g} m, steering_rate = "
            f"{math.degrees(scenario.steering_rate):g} deg/s)")
    if raw.status == engine.STATUS_NOT_CONVERGED:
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
    if raw.status == engine.STATUS_NOT_FINITE:
        why = ("; with slip_model = 'paper' this happens when a car's vx reaches 0 (the "
               "paper's slip divides by vx): use slip_model = 'bounded'"
               if scenario.slip_model == "paper" else "")
        raise SimulationError(
            f"a state became infinite or NaN at t = {raw.time[raw.n_samples - 1]:.4f} s{why}")
    if raw.status == engine.STATUS_TOO_MANY_CONTACTS:
        raise SimulationError(
            f"more than {MAX_CONTACTS} contacts: the cars stay locked together; shorten "
            f"duration_after_contact or use pursuer_steering_after_contact = 'hold'")
    raise SimulationError(f"the core returned an unknown status {raw.status}")


def solve_impact_case(case) -> dict:
    """Solve the collision model for an ImpactCase (pitsim.config); a JSON-friendly dict."""
    from pitsim.core.impact import half_sine_force, solve_impact
    from pitsim.core.types import ContactGeometry, VehicleState

    target = load_vehicle(case.target.vehicle, "target.vehicle")
    pursuer = load_vehicle(case.pursuer.vehicle, "pursuer.vehicle")
    options = ModelOptions(
        road_friction=case.road_friction,
        slip_model=SLIP_PAPER if case.slip_model == "paper" else SLIP_BOUNDED,
        collision_model=PAPER_LITERAL if case.collision_model == "paper_literal"
        else CONSISTENT,
        impact_tire_law=SATURATED if case.impact_tire_law == "saturated" else LINEAR_INCREMENT)
    geometry = ContactGeometry(case.target.contact_x, case.target.contact_y,
                               case.target.contact_z, case.pursuer.contact_x,
                               case.pursuer.contact_y, case.pursuer.contact_z, case.gamma,
                               case.theta2)
    coefficients = ImpactCoefficients(case.restitution, case.tangential_ratio,
                                      case.collision_duration)

    def state(car):
        return VehicleState(0.0, 0.0, 0.0, car.vx, car.vy, car.yaw_rate, car.roll_rate,
                            car.roll_angle)

    steering = tuple(float(v) for v in (
        case.target.steer, case.target.steer if case.target.steer_after is None
        else case.target.steer_after, case.pursuer.steer,
        case.pursuer.steer if case.pursuer.steer_after is None else case.pursuer.steer_after))
    res = solve_impact(state(case.target), state(case.pursuer), geometry, coefficients,
                       steering, target.params(), pursuer.params(), options)
    if not res.converged:
        raise ConfigError(
            f"the collision model did not converge for this case (Newton: {res.iterations} "
            f"iterations, residual {res.residual:.2e}): check that the contact points "
            f"approach each other and that vx is not near 0 with slip_model = 'paper'")
    normal = res.impulse_x * math.cos(case.gamma) + res.impulse_y * math.sin(case.gamma)
    tangential = -res.impulse_x * math.sin(case.gamma) + res.impulse_y * math.cos(case.gamma)
    duration = case.collision_duration
    peak = half_sine_force(abs(normal), duration, 0.5 * duration) if duration > 0 else math.inf

    def motion(car, post):
        pre = {"vx": car.vx, "vy": car.vy, "yaw_rate": car.yaw_rate, "roll_rate": car.roll_rate}
        return {"pre": pre, "post": dict(zip(pre, post, strict=True)),
                "units": "m/s, rad/s; body frame"}

    return {
        "target": {**motion(case.target, (res.target_vx, res.target_vy, res.target_yaw_rate,
                                          res.target_roll_rate)),
                   "impulse_x_N_s": res.impulse_x, "impulse_y_N_s": res.impulse_y},
        "pursuer": {**motion(case.pursuer, (res.pursuer_vx, res.pursuer_vy,
                                            res.pursuer_yaw_rate, res.pursuer_roll_rate)),
                    "impulse_x_N_s": res.pursuer_impulse_x,
                    "impulse_y_N_s": res.pursuer_impulse_y},
        "normal_impulse_N_s": normal,
        "tangential_impulse_N_s": tangential,
        "peak_force_N": peak,
        "force_profile": "half-sine over the collision window",
        "solver": {"iterations": int(res.iterations), "residual": float(res.residual),
                   "converged": bool(res.converged)},
        "inputs": case.model_dump(),
    }


@dataclass(frozen=True)
class BatchResult:
    """Metrics of many runs: one row per scenario, the columns of Metrics (SI)."""

    status: np.ndarray  # (n,) core status; 0 = OK
    summaries: np.ndarray  # (n, len(Metrics fields)), NaN where the status is not OK

    def metrics(self, i: int) -> Metrics:
        return Metrics.from_summary(self.summaries[i])

    def error(self, i: int) -> str:
        """The message a single run would raise for case i ('' when it succeeded)."""
        return STATUS_TEXT.get(int(self.status[i]), "") if self.status[i] else ""


STATUS_BAD_INPUT = 100  # a study's case whose keys contradict each other (never run)
STATUS_CORE_ERROR = 101  # the compiled core raised (a numerical breakdown) for this case
STATUS_TEXT = {
    STATUS_BAD_INPUT: "inconsistent input (e.g. an impact offset beyond the car's body)",
    STATUS_CORE_ERROR: "the physics broke down (a singular solve in the compiled core)",
    engine.STATUS_NO_CONTACT: "the pursuer never reached the target",
    engine.STATUS_NOT_CONVERGED: "the collision model did not converge",
    engine.STATUS_NOT_FINITE: "a state became infinite or NaN",
    engine.STATUS_TOO_MANY_CONTACTS: "more contacts than the limit",
}


def pack_scenario(scenario: Scenario) -> np.ndarray:
    """The packed core inputs of one scenario (pitsim.core.batch)."""
    from pitsim.core.batch import pack_case

    target = _cached_vehicle(scenario.target_vehicle, "target_vehicle")
    pursuer = _cached_vehicle(scenario.pursuer_vehicle, "pursuer_vehicle")
    inputs = core_inputs(scenario, target, pursuer)
    return pack_case(inputs[0], inputs[1], target_params(scenario, target), pursuer.params(),
                     *inputs[2:])


def target_params(scenario: Scenario, target: Vehicle):
    """The target's core parameters, with the scenario's drivetrain if it names one."""
    params = target.params()
    if scenario.target_drivetrain != "vehicle":
        params = params._replace(drive_front_share=DRIVE_FRONT_SHARE[scenario.target_drivetrain])
    return params


_VEHICLES: dict[tuple, Vehicle] = {}


def _cached_vehicle(name: str, label: str) -> Vehicle:
    """load_vehicle, remembered per preset name or per file and its modification time."""
    path = Path(name)
    stamp = path.stat().st_mtime_ns if is_existing_file(path) else None
    key = (name, label, stamp)
    if key not in _VEHICLES:
        _VEHICLES[key] = load_vehicle(name, label)
    return _VEHICLES[key]


def simulate_batch(scenarios) -> BatchResult:
    """Run many scenarios in parallel on all cores (numba threads), with the same compiled
    physics and metrics as ``simulate``; no time series are kept."""
    rows = np.stack([pack_scenario(s) for s in scenarios])
    return simulate_rows(rows)


def simulate_rows(rows: np.ndarray) -> BatchResult:
    """Run packed rows (pack_scenario) in parallel."""
    from pitsim.core.batch import run_batch

    rows = np.ascontiguousarray(rows, dtype=np.float64)
    try:
        status, summaries = run_batch(rows)
    except Exception:  # one case broke the core down, and with it the parallel batch:
        # run the cases one by one, so that the others keep their results
        status = np.full(len(rows), STATUS_CORE_ERROR, dtype=np.int64)
        summaries = np.full((len(rows), len(fields(Metrics))), np.nan)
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
