"""Validated configuration: the Vehicle and Scenario models, units parsed at this boundary.

Every quantity field accepts a bare number in the unit listed in its help (the paper's unit:
deg/s for the steering rate, SI for the rest) or a string with its own unit ("40 mph"). After
validation every value is SI (radians, m/s, ...). Bad input raises ConfigError with one line per
problem naming the key and its allowed range.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import annotated_types
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from pitsim.core.types import GRAVITY, VehicleParams
from pitsim.units import from_si, to_si


class ConfigError(ValueError):
    """Invalid user input; the message is meant to be shown as it is."""


@dataclass(frozen=True)
class Unit:
    """The unit a person gives a field in, and the SI unit it is stored in."""

    input: str
    si: str


def quantity(input_unit: str, si_unit: str | None = None) -> Any:
    """A float field given in ``input_unit`` (or a string with units) and stored in SI."""
    si = si_unit or input_unit
    convert = BeforeValidator(lambda v: to_si(v, input_unit, si))
    return Annotated[float, Unit(input_unit, si), convert]


Meters = quantity("m")
Seconds = quantity("s")
Ratio = quantity("dimensionless")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Vehicle(_Model):
    """Parameters of one car: Table 1 of the paper and its body outline."""

    name: str = "custom"
    description: str = ""
    source: str = Field("", description="where the values come from")
    a: Meters = Field(gt=0, le=5, description="CG to front axle")
    b: Meters = Field(gt=0, le=5, description="CG to rear axle")
    cornering_stiffness_front: quantity("N/rad", "N") = Field(
        gt=0, le=1e7, description="cornering stiffness of the front axle, C_f")
    cornering_stiffness_rear: quantity("N/rad", "N") = Field(
        gt=0, le=1e7, description="cornering stiffness of the rear axle, C_r")
    roll_damping: quantity("N*m*s/rad", "N*m*s") = Field(
        ge=0, le=1e6, description="suspension roll damping, D_s")
    roll_stiffness: quantity("N*m/rad", "N*m") = Field(
        gt=0, le=1e8, description="suspension roll stiffness, K_s")
    roll_arm: Meters = Field(ge=0, le=3, description="sprung-mass CG above the roll axis, h")
    cg_height: Meters = Field(gt=0, le=3, description="CG above ground, h_CG")
    steering_ratio: Ratio = Field(gt=0, le=100, description="steering ratio i_SW")
    roll_inertia: quantity("kg*m^2") = Field(
        gt=0, le=1e6, description="sprung-mass roll inertia about the roll axis, I_xxs")
    product_inertia: quantity("kg*m^2") = Field(
        ge=-1e5, le=1e5, description="sprung-mass product of inertia, I_xz")
    yaw_inertia: quantity("kg*m^2") = Field(gt=0, le=1e7, description="yaw inertia, I_zz")
    mass_nonrolling: quantity("kg") = Field(ge=0, le=1e5, description="non-rolling mass, m_NR")
    mass_rolling: quantity("kg") = Field(gt=0, le=1e5, description="rolling mass, m_R")
    half_width: Meters = Field(gt=0, le=3, description="half of the body width, HW")
    front_overhang: Meters = Field(ge=0, le=5, description="body ahead of the front axle")
    rear_overhang: Meters = Field(ge=0, le=5, description="body behind the rear axle")
    max_steering_wheel_angle: quantity("deg", "rad") = Field(
        math.radians(540), gt=0, le=math.radians(3600), description="steering lock at the wheel")
    track_width: Meters = Field(1.6, gt=0, le=4, description="between left and right wheels")
    wheel_radius: Meters = Field(0.33, gt=0, le=2, description="tire rolling radius")
    brake_gain_front: quantity("N*m/bar", "N*m/Pa") = Field(
        4.4e-4, ge=0, le=1, description="brake torque per wheel per pressure, front")
    brake_gain_rear: quantity("N*m/bar", "N*m/Pa") = Field(
        2.0e-4, ge=0, le=1, description="brake torque per wheel per pressure, rear")
    drive_front_share: Ratio = Field(0.0, ge=0, le=1, description=(
        "share of the drive force on the front axle: 0 rear-wheel drive, 1 front-wheel drive"))
    unusual_inertia: bool = Field(False, description=(
        "accept radii of gyration outside VEHICLE_RANGES (a body known to be unusual, e.g. "
        "a loaded truck); the other physical checks still apply"))

    @property
    def mass(self) -> float:
        """Total mass M = m_R + m_NR [kg]."""
        return self.mass_rolling + self.mass_nonrolling

    def params(self) -> VehicleParams:
        """The core's named parameters (SI)."""
        return VehicleParams(
            a=self.a, b=self.b, cornering_front=self.cornering_stiffness_front,
            cornering_rear=self.cornering_stiffness_rear, roll_damping=self.roll_damping,
            roll_stiffness=self.roll_stiffness, roll_arm=self.roll_arm, cg_height=self.cg_height,
            steering_ratio=self.steering_ratio, roll_inertia=self.roll_inertia,
            product_inertia=self.product_inertia, yaw_inertia=self.yaw_inertia,
            mass_nonrolling=self.mass_nonrolling, mass_rolling=self.mass_rolling,
            half_width=self.half_width, front_overhang=self.front_overhang,
            rear_overhang=self.rear_overhang,
            max_steering_wheel_angle=self.max_steering_wheel_angle, track_width=self.track_width,
            wheel_radius=self.wheel_radius, brake_gain_front=self.brake_gain_front,
            brake_gain_rear=self.brake_gain_rear, drive_front_share=self.drive_front_share)

    def check_consistency(self, label: str) -> None:
        """Physical consistency beyond single-field ranges (raises ConfigError): a body of
        the sizes and mass distribution of a road vehicle (VEHICLE_RANGES) with a positive
        definite mass matrix and a stable roll spring."""
        self._check_ranges(label)
        mrh = self.mass_rolling * self.roll_arm
        if self.roll_stiffness <= mrh * GRAVITY:
            raise ConfigError(
                f"{label}: roll_stiffness = {self.roll_stiffness:g} N*m/rad must exceed "
                f"m_R g h = {mrh * GRAVITY:.0f} N*m/rad, or the body falls over on its springs")
        # the mass matrix of Eqs. 4-6 must be positive definite
        det2 = self.yaw_inertia * self.roll_inertia - self.product_inertia**2
        det3 = self.mass * det2 - mrh**2 * self.yaw_inertia
        if det2 <= 0 or det3 <= 0:
            raise ConfigError(
                f"{label}: the inertias are inconsistent (the mass matrix of Eqs. 4-6 is not "
                f"positive definite): need I_zz I_xxs > I_xz^2 and M (I_zz I_xxs - I_xz^2) > "
                f"(m_R h)^2 I_zz")


    def _check_ranges(self, label: str) -> None:
        r = VEHICLE_RANGES
        wheelbase = self.a + self.b
        checks = [
            ("mass_rolling + mass_nonrolling", self.mass, r["mass"], "kg"),
            ("mass_rolling / (mass_rolling + mass_nonrolling)",
             self.mass_rolling / self.mass, r["sprung_share"], ""),
            ("a + b (wheelbase)", wheelbase, r["wheelbase"], "m"),
            ("track_width", self.track_width, r["track"], "m"),
            ("2 half_width (body width)", 2 * self.half_width, r["width"], "m"),
            ("cg_height", self.cg_height, r["cg_height"], "m"),
            ("wheel_radius", self.wheel_radius, r["wheel_radius"], "m"),
            ("front_overhang", self.front_overhang, r["overhang"], "m"),
            ("rear_overhang", self.rear_overhang, r["overhang"], "m"),
        ]
        if not self.unusual_inertia:
            checks += [
                ("yaw dynamic index I_zz / (M a b)", self.yaw_inertia / (self.mass * self.a
                                                                         * self.b),
                 r["yaw_dynamic_index"], ""),
                ("roll radius of gyration sqrt(I_xxs / m_R) / track_width",
                 math.sqrt(self.roll_inertia / self.mass_rolling) / self.track_width,
                 r["roll_gyration_per_track"], ""),
            ]
        for name, value, (low, high), unit in checks:
            if not low <= value <= high:
                unit_text = f" {unit}" if unit else ""
                hint = (" (or set unusual_inertia = true for a body known to be unusual)"
                        if "inertia" in name or "gyration" in name else "")
                raise ConfigError(
                    f"{label}: {name} = {value:.4g}{unit_text} is outside the range of road "
                    f"vehicles: must be between {low:g} and {high:g}{unit_text}{hint}")
        if self.track_width > 2 * self.half_width:
            raise ConfigError(
                f"{label}: track_width = {self.track_width:g} m is wider than the body "
                f"(2 half_width = {2 * self.half_width:g} m): the wheels lie inside the body")
        if self.roll_arm >= self.cg_height:
            raise ConfigError(
                f"{label}: roll_arm = {self.roll_arm:g} m must be below cg_height = "
                f"{self.cg_height:g} m: the roll axis lies between the ground and the CG")
        if self.roll_inertia < self.mass_rolling * self.roll_arm**2:
            raise ConfigError(
                f"{label}: roll_inertia = {self.roll_inertia:g} kg*m^2 about the roll axis is "
                f"below m_R h^2 = {self.mass_rolling * self.roll_arm**2:.0f} kg*m^2 (parallel "
                f"axes: it is the inertia about the sprung CG plus m_R h^2)")


