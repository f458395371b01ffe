"""Validated configuration: the Vehicle and Scenario models, units parsed at this boundary.

Every quantity field accepts a bare number in the unit listed in its help (the paper's unit:
deg/s for the steering rate, SI for the rest) or a string with its own unit ("40 mph"). After
validation every value is SI (radians, m/s, ...). Bad input raises ConfigError with one line per
problem naming the key and its allowed range.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from numbers import Real
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import annotated_types
import tomli_w
from pydantic import (
    AliasChoices,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_serializer,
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


class _InSI(float):
    """A bare number already in SI (from a dump marked ``units = "SI"``): taken as it is."""


def _convert(value: Any, input_unit: str, si_unit: str) -> Any:
    if isinstance(value, _InSI) or value is None:
        return float(value) if value is not None else None
    return to_si(value, input_unit, si_unit)


@dataclass(frozen=True)
class FileReference:
    """Marks a string field that names a file (or a preset): a relative path inside a TOML
    file is resolved from that file's folder (``resolve_file_keys``)."""


FILE = FileReference()
FileKey = Annotated[str, FILE]


def quantity(input_unit: str, si_unit: str | None = None) -> Any:
    """A float field given in ``input_unit`` (or a string with units) and stored in SI."""
    si = si_unit or input_unit
    convert = BeforeValidator(lambda v: _convert(v, input_unit, si))
    return Annotated[float, Unit(input_unit, si), convert]


Meters = quantity("m")
Seconds = quantity("s")
Ratio = quantity("dimensionless")


SI_MARKER = "units"  # a dump says ``units = "SI"``: its bare numbers are SI, not input units


