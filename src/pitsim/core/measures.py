"""Measures of a run computed in the core, so that a single run and a batch share them."""

from math import cos, sin
from typing import NamedTuple

import numpy as np

from pitsim.core._jit import jit
from pitsim.core.impact import contact_relative_velocity, roll_levers
from pitsim.core.run import (
    COL_DURATION,
    COL_EPISODE,
    COL_TARGET_POST_YAW_RATE,
    COL_TIME,
    CONTACT_FIELDS,
    MODEL_COLLISION,
)
from pitsim.core.run.rest import rest_of
from pitsim.core.types import GRAVITY, ContactGeometry, VehicleState
from pitsim.core.vehicle import (
    kinetic_energy,
    load_transfer_ratio,
    steady_state_sideslip_weight,
    tire_forces,
)

__all__ = [
    "COL_GAMMA",
    "COL_IMPULSE_X",
    "COL_IMPULSE_Y",
    "COL_MODEL",
    "COL_PURSUER_POINT",
    "COL_PURSUER_POST",
    "COL_PURSUER_PRE",
    "COL_TARGET_POINT",
    "COL_TARGET_POST",
    "COL_TARGET_PRE",
    "COL_THETA2",
    "CRUSH_LIMIT",
    "ENERGY_TOLERANCE_ABS",
    "ENERGY_TOLERANCE_FRACTION",
    "HIT_WINDOW",
    "INVALID_ENERGY_GAIN",
    "INVALID_IMPACT_ENERGY",
    "INVALID_OVERLAP",
    "INVALID_PULLING",
    "INVALID_ROLL",
    "INVALID_WINDOW",
    "LOAD_TRANSFER_LIMIT",
    "METRIC_FIELDS",
    "METRIC_NAMES",
    "PULL_TOLERANCE",
    "ROLL_ANGLE_LIMIT",
    "SPIN_OUT_HEADING",
    "VALIDITY_REASONS",
    "WHEEL_LIFT_LTR",
    "WINDOW_SLIDE_LIMIT",
    "WINDOW_TURN_LIMIT",
    "MetricField",
    "RunSummary",
    "energy_tolerance",
    "impact_checks",
    "load_transfer_series",
    "mechanical_energy",
    "run_summary",
    "skid_spin_index",
    "target_load_transfer",
    "window_checks",
]

SPIN_OUT_HEADING = np.pi / 2  # [rad], heading change beyond which the target has spun out
# [s] after the first contact: the target's yaw rate within it is the hit's (the push of a
# braking pursuer ends within 0.8 s of the first contact in the ESC study), later extremes are
# the driver's and the ESC's (the mild ESC-on case's +77 deg/s overshoot 2.7 s after the hit)
HIT_WINDOW = 1.0
WHEEL_LIFT_LTR = 1.0  # |LTR| at which the wheels of one side carry no load

# --- validity of a run's physics (docs/design.md, "What valid means") ---------------------
# Each reason is one bit of the metric "validity"; 0 = valid. The thresholds and why:
ENERGY_TOLERANCE_FRACTION = 1e-3  # of the pair's kinetic energy before the impact [-] ...
ENERGY_TOLERANCE_ABS = 1.0  # ... plus this [J]: far above round-off, far below any real gain
PULL_TOLERANCE = 1e-3  # [N s] a normal impulse below -this pulls the cars together
CRUSH_LIMIT = 0.5  # [m] deepest outline overlap: the residual crush of cars in 50-60 km/h
# side and oblique crash tests stays below ~0.45 m; deeper, the bodies would pass through
# engine, wheels and pillars, which no contact model here describes
ROLL_ANGLE_LIMIT = 0.2  # [rad] (11.5 deg) roll of either car beyond the linear roll model:
# the suspension travel of a car (~0.15 m per wheel over a 1.6 m track) ends near there
LOAD_TRANSFER_LIMIT = 1.5  # |LTR| of the target: lift (1) is the onset the model reports;
# at 1.5 the lifted wheels would hold the car down with a quarter of its weight
WINDOW_TURN_LIMIT = 0.35  # [rad] (20 deg) relative heading change within a collision window:
# the window keeps the normal of the instant of contact, 6 % off at 20 deg
WINDOW_SLIDE_LIMIT = 0.5  # [m] tangential sliding of the contact point within the window: the
# contact would have left the corner it started on (the crush limit's scale)