# The ranges of road vehicles (cars to light trucks) a Vehicle must fall in; sources in
# docs/design.md, "Vehicles as physical bodies". The inertias are relative to mass and size:
# the yaw dynamic index I_zz / (M a b) of measured cars and light trucks is 0.8-1.2
# (Heydinger et al., SAE 1999-01-1336), the roll radius of gyration about the roll axis
# 0.35-0.6 of the track; the ranges here are wider, to admit unusual bodies.
VEHICLE_RANGES = {
    "mass": (300.0, 10_000.0),  # [kg] a city car to a heavy pickup or van
    "sprung_share": (0.5, 1.0),  # m_R / M: the unsprung mass is 10-20 % of a car's
    "wheelbase": (1.5, 6.0),  # [m]
    "track": (1.0, 2.5),  # [m]
    "width": (1.2, 2.6),  # [m] 2.55 m is the legal width limit of road vehicles (EU)
    "cg_height": (0.25, 1.5),  # [m]
    "wheel_radius": (0.15, 0.8),  # [m]
    "overhang": (0.0, 3.0),  # [m]
    "yaw_dynamic_index": (0.5, 2.0),  # I_zz / (M a b) [-]
    "roll_gyration_per_track": (0.15, 1.0),  # sqrt(I_xxs / m_R) / T [-]
}