class _Model(BaseModel):
    """A configuration model whose dumps round-trip exactly.

    Bare numbers are read in each field's listed input unit (deg/s for a steering rate), but
    values are stored in SI; so every dump carries ``units = "SI"``, and input that carries it
    takes its bare numbers as SI. ``Model(**m.model_dump())`` and the same dump written to TOML
    or given as ``--set`` pairs therefore give back the very same floats.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _read_si_marker(cls, data: Any) -> Any:
        return take_si_marker(cls, data)

    @model_serializer(mode="wrap")
    def _write_si_marker(self, handler) -> dict:
        return {**handler(self), SI_MARKER: "SI"}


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
        """Give the core's named parameters of this vehicle.

        Returns
        -------
        pitsim.core.types.VehicleParams
            The parameters in SI units, as the compiled core takes them.
        """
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
        """Check physical consistency beyond the single-field ranges.

        Parameters
        ----------
        label : str
            How the error message names this vehicle.

        Raises
        ------
        ConfigError
            If the body would fall over on its springs or its inertias are inconsistent.
        """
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
PursuerAfterContact = Literal["continue", "hold", "release", "brake", "evade"]
RENAMED_KEYS = {"pursuer_steering_after_contact": "pursuer_after_contact"}
OnOff = Literal["off", "on"]
DriverKind = Literal["none", "skilled", "panic"]
Integration = Literal["fast", "fixed"]


TABLE_COLUMNS = {  # column: (unit given, SI unit, lower, upper bound in the given unit)
    "steering_wheel_angle": ("deg", "rad", -3600.0, 3600.0),
    "brake": ("m/s^2", "m/s^2", 0.0, 30.0),
    "throttle": ("m/s^2", "m/s^2", 0.0, 10.0),
}


def _read_table_csv(value: Any) -> Any:
    """A CSV file name becomes the table's columns: time_s and any of
    steering_wheel_angle_deg, brake_m_s2, throttle_m_s2 (one row per point)."""
    if not isinstance(value, str):
        return value
    import csv

    path = Path(value)
    if not path.is_file():
        raise ValueError(f"{value}: no such CSV file")
    names = {"time_s": "time", "steering_wheel_angle_deg": "steering_wheel_angle",
             "brake_m_s2": "brake", "throttle_m_s2": "throttle"}
    try:
        with path.open(newline="") as stream:
            rows = list(csv.DictReader(stream))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{value}: cannot be read ({exc})") from None
    header = list(rows[0]) if rows else []
    unknown = [h for h in header if h not in names]
    if not rows or unknown or "time_s" not in header:
        raise ValueError(f"{value}: expected a header time_s and any of "
                         f"{', '.join(list(names)[1:])}, one row per point"
                         + (f" (unknown: {', '.join(unknown)})" if unknown else ""))
    try:
        return {names[h]: [float(r[h]) for r in rows] for h in header}
    except (TypeError, ValueError):
        raise ValueError(f"{value}: every cell must be a number") from None


class InputTable(_Model):
    """One car's inputs over time, linear between the points (time in s, steering-wheel
    angle in deg, left positive, brake as a deceleration demand and throttle as an
    acceleration demand in m/s^2); given inline in the TOML or as a CSV file name."""

    time: list[float] = Field(min_length=1, max_length=100000)
    steering_wheel_angle: list[float] | None = None
    brake: list[float] | None = None
    throttle: list[float] | None = None

    @model_validator(mode="after")
    def _check(self) -> InputTable:
        t = self.time
        if not all(math.isfinite(v) and 0 <= v <= 1e4 for v in t) or \
                any(b <= a for a, b in zip(t, t[1:], strict=False)):
            raise ValueError("time must rise strictly, between 0 and 10000 s")
        given = [c for c in TABLE_COLUMNS if getattr(self, c) is not None]
        if not given:
            raise ValueError(f"give at least one of {', '.join(TABLE_COLUMNS)} beside time")
        for column in given:
            unit, _, lower, upper = TABLE_COLUMNS[column]
            values = getattr(self, column)
            if len(values) != len(t):
                raise ValueError(f"{column} has {len(values)} points, time {len(t)}")
            if not all(math.isfinite(v) and lower <= v <= upper for v in values):
                raise ValueError(f"{column} must be between {lower:g} and {upper:g} {unit}")
        return self

    def channels(self) -> dict[str, tuple[list[float], list[float]]]:
        """column -> (time [s], values [SI]) of the columns given."""
        out = {}
        for column, (unit, si, _, _) in TABLE_COLUMNS.items():
            values = getattr(self, column)
            if values is not None:
                out[column] = (list(self.time), [to_si(v, unit, si) for v in values])
        return out


TableOrFile = Annotated[InputTable, FILE, BeforeValidator(_read_table_csv)]


MIN_SPEED = 0.1  # [m/s] the tire slip of Eq. 4 divides by vx: at rest it has no meaning
MIN_TIME_STEP = 1e-5  # [s] finer adds only round-off (docs/design.md, "Numerics")
MIN_CONTACT_DURATION = 1e-3  # [s] collision and recontact windows: 0 or at least this
MAX_STEPS = 2_000_000  # integration steps a run may take (its arrays are allocated up front)
# the collision window (Eqs. 7-14) integrates the tire forces by the trapezoid rule: valid while
# the tires change a car's speed little within it, mu_R g Delta t <= this share of the slower
# car's speed (docs/design.md, "Where the collision window is valid")
WINDOW_TIRE_SHARE = 0.25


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
    pursuer_after_contact: PursuerAfterContact = Field("continue", description=(
        "the pursuer after the first contact: keeps ramping its steering, holds the angle "
        "reached, releases the wheel to centre at steering_rate; brake: after "
        "pursuer_reaction_delay full ABS braking, wheel back to centre; evade: the same "
        "braking, steering away from the target (docs/design.md)"))
    pursuer_reaction_delay: Seconds = Field(0.5, ge=0, le=5, description=(
        "first contact to the pursuer's braking (brake, evade)"))
    pursuer_evade_angle: quantity("deg", "rad") = Field(math.radians(90), gt=0,
                                                        le=math.radians(720), description=(
        "steering-wheel angle away from the target that evade turns to, at steering_rate"))
    pursuer_speed: quantity("m/s") | None = Field(None, ge=MIN_SPEED, le=70, description=(
        "initial speed of the pursuer (none: the target's speed)"))
    pursuer_start_x: Meters | None = Field(None, ge=-100, le=100, description=(
        "pursuer CG ahead (+) of the target CG at t = 0 (none: aligned so that the impact "
        "offsets meet at the first contact); the lateral start is lateral_clearance"))
    target_inputs: TableOrFile | None = Field(None, description=(
        "the target's input table over time: an inline table or a CSV file (README)"))
    pursuer_inputs: TableOrFile | None = Field(None, description=(
        "the pursuer's input table over time (its steering replaces the ramp of Eq. 1)"))
    target_esc: OnOff = Field("off", description="the target's yaw-stability control (ESC)")
    esc_file: FileKey = Field("default", description=(
        "ESC parameters: 'default' (pitsim/controllers/esc.toml) or a TOML file"))
    target_driver: DriverKind = Field("none", description=(
        "the target's driver after the contact: holds the steering, skilled, or panicking"))
    driver_file: FileKey = Field("default", description=(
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
    target_vehicle: FileKey = Field("big_sedan", description="preset name or vehicle TOML file")
    pursuer_vehicle: FileKey = Field("big_sedan", description="preset name or vehicle TOML file")
    time_step: Seconds = Field(2.5e-3, ge=MIN_TIME_STEP, le=0.01, description=(
        "RK4 integration step (divide control_period by it; docs/performance.md)"))
    integration: Integration = Field("fast", description=(
        "fast: after the first contact, RK4 steps of up to 4 x time_step (10 ms at most) where "
        "no contact force is possible and no controller updates, the samples still every "
        "time_step; fixed: every RK4 step is time_step (the reference path; "
        "docs/performance.md)"))
    output_interval: Seconds = Field(0.01, ge=0, le=1, description=(
        "sampling of timeseries.csv (0: every integration step, else at least time_step)"))
    separation_distance: Meters = Field(0.02, gt=0, le=1, description=(
        "gap between the dented outlines that ends a contact episode"))
    recontact_duration: Seconds = Field(0.0, ge=0, le=0.5, description=(
        "duration of an isolated successive (compliant) contact, at least 1 ms; 0: "
        "collision_duration, or 0.01 s in the impulsive limit"))
    control_period: Seconds = Field(0.01, gt=0, le=0.5, description=(
        "update period of the target's ESC and driver and the pursuer's ABS (100 Hz)"))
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
        slower = min(self.speed, self.pursuer_speed or self.speed)
        longest = WINDOW_TIRE_SHARE * slower / (self.road_friction * GRAVITY)
        if self.collision_duration > longest:
            raise ValueError(
                f"collision_duration = {self.collision_duration:g} s is too long for a speed of "
                f"{slower:.4g} m/s on road_friction = {self.road_friction:g}: within the window "
                f"the tires would change the speed by "
                f"{self.road_friction * GRAVITY * self.collision_duration:.3g} m/s, more than "
                f"{WINDOW_TIRE_SHARE:g} of it; allowed: 0 (the impulsive limit) up to "
                f"{longest:.3g} s")
        return self

    def resolved_recontact_duration(self) -> float:
        """Give the duration of the compliant successive contacts.

        Returns
        -------
        float
            ``recontact_duration`` if set, else ``collision_duration``, else 0.01 [s].
        """
        if self.recontact_duration > 0:
            return self.recontact_duration
        return self.collision_duration if self.collision_duration > 0 else 0.01


# --- loading --------------------------------------------------------------------------------

def _unit_of(field) -> Unit | None:
    # an optional quantity (X | None) carries its unit inside the union
    inner = [m for arg in getattr(field.annotation, "__args__", ())
             for m in getattr(arg, "__metadata__", ())]
    for item in [*field.metadata, *inner]:
        if isinstance(item, Unit):
            return item
    return None


def take_si_marker(model: type[BaseModel], data: Any) -> Any:
    """``data`` without its ``units = "SI"`` marker, its bare quantities marked as SI."""
    if not isinstance(data, dict) or SI_MARKER not in data:
        return data
    data = dict(data)
    marker = data.pop(SI_MARKER)
    if marker != "SI":
        raise ValueError(f"{SI_MARKER} = {marker!r}: must be 'SI' (a dump's bare numbers are "
                         f"SI) or left out (bare numbers in the listed units)")
    for name, field in model.model_fields.items():
        value = data.get(name)
        if _has_unit(field) and isinstance(value, Real) and not isinstance(value, bool):
            data[name] = _InSI(value)
    return data


def _has_unit(field) -> bool:
    """Whether a field is a quantity, also inside ``Optional[...]``."""
    def search(annotation) -> bool:
        if any(isinstance(item, Unit) for item in getattr(annotation, "__metadata__", ())):
            return True
        return any(search(arg) for arg in get_args(annotation))

    return _unit_of(field) is not None or search(field.annotation)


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
                            data: dict, names: dict[str, str] | None = None) -> str:
    """One line per problem, naming the key (as ``names`` calls it, e.g. a table column), the
    value as given and what it allows."""
    lines = []
    known = list(model.model_fields)
    for err in exc.errors():
        name = ".".join(str(p) for p in err["loc"]) or "(top level)"
        if names and err["loc"] and str(err["loc"][0]) in names:
            name = names[str(err["loc"][0])]
        field = field_named(model, str(err["loc"][0])) if err["loc"] else None
        given = data.get(err["loc"][0], err.get("input")) if err["loc"] else err.get("input")
        kind = err["type"]
        if kind == "extra_forbidden" and name in RENAMED_KEYS:
            lines.append(f"{where}: '{name}' was renamed: use {RENAMED_KEYS[name]} = "
                         f"{given!r} (choices: continue, hold, release, brake, evade)")
        elif kind == "extra_forbidden":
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


def field_named(model: type[BaseModel], key: str):
    """The field of ``model`` called ``key`` or accepting it as an alias (None if none)."""
    if key in model.model_fields:
        return model.model_fields[key]
    for field in model.model_fields.values():
        alias = field.validation_alias
        if isinstance(alias, AliasChoices) and key in alias.choices:
            return field
    return None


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
    """Names of the vehicle files shipped with pitsim (full vehicles, for ``pitsim run``)."""
    return _presets(resources.files("pitsim") / "vehicles")


def planar_presets() -> list[str]:
    """Names of the planar bodies shipped with pitsim (mass and yaw inertia, for impacts)."""
    return _presets(resources.files("pitsim") / "vehicles" / "planar")


def _presets(folder) -> list[str]:
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                  if p.name.endswith(".toml"))


def resolve_file(value: Any, folder: Path) -> Any:
    """A file named inside a TOML file, looked up in that file's folder.

    A relative path that exists there becomes that path; one with a folder or a .toml suffix
    that does not exist becomes the path looked at (so that the error names it); anything
    else is kept as given: a preset name ("big_sedan", "default") or an absolute path.
    """
    if not isinstance(value, str) or not value.strip():
        return value
    path = Path(value).expanduser()
    if path.is_absolute():
        return str(path)
    candidate = Path(folder) / path
    if candidate.is_file() or len(path.parts) > 1 or path.suffix == ".toml":
        return str(candidate)
    return value


def _is_file_key(field) -> bool:
    """Whether a field names a file (its type carries FILE), also inside ``Optional``."""
    def search(annotation) -> bool:
        if any(item is FILE for item in getattr(annotation, "__metadata__", ())):
            return True
        return any(search(arg) for arg in get_args(annotation))

    return FILE in field.metadata or search(field.annotation)


def resolve_file_keys(model: type[BaseModel], data: dict, folder: Path) -> dict:
    """``data`` with every file key of ``model`` (fields marked FILE) resolved from
    ``folder`` (``resolve_file``): files named in a TOML are relative to its folder."""
    out = dict(data)
    for name, field in model.model_fields.items():
        if _is_file_key(field) and name in out:
            out[name] = resolve_file(out[name], folder)
    return out


def _vehicle_data(name_or_path: str, label: str) -> tuple[dict, str, bool]:
    """(data, where, planar) of a preset (full first, then planar) or a vehicle file; a file
    with a ``mass`` key is a planar body."""
    folder = resources.files("pitsim") / "vehicles"
    if name_or_path in vehicle_presets():
        text = (folder / f"{name_or_path}.toml").read_text()
        return tomllib.loads(text), f"{label} preset '{name_or_path}'", False
    if name_or_path in planar_presets():
        text = (folder / "planar" / f"{name_or_path}.toml").read_text()
        return tomllib.loads(text), f"{label} preset '{name_or_path}'", True
    if is_existing_file(name_or_path):
        data = read_toml(name_or_path)
        return data, f"{label} file {name_or_path}", "mass" in data
    raise ConfigError(f"{label} = {shown_name(name_or_path)}: neither a preset "
                      f"({', '.join(vehicle_presets() + planar_presets())}) nor an existing "
                      f"file")


def load_vehicle(name_or_path: str, label: str = "vehicle") -> Vehicle:
    """Load a vehicle from a preset name or a TOML file.

    Parameters
    ----------
    name_or_path : str
        A preset (``big_sedan``, ``suv``) or the path of a vehicle TOML file.
    label : str, optional
        How error messages name it (``target_vehicle``, ...).

    Returns
    -------
    Vehicle
        The validated vehicle (SI).

    Raises
    ------
    ConfigError
        If it is neither a preset nor a file, a planar body (mass and yaw inertia
        only, for ``pitsim impact``), or a value is out of range.
    """
    data, where, planar = _vehicle_data(name_or_path, label)
    if planar:
        raise ConfigError(
            f"{where} is a planar body (mass and yaw inertia only, for pitsim impact): this "
            f"needs a full vehicle with tire, roll and outline entries, e.g. "
            f"{', '.join(vehicle_presets())}")
    vehicle = _validate(Vehicle, data, where)
    vehicle.check_consistency(where)
    return vehicle


def load_impact_vehicle(name_or_path: str, label: str = "vehicle") -> Vehicle | PlanarVehicle:
    """A full Vehicle or a PlanarVehicle (mass and yaw inertia only) for an impact."""
    data, where, planar = _vehicle_data(name_or_path, label)
    if planar:
        return _validate(PlanarVehicle, data, where)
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
    """Load a scenario from an optional file and ``KEY: VALUE`` overrides.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A scenario TOML file, or a run's ``summary.json`` (its scenario: the same run again).
    overrides : dict, optional
        Keys that replace the file's, as ``--set`` gives them (a bare number in the key's
        listed unit, a string with its own unit).

    Returns
    -------
    Scenario
        The validated scenario (SI).

    Raises
    ------
    ConfigError
        One line per problem, naming the key and its allowed range.
    """
    data: dict = {}
    where = "scenario"
    if path is not None:
        data = resolve_file_keys(Scenario, read_scenario_file(path), Path(path).parent)
        where = f"scenario {path}"
    try:  # a file in SI (a dump) and --set pairs in the listed units, or the other way round
        data = {**take_si_marker(Scenario, data), **take_si_marker(Scenario, overrides or {})}
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    if overrides and path is None:
        where = "--set"
    return _validate(Scenario, data, where)


def read_scenario_file(path: str | Path) -> dict:
    """A scenario TOML file, or the ``scenario`` of a run's summary.json."""
    if Path(path).suffix.lower() != ".json":
        return read_toml(path)
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not a readable JSON file ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("scenario", data), dict):
        raise ConfigError(f"{path}: expected a scenario or a summary.json with a 'scenario'")
    return data.get("scenario", data)