INVALID_IMPACT_ENERGY = 1  # the pair's kinetic energy rose across a collision-model impact
INVALID_PULLING = 2  # a contact's normal impulse pulled the cars together (Pn < 0)
INVALID_OVERLAP = 4  # the outlines overlapped beyond CRUSH_LIMIT
INVALID_ROLL = 8  # roll or load transfer beyond the linear roll model's range
INVALID_ENERGY_GAIN = 16  # without throttle, the pair gained energy after the first impact
INVALID_WINDOW = 32  # the collision window turned or slid beyond the limits above
VALIDITY_REASONS = (
    (INVALID_IMPACT_ENERGY, "energy_created_at_impact"),
    (INVALID_PULLING, "pulling_impulse"),
    (INVALID_OVERLAP, "overlap_beyond_crush_limit"),
    (INVALID_ROLL, "roll_beyond_linear_model"),
    (INVALID_ENERGY_GAIN, "energy_gained_without_power"),
    (INVALID_WINDOW, "collision_window_out_of_range"),
)

_C = {name: i for i, name in enumerate(CONTACT_FIELDS)}
COL_MODEL = _C["model"]
COL_GAMMA = _C["gamma"]
COL_IMPULSE_X = _C["impulse_x"]
COL_IMPULSE_Y = _C["impulse_y"]
COL_TARGET_PRE = _C["target_pre_vx"]  # vx, vy, yaw rate, roll rate follow in this order
COL_TARGET_POST = _C["target_post_vx"]
COL_PURSUER_PRE = _C["pursuer_pre_vx"]
COL_PURSUER_POST = _C["pursuer_post_vx"]
COL_THETA2 = _C["theta2"]
COL_TARGET_POINT = _C["target_point_x"]  # x, y, z follow
COL_PURSUER_POINT = _C["pursuer_point_x"]


@jit
def skid_spin_index(vy, yaw_rate, weight):
    """J = |vy| + |W yaw_rate| [m/s]: skidding plus weighted spinning (Eq. 15).

    vy [m/s], yaw_rate [rad/s], weight W [m] (Eq. 16); scalars or arrays."""
    return np.abs(vy) + np.abs(weight * yaw_rate)


class MetricField(NamedTuple):
    """One metric of a run: its name (ended by its SI unit), unit, long name and type."""

    name: str
    unit: str  # SI, as in the CF ``units`` attribute; "1" for a pure number
    long_name: str
    kind: type  # float, int (a count) or bool (a flag); the core holds every one as a float