Side = Literal["right", "left"]
Drivetrain = Literal["vehicle", "fwd", "rwd", "awd"]
DRIVE_FRONT_SHARE = {"fwd": 1.0, "rwd": 0.0, "awd": 0.5}
CollisionModel = Literal["consistent", "paper_literal"]
ImpactTireLaw = Literal["linear_increment", "saturated"]
SlipModel = Literal["bounded", "paper"]
SteeringAfterContact = Literal["continue", "hold", "release"]
OnOff = Literal["off", "on"]
DriverKind = Literal["none", "skilled", "panic"]


MIN_SPEED = 0.1  # [m/s] the tire slip of Eq. 4 divides by vx: at rest it has no meaning
MIN_TIME_STEP = 1e-5  # [s] finer adds only round-off (docs/design.md, "Numerics")
MIN_CONTACT_DURATION = 1e-3  # [s] collision and recontact windows: 0 or at least this
MAX_STEPS = 2_000_000  # integration steps a run may take (its arrays are allocated up front)


class Scenario(_Model):
    """One PIT maneuver. Defaults are the paper's nominal case."""

    speed: quantity("m/s") = Field(17.88, ge=MIN_SPEED, le=70, description=(
        "initial speed of both cars (40 mph)"))
    lateral_clearance: Meters = Field(0.8, gt=0, le=5, description=(
        "initial gap between the pursuer's left side and the target's right side, Delta Y"))
    steering_rate: quantity("deg/s", "rad/s") = Field(math.radians(260), gt=0,
                                                      le=math.radians(2000), description=(
        "pursuer's steering-wheel rate towards the target, k_delta (Eq. 1)"))
    steer_start: Seconds = Field(2.0, ge=0, le=600, description="time the pursuer starts to steer")
    restitution: Ratio = Field(0.45, ge=0, le=1, description="coefficient of restitution e")
    tangential_ratio: Ratio = Field(0.12, ge=0, le=1, description=(
        "coefficient of tangential interaction mu = Pt/Pn"))
    road_friction: Ratio = Field(0.8, gt=0, le=1.5, description="road adhesion coefficient mu_R")
    collision_duration: Seconds = Field(0.1, ge=0, le=0.5, description=(
        "collision window Delta t; 0 is the impulsive limit, else at least 1 ms"))
    target_impact_offset: Meters = Field(0.9, ge=0, le=5, description=(
        "first contact behind the target's rear axle"))
    pursuer_impact_offset: Meters = Field(0.8, ge=0, le=5, description=(
        "first contact ahead of the pursuer's front axle"))
    impact_height: Meters = Field(0.0, ge=-2, le=2, description=(
        "contact height above each car's CG"))
    side: Side = Field("right", description="the target's rear quarter that is struck")
    collision_model: CollisionModel = Field("consistent", description=(
        "collision model: errata corrected, or the printed Eqs. 8-12"))
    impact_tire_law: ImpactTireLaw = Field("linear_increment", description=(
        "tire forces in the collision window: the paper's linear increment, or saturated"))
    slip_model: SlipModel = Field("bounded", description=(
        "tire slip: bounded at large angles and vx <= 0, or the paper's delta - v/u"))
    pursuer_steering_after_contact: SteeringAfterContact = Field("continue", description=(
        "the pursuer keeps ramping its steering, holds the angle reached at contact, or "
        "releases the wheel back to centre at the same rate"))
    target_esc: OnOff = Field("off", description="the target's yaw-stability control (ESC)")
    esc_file: str = Field("default", description=(
        "ESC parameters: 'default' (pitsim/controllers/esc.toml) or a TOML file"))
    target_driver: DriverKind = Field("none", description=(
        "the target's driver after the contact: holds the steering, skilled, or panicking"))
    driver_file: str = Field("default", description=(
        "driver parameters: 'default' (pitsim/controllers/drivers.toml) or a TOML file with "
        "[skilled] and [panic] tables"))
    target_throttle: quantity("m/s^2") = Field(0.0, ge=0, le=10, description=(
        "the target's traction demand after the first contact as an acceleration (drive "
        "force = M x this): the fleeing driver keeps the throttle down"))
    target_drivetrain: Drivetrain = Field("vehicle", description=(
        "the target's driven wheels: the vehicle file's drive_front_share, or front, rear, "
        "all (50:50)"))
    duration_after_contact: Seconds = Field(3.0, gt=0, le=600, description=(
        "simulated time after the first contact"))
    target_vehicle: str = Field("big_sedan", description="preset name or vehicle TOML file")
    pursuer_vehicle: str = Field("big_sedan", description="preset name or vehicle TOML file")
    time_step: Seconds = Field(2.5e-3, ge=MIN_TIME_STEP, le=0.01, description=(
        "RK4 integration step (divide control_period by it; docs/performance.md)"))
    output_interval: Seconds = Field(0.01, ge=0, le=1, description=(
        "sampling of timeseries.csv (0: every integration step, else at least time_step)"))
    separation_distance: Meters = Field(0.02, gt=0, le=1, description=(
        "gap between the dented outlines that ends a contact episode"))
    recontact_duration: Seconds = Field(0.0, ge=0, le=0.5, description=(
        "duration of an isolated successive (compliant) contact, at least 1 ms; 0: "
        "collision_duration, or 0.01 s in the impulsive limit"))
    control_period: Seconds = Field(0.01, gt=0, le=0.5, description=(
        "update period of the target's ESC and driver (100 Hz)"))
    max_time_to_contact: Seconds = Field(10.0, gt=0, le=600, description=(
        "give up when the pursuer has not reached the target this long after steer_start"))

    @field_validator("collision_duration", "recontact_duration")
    @classmethod
    def _zero_or_resolvable(cls, value: float) -> float:
        # Vehicle crash pulses last 50-200 ms; a window under 1 ms is the impulsive limit in
        # all but name, and the compliant contacts resolve it with CONTACT_STEPS RK4 substeps
        # per duration: 1 ms keeps that at most 320 substeps of a 10 ms step (a 1e-9 s
        # window asked for 3e8 and never ended).
        if 0.0 < value < MIN_CONTACT_DURATION:
            raise ValueError(f"{value:g} s is shorter than {MIN_CONTACT_DURATION * 1e3:g} ms: "
                             "use 0 (the impulsive limit) or a window of at least 1 ms")
        return value

    @model_validator(mode="after")
    def _bounded_work(self) -> Scenario:
        if 0.0 < self.output_interval < self.time_step:
            raise ValueError(
                f"output_interval = {self.output_interval:g} s is shorter than time_step = "
                f"{self.time_step:g} s: use 0 (every integration step) or at least time_step")
        span = self.steer_start + self.max_time_to_contact + self.duration_after_contact \
            + self.collision_duration
        if span / self.time_step > MAX_STEPS:
            raise ValueError(
                f"time_step = {self.time_step:g} s: the run could take {span / self.time_step:.3g}"
                f" steps (steer_start + max_time_to_contact + duration_after_contact = "
                f"{span:g} s), more than {MAX_STEPS:,}: use time_step >= "
                f"{span / MAX_STEPS:.3g} s or shorter durations")
        return self

    def resolved_recontact_duration(self) -> float:
        """[s] Duration of the compliant successive contacts."""
        if self.recontact_duration > 0:
            return self.recontact_duration
        return self.collision_duration if self.collision_duration > 0 else 0.01