def to_toml(model: BaseModel) -> str:
    """The model as TOML that loads back to the very same values (SI, marked ``units``)."""
    values = model.model_dump(exclude_none=True)  # TOML has no null: None is the default
    header = (f"# {type(model).__name__} written by pitsim: bare numbers are SI (m, s, kg, rad; "
              f"speeds m/s, rates rad/s), as {SI_MARKER} = \"SI\" says.\n")
    return header + tomli_w.dumps(values)


def scenario_help() -> list[tuple[str, str, str, str]]:
    """(key, unit, default, description) of every scenario key, for --help."""
    rows = []
    for name, field in Scenario.model_fields.items():
        unit = _unit_of(field)
        default = field.default
        if unit:
            shown = "" if unit.input == "dimensionless" else unit.input
            default_text = ("none" if default is None
                            else f"{from_si(default, unit.input, unit.si):g}")
        else:
            shown = ""
            default_text = "none" if default is None else str(default)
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
Mass = quantity("kg")
Inertia = quantity("kg*m^2")
BARRIER = "barrier"


class PlanarVehicle(_Model):
    """A car as a rigid body in the plane, for an impulsive impact: mass and yaw inertia."""

    name: str = "custom"
    description: str = ""
    source: str = Field("", description="where the values come from")
    mass: Mass = Field(gt=0, le=1e5, description="total mass M")
    yaw_inertia: Inertia = Field(gt=0, le=1e7, description="yaw inertia about the CG, I_zz")