# The metrics of one run, declared once, in the order of a summary. RunSummary below, the
# batch's summary columns (core/batch.py), pitsim.metrics.Metrics, and the names, units and
# long names of every result, store and table (pitsim.results) come from this tuple.
METRIC_FIELDS = (
    MetricField("yaw_rate_index_rad_s", "rad/s",
                "yaw-rate index (target yaw rate out of the first collision solve)", float),
    MetricField("peak_yaw_rate_rad_s", "rad/s", "peak |yaw rate| of the target", float),
    MetricField("peak_yaw_rate_time_s", "s", "time of the peak yaw rate", float),
    MetricField("hit_yaw_rate_rad_s", "rad/s",
                "the hit's yaw rate: the target's yaw rate of largest magnitude (signed) "
                "within HIT_WINDOW = 1 s after the first contact", float),
    MetricField("heading_change_rad", "rad", "heading change of the target, end minus start",
                float),
    MetricField("max_heading_change_rad", "rad", "largest |heading change| of the target",
                float),
    MetricField("peak_j_m_s", "m/s", "peak J (Eq. 15)", float),
    MetricField("peak_j_time_s", "s", "time of the peak J", float),
    MetricField("first_contact_time_s", "s", "time of the first contact", float),
    MetricField("last_contact_end_s", "s", "end of the last contact", float),
    MetricField("n_episodes", "1", "contact episodes (separated by a true separation)", int),
    MetricField("n_impulses", "1", "impulses (contacts)", int),
    MetricField("max_overlap_m", "m", "deepest interpenetration of the outlines", float),
    MetricField("spin_out", "1", "spin-out (|heading change| beyond 90 deg)", bool),
    MetricField("peak_load_transfer", "1", "peak |load transfer ratio| of the target", float),
    MetricField("peak_load_transfer_time_s", "s", "time of the peak load transfer", float),
    MetricField("wheel_lift", "1", "two-wheel lift (|load transfer ratio| reached 1)", bool),
    MetricField("last_contact_time_s", "s", "start of the last impulse", float),
    MetricField("impact_kinetic_energy_J", "J",
                "kinetic energy of the pair just before the first impact", float),
    MetricField("impact_energy_gain_J", "J",
                "largest rise of the pair's kinetic energy across a collision-model impact "
                "(< 0: energy lost, as it must be)", float),
    MetricField("min_normal_impulse_N_s", "N s",
                "smallest normal impulse of any contact (< 0: pulling)", float),
    MetricField("max_roll_angle_rad", "rad", "largest |roll angle| of either car", float),
    MetricField("energy_gain_after_impact_J", "J",
                "largest rise of the pair's mechanical energy after the first impact", float),
    *(field for car in ("target", "pursuer") for field in (
        MetricField(f"{car}_rest_x_m", "m", f"X of the {car}'s CG at rest (or at the end)",
                    float),
        MetricField(f"{car}_rest_y_m", "m", f"Y of the {car}'s CG at rest (or at the end)",
                    float),
        MetricField(f"{car}_rest_heading_rad", "rad",
                    f"heading of the {car} at rest (or at the end), not wrapped", float),
        MetricField(f"{car}_at_rest", "1", f"the {car} is at rest at the end of the run",
                    bool),
        MetricField(f"{car}_rest_time_s", "s",
                    f"time from which the {car} stays at rest (not at rest: the end)",
                    float),
    )),
    MetricField("validity", "1", "validity bitmask (0: the physics is valid)", int),
)
METRIC_NAMES = tuple(f.name for f in METRIC_FIELDS)
# The metrics of one run as the compiled core returns them (SI floats, METRIC_FIELDS order)
RunSummary = NamedTuple("RunSummary", [(name, float) for name in METRIC_NAMES])


@jit
def target_load_transfer(state, steer, pressures, drive_force, target_params, options):
    """The target's LTR at one recorded sample: its VehicleState, road-wheel angle [rad],
    brake pressures [Pa] and traction [N] (the tire forces of Eqs. 4-5 and the roll state of
    Eq. 6)."""
    _, lateral, _ = tire_forces(state, steer, pressures, drive_force, target_params,
                                options.road_friction, options.slip_model,
                                options.collision_model)
    return load_transfer_ratio(state.roll_angle, state.roll_rate, lateral, target_params)


@jit
def load_transfer_series(raw, target_params, options):
    """The target's LTR at every sample of a RunOutput [-]."""
    out = np.empty(raw.n_samples)
    target = raw.target
    brake = raw.brake_pressure
    steer = raw.target_steer
    drive = raw.drive_force
    for k in range(raw.n_samples):
        state = VehicleState(target[k, 0], target[k, 1], target[k, 2], target[k, 3],
                             target[k, 4], target[k, 5], target[k, 6], target[k, 7])
        out[k] = target_load_transfer(state, steer[k],
                                      (brake[k, 0], brake[k, 1], brake[k, 2], brake[k, 3]),
                                      drive[k], target_params, options)
    return out


@jit
def mechanical_energy(row, params):
    """Kinetic energy of the 4-DOF model plus the roll potential [J] of one VehicleState (or
    a row of 8 in its order).

    The potential of Eq. 6's roll moment (m_R g h - K_s) phi is (K_s - m_R g h) phi^2 / 2;
    with the kinetic energy of the mass matrix of Eqs. 4-6 (vehicle.kinetic_energy) this is
    the energy that tires, dampers, brakes and contacts can only take away when no traction
    is applied."""
    stiffness = params.roll_stiffness - params.mass_rolling * params.roll_arm * GRAVITY
    return kinetic_energy(row[3], row[4], row[5], row[6], params) \
        + 0.5 * stiffness * row[7] * row[7]


@jit
def _contact_kinetic_energy(row, start, params):
    return kinetic_energy(row[start], row[start + 1], row[start + 2], row[start + 3], params)


@jit
def energy_tolerance(energy):
    """The energy gain [J] that counts as created, for a pair of kinetic energy ``energy``."""
    return ENERGY_TOLERANCE_FRACTION * abs(energy) + ENERGY_TOLERANCE_ABS


