"""Impact reconstruction: one impact (``pitsim impact``) and what it did to each car.

Two solvers, chosen by the bodies:

- both cars full vehicles (tire, roll and outline entries): the collision model of Eqs. 7-14
  (``pitsim.core.impact.solve_impact_ratio``), any Delta t;
- a planar body (mass and yaw inertia only) or a fixed barrier as car 2: Brach's planar
  impulsive impact (``pitsim.core.impact.planar_impact``), Delta t = 0.

Per car (``car_outputs``): the velocity change of the CG in the car's frame at contact, the
principal direction of force, the yaw-rate change, the impulse, the kinetic energy before and
after and the car's share of the energy dissipated (docs/validation.md gives the definitions).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from pitsim.config import (
    BARRIER,
    ConfigError,
    ImpactCar,
    ImpactCase,
    PlanarVehicle,
    Vehicle,
    format_validation_error,
    is_existing_file,
    load_impact_vehicle,
    not_a_file_reason,
)
from pitsim.core import impact as core
from pitsim.core import interpret
from pitsim.core.tires import SLIP_BOUNDED, SLIP_PAPER
from pitsim.core.types import ContactGeometry, ImpactCoefficients, ModelOptions, VehicleState
from pitsim.core.vehicle import kinetic_energy
from pitsim.tables import finite

__all__ = [
    "BRANCHES",
    "CARS",
    "CAR_COLUMNS",
    "CASE_COLUMNS",
    "KNOWN_COLUMNS",
    "MAX_CONTACT_DISTANCE",
    "MAX_OUTSIDE_OUTLINE",
    "META_COLUMNS",
    "MIN_CONTACT_DISTANCE",
    "RATIO_KINDS",
    "REFERENCE_COLUMNS",
    "REQUIRED_COLUMNS",
    "CarImpact",
    "TableCase",
    "car_outputs",
    "case_from_row",
    "case_table_header",
    "case_table_length",
    "clock_position",
    "contact_outputs",
    "energy_shares",
    "iter_case_table",
    "iter_solved_table",
    "pair_outputs",
    "principal_direction_of_force",
    "read_case_table",
    "reference_comparison",
    "result_columns",
    "result_row",
    "rotate",
    "solve_case_table",
    "solve_impact_case",
    "solve_table_case",
]

RATIO_KINDS = {"tangential_ratio": core.RATIO_COULOMB, "impulse_ratio": core.RATIO_SIGNED,
               "impulse_ratio_pct_critical": core.RATIO_PERCENT_CRITICAL}
BRANCHES = {core.BRANCH_STICKING: "sticking", core.BRANCH_SLIDING: "sliding",
            core.BRANCH_ENERGY_LIMITED: "lowered to create no energy",
            core.BRANCH_SEPARATING: "no contact impulse: the tires part the cars"}


@dataclass(frozen=True)
class CarImpact:
    """One car across an impact (SI): velocities in its own frame, the post-impact ones in the
    frame it has at separation (turned by ``heading_change`` over the window)."""

    pre: tuple[float, float, float]  # vx, vy [m/s], yaw rate [rad/s]
    post: tuple[float, float, float]
    heading_change: float  # over the collision window [rad]; 0 in the impulsive limit
    impulse: tuple[float, float]  # on this car, its frame at contact [N s]
    energy_before: float  # kinetic energy [J]
    energy_after: float
    inverse_mass: float  # [1/kg]; 0 for a barrier


def rotate(angle: float, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


def principal_direction_of_force(fx: float, fy: float) -> float | None:
    """PDOF [deg] of the force (fx, fy) on a car in its frame (x forward, y left): the
    direction the force comes from, clockwise from straight ahead, 0-360 (0 frontal, 90 from
    the right, 180 rear, 270 from the left; SAE J224 / NASS CDS). None for no force."""
    if fx == 0.0 and fy == 0.0:
        return None
    return math.degrees(math.atan2(fy, -fx)) % 360.0


def clock_position(pdof_deg: float | None) -> int | None:
    """The PDOF as the hour on a clock face (12 frontal, 3 from the right, 6 rear)."""
    if pdof_deg is None:
        return None
    hour = round(pdof_deg / 30.0) % 12
    return 12 if hour == 0 else hour


def energy_shares(car_1: CarImpact, car_2: CarImpact, theta2: float) -> tuple[float, float]:
    """Each car's share [J] of the kinetic energy dissipated: the loss of its kinetic energy
    relative to the centre of mass of the pair, -(dT_i - P_i . V_cm), with V_cm the CG-velocity
    centroid before the impact (a barrier's velocity, 0, when car 2 is a barrier). The shares
    add up to the total loss because the impulses are equal and opposite (Koenig)."""
    v1 = np.array(car_1.pre[:2])
    v2 = np.array(rotate(theta2, *car_2.pre[:2]))  # car 1's frame
    total = car_1.inverse_mass + car_2.inverse_mass
    centre = (car_2.inverse_mass * v1 + car_1.inverse_mass * v2) / total
    work = float(np.dot(car_1.impulse, centre))  # P_1 . V_cm; P_2 . V_cm = -P_1 . V_cm
    return (car_1.energy_before - car_1.energy_after + work + 0.0,  # + 0.0: no -0.0
            car_2.energy_before - car_2.energy_after - work + 0.0)


def car_outputs(car: CarImpact, share: float) -> dict:
    """What the impact did to one car (the keys name the units)."""
    vx, vy = rotate(car.heading_change, car.post[0], car.post[1])
    dvx, dvy = vx - car.pre[0], vy - car.pre[1]
    dv = math.hypot(dvx, dvy)
    pdof = principal_direction_of_force(*car.impulse)
    return {
        "delta_v_x_m_s": dvx, "delta_v_y_m_s": dvy, "delta_v_m_s": dv,
        "delta_v_direction_deg": math.degrees(math.atan2(dvy, dvx)) if dv > 0 else None,
        "pdof_deg": pdof, "pdof_clock": clock_position(pdof),
        "delta_yaw_rate_deg_s": math.degrees(car.post[2] - car.pre[2]),
        "impulse_x_N_s": car.impulse[0], "impulse_y_N_s": car.impulse[1],
        "impulse_N_s": math.hypot(*car.impulse),
        "kinetic_energy_before_J": car.energy_before, "kinetic_energy_after_J": car.energy_after,
        "energy_dissipated_share_J": share,
    }


def pair_outputs(car_1: CarImpact, car_2: CarImpact, theta2: float) -> dict:
    """car_outputs of both cars and the total energy dissipated [J]."""
    share_1, share_2 = energy_shares(car_1, car_2, theta2)
    total = (car_1.energy_before + car_2.energy_before
             - car_1.energy_after - car_2.energy_after)
    return {"target": car_outputs(car_1, share_1), "pursuer": car_outputs(car_2, share_2),
            "energy_dissipated_J": total}


def contact_outputs(contact, target: Vehicle, pursuer: Vehicle) -> dict:
    """pair_outputs of a collision-model contact of ``pitsim run`` (a simulate.Contact)."""
    cars = []
    for prefix, params, impulse in (
            ("target", target.params(), (contact.impulse_x, contact.impulse_y)),
            ("pursuer", pursuer.params(), (contact.pursuer_impulse_x,
                                           contact.pursuer_impulse_y))):
        pre = tuple(getattr(contact, f"{prefix}_pre_{k}") for k in
                    ("vx", "vy", "yaw_rate", "roll_rate"))
        post = tuple(getattr(contact, f"{prefix}_post_{k}") for k in
                     ("vx", "vy", "yaw_rate", "roll_rate"))
        cars.append(_four_dof_car(pre, post, contact.duration, impulse, params))
    return pair_outputs(cars[0], cars[1], contact.theta2)


def _four_dof_car(pre, post, duration, impulse, params) -> CarImpact:
    """CarImpact of a 4-DOF car from (vx, vy, yaw rate, roll rate) before and after: the
    velocities are those of its mass centre, vy - (m_R h / M) p (the sprung mass swings
    sideways as it rolls), so that M delta-V is the impulse in the impulsive limit; the
    kinetic energy includes the roll motion."""
    mass = params.mass_rolling + params.mass_nonrolling
    swing = params.mass_rolling * params.roll_arm / mass

    def centre(s):
        return (s[0], s[1] - swing * s[3], s[2])

    return CarImpact(centre(pre), centre(post), 0.5 * duration * (pre[2] + post[2]), impulse,
                     interpret.call(kinetic_energy, *pre, params),
                     interpret.call(kinetic_energy, *post, params), 1.0 / mass)


# --- one impact ---------------------------------------------------------------------------

def _body(car: ImpactCar, label: str) -> Vehicle | PlanarVehicle | None:
    if car.is_barrier:
        return None
    if car.vehicle is not None:
        return load_impact_vehicle(car.vehicle, f"{label}.vehicle")
    return PlanarVehicle(name=car.name or "custom", mass=car.mass, yaw_inertia=car.yaw_inertia)


# Where an impact centre can be (it lies on the contact surface of the crushed body):
MIN_CONTACT_DISTANCE = 0.1  # [m] from the CG: half the narrowest road vehicle's width
# (1.2 m, VEHICLE_RANGES) less the deepest side crush of crash tests (about 0.5 m)
MAX_OUTSIDE_OUTLINE = 0.5  # [m] beyond a full vehicle's undeformed outline: a measured
# impact centre lies on the body, off it only by the error of a scene measurement
MAX_CONTACT_DISTANCE = 9.0  # [m] from a planar body's CG (no outline): the farthest point
# of a road vehicle, its longest wheelbase (6 m) plus overhang (3 m), VEHICLE_RANGES


def _check_contact_point(car: ImpactCar, body, label: str) -> None:
    """The impact centre of a car lies on its body: not at its CG, not outside its outline
    (a full vehicle) or beyond the reach of a road vehicle (a planar body)."""
    if body is None:
        return
    x, y = car.point()
    where = f"{label}: the impact centre (contact_x, contact_y) = ({x:.3g}, {y:.3g}) m"
    distance = math.hypot(x, y)
    if distance < MIN_CONTACT_DISTANCE:
        raise ConfigError(f"{where} is {distance:.3g} m from the CG: it lies on the body's "
                          f"surface, at least {MIN_CONTACT_DISTANCE:g} m from the CG")
    if isinstance(body, Vehicle):
        front, rear = body.a + body.front_overhang, body.b + body.rear_overhang
        m = MAX_OUTSIDE_OUTLINE
        if not (-rear - m <= x <= front + m and abs(y) <= body.half_width + m):
            raise ConfigError(
                f"{where} is outside the body of {body.name}: x must be between "
                f"{-rear - m:.3g} and {front + m:.3g} m and |y| at most "
                f"{body.half_width + m:.3g} m (its outline and {m:g} m beyond it)")
    elif distance > MAX_CONTACT_DISTANCE:
        raise ConfigError(f"{where} is {distance:.3g} m from the CG: at most "
                          f"{MAX_CONTACT_DISTANCE:g} m (the farthest point of a road vehicle)")


def _mass_inertia(body) -> tuple[float, float]:
    return body.mass, body.yaw_inertia


def solve_impact_case(case: ImpactCase) -> dict:
    """Solve one impact; a JSON-friendly dict (SI, keys naming units; None where undefined).
    Raises ConfigError for inputs that give no impact (separating, no normal impulse)."""
    target = _body(case.target, "target")
    pursuer = _body(case.pursuer, "pursuer")
    _check_contact_point(case.target, target, "car1")
    _check_contact_point(case.pursuer, pursuer, "car2")
    kind, value = case.ratio()
    if isinstance(target, Vehicle) and isinstance(pursuer, Vehicle):
        solved = _collision_model(case, target, pursuer, RATIO_KINDS[kind], value)
    else:
        if case.collision_duration > 0:
            raise ConfigError(
                f"collision_duration = {case.collision_duration:g} s: a planar body (mass and "
                f"yaw inertia only) or a barrier has only the impulsive limit: give 0, or full "
                f"vehicles for both cars")
        if case.collision_model == "paper_literal":
            raise ConfigError("collision_model = 'paper_literal' needs full vehicles for both "
                              "cars (a planar body or a barrier is solved by Brach's model)")
        for label, car in (("car1", case.target), ("car2", case.pursuer)):
            if car.roll_rate:
                raise ConfigError(
                    f"{label}.roll_rate: a planar body, or a car against a barrier, has no "
                    f"roll: give 0, or full vehicles for both cars")
        solved = _planar(case, target, pursuer, RATIO_KINDS[kind], value)
    critical, used = solved["critical_ratio"], solved.pop("ratio_used")
    solved["ratio"] = {
        "given": kind, "value": value, "critical_ratio": critical, "ratio_used": used,
        "percent_of_critical": 100.0 * used / critical if critical else None,
        "branch": BRANCHES[solved.pop("branch")],
        "sign": "Pt along t = n turned +90 deg; n from car 2 into car 1 (normal_angle)"}
    del solved["critical_ratio"]
    names = {"target": case.target.name or _name(target),
             "pursuer": BARRIER if case.pursuer.is_barrier else
             case.pursuer.name or _name(pursuer)}
    for car in ("target", "pursuer"):
        solved[car] = {"name": names[car], **solved[car]}
    solved["inputs"] = case.model_dump()
    return finite(solved)


def _name(body) -> str:
    return getattr(body, "name", "custom")


def _planar(case: ImpactCase, target, pursuer, ratio_kind: int, value: float) -> dict:
    """Brach's planar impulsive impact (core.planar_impact) for an ImpactCase."""
    m1, i1 = _mass_inertia(target)
    x1, y1 = case.target.point()
    theta2 = 0.0 if case.pursuer.is_barrier else case.theta2
    body_1 = core.PlanarBody(1 / m1, 1 / i1, x1, y1, case.target.vx, case.target.vy,
                             case.target.yaw_rate)
    if pursuer is None:
        m2 = i2 = math.inf
        x2 = y2 = 0.0
        body_2 = core.PlanarBody(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        pre_2 = (0.0, 0.0, 0.0)
    else:
        m2, i2 = _mass_inertia(pursuer)
        x2, y2 = case.pursuer.point()
        pre_2 = (case.pursuer.vx, case.pursuer.vy, case.pursuer.yaw_rate)
        body_2 = core.PlanarBody(1 / m2, 1 / i2, *rotate(theta2, x2, y2),
                                 *rotate(theta2, *pre_2[:2]), pre_2[2])
    res = interpret.call(core.planar_impact, body_1, body_2, case.gamma, case.restitution,
                         ratio_kind, value)
    if res.status == core.PLANAR_SEPARATING:
        raise ConfigError(_separating(res.closing_speed))
    if res.status == core.PLANAR_NO_NORMAL_IMPULSE:
        raise ConfigError(
            f"an impulse ratio of {res.ratio:.4g} needs a pulling normal impulse with this "
            f"geometry (critical ratio {res.critical_ratio:.4g}): give a smaller ratio")
    gamma = case.gamma
    px, py = rotate(gamma, res.normal_impulse, res.tangential_impulse)  # car 1's frame
    pre_1 = (case.target.vx, case.target.vy, case.target.yaw_rate)
    post_1 = (pre_1[0] + px / m1, pre_1[1] + py / m1, pre_1[2] + (x1 * py - y1 * px) / i1)
    qx, qy = rotate(-theta2, -px, -py)  # on car 2, its frame
    post_2 = (pre_2[0] + qx / m2, pre_2[1] + qy / m2, pre_2[2] + (x2 * qy - y2 * qx) / i2)

    def energy(m, i, v):
        return 0.0 if math.isinf(m) else 0.5 * m * (v[0] ** 2 + v[1] ** 2) + 0.5 * i * v[2] ** 2

    car_1 = CarImpact(pre_1, post_1, 0.0, (px, py), energy(m1, i1, pre_1),
                      energy(m1, i1, post_1), 1 / m1)
    car_2 = CarImpact(pre_2, post_2, 0.0, (qx, qy), energy(m2, i2, pre_2),
                      energy(m2, i2, post_2), 1 / m2)
    out = pair_outputs(car_1, car_2, theta2)
    for key, pre, post in (("target", pre_1, post_1), ("pursuer", pre_2, post_2)):
        out[key] = {**_motion(pre + (0.0,), post + (0.0,)), **out[key]}
    return {
        "model": "Brach's planar impulsive impact (rigid bodies, Delta t = 0)",
        **out,
        "normal_impulse_N_s": res.normal_impulse,
        "tangential_impulse_N_s": res.tangential_impulse,
        "closing_speed_m_s": res.closing_speed,
        "peak_force_N": None,
        "force_profile": "impulsive (no force history)",
        "critical_ratio": res.critical_ratio, "ratio_used": res.ratio, "branch": res.branch,
        "solver": {"iterations": 0, "residual": 0.0, "converged": True},
    }


def _separating(closing_speed: float) -> str:
    return (f"the impact centres do not approach along the normal (normal velocity of car 1's "
            f"relative to car 2's {closing_speed:+.3g} m/s, must be < 0): check normal_angle "
            f"(the normal points from car 2 into car 1), the impact centres and the velocities")


def _motion(pre, post) -> dict:
    keys = ("vx", "vy", "yaw_rate", "roll_rate")
    return {"pre": dict(zip(keys, pre, strict=True)), "post": dict(zip(keys, post, strict=True)),
            "units": "m/s, rad/s; body frame"}


def _collision_model(case: ImpactCase, target: Vehicle, pursuer: Vehicle, ratio_kind: int,
                     value: float) -> dict:
    """The collision model of Eqs. 7-14 (core.solve_impact_ratio) for an ImpactCase."""
    options = ModelOptions(
        road_friction=case.road_friction,
        slip_model=SLIP_PAPER if case.slip_model == "paper" else SLIP_BOUNDED,
        collision_model=core.PAPER_LITERAL if case.collision_model == "paper_literal"
        else core.CONSISTENT,
        impact_tire_law=core.SATURATED if case.impact_tire_law == "saturated"
        else core.LINEAR_INCREMENT)
    if options.collision_model == core.PAPER_LITERAL and \
            ratio_kind == core.RATIO_PERCENT_CRITICAL:
        raise ConfigError("impulse_ratio_pct_critical needs collision_model = 'consistent' "
                          "(the printed Eq. 12 has no critical ratio)")
    (x1, y1), (x2, y2) = case.target.point(), case.pursuer.point()
    geometry = ContactGeometry(x1, y1, case.target.contact_z, x2, y2, case.pursuer.contact_z,
                               case.gamma, case.theta2)
    coefficients = ImpactCoefficients(case.restitution, value, case.collision_duration)

    def state(car):
        return VehicleState(0.0, 0.0, 0.0, car.vx, car.vy, car.yaw_rate, car.roll_rate,
                            car.roll_angle)

    def after(car):
        return car.steer if car.steer_after is None else car.steer_after

    steering = (case.target.steer, after(case.target), case.pursuer.steer, after(case.pursuer))
    res, critical, used, branch = interpret.call(
        core.solve_impact_ratio, state(case.target), state(case.pursuer), geometry,
        coefficients, ratio_kind, tuple(float(v) for v in steering), target.params(),
        pursuer.params(), options)
    if math.isnan(critical) and options.collision_model == core.CONSISTENT:  # for the report
        critical = interpret.call(
            core.solve_impact_ratio, state(case.target), state(case.pursuer), geometry,
            coefficients._replace(duration=0.0), core.RATIO_PERCENT_CRITICAL,
            tuple(float(v) for v in steering), target.params(), pursuer.params(), options)[1]
    if not res.converged:
        raise ConfigError(
            f"the collision model did not converge for this case (Newton: {res.iterations} "
            f"iterations, residual {res.residual:.2e}): check that the contact points "
            f"approach each other and that vx is not near 0 with slip_model = 'paper'")
    pre_normal = _closing_speed(case, target, pursuer, geometry, options)
    if pre_normal >= 0.0:
        raise ConfigError(_separating(pre_normal))
    normal = res.impulse_x * math.cos(case.gamma) + res.impulse_y * math.sin(case.gamma)
    tangential = -res.impulse_x * math.sin(case.gamma) + res.impulse_y * math.cos(case.gamma)
    duration = case.collision_duration
    cars = []
    motions = []
    for car, body, post, impulse in (
            (case.target, target, (res.target_vx, res.target_vy, res.target_yaw_rate,
                                   res.target_roll_rate), (res.impulse_x, res.impulse_y)),
            (case.pursuer, pursuer, (res.pursuer_vx, res.pursuer_vy, res.pursuer_yaw_rate,
                                     res.pursuer_roll_rate),
             (res.pursuer_impulse_x, res.pursuer_impulse_y))):
        pre = (car.vx, car.vy, car.yaw_rate, car.roll_rate)
        cars.append(_four_dof_car(pre, post, duration, impulse, body.params()))
        motions.append(_motion(pre, post))
    out = pair_outputs(cars[0], cars[1], case.theta2)
    for key, motion in zip(("target", "pursuer"), motions, strict=True):
        out[key] = {**motion, **out[key]}
    return {
        "model": "collision model of Eqs. 7-14 (4-DOF vehicles)",
        **out,
        "normal_impulse_N_s": normal,
        "tangential_impulse_N_s": tangential,
        "closing_speed_m_s": pre_normal,
        "peak_force_N": interpret.call(core.half_sine_force, abs(normal), duration,
                                       0.5 * duration)
        if duration > 0 else None,
        "force_profile": "half-sine over the collision window" if duration > 0
        else "impulsive (no force history)",
        "critical_ratio": critical, "ratio_used": used, "branch": branch,
        "solver": {"iterations": int(res.iterations), "residual": float(res.residual),
                   "converged": bool(res.converged)},
    }


def _closing_speed(case, target, pursuer, geometry, options) -> float:
    levers = interpret.call(core.contact_levers, geometry, target.params(), pursuer.params(),
                            options.collision_model)
    motion = [(c.vx, c.vy, c.yaw_rate, c.roll_rate) for c in (case.target, case.pursuer)]
    normal, _ = interpret.call(core.contact_relative_velocity, *motion, geometry,
                               geometry.theta2, *levers)
    return normal


# --- case tables (the format of pitsim/validation/impact_tests.csv) -----------------------

CAR_COLUMNS = {"name": "name", "mass_kg": "mass", "yaw_inertia_kg_m2": "yaw_inertia",
               "impact_x_m": "contact_x", "impact_y_m": "contact_y", "vx_m_s": "vx",
               "vy_m_s": "vy", "yaw_rate_deg_s": "yaw_rate"}
CASE_COLUMNS = {"normal_angle_deg": "gamma", "relative_heading_deg": "theta2",
                "restitution": "restitution",
                "impulse_ratio_pct_critical": "impulse_ratio_pct_critical"}
META_COLUMNS = ("test", "source", "reference_kind", "reference_signed")
REFERENCE_COLUMNS = ("ref_v1_dvx_m_s", "ref_v1_dvy_m_s", "ref_v1_dv_m_s",
                     "ref_v1_dyaw_rate_deg_s", "ref_v2_dv_m_s", "ref_v2_dyaw_rate_deg_s")
CARS = (("v1", "target"), ("v2", "pursuer"))
REQUIRED_COLUMNS = ("case_id", *CASE_COLUMNS,
                    *(f"{p}_{c}" for p, _ in CARS for c in CAR_COLUMNS))
KNOWN_COLUMNS = frozenset((*REQUIRED_COLUMNS, *META_COLUMNS, *REFERENCE_COLUMNS))


def _column_of(key: tuple[str, ...]) -> str:
    """The case-table column of an ImpactCase key path (e.g. ("target", "vx"))."""
    if len(key) == 2:
        prefix = dict((car, p) for p, car in CARS)[key[0]]
        for column, field in CAR_COLUMNS.items():
            if field == key[1]:
                return f"{prefix}_{column}"
        return f"{prefix}_{key[1]}"
    for column, field in CASE_COLUMNS.items():
        if field == key[0]:
            return column
    return key[0]


@dataclass(frozen=True)
class TableCase:
    """One row of a case table: the validated case, or the problems found in the row."""

    case_id: str
    row: dict
    case: ImpactCase | None
    errors: tuple[str, ...]


def read_case_table(path) -> list[TableCase]:
    """The rows of a case table (columns of pitsim/validation/impact_tests.csv; the ref_*,
    test, source and reference_* columns are optional). Raises ConfigError when the file
    itself is unusable; a bad row is returned with its errors, one line per problem naming
    the case and the column."""
    return list(iter_case_table(path))


def iter_case_table(path) -> Iterator[TableCase]:
    """The rows of a case table as ``read_case_table`` gives them, one at a time, read as
    they are needed: a table of any length takes the memory of one row (and of the case
    ids seen). The file's own problems are raised before the first row."""
    path = Path(path)
    if not is_existing_file(path):
        raise ConfigError(f"{path}: {not_a_file_reason(path)}")
    try:
        with path.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.DictReader(stream)
            columns = reader.fieldnames or []
            _check_columns(path, columns)
            seen: set[str] = set()
            number = 1
            for number, row in enumerate(reader, start=2):
                yield _table_case(path, columns, number, row, seen)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError(f"{path}: cannot be read as a CSV file ({exc})") from None
    if number == 1:
        raise ConfigError(f"{path}: no cases (only a header)")


def case_table_header(path) -> list[str]:
    """The columns of a case table's header ([] where it cannot be read)."""
    try:
        with Path(path).open(newline="", encoding="utf-8-sig") as stream:
            return next(csv.reader(stream), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return []


def case_table_length(path) -> int:
    """The number of rows of a case table after its header (0 where it cannot be read):
    one quick pass over the file, for a progress bar."""
    try:
        with Path(path).open(newline="", encoding="utf-8-sig") as stream:
            return max(0, sum(1 for _ in csv.reader(stream)) - 1)
    except (OSError, UnicodeDecodeError, csv.Error):
        return 0


def _check_columns(path: Path, columns: list[str]) -> None:
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    unknown = [c for c in columns if c not in KNOWN_COLUMNS]
    if missing or unknown:
        problems = ([f"missing column(s) {', '.join(missing)}"] if missing else []) + \
            ([f"unknown column(s) {', '.join(unknown)}"] if unknown else [])
        raise ConfigError(f"{path}: {'; '.join(problems)} (the columns of "
                          f"pitsim/validation/impact_tests.csv: docs/validation.md)")


def _table_case(path: Path, columns: list[str], number: int, row: dict,
                seen: set[str]) -> TableCase:
    """Line ``number`` of a case table, validated (``seen``: the case ids before it)."""
    case_id = (row.get("case_id") or "").strip() or f"line {number}"
    where = f"{path}: case {case_id}"
    if case_id in seen:
        return TableCase(case_id, row, None, (f"{where}: column case_id: used twice",))
    seen.add(case_id)
    fields = len(columns) + len(row.get(None, ())) - sum(v is None for v in row.values())
    if fields != len(columns):  # csv.DictReader keeps extra fields under None
        return TableCase(case_id, row, None, (
            f"{where}: line {number} has {fields} fields, the header {len(columns)}: a "
            "comma too many or too few",))
    try:
        return TableCase(case_id, row, case_from_row(row, where), ())
    except ConfigError as exc:
        return TableCase(case_id, row, None, tuple(str(exc).splitlines()))


def case_from_row(row: dict, where: str) -> ImpactCase:
    """An ImpactCase from one case-table row (strings as read; a cell may carry a unit)."""

    def cell(column):
        """The cell as a number when it is one, else its text (which may carry a unit)."""
        value = row.get(column)
        text = value.strip() if isinstance(value, str) else ""
        try:
            return float(text)
        except ValueError:
            return text

    lines: list[str] = []
    cars = {}
    for prefix, car in CARS:
        data = {field: cell(f"{prefix}_{column}") for column, field in CAR_COLUMNS.items()
                if cell(f"{prefix}_{column}") != ""}
        if "name" in data:
            data["name"] = str(row[f"{prefix}_name"]).strip()
        if data.get("name", "").lower() == BARRIER:
            data = {"vehicle": BARRIER, **{k: v for k, v in data.items() if k != "name"}}
        names = {field: f"column {prefix}_{column}" for column, field in CAR_COLUMNS.items()}
        try:
            cars[car] = ImpactCar.model_validate(data)
        except ValidationError as exc:
            lines += format_validation_error(exc, ImpactCar, where, data, names).splitlines()
    data = {field: cell(column) for column, field in CASE_COLUMNS.items() if cell(column) != ""}
    if not lines:
        names = {field: f"column {column}" for column, field in CASE_COLUMNS.items()}
        try:
            case = ImpactCase.model_validate({**data, **cars})
        except ValidationError as exc:
            lines += format_validation_error(exc, ImpactCase, where, data, names).splitlines()
        else:
            lines += [f"{where}: column {_column_of(key)}: {text}"
                      for key, text in case.problems()]
    if lines:
        raise ConfigError("\n".join(lines))
    return case


def result_row(solved: dict) -> dict:
    """One flat results.csv row of a solve_impact_case result (SI, angles in degrees)."""
    ratio = solved["ratio"]
    out = {"model": solved["model"], "critical_ratio": ratio["critical_ratio"],
           "ratio_used": ratio["ratio_used"], "percent_of_critical": ratio["percent_of_critical"],
           "branch": ratio["branch"], "normal_impulse_N_s": solved["normal_impulse_N_s"],
           "tangential_impulse_N_s": solved["tangential_impulse_N_s"],
           "closing_speed_m_s": solved["closing_speed_m_s"],
           "energy_dissipated_J": solved["energy_dissipated_J"]}
    for prefix, car in CARS:
        c = solved[car]
        out.update({
            f"{prefix}_name": c["name"],
            f"{prefix}_dvx_m_s": c["delta_v_x_m_s"], f"{prefix}_dvy_m_s": c["delta_v_y_m_s"],
            f"{prefix}_dv_m_s": c["delta_v_m_s"],
            f"{prefix}_dv_direction_deg": c["delta_v_direction_deg"],
            f"{prefix}_pdof_deg": c["pdof_deg"], f"{prefix}_pdof_clock": c["pdof_clock"],
            f"{prefix}_dyaw_rate_deg_s": c["delta_yaw_rate_deg_s"],
            f"{prefix}_impulse_x_N_s": c["impulse_x_N_s"],
            f"{prefix}_impulse_y_N_s": c["impulse_y_N_s"],
            f"{prefix}_impulse_N_s": c["impulse_N_s"],
            f"{prefix}_kinetic_energy_before_J": c["kinetic_energy_before_J"],
            f"{prefix}_kinetic_energy_after_J": c["kinetic_energy_after_J"],
            f"{prefix}_energy_dissipated_share_J": c["energy_dissipated_share_J"],
            f"{prefix}_post_vx_m_s": c["post"]["vx"], f"{prefix}_post_vy_m_s": c["post"]["vy"],
            f"{prefix}_post_yaw_rate_deg_s": math.degrees(c["post"]["yaw_rate"]),
        })
    return out


def reference_comparison(row: dict, computed: dict) -> dict:
    """The published values of a row next to the computed ones, with the errors (computed
    minus published; magnitudes where reference_signed = no). Empty without references."""
    signed = (row.get("reference_signed") or "yes").strip().lower() != "no"
    out: dict = {}

    def ref(column):
        text = (row.get(column) or "").strip()
        return float(text) if text else None

    for column in REFERENCE_COLUMNS:
        published = ref(column)
        if published is None:
            continue
        name = column.removeprefix("ref_")
        value = computed[name]
        if not signed:
            published, value = abs(published), abs(value)
        out[column] = published
        out[f"err_{name}"] = value - published
        out[f"err_{name.rsplit('_', 2)[0]}_pct"] = (100 * (value - published) / abs(published)
                                                    if published else None)
    dvx, dvy = ref("ref_v1_dvx_m_s"), ref("ref_v1_dvy_m_s")
    if dvx is not None and dvy is not None and signed:
        direction = math.degrees(math.atan2(dvy, dvx))
        out["ref_v1_dv_direction_deg"] = direction
        difference = computed["v1_dv_direction_deg"] - direction
        out["err_v1_dv_direction_deg"] = (difference + 180.0) % 360.0 - 180.0
    return out


def solve_case_table(path) -> tuple[list[dict], list[str]]:
    """Every row of a case table through ``solve_impact_case``: (results.csv rows, error
    lines). A bad row gets its error in the ``error`` column and the others are computed."""
    rows, errors = [], []
    for row, lines in iter_solved_table(path):
        rows.append(row)
        errors += lines
    return rows, errors


def iter_solved_table(path) -> Iterator[tuple[dict, list[str]]]:
    """(results.csv row, error lines) of each row of a case table, one at a time as
    ``solve_case_table`` gives them all."""
    for item in iter_case_table(path):
        yield solve_table_case(path, item)


def solve_table_case(path, item: TableCase) -> tuple[dict, list[str]]:
    """One row of a case table solved: (its results.csv row, its error lines)."""
    meta = {"case_id": item.case_id,
            **{k: item.row.get(k, "") for k in ("test", "reference_kind", "reference_signed")}}
    lines = list(item.errors)
    if item.case is not None:
        try:
            computed = result_row(solve_impact_case(item.case))
        except ConfigError as exc:
            lines = [f"{path}: case {item.case_id}: {line}" for line in str(exc).splitlines()]
        else:
            return finite({**meta, "error": "", **computed,
                           **reference_comparison(item.row, computed)}), []
    return {**meta, "error": " ".join(line.split(": ", 2)[-1] for line in lines)}, lines


def result_columns(header: list[str], solved: dict) -> list[str]:
    """Every column of results.csv for a case table with the columns ``header``, in the
    order of a row that has them all; ``solved``: a row computed from it."""
    references = reference_comparison(
        {c: "1" for c in header if c in REFERENCE_COLUMNS}, solved)
    return [*(k for k in solved if k not in references), *references]