class ImpactCar(_Model):
    """One car (or car 2 = a fixed barrier) just before a collision, for ``pitsim impact``."""

    vehicle: Annotated[str | None, FILE] = Field(None, description=(
        "preset name, vehicle TOML file, or 'barrier' (car 2 only); or give mass and "
        "yaw_inertia"))
    name: str = Field("", description="a label for the reports")
    mass: Mass | None = Field(None, gt=0, le=1e5, description="total mass (planar body)")
    yaw_inertia: Inertia | None = Field(None, gt=0, le=1e7, description=(
        "yaw inertia about the CG (planar body)"))
    vx: Speed | None = Field(None, ge=-70, le=70, description="longitudinal velocity, body frame")
    vy: Speed = Field(0.0, ge=-70, le=70, description="lateral velocity, body frame")
    yaw_rate: Rate = Field(0.0, ge=-20, le=20, description="yaw rate")
    roll_rate: Rate = Field(0.0, ge=-20, le=20, description="roll rate")
    roll_angle: Angle = Field(0.0, ge=-0.5, le=0.5, description="roll angle")
    steer: Angle = Field(0.0, ge=-1.0, le=1.0, description="road-wheel angle at contact")
    steer_after: Angle | None = Field(None, ge=-1.0, le=1.0, description=(
        "road-wheel angle at the end of the window (default: steer)"))
    contact_x: Meters | None = Field(None, ge=-10, le=10, description=(
        "impact centre from the CG, body frame (x forward)"))
    contact_y: Meters | None = Field(None, ge=-10, le=10, description=(
        "impact centre from the CG, body frame (y left)"))
    contact_distance: Meters | None = Field(None, ge=0, le=10, description=(
        "impact centre: distance from the CG (with contact_angle)"))
    contact_angle: Angle | None = Field(None, ge=-2 * math.pi, le=2 * math.pi, description=(
        "impact centre: angle from the car's +x axis, counter-clockwise"))
    contact_z: Meters = Field(0.0, ge=-2, le=2, description="contact height above the CG")

    @property
    def is_barrier(self) -> bool:
        return self.vehicle == BARRIER

    def point(self) -> tuple[float, float]:
        """The impact centre (x, y) [m] in the car's frame, Cartesian or from polar."""
        if self.contact_distance is not None:
            angle = self.contact_angle or 0.0
            return (self.contact_distance * math.cos(angle),
                    self.contact_distance * math.sin(angle))
        return (self.contact_x or 0.0, self.contact_y or 0.0)