@jit
def impact_checks(raw, target_params, pursuer_params):
    """(the pair's kinetic energy before the first impact [J], the largest kinetic energy
    gain across a collision-model impact [J], the smallest normal impulse [N s], the validity
    bits they raise) from the contact rows of a RunOutput.

    Kinetic energy from the pre/post velocities of both cars (vehicle.kinetic_energy); the
    normal impulse Pn = P . n on the target, n the contact normal pursuer -> target (Eq. 12:
    Pn >= 0, a contact only pushes)."""
    gain = -np.inf
    min_pn = np.inf
    bits = 0
    first = _contact_kinetic_energy(raw.contacts[0], COL_TARGET_PRE, target_params) \
        + _contact_kinetic_energy(raw.contacts[0], COL_PURSUER_PRE, pursuer_params)
    for i in range(raw.n_contacts):
        row = raw.contacts[i]
        pn = row[COL_IMPULSE_X] * cos(row[COL_GAMMA]) + row[COL_IMPULSE_Y] * sin(row[COL_GAMMA])
        min_pn = min(min_pn, pn)
        if pn < -PULL_TOLERANCE:
            bits |= INVALID_PULLING
        if row[COL_MODEL] == MODEL_COLLISION:
            before = _contact_kinetic_energy(row, COL_TARGET_PRE, target_params) \
                + _contact_kinetic_energy(row, COL_PURSUER_PRE, pursuer_params)
            after = _contact_kinetic_energy(row, COL_TARGET_POST, target_params) \
                + _contact_kinetic_energy(row, COL_PURSUER_POST, pursuer_params)
            gain = max(gain, after - before)
            if after - before > energy_tolerance(before):
                bits |= INVALID_IMPACT_ENERGY
            bits |= window_checks(row, target_params, pursuer_params)
    return first, gain, min_pn, bits


@jit
def _contact_motion(row, start):
    return row[start], row[start + 1], row[start + 2], row[start + 3]


@jit
def window_checks(row, target_params, pursuer_params):
    """INVALID_WINDOW if a collision window (contact row) turned the relative heading by more
    than WINDOW_TURN_LIMIT, Delta t (w2 + W2 - w1 - W1)/2, or let the contact point slide
    along the other body by more than WINDOW_SLIDE_LIMIT, Delta t |u_t + U_t|/2 (the sliding
    velocity of Eq. 12 before and after, contact_relative_velocity); else 0. docs/design.md,
    "Where the collision window is valid"."""
    duration = row[COL_DURATION]
    if duration <= 0.0:
        return 0
    turn = 0.5 * duration * (row[COL_PURSUER_PRE + 2] + row[COL_PURSUER_POST + 2]
                             - row[COL_TARGET_PRE + 2] - row[COL_TARGET_POST + 2])
    geometry = ContactGeometry(row[COL_TARGET_POINT], row[COL_TARGET_POINT + 1],
                               row[COL_TARGET_POINT + 2], row[COL_PURSUER_POINT],
                               row[COL_PURSUER_POINT + 1], row[COL_PURSUER_POINT + 2],
                               row[COL_GAMMA], row[COL_THETA2])
    lever_1, lever_2 = roll_levers(geometry, target_params, pursuer_params)
    _, slide_pre = contact_relative_velocity(_contact_motion(row, COL_TARGET_PRE),
                                             _contact_motion(row, COL_PURSUER_PRE), geometry,
                                             geometry.theta2, lever_1, lever_2)
    _, slide_post = contact_relative_velocity(_contact_motion(row, COL_TARGET_POST),
                                              _contact_motion(row, COL_PURSUER_POST), geometry,
                                              geometry.theta2 + turn, lever_1, lever_2)
    if abs(turn) > WINDOW_TURN_LIMIT or \
            0.5 * duration * abs(slide_pre + slide_post) > WINDOW_SLIDE_LIMIT:
        return INVALID_WINDOW
    return 0


@jit
def _row_state(states, k):
    """Row k of recorded states (n x 8) as a VehicleState (no array view)."""
    return VehicleState(states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4],
                        states[k, 5], states[k, 6], states[k, 7])