# --- loading --------------------------------------------------------------------------------

def _unit_of(field) -> Unit | None:
    for item in field.metadata:
        if isinstance(item, Unit):
            return item
    return None


def _bounds_text(field) -> str:
    unit = _unit_of(field)
    shown = unit.input if unit and unit.input != "dimensionless" else ""
    parts = []
    lower = upper = None
    for item in field.metadata:
        if isinstance(item, annotated_types.Gt):
            lower = (">", item.gt)
        elif isinstance(item, annotated_types.Ge):
            lower = (">=", item.ge)
        elif isinstance(item, annotated_types.Lt):
            upper = ("<", item.lt)
        elif isinstance(item, annotated_types.Le):
            upper = ("<=", item.le)

    def show(value):
        if unit:
            value = from_si(value, unit.input, unit.si)
        return f"{value:g}" + (f" {shown}" if shown else "")

    if lower and upper and lower[0] == ">=" and upper[0] == "<=":
        return f"between {show(lower[1])} and {show(upper[1])}"
    for bound in (lower, upper):
        if bound:
            parts.append(f"{bound[0]} {show(bound[1])}")
    return " and ".join(parts)


def format_validation_error(exc: ValidationError, model: type[BaseModel], where: str,
                            data: dict) -> str:
    """One line per problem, naming the key, the value as given and what it allows."""
    lines = []
    known = list(model.model_fields)
    for err in exc.errors():
        name = ".".join(str(p) for p in err["loc"]) or "(top level)"
        field = model.model_fields.get(str(err["loc"][0])) if err["loc"] else None
        given = data.get(err["loc"][0], err.get("input")) if err["loc"] else err.get("input")
        kind = err["type"]
        if kind == "extra_forbidden":
            close = difflib.get_close_matches(name, known, n=1)
            hint = (f"did you mean '{close[0]}'?" if close
                    else f"known keys: {', '.join(known)}")
            lines.append(f"{where}: unknown key '{name}': {hint}")
        elif kind == "missing":
            lines.append(f"{where}: missing key '{name}' ({_describe(field)})")
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            lines.append(f"{where}: {name} = {given!r} is out of range: must be "
                         f"{_bounds_text(field)}")
        elif kind == "literal_error":
            lines.append(f"{where}: {name} = {given!r}: must be {err['ctx']['expected']}")
        elif kind == "value_error" and not err["loc"]:
            lines.append(f"{where}: {err['ctx']['error']}")  # a rule across keys
        elif kind == "value_error":
            lines.append(f"{where}: {name}: {err['ctx']['error']}")
        else:
            lines.append(f"{where}: {name} = {given!r}: {err['msg']}")
    return "\n".join(lines)