RATIO_KEYS = ("tangential_ratio", "impulse_ratio", "impulse_ratio_pct_critical")
DEFAULT_TANGENTIAL_RATIO = 0.12


class ImpactCase(_Model):
    """Inputs of one impact for ``pitsim impact``: car 1 (the target) struck by car 2 (the
    pursuer) or car 1 into a fixed barrier."""

    gamma: Angle = Field(validation_alias=AliasChoices("normal_angle", "gamma"),
                         ge=-2 * math.pi, le=2 * math.pi, description=(
        "normal angle in car 1's frame, the normal pointing from car 2 into car 1"))
    theta2: Angle | None = Field(None, validation_alias=AliasChoices(
        "relative_heading", "theta2"), ge=-2 * math.pi, le=2 * math.pi, description=(
        "heading of car 2 minus heading of car 1 (0 for a barrier: its frame is car 1's)"))
    restitution: Ratio = Field(0.45, ge=0, le=1, description="coefficient of restitution e")
    tangential_ratio: Ratio | None = Field(None, ge=0, allow_inf_nan=False, description=(
        "friction bound mu of Brach's rule: the contact sticks if |mu_0| <= mu, else slides "
        "with |Pt| = mu Pn (default 0.12 when no ratio is given)"))
    impulse_ratio: Ratio | None = Field(None, allow_inf_nan=False, description=(
        "signed impulse ratio Pt/Pn, Pt along the tangent t = n turned +90 deg"))
    impulse_ratio_pct_critical: Ratio | None = Field(None, ge=0, le=100, description=(
        "impulse ratio as a percentage of the critical ratio mu_0 (100: the contact point "
        "stops sliding)"))
    collision_duration: Seconds = Field(0.0, ge=0, le=0.5, description=(
        "Delta t; 0 is the impulsive limit (rigid-body impact)"))
    road_friction: Ratio = Field(0.8, gt=0, le=1.5, description="mu_R")
    collision_model: CollisionModel = "consistent"
    impact_tire_law: ImpactTireLaw = "linear_increment"
    slip_model: SlipModel = "bounded"
    target: ImpactCar = Field(validation_alias=AliasChoices("car1", "target"))
    pursuer: ImpactCar = Field(validation_alias=AliasChoices("car2", "pursuer"))

    def ratio(self) -> tuple[str, float]:
        """(which of RATIO_KEYS is given, its value); the default friction bound if none."""
        for key in RATIO_KEYS:
            value = getattr(self, key)
            if value is not None:
                return key, value
        return "tangential_ratio", DEFAULT_TANGENTIAL_RATIO

    def problems(self) -> list[tuple[tuple[str, ...], str]]:
        """What the field ranges cannot say: (key path, message) for each problem."""
        out: list[tuple[tuple[str, ...], str]] = []
        given = [k for k in RATIO_KEYS if getattr(self, k) is not None]
        if len(given) > 1:
            out.append(((given[1],), f"give one impulse ratio, not {' and '.join(given)}"))
        if self.target.is_barrier:
            out.append((("target", "vehicle"), "the barrier must be car 2 (the pursuer)"))
        for label, car in (("target", self.target), ("pursuer", self.pursuer)):
            out += [((label, *key), text) for key, text in _car_problems(car)]
        if not self.pursuer.is_barrier and self.theta2 is None:
            out.append((("theta2",), "missing: the heading of car 2 minus that of car 1"))
        return out