@jit
def run_summary(raw, target_params, pursuer_params, load_transfer):
    """RunSummary of a RunOutput (pitsim.core.run) whose status is OK; load_transfer: its
    ``load_transfer_series``. Its ``validity`` is 0 or the INVALID_* bits of the checks that
    failed (the thresholds above; docs/design.md)."""
    n = raw.n_samples
    contacts = raw.contacts
    target = raw.target
    pursuer = raw.pursuer
    time = raw.time
    gap = raw.gap
    peak_yaw = 0.0
    peak_yaw_time = raw.time[0]
    hit_yaw = 0.0
    hit_end = raw.first_contact_time + HIT_WINDOW
    peak_j = 0.0
    peak_j_time = raw.time[0]
    max_heading = 0.0
    min_gap = np.inf
    peak_ltr = 0.0
    peak_ltr_time = raw.time[0]
    heading_0 = raw.target[0, 2]
    max_roll = 0.0
    for k in range(n):
        ltr = abs(load_transfer[k])
        if ltr > peak_ltr:
            peak_ltr = ltr
            peak_ltr_time = time[k]
        r = target[k, 5]
        if abs(r) > peak_yaw:
            peak_yaw = abs(r)
            peak_yaw_time = time[k]
        if raw.first_contact_time <= time[k] <= hit_end and abs(r) > abs(hit_yaw):
            hit_yaw = r
        j = skid_spin_index(target[k, 4], r,
                            steady_state_sideslip_weight(target[k, 3], target_params))
        if j > peak_j:
            peak_j = j
            peak_j_time = time[k]
        heading = abs(target[k, 2] - heading_0)
        if heading > max_heading:
            max_heading = heading
        if gap[k] < min_gap:
            min_gap = gap[k]
        max_roll = max(max_roll, abs(target[k, 7]), abs(pursuer[k, 7]))
    last_end = 0.0
    last_start = 0.0
    episodes = 0.0
    for i in range(raw.n_contacts):
        last_end = max(last_end, contacts[i, COL_TIME] + contacts[i, COL_DURATION])
        last_start = max(last_start, contacts[i, COL_TIME])
        episodes = max(episodes, contacts[i, COL_EPISODE] + 1.0)
    first_energy, impact_gain, min_pn, bits = impact_checks(raw, target_params, pursuer_params)
    # after the first impact: the pair's energy may only fall while no traction is applied
    window_end = contacts[0, COL_TIME] + contacts[0, COL_DURATION] - 1e-9
    reference = np.nan
    energy_gain = 0.0
    powered = False
    drive = raw.drive_force
    for k in range(n):
        if time[k] < window_end:
            continue
        powered = powered or drive[k] > 0.0
        energy = mechanical_energy(_row_state(target, k), target_params) \
            + mechanical_energy(_row_state(pursuer, k), pursuer_params)
        if np.isnan(reference):
            reference = energy
        energy_gain = max(energy_gain, energy - reference)
    if not powered and energy_gain > energy_tolerance(first_energy):
        bits |= INVALID_ENERGY_GAIN
    overlap = max(0.0, -min_gap)
    if overlap > CRUSH_LIMIT:
        bits |= INVALID_OVERLAP
    if max_roll > ROLL_ANGLE_LIMIT or peak_ltr > LOAD_TRANSFER_LIMIT:
        bits |= INVALID_ROLL
    t_x, t_y, t_heading, t_rest, t_since = rest_of(target, time, n)
    p_x, p_y, p_heading, p_rest, p_since = rest_of(pursuer, time, n)
    # no conditional expression among the arguments: a call of more than 30 arguments is
    # compiled by Python as one tuple (CALL_FUNCTION_EX), which numba takes only without them
    spin_out = 1.0 if max_heading > SPIN_OUT_HEADING else 0.0
    lift = 1.0 if peak_ltr >= WHEEL_LIFT_LTR else 0.0
    return RunSummary(contacts[0, COL_TARGET_POST_YAW_RATE], peak_yaw, peak_yaw_time, hit_yaw,
                      raw.target[n - 1, 2] - heading_0, max_heading, peak_j, peak_j_time,
                      raw.first_contact_time, last_end, episodes, float(raw.n_contacts),
                      overlap, spin_out, peak_ltr, peak_ltr_time, lift,
                      last_start, first_energy, impact_gain, min_pn, max_roll, energy_gain,
                      t_x, t_y, t_heading, t_rest, t_since, p_x, p_y,
                      p_heading, p_rest, p_since, float(bits))