def _describe(field) -> str:
    if field is None:
        return ""
    unit = _unit_of(field)
    return f"{field.description}" + (f", in {unit.input}" if unit else "")


def _validate(model: type[BaseModel], data: dict, where: str):
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, model, where, data)) from None


def is_existing_file(name: str | Path) -> bool:
    """Whether ``name`` is a readable path to an existing file: False, not an error, for a
    name the system cannot look up (too long, a NUL byte, ...)."""
    try:
        return Path(name).is_file()
    except (OSError, ValueError):
        return False


def shown_name(name: str | Path, limit: int = 80) -> str:
    """A file name as an error message shows it: quoted, cut to ``limit`` characters."""
    text = str(name)
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} chars)"


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file, turning every failure into a ConfigError."""
    if not is_existing_file(path):
        raise ConfigError(f"{shown_name(path)}: no such file")
    path = Path(path)
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not a valid TOML file ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read ({exc})") from None


def vehicle_presets() -> list[str]:
    """Names of the vehicle files shipped with pitsim."""
    folder = resources.files("pitsim") / "vehicles"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                  if p.name.endswith(".toml"))


def load_vehicle(name_or_path: str, label: str = "vehicle") -> Vehicle:
    """A Vehicle from a preset name (``big_sedan``) or a TOML file path."""
    if name_or_path in vehicle_presets():
        text = (resources.files("pitsim") / "vehicles" / f"{name_or_path}.toml").read_text()
        data = tomllib.loads(text)
        where = f"{label} preset '{name_or_path}'"
    elif is_existing_file(name_or_path):
        data = read_toml(name_or_path)
        where = f"{label} file {name_or_path}"
    else:
        raise ConfigError(f"{label} = {shown_name(name_or_path)}: neither a preset "
                          f"({', '.join(vehicle_presets())}) nor an existing file")
    vehicle = _validate(Vehicle, data, where)
    vehicle.check_consistency(where)
    return vehicle


def parse_assignment(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` from the command line; VALUE is read as TOML when it can be."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected KEY=VALUE, e.g. --set speed='50 mph'")
    key, _, raw = text.partition("=")
    key = key.strip()
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def load_scenario(path: str | Path | None = None, overrides: dict | None = None) -> Scenario:
    """A Scenario from an optional TOML file and ``KEY: VALUE`` overrides."""
    data: dict = {}
    where = "scenario"
    if path is not None:
        data = read_toml(path)
        where = f"scenario {path}"
    data.update(overrides or {})
    if overrides and path is None:
        where = "--set"
    return _validate(Scenario, data, where)


def scenario_help() -> list[tuple[str, str, str, str]]:
    """(key, unit, default, description) of every scenario key, for --help."""
    rows = []
    for name, field in Scenario.model_fields.items():
        unit = _unit_of(field)
        default = field.default
        if unit:
            shown = "" if unit.input == "dimensionless" else unit.input
            default_text = f"{from_si(default, unit.input, unit.si):g}"
        else:
            shown = ""
            default_text = str(default)
        choices = getattr(field.annotation, "__args__", None)
        description = field.description or ""
        if choices and all(isinstance(c, str) for c in choices):
            description += f" ({' | '.join(choices)})"
        rows.append((name, shown, default_text, description))
    return rows


# --- the collision model alone (pitsim impact) ------------------------------------------------

Angle = quantity("deg", "rad")
Rate = quantity("deg/s", "rad/s")
Speed = quantity("m/s")


class ImpactCar(_Model):
    """One car just before a collision, for ``pitsim impact``."""

    vehicle: str = Field("big_sedan", description="preset name or vehicle TOML file")
    vx: Speed = Field(gt=-70, le=70, description="longitudinal velocity, body frame")
    vy: Speed = Field(0.0, ge=-70, le=70, description="lateral velocity, body frame")
    yaw_rate: Rate = Field(0.0, ge=-20, le=20, description="yaw rate")
    roll_rate: Rate = Field(0.0, ge=-20, le=20, description="roll rate")
    roll_angle: Angle = Field(0.0, ge=-0.5, le=0.5, description="roll angle")
    steer: Angle = Field(0.0, ge=-1.0, le=1.0, description="road-wheel angle at contact")
    steer_after: Angle | None = Field(None, ge=-1.0, le=1.0, description=(
        "road-wheel angle at the end of the window (default: steer)"))
    contact_x: Meters = Field(ge=-10, le=10, description="contact point, body frame")
    contact_y: Meters = Field(ge=-5, le=5, description="contact point, body frame")
    contact_z: Meters = Field(0.0, ge=-2, le=2, description="contact height above the CG")


class ImpactCase(_Model):
    """Inputs of the collision model (Eqs. 7-14) for ``pitsim impact``."""

    gamma: Angle = Field(ge=-2 * math.pi, le=2 * math.pi, description=(
        "normal angle in the target frame, pursuer -> target"))
    theta2: Angle = Field(ge=-2 * math.pi, le=2 * math.pi, description=(
        "heading of the pursuer minus heading of the target"))
    restitution: Ratio = Field(0.45, ge=0, le=1, description="coefficient of restitution e")
    tangential_ratio: Ratio = Field(0.12, ge=0, le=1, description="mu = Pt/Pn")
    collision_duration: Seconds = Field(0.1, ge=0, le=0.5, description="Delta t")
    road_friction: Ratio = Field(0.8, gt=0, le=1.5, description="mu_R")
    collision_model: CollisionModel = "consistent"
    impact_tire_law: ImpactTireLaw = "linear_increment"
    slip_model: SlipModel = "bounded"
    target: ImpactCar
    pursuer: ImpactCar


def load_impact_case(path: str | Path) -> ImpactCase:
    """An ImpactCase from a TOML file (tables [target] and [pursuer])."""
    data = read_toml(path)
    where = f"impact file {path}"
    for car in ("target", "pursuer"):
        if isinstance(data.get(car), dict):
            _validate(ImpactCar, data[car], f"{where} [{car}]")
    return _validate(ImpactCase, data, where)



# --- controllers: ESC and drivers -----------------------------------------------------------

class EscConfig(_Model):
    """Parameters of the yaw-stability controller (pitsim/controllers/esc.toml)."""

    name: str = "custom"
    yaw_gain: quantity("N*m*s/rad", "N*m*s") = Field(gt=0, le=1e6, description=(
        "yaw moment per yaw-rate error beyond the dead-band"))
    sideslip_gain: quantity("N*m/rad", "N*m") = Field(ge=0, le=1e7, description=(
        "yaw moment per sideslip beyond the limit"))
    yaw_deadband: quantity("deg/s", "rad/s") = Field(ge=0, le=math.radians(30), description=(
        "dead-band"))
    sideslip_limit: quantity("deg", "rad") = Field(gt=0, le=math.radians(45), description=(
        "sideslip limit"))
    friction_fraction: Ratio = Field(gt=0, le=1.5, description=(
        "reference yaw rate bounded by this x mu_R g / vx"))
    # a hydraulic brake system works below ~250 bar and an ESC pump builds 100-1000 bar/s
    max_pressure: quantity("bar", "Pa") = Field(gt=0, le=3e7, description=(
        "pressure limit (at most 300 bar)"))
    pressure_rate: quantity("bar/s", "Pa/s") = Field(gt=0, le=5e8, description=(
        "rate limit (at most 5000 bar/s)"))
    min_speed: quantity("m/s") = Field(ge=0, le=50, description="no intervention below")

    def params(self):
        from pitsim.core.types import EscParams

        return EscParams(True, self.yaw_gain, self.sideslip_gain, self.yaw_deadband,
                         self.sideslip_limit, self.friction_fraction, self.max_pressure,
                         self.pressure_rate, self.min_speed)


class DriverConfig(_Model):
    """Parameters of one driver model (a table of pitsim/controllers/drivers.toml)."""

    reaction_delay: Seconds = Field(ge=0, le=3, description="reaction delay")
    preview_time: Seconds = Field(gt=0, le=10, description="preview time")
    min_preview: Meters = Field(gt=0, le=200, description="shortest preview distance")
    lateral_gain: Ratio = Field(ge=0, le=20, description="gain on the preview lateral error")
    heading_gain: Ratio = Field(ge=0, le=20, description="gain on the heading error")
    # people turn a steering wheel at up to ~1500 deg/s; a lock is at most ~3 turns
    max_rate: quantity("deg/s", "rad/s") = Field(gt=0, le=math.radians(2000), description=(
        "wheel rate limit (at most 2000 deg/s)"))
    max_angle: quantity("deg", "rad") = Field(gt=0, le=math.radians(1080), description=(
        "wheel angle limit (at most 1080 deg)"))

    def params(self):
        from pitsim.core.types import DriverParams

        return DriverParams(True, self.reaction_delay, self.preview_time, self.min_preview,
                            self.lateral_gain, self.heading_gain, self.max_rate,
                            self.max_angle)


def _controller_file(name_or_path: str, preset: str, label: str) -> tuple[dict, str]:
    if name_or_path == "default":
        text = (resources.files("pitsim") / "controllers" / preset).read_text()
        return tomllib.loads(text), f"{label} preset"
    if is_existing_file(name_or_path):
        return read_toml(name_or_path), f"{label} file {name_or_path}"
    raise ConfigError(f"{label} = {shown_name(name_or_path)}: neither 'default' nor an "
                      "existing file")


def load_esc(name_or_path: str = "default") -> EscConfig:
    data, where = _controller_file(name_or_path, "esc.toml", "esc_file")
    return _validate(EscConfig, data, where)


def load_driver(kind: str, name_or_path: str = "default") -> DriverConfig:
    data, where = _controller_file(name_or_path, "drivers.toml", "driver_file")
    if kind not in data or not isinstance(data[kind], dict):
        raise ConfigError(f"{where}: no [{kind}] table (needed for target_driver = '{kind}')")
    return _validate(DriverConfig, data[kind], f"{where} [{kind}]")