def _car_problems(car: ImpactCar) -> list[tuple[tuple[str, ...], str]]:
    out: list[tuple[tuple[str, ...], str]] = []
    if car.is_barrier:
        for key in ("mass", "yaw_inertia", "contact_distance", "contact_angle"):
            if getattr(car, key) is not None:
                out.append(((key,), "a barrier has no " + key.replace("_", " ")))
        for key in ("vx", "vy", "yaw_rate"):
            if getattr(car, key):
                out.append(((key,), "a barrier is at rest: must be 0"))
        return out
    if car.vx is None:
        out.append((("vx",), "missing: the longitudinal velocity before the impact"))
    if car.vehicle is not None and (car.mass is not None or car.yaw_inertia is not None):
        out.append((("mass",), "give either vehicle or mass and yaw_inertia, not both"))
    elif car.vehicle is None:
        for key in ("mass", "yaw_inertia"):
            if getattr(car, key) is None:
                out.append(((key,), "missing: give vehicle, or mass and yaw_inertia"))
    cartesian = (car.contact_x, car.contact_y)
    polar = (car.contact_distance, car.contact_angle)
    if any(v is not None for v in cartesian) and any(v is not None for v in polar):
        out.append((("contact_distance",), "give the impact centre as contact_x, contact_y "
                                           "or as contact_distance, contact_angle, not both"))
    else:
        keys = (("contact_distance", "contact_angle")
                if any(v is not None for v in polar) else ("contact_x", "contact_y"))
        for key in keys:
            if getattr(car, key) is None:
                out.append(((key,), "missing: the impact centre from the car's CG"))
    return out


def load_impact_case(path: str | Path) -> ImpactCase:
    """An ImpactCase from a TOML file (tables [target] and [pursuer], or [car1] and [car2]);
    vehicle files named in it are looked up from its folder, then among the presets."""
    data = read_toml(path)
    where = f"impact file {path}"
    for car in ("target", "pursuer", "car1", "car2"):
        if isinstance(data.get(car), dict):
            data[car] = resolve_file_keys(ImpactCar, data[car], Path(path).parent)
            _validate(ImpactCar, data[car], f"{where} [{car}]")
    case = _validate(ImpactCase, data, where)
    shown = {"target": "car1" if "car1" in data else "target",
             "pursuer": "car2" if "car2" in data else "pursuer",
             "theta2": "theta2" if "theta2" in data else "relative_heading"}
    problems = case.problems()
    if problems:
        raise ConfigError("\n".join(f"{where}: {'.'.join(shown.get(k, k) for k in key)}: "
                                    f"{text}" for key, text in problems))
    return case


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
