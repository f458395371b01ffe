"""The staged run of one PIT maneuver: pre-impact, collisions, post-impact (run_maneuver calls
_pre_impact, _first_collision and _post_impact; docs/design.md, "Stages of one run").

1. Pre-impact: both cars follow the bicycle model, each at its speed (changed only by its
   brake and throttle tables); without tables the target drives straight along Y = 0 and the
   pursuer steers by the ramp of Eq. 1 (or its steering table). The first contact is the zero
   of the clearance of Eq. 2 (the paper's set-up) or of the outlines' gap (a given pursuer
   start, a steering target), located by bisection inside the RK4 step.
2. The first contact is solved by the collision model (Eqs. 7-14): the states jump from their
   pre-impact values at the contact instant to their post-impact values one collision window
   later (poses by the trapezoid rule, as the model integrates the velocities). The overlap
   left at the end of the window is the crush of that impact: it stays for the rest of the
   run (the outlines are dented by that much).
3. Post-impact: both cars follow the 4-DOF model (Eqs. 3-6) with fixed-step RK4. Successive
   contacts (the pursuer shoving the target's rear) act through a compliant spring-dashpot
   contact on the outlines, tuned to the same restitution and duration as the collision
   model and with the same tangential ratio; it engages beyond the crush depth. Each
   compliant contact, from first touch until the force vanishes, is reported as one impulse.
   Impulses belong to one contact episode until the dented outlines separate by more than
   ``separation_distance`` (_track_contact). The discrete controllers (the target's driver
   and ESC, the pursuer's ABS when it brakes or evades) update every control_period
   (_update_controls); the input tables add to them continuously in time (_car_inputs).

The two VehicleStates are packed into one flat vector in one place only (``_pack``/``_unpack``).
"""

from math import atan2, ceil, cos, inf, isfinite, pi, sin
from typing import NamedTuple

import numpy as np

from pitsim.core._jit import inline_jit, jit
from pitsim.core.contact import (
    clearance_eq2,
    corner_geometry,
    outline_contact,
    point_velocity_global,
    to_body_frame,
)
from pitsim.core.control import (
    BRAKE_PRESSURE_RATE,
    PURSUER_BRAKE,
    PURSUER_STEER,
    PURSUER_THROTTLE,
    TARGET_BRAKE,
    TARGET_STEER,
    TARGET_THROTTLE,
    abs_pressures,
    brake_pressure_for,
    driver_steering,
    esc_pressure_command,
    esc_yaw_moment,
    has_table,
    ramp_steering,
    rate_limited,
    table_array,
    table_value,
)
from pitsim.core.impact import (
    compliant_contact_force,
    compliant_contact_gains,
    half_sine_force,
    planar_effective_mass,
    solve_impact,
)
from pitsim.core.types import GRAVITY, NO_BRAKING, ContactGeometry, VehicleState
from pitsim.core.vehicle import (
    bicycle_derivatives,
    four_dof_derivatives,
    pose_rates,
    quasi_static_roll,
)

AFTER_CONTINUE = 0  # the ramp of Eq. 1 (or the steering table) goes on
AFTER_HOLD = 1  # the angle reached at the first contact is held
AFTER_RELEASE = 2  # the steering wheel returns to centre at steering_rate
AFTER_BRAKE = 3  # after the reaction delay: full ABS braking, the wheel back to centre
AFTER_EVADE = 4  # after the reaction delay: full ABS braking, steering away from the target

STATUS_OK = 0
STATUS_NO_CONTACT = 1  # the pursuer never reached the target
STATUS_NOT_CONVERGED = 2  # the collision solve of one contact failed
STATUS_NOT_FINITE = 3  # a state became NaN or infinite
STATUS_TOO_MANY_CONTACTS = 4  # more impulses than max_contacts

EVENT_TIME_TOLERANCE = 1e-8  # [s], bisection width for contact instants
CONTACT_STEPS = 32  # RK4 steps at least per recontact_duration while a contact is possible
MAX_COARSE_STEP = 0.01  # [s], the longest merged RK4 step (_coarse_step)
COARSE_STIFFNESS = 0.25  # a merged step times the fastest tire rate (_tire_rate) at most [-]


class ContactRow(NamedTuple):
    """One impulse of the contact table (SI units, body frames; all floats for the array)."""

    time: float  # start of the collision window [s]
    episode: float  # contact episode, counted from 0
    gamma: float  # normal angle in the target frame [rad]
    theta2: float  # psi_2 - psi_1 [rad]
    closing_speed: float  # normal velocity of target point relative to pursuer point [m/s]
    impulse_x: float  # on the target, target frame [N s]
    impulse_y: float
    pursuer_impulse_x: float  # on the pursuer, pursuer frame [N s]
    pursuer_impulse_y: float
    target_point_x: float  # contact point, target frame [m]
    target_point_y: float
    target_point_z: float
    pursuer_point_x: float  # contact point, pursuer frame [m]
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
    iterations: float
    residual: float  # largest scaled residual of the collision solve [m/s or rad/s]
    duration: float  # collision window or compliant contact duration [s]
    model: float  # MODEL_COLLISION or MODEL_COMPLIANT
    peak_force: float  # largest normal contact force [N]


MODEL_COLLISION = 0.0  # solved by the collision model of Eqs. 7-14
MODEL_COMPLIANT = 1.0  # a successive contact through the compliant contact force


CONTACT_FIELDS = ContactRow._fields
COL_TIME = CONTACT_FIELDS.index("time")
COL_EPISODE = CONTACT_FIELDS.index("episode")
COL_TARGET_POST_YAW_RATE = CONTACT_FIELDS.index("target_post_yaw_rate")
COL_DURATION = CONTACT_FIELDS.index("duration")


class ManeuverParams(NamedTuple):
    """The scenario of one PIT maneuver in SI units (validated by pitsim.config)."""

    speed: float  # the target before the maneuver [m/s]
    lateral_clearance: float  # Delta Y between the pursuer's left and the target's right [m]
    steering_rate: float  # k_delta at the steering wheel, towards the target, > 0 [rad/s]
    steer_start: float  # [s]
    target_impact_offset: float  # first contact behind the target's rear axle [m]
    pursuer_impact_offset: float  # first contact ahead of the pursuer's front axle [m]
    impact_height: float  # contact height above each car's CG [m]
    side: float  # +1: target's right rear struck, -1: mirrored (left rear)
    pursuer_action: int  # the pursuer after the first contact: AFTER_CONTINUE ... AFTER_EVADE
    duration_after_contact: float  # [s]
    time_step: float  # RK4 step [s]
    separation_distance: float  # gap that ends a contact episode [m]
    max_time_to_contact: float  # after steer_start [s]
    max_contacts: int
    recontact_duration: float  # duration of an isolated compliant contact [s]
    recontact_damping_ratio: float  # zeta of the compliant contact (impact.compliant_damping_ratio)
    sliding_speed: float  # regularisation of the compliant contact's friction [m/s]
    control_period: float  # the ESC, driver and ABS update at this period [s]
    target_drive_force: float  # traction demand of the target after the first contact [N]
    pursuer_speed: float  # the pursuer before the maneuver [m/s]
    pursuer_start_x: float  # pursuer CG ahead of the target CG at t = 0 [m]; NaN: aligned
    reaction_delay: float  # pursuer: first contact to braking / evading [s]
    evade_angle: float  # steering-wheel angle of the evasion, away from the target [rad]
    coarse_steps: int  # 1: every RK4 step is time_step; n > 1: up to n steps merged into one
    # where no contact force is possible and no controller updates (_coarse_step)


class RunOutput(NamedTuple):
    """Raw arrays of one run; pitsim.simulation gives them names and units."""

    status: int
    n_samples: int
    n_contacts: int
    first_contact_time: float
    time: np.ndarray  # (n,)
    target: np.ndarray  # (n, 8) VehicleState rows
    pursuer: np.ndarray  # (n, 8)
    target_steer: np.ndarray  # (n,) road-wheel angle [rad]
    pursuer_steer: np.ndarray  # (n,)
    gap: np.ndarray  # (n,) signed outline gap [m]
    contact_force: np.ndarray  # (n,) normal contact force on the target [N]
    brake_pressure: np.ndarray  # (n, 4) the target's brake pressures FL, FR, RL, RR [Pa]
    contacts: np.ndarray  # (max_contacts, len(CONTACT_FIELDS))
    drive_force: np.ndarray  # (n,) the target's traction demand [N]


@jit
def _pack(target, pursuer):
    """The one layout of both cars' states: target then pursuer, VehicleState order."""
    y = np.empty(16)
    for i in range(8):
        y[i] = target[i]
        y[8 + i] = pursuer[i]
    return y


@jit
def _unpack(y):
    return (VehicleState(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]),
            VehicleState(y[8], y[9], y[10], y[11], y[12], y[13], y[14], y[15]))


@jit
def _toward(value, goal, change):
    """value moved towards goal by at most change >= 0."""
    if value > goal:
        return max(goal, value - change)
    return min(goal, value + change)


@jit
def _pursuer_plan(time, scenario, params, tables):
    """The pursuer's road-wheel angle [rad] as planned: its steering table if it has one,
    else the ramp of Eq. 1 towards the target."""
    if has_table(tables, PURSUER_STEER):
        return table_value(tables, PURSUER_STEER, time) / params.steering_ratio
    return _ramp_plan(time, scenario, params)


@inline_jit
def _ramp_plan(time, scenario, params):
    """The ramp of Eq. 1 towards the target (side), to the steering lock [rad]."""
    return ramp_steering(time, scenario.steer_start, scenario.side * scenario.steering_rate,
                         params.steering_ratio, params.max_steering_wheel_angle)


@inline_jit
def _pursuer_steer_from(time, plan, reached, scenario, pursuer_params, contact_time, away):
    """Road-wheel angle of the pursuer from its planned angle now (plan) and at the first
    contact (reached; contact_time = inf before it is known): the plan until the contact,
    then as ``pursuer_action`` says: continue, hold the angle reached, release it to centre
    at steering_rate; brake and evade hold it for the reaction delay, then release it
    (brake) or turn it at steering_rate to evade_angle on the side ``away`` (+1 left, -1
    right; Controls.evade_side) (evade)."""
    action = scenario.pursuer_action
    ratio = pursuer_params.steering_ratio
    if action == AFTER_HOLD:
        return plan if time <= contact_time else reached
    if action == AFTER_CONTINUE or time <= contact_time:
        return plan
    if action == AFTER_RELEASE:
        return _toward(reached, 0.0, scenario.steering_rate * (time - contact_time) / ratio)
    react = contact_time + scenario.reaction_delay
    if time <= react:
        return reached
    change = scenario.steering_rate * (time - react) / ratio
    if action == AFTER_BRAKE:
        return _toward(reached, 0.0, change)
    return _toward(reached, away * scenario.evade_angle / ratio, change)


@jit
def _pursuer_steer(time, scenario, pursuer_params, tables, contact_time):
    """_pursuer_steer_from with the plan taken from the tables (outside the integrator)."""
    plan = _pursuer_plan(time, scenario, pursuer_params, tables)
    reached = plan
    if time > contact_time:
        reached = _pursuer_plan(contact_time, scenario, pursuer_params, tables)
    return _pursuer_steer_from(time, plan, reached, scenario, pursuer_params, contact_time,
                               0.0)


class Controls(NamedTuple):
    """The discrete controllers' outputs, held between their updates (control_period)."""

    driver_steer: float  # the target's driver: road-wheel angle [rad] added to its table
    target_pressures: tuple  # the target's ESC (FL, FR, RL, RR) [Pa]
    pursuer_pressures: tuple  # the pursuer's ABS braking of brake / evade [Pa]
    evade_side: float  # evade steers left (+1) or right (-1), chosen when the pursuer reacts


NO_CONTROLS = Controls(0.0, NO_BRAKING, NO_BRAKING, 0.0)


class KnownForce(NamedTuple):
    """The compliant contact force at a state, when the engine has it already (the end of
    the previous RK4 substep is the start of the next): global frame, as _contact_force."""

    valid: bool
    fx: float  # [N]
    fy: float
    fn: float  # normal force [N]
    px: float  # contact point [m]
    py: float


NO_FORCE = KnownForce(False, 0.0, 0.0, 0.0, 0.0, 0.0)


@jit
def _rate_limited_pressures(previous, command, rate, period):
    return (rate_limited(previous[0], command[0], rate, period),
            rate_limited(previous[1], command[1], rate, period),
            rate_limited(previous[2], command[2], rate, period),
            rate_limited(previous[3], command[3], rate, period))


@jit
def _update_controls(controls, out, k, t, y, contact_time, scenario, target_params,
                     pursuer_params, options, esc, driver, tables):
    """One update of the discrete controllers at time t: the target's driver (on its delayed
    state) and ESC (on the steering the car gets: table plus driver), and the pursuer's ABS
    once its reaction delay after the first contact has passed (brake, evade)."""
    period = scenario.control_period
    delayed = _delayed_target(out, k, t - driver.reaction_delay)
    driver_steer = driver_steering(delayed, 0.0, 0.0, controls.driver_steer, target_params,
                                   driver, period)
    target, pursuer = _unpack(y)
    steer = driver_steer
    if has_table(tables, TARGET_STEER):
        steer += table_value(tables, TARGET_STEER, t) / target_params.steering_ratio
    moment = esc_yaw_moment(target.vx, target.vy, target.yaw_rate, steer, target_params, esc,
                            options.road_friction)
    command = esc_pressure_command(moment, target.yaw_rate, target_params, esc)
    target_pressures = _rate_limited_pressures(controls.target_pressures, command,
                                               esc.pressure_rate, period)
    pursuer_pressures = controls.pursuer_pressures
    evade_side = controls.evade_side
    if (scenario.pursuer_action == AFTER_BRAKE or scenario.pursuer_action == AFTER_EVADE) \
            and t >= contact_time + scenario.reaction_delay - 1e-12:
        full = abs_pressures(pursuer.vx, pursuer.yaw_rate, pursuer_params,
                             options.road_friction)
        pursuer_pressures = _rate_limited_pressures(pursuer_pressures, full,
                                                    BRAKE_PRESSURE_RATE, period)
        if evade_side == 0.0:
            # away from where the pursuer's driver sees the target when reacting: the side
            # opposite to the target's CG in the pursuer's frame
            _, seen_y = to_body_frame(pursuer.X, pursuer.Y, pursuer.heading, target.X,
                                      target.Y)
            evade_side = -1.0 if seen_y >= 0.0 else 1.0
    return Controls(driver_steer, target_pressures, pursuer_pressures, evade_side)


@inline_jit
def _inputs_at(time, controls, reached, contact_time, scenario, target_params, pursuer_params,
               tables):
    """_car_inputs at ``time`` with the tables (if any) evaluated there. A run without any
    table (control.table_array: one column) never hands the array to a compiled call: each
    such call counts a reference to it, atomically, a fifth of the run's time once."""
    if tables.shape[1] == 1:
        return _plain_inputs(time, controls, reached, contact_time, scenario, pursuer_params)
    return _table_inputs(time, controls, reached, contact_time, scenario, target_params,
                         pursuer_params, tables)


@jit
def _plain_inputs(time, controls, reached, contact_time, scenario, pursuer_params):
    """_car_inputs at ``time`` of a run without any table."""
    values = (0.0, 0.0, 0.0, _ramp_plan(time, scenario, pursuer_params), 0.0, 0.0)
    return _car_inputs(time, values, controls, scenario, pursuer_params, reached,
                       contact_time)


@jit
def _table_inputs(time, controls, reached, contact_time, scenario, target_params,
                  pursuer_params, tables):
    """_car_inputs at ``time`` with the tables evaluated there."""
    values = _table_values(tables, time, scenario, target_params, pursuer_params)
    return _car_inputs(time, values, controls, scenario, pursuer_params, reached,
                       contact_time)


@jit
def _table_values(tables, time, scenario, target_params, pursuer_params):
    """What the tables ask of both cars at ``time``: (target road-wheel angle [rad], target
    brake pressure [Pa] on each wheel, target traction [N], the pursuer's planned road-wheel
    angle (_pursuer_plan), its brake pressure, its traction); zeros for absent tables."""
    target_steer = 0.0
    if has_table(tables, TARGET_STEER):
        target_steer = table_value(tables, TARGET_STEER, time) / target_params.steering_ratio
    return (target_steer,
            brake_pressure_for(table_value(tables, TARGET_BRAKE, time), target_params),
            _table_drive(tables, TARGET_THROTTLE, time, target_params),
            _pursuer_plan(time, scenario, pursuer_params, tables),
            brake_pressure_for(table_value(tables, PURSUER_BRAKE, time), pursuer_params),
            _table_drive(tables, PURSUER_THROTTLE, time, pursuer_params))


@jit
def _table_drive(tables, channel, time, params):
    """Traction demand [N] of a throttle table: M x the demanded acceleration."""
    if not has_table(tables, channel):
        return 0.0
    return (params.mass_rolling + params.mass_nonrolling) * max(
        0.0, table_value(tables, channel, time))


@inline_jit
def _add_pressure(pressures, p):
    return (pressures[0] + p, pressures[1] + p, pressures[2] + p, pressures[3] + p)


@inline_jit
def _car_inputs(time, values, controls, scenario, pursuer_params, reached, contact_time):
    """Both cars' inputs at a time after the first contact, in the documented order: the
    tables (values: _table_values at this time) plus the discrete controllers' held
    outputs; reached: the pursuer's planned angle at the contact. Returns (target steer
    [rad], target pressures, target drive [N], pursuer steer, its pressures, its drive)."""
    target_steer, target_p, target_drive, plan, pursuer_p, pursuer_drive = values
    return (controls.driver_steer + target_steer,
            _add_pressure(controls.target_pressures, target_p),
            scenario.target_drive_force + target_drive,
            _pursuer_steer_from(time, plan, reached, scenario, pursuer_params, contact_time,
                                controls.evade_side),
            _add_pressure(controls.pursuer_pressures, pursuer_p), pursuer_drive)


NEAR_GAP = 0.5  # [m], beyond this the recorded gap is a lower bound (bounding circles or axes)


@jit
def _outline_contact_of(y, target_params, pursuer_params):
    """_outline_contact of the packed state y."""
    target, pursuer = _unpack(y)
    return _outline_contact(target, pursuer, target_params, pursuer_params)


@jit
def _outline_contact(target, pursuer, target_params, pursuer_params):
    """Gap, point and normal of the two outlines (contact.outline_contact). Beyond NEAR_GAP
    the gap is a lower bound (the bounding circles', or a separating axis's): no contact is
    possible there and the point and normal are unused."""
    f1 = target_params.a + target_params.front_overhang
    r1 = target_params.b + target_params.rear_overhang
    f2 = pursuer_params.a + pursuer_params.front_overhang
    r2 = pursuer_params.b + pursuer_params.rear_overhang
    radius = (np.hypot(max(f1, r1), target_params.half_width)
              + np.hypot(max(f2, r2), pursuer_params.half_width))
    apart = np.hypot(pursuer.X - target.X, pursuer.Y - target.Y) - radius
    if apart > NEAR_GAP:
        return apart, 0.0, 0.0, 0.0, 1.0
    return outline_contact((target.X, target.Y, target.heading, f1, r1, target_params.half_width),
                           (pursuer.X, pursuer.Y, pursuer.heading, f2, r2,
                            pursuer_params.half_width), NEAR_GAP)


@jit
def _closing_speed_bound(y, target_params, pursuer_params):
    """An upper bound [m/s] of how fast any two points of the outlines approach each other."""
    target, pursuer = _unpack(y)
    r1 = np.hypot(max(target_params.a + target_params.front_overhang,
                      target_params.b + target_params.rear_overhang), target_params.half_width)
    r2 = np.hypot(max(pursuer_params.a + pursuer_params.front_overhang,
                      pursuer_params.b + pursuer_params.rear_overhang),
                  pursuer_params.half_width)
    return (np.hypot(target.vx, target.vy) + np.hypot(pursuer.vx, pursuer.vy)
            + abs(target.yaw_rate) * r1 + abs(pursuer.yaw_rate) * r2)


@jit
def _relative_speed_bound(y, target_params, pursuer_params):
    """An upper bound [m/s] of the relative speed of any point of one outline against any
    point of the other: |V1 - V2| of the CGs (global frame) plus |yaw rate| x the farthest
    corner of each car; the gap changes no faster than this."""
    target, pursuer = _unpack(y)
    r1 = np.hypot(max(target_params.a + target_params.front_overhang,
                      target_params.b + target_params.rear_overhang), target_params.half_width)
    r2 = np.hypot(max(pursuer_params.a + pursuer_params.front_overhang,
                      pursuer_params.b + pursuer_params.rear_overhang),
                  pursuer_params.half_width)
    c1 = cos(target.heading)
    s1 = sin(target.heading)
    c2 = cos(pursuer.heading)
    s2 = sin(pursuer.heading)
    dx = (c1 * target.vx - s1 * target.vy) - (c2 * pursuer.vx - s2 * pursuer.vy)
    dy = (s1 * target.vx + c1 * target.vy) - (s2 * pursuer.vx + c2 * pursuer.vy)
    return np.hypot(dx, dy) + abs(target.yaw_rate) * r1 + abs(pursuer.yaw_rate) * r2


@jit
def _relative_point_velocity(y, px, py, nx, ny):
    """_point_velocities of the packed state y."""
    target, pursuer = _unpack(y)
    return _point_velocities(target, pursuer, px, py, nx, ny)


@jit
def _point_velocities(target, pursuer, px, py, nx, ny):
    """Normal and tangential velocity [m/s] of the target's point at (px, py) relative to the
    pursuer's (global frame; normal n from the pursuer into the target, t = (-ny, nx))."""
    u1x, u1y = point_velocity_global(target.X, target.Y, target.heading, target.vx, target.vy,
                                     target.yaw_rate, px, py)
    u2x, u2y = point_velocity_global(pursuer.X, pursuer.Y, pursuer.heading, pursuer.vx,
                                     pursuer.vy, pursuer.yaw_rate, px, py)
    dx = u1x - u2x
    dy = u1y - u2y
    return dx * nx + dy * ny, -dx * ny + dy * nx


@jit
def _compliant_force(y, crush, scenario, coefficients, target_params, pursuer_params):
    """_contact_force of the packed state y."""
    target, pursuer = _unpack(y)
    return _contact_force(target, pursuer, crush, scenario, coefficients, target_params,
                          pursuer_params)


@jit
def _contact_force(target, pursuer, crush, scenario, coefficients, target_params,
                   pursuer_params):
    """Compliant contact force on the target, global frame.

    Returns (fx, fy [N], normal force [N], px, py [m], nx, ny, gap [m], normal speed [m/s]).
    """
    gap, px, py, nx, ny = _outline_contact(target, pursuer, target_params, pursuer_params)
    penetration = -gap - crush
    if penetration <= 0.0:
        return 0.0, 0.0, 0.0, px, py, nx, ny, gap, 0.0
    normal_speed, tangential_speed = _point_velocities(target, pursuer, px, py, nx, ny)
    arm1 = (px - target.X) * ny - (py - target.Y) * nx
    arm2 = (px - pursuer.X) * ny - (py - pursuer.Y) * nx
    m_eff = planar_effective_mass(
        target_params.mass_rolling + target_params.mass_nonrolling, target_params.yaw_inertia,
        arm1, pursuer_params.mass_rolling + pursuer_params.mass_nonrolling,
        pursuer_params.yaw_inertia, arm2)
    stiffness, damping = compliant_contact_gains(m_eff, scenario.recontact_damping_ratio,
                                                 scenario.recontact_duration)
    fn, ft = compliant_contact_force(penetration, -normal_speed, tangential_speed, stiffness,
                                     damping, coefficients.tangential_ratio,
                                     scenario.sliding_speed)
    return fn * nx - ft * ny, fn * ny + ft * nx, fn, px, py, nx, ny, gap, normal_speed


@jit
def _pair_derivatives(target, pursuer, inputs, crush, scenario, coefficients, target_params,
                      pursuer_params, options, known):
    """Both cars' 4-DOF derivatives (VehicleStates) under ``inputs`` (_car_inputs at this
    time); crush < 0: no contact force possible at this state; known: the contact force at
    this state if already computed (a KnownForce)."""
    target_steer, pressures, drive, steer, pursuer_pressures, pursuer_drive = inputs
    fx = fy = fn = px = py = 0.0
    if known.valid:
        fx, fy, fn, px, py = known.fx, known.fy, known.fn, known.px, known.py
    elif crush >= 0.0:
        fx, fy, fn, px, py, _, _, _, _ = _contact_force(target, pursuer, crush, scenario,
                                                       coefficients, target_params,
                                                       pursuer_params)
    f1x = f1y = x1 = y1 = f2x = f2y = x2 = y2 = 0.0
    if fn > 0.0:
        c1 = cos(target.heading)
        s1 = sin(target.heading)
        f1x = c1 * fx + s1 * fy
        f1y = -s1 * fx + c1 * fy
        x1, y1 = to_body_frame(target.X, target.Y, target.heading, px, py)
        c2 = cos(pursuer.heading)
        s2 = sin(pursuer.heading)
        f2x = -(c2 * fx + s2 * fy)
        f2y = -(-s2 * fx + c2 * fy)
        x2, y2 = to_body_frame(pursuer.X, pursuer.Y, pursuer.heading, px, py)
    d1 = four_dof_derivatives(target, target_steer, pressures, drive, f1x, f1y, x1, y1,
                              scenario.impact_height, target_params, options.road_friction,
                              options.slip_model, options.collision_model)
    d2 = four_dof_derivatives(pursuer, steer, pursuer_pressures, pursuer_drive, f2x, f2y, x2,
                              y2, scenario.impact_height, pursuer_params, options.road_friction,
                              options.slip_model, options.collision_model)
    return d1, d2


@jit
def _step(s, d, h):
    """s + h d for VehicleStates (no heap allocation)."""
    return VehicleState(s.X + h * d.X, s.Y + h * d.Y, s.heading + h * d.heading,
                        s.vx + h * d.vx, s.vy + h * d.vy, s.yaw_rate + h * d.yaw_rate,
                        s.roll_rate + h * d.roll_rate, s.roll_angle + h * d.roll_angle)


@jit
def _rk4_sum(s, k1, k2, k3, k4, h):
    w = h / 6.0
    return VehicleState(
        s.X + w * (k1.X + 2.0 * k2.X + 2.0 * k3.X + k4.X),
        s.Y + w * (k1.Y + 2.0 * k2.Y + 2.0 * k3.Y + k4.Y),
        s.heading + w * (k1.heading + 2.0 * k2.heading + 2.0 * k3.heading + k4.heading),
        s.vx + w * (k1.vx + 2.0 * k2.vx + 2.0 * k3.vx + k4.vx),
        s.vy + w * (k1.vy + 2.0 * k2.vy + 2.0 * k3.vy + k4.vy),
        s.yaw_rate + w * (k1.yaw_rate + 2.0 * k2.yaw_rate + 2.0 * k3.yaw_rate + k4.yaw_rate),
        s.roll_rate + w * (k1.roll_rate + 2.0 * k2.roll_rate + 2.0 * k3.roll_rate
                           + k4.roll_rate),
        s.roll_angle + w * (k1.roll_angle + 2.0 * k2.roll_angle + 2.0 * k3.roll_angle
                            + k4.roll_angle))


@jit
def _pair_rk4(y, h, crush, start, middle, end, scenario, coefficients, target_params,
              pursuer_params, options, known, reach):
    """One classical RK4 step of both cars' 4-DOF models with the compliant contact; start,
    middle, end: both cars' inputs (_car_inputs) at the beginning, middle and end of the step
    (the controllers' outputs held, the tables following time); known: the contact force at
    y if computed (KnownForce); reach: (gap + crush at y [m], 2 x a bound of the closing
    speed [m/s]): a stage a time tau into the step looks for a contact force only if
    gap + crush <= reach tau + 1e-3 (the test that _post_impact makes for the whole step)."""
    margin, rate = reach
    half = crush if margin <= rate * 0.5 * h + 1e-3 else -1.0
    t0, p0, a, b = _pair_stages(y, h, (crush, half, crush), start, middle, end, scenario,
                                coefficients, target_params, pursuer_params, options, known)
    return _pack(_rk4_sum(t0, a[0], a[1], a[2], a[3], h),
                 _rk4_sum(p0, b[0], b[1], b[2], b[3], h))


@jit
def _pair_stages(y, h, crushes, start, middle, end, scenario, coefficients, target_params,
                 pursuer_params, options, known):
    """Both cars' states at the start of an RK4 step and the four stage derivatives of each
    (target a, pursuer b), as _pair_rk4 uses them; crushes: the crush for the stage at the
    start, the two in the middle and the one at the end (< 0: no contact force possible
    there); known: the contact force at y if already computed (KnownForce)."""
    first, middle_crush, last = crushes
    t0, p0 = _unpack(y)
    a1, b1 = _pair_derivatives(t0, p0, start, first, scenario, coefficients, target_params,
                               pursuer_params, options, known)
    a2, b2 = _pair_derivatives(_step(t0, a1, 0.5 * h), _step(p0, b1, 0.5 * h), middle,
                               middle_crush, scenario, coefficients, target_params,
                               pursuer_params, options, NO_FORCE)
    a3, b3 = _pair_derivatives(_step(t0, a2, 0.5 * h), _step(p0, b2, 0.5 * h), middle,
                               middle_crush, scenario, coefficients, target_params,
                               pursuer_params, options, NO_FORCE)
    a4, b4 = _pair_derivatives(_step(t0, a3, h), _step(p0, b3, h), end, last, scenario,
                               coefficients, target_params, pursuer_params, options, NO_FORCE)
    return t0, p0, (a1, a2, a3, a4), (b1, b2, b3, b4)


@jit
def _rk4_dense(s, k, h, theta):
    """The state a fraction theta of an RK4 step h after s, from the step's stages k: the
    continuous extension of order 3 of the classical RK4 (Hairer, Norsett & Wanner, Solving
    ODEs I, 2nd ed., Sec. II.6, Eq. 6.7); theta = 1 is the step itself."""
    c1 = h * theta * (1.0 - theta * (1.5 - theta * (2.0 / 3.0)))
    c2 = h * theta * theta * (1.0 - theta * (2.0 / 3.0))
    c4 = h * theta * theta * (theta * (2.0 / 3.0) - 0.5)
    k1, k2, k3, k4 = k
    return VehicleState(
        s.X + c1 * k1.X + c2 * (k2.X + k3.X) + c4 * k4.X,
        s.Y + c1 * k1.Y + c2 * (k2.Y + k3.Y) + c4 * k4.Y,
        s.heading + c1 * k1.heading + c2 * (k2.heading + k3.heading) + c4 * k4.heading,
        s.vx + c1 * k1.vx + c2 * (k2.vx + k3.vx) + c4 * k4.vx,
        s.vy + c1 * k1.vy + c2 * (k2.vy + k3.vy) + c4 * k4.vy,
        s.yaw_rate + c1 * k1.yaw_rate + c2 * (k2.yaw_rate + k3.yaw_rate) + c4 * k4.yaw_rate,
        s.roll_rate + c1 * k1.roll_rate + c2 * (k2.roll_rate + k3.roll_rate)
        + c4 * k4.roll_rate,
        s.roll_angle + c1 * k1.roll_angle + c2 * (k2.roll_angle + k3.roll_angle)
        + c4 * k4.roll_angle)


@jit
def _coarse_count(t, t_end, next_control, gap, crush, active, y, k, n_max, scenario,
                  target_params, pursuer_params):
    """How many steps of time_step the next RK4 step may merge (1: none): at most
    ``coarse_steps`` and MAX_COARSE_STEP, ending by t_end and by the next controller update,
    at most COARSE_STIFFNESS over the fastest tire rate of either car (a slow car's tires
    make its dynamics stiff: RK4's error grows as (step x rate)^4), and only while no
    contact is open and no contact force is possible within it (the gap cannot close at
    twice the bound of the relative speed, _relative_speed_bound)."""
    dt = scenario.time_step
    m = min(scenario.coarse_steps, int(MAX_COARSE_STEP / dt + 1e-9), n_max - 3 - k)
    if m <= 1 or active:
        return 1
    bound = _relative_speed_bound(y, target_params, pursuer_params)
    target, pursuer = _unpack(y)
    longest = COARSE_STIFFNESS / max(_tire_rate(target.vx, target.vy, target_params),
                                     _tire_rate(pursuer.vx, pursuer.vy, pursuer_params))
    while m > 1:
        end = t + m * dt
        if end <= t_end + 1e-12 and end <= next_control + 1e-12 and m * dt <= longest \
                and gap + crush > 2.0 * m * dt * bound + 1e-3:
            return m
        m -= 1
    return 1


@jit
def _tire_rate(vx, vy, params):
    """The fastest rate [1/s] of a car's linear tire dynamics at the speed |v|: the lateral
    (C_f + C_r) / (M |v|) and yaw (a^2 C_f + b^2 C_r) / (I_zz |v|) eigenvalues of the bicycle
    model's slip dynamics, which grow as the car slows (a car sliding sideways has saturated
    tires, whose rate is lower still: |v|, not vx, is the speed that bounds it)."""
    speed = max(np.hypot(vx, vy), 0.1)
    lateral = (params.cornering_front + params.cornering_rear) \
        / ((params.mass_rolling + params.mass_nonrolling) * speed)
    yaw = (params.a * params.a * params.cornering_front
           + params.b * params.b * params.cornering_rear) / (params.yaw_inertia * speed)
    return max(lateral, yaw)


@inline_jit
def _coarse_step(out, k, t, y, m, crush, controls, reached, t_first, scenario, coefficients,
                 target_params, pursuer_params, options, tables):
    """One RK4 step of H = m time_step without contact force (_coarse_count allows it), the m
    samples inside it recorded every time_step from the step's continuous extension
    (_rk4_dense), as the fixed-step path records them. Returns (status, k, t, y, gap at the
    end, whether the outlines were apart by separation_distance at a sample)."""
    dt = scenario.time_step
    big = m * dt
    start = _inputs_at(t, controls, reached, t_first, scenario, target_params, pursuer_params,
                       tables)
    middle = _inputs_at(t + 0.5 * big, controls, reached, t_first, scenario, target_params,
                        pursuer_params, tables)
    end = _inputs_at(t + big, controls, reached, t_first, scenario, target_params,
                     pursuer_params, tables)
    t0, p0, a, b = _pair_stages(y, big, (-1.0, -1.0, -1.0), start, middle, end, scenario,
                                coefficients, target_params, pursuer_params, options, NO_FORCE)
    separated = False
    gap = 0.0
    target = t0
    pursuer = p0
    for j in range(1, m + 1):
        theta = j / m
        target = _rk4_dense(t0, a, big, theta)
        pursuer = _rk4_dense(p0, b, big, theta)
        for i in range(8):
            if not (isfinite(target[i]) and isfinite(pursuer[i])):
                return STATUS_NOT_FINITE, k, t, y, gap, separated
        tj = t + j * dt
        gap, _, _, _, _ = _outline_contact(target, pursuer, target_params, pursuer_params)
        if gap + crush > scenario.separation_distance:
            separated = True
        k += 1
        target_steer, pressures, drive, steer, _, _ = _inputs_at(
            tj, controls, reached, t_first, scenario, target_params, pursuer_params, tables)
        _record_states(out, k, tj, target, pursuer, target_steer, steer, gap, 0.0, pressures,
                       drive)
    return STATUS_OK, k, t + big, _pack(target, pursuer), gap, separated


# --- 1. pre-impact: both cars on the bicycle model -------------------------------------------
# A car before the contact is z = (X, Y, heading, vy, yaw_rate, vx): the paper's 2-DOF model
# at the speed vx, which changes only at the acceleration its tables demand (throttle minus
# brake, at most mu_R g: the 2-DOF model has no wheel loads).


@inline_jit
def _bicycle_inputs(time, car, scenario, params, options, tables):
    """(road-wheel angle [rad], longitudinal acceleration demand [m/s^2]) of one car before
    the contact; car 0 is the target (its steering table or straight), 1 the pursuer (as
    _inputs_at, the array goes to a compiled call only if there are tables)."""
    if tables.shape[1] == 1:
        return (0.0 if car == 0 else _ramp_plan(time, scenario, params)), 0.0
    return _table_bicycle_inputs(time, car, scenario, params, options, tables)


@jit
def _table_bicycle_inputs(time, car, scenario, params, options, tables):
    """_bicycle_inputs from the tables."""
    first = TARGET_STEER if car == 0 else PURSUER_STEER
    if car == 0:
        steer = table_value(tables, TARGET_STEER, time) / params.steering_ratio
    else:
        steer = _pursuer_plan(time, scenario, params, tables)
    accel = 0.0
    if has_table(tables, first + 1) or has_table(tables, first + 2):
        limit = options.road_friction * GRAVITY
        accel = max(-limit, min(limit, table_value(tables, first + 2, time)
                                - table_value(tables, first + 1, time)))
    return steer, accel


@jit
def _bicycle_state_derivatives(z, inputs, params, options):
    """dz/dt of a bicycle-model state z (an array or a tuple of 6) under inputs
    (_bicycle_inputs), as a tuple."""
    steer, accel = inputs
    if z[5] <= 0.0 and accel < 0.0:
        accel = 0.0  # brakes stop a car, they do not reverse it
    dvy, dr = bicycle_derivatives(z[5], z[3], z[4], steer, params, options.road_friction,
                                  options.slip_model, options.collision_model)
    dX, dY, dpsi = pose_rates(z[2], z[5], z[3], z[4])
    return (dX, dY, dpsi, dvy, dr, accel)


@inline_jit
def _bicycle_stage(z, k, h):
    """z + h k for bicycle-model states, as a tuple (no heap allocation)."""
    return (z[0] + h * k[0], z[1] + h * k[1], z[2] + h * k[2], z[3] + h * k[3],
            z[4] + h * k[4], z[5] + h * k[5])


@jit
def _bicycle_rk4(z, time, h, car, scenario, params, options, tables):
    """One classical RK4 step h of a car's bicycle model from the state z (array of 6)."""
    start = _bicycle_inputs(time, car, scenario, params, options, tables)
    middle = _bicycle_inputs(time + 0.5 * h, car, scenario, params, options, tables)
    end = _bicycle_inputs(time + h, car, scenario, params, options, tables)
    k1 = _bicycle_state_derivatives(z, start, params, options)
    k2 = _bicycle_state_derivatives(_bicycle_stage(z, k1, 0.5 * h), middle, params, options)
    k3 = _bicycle_state_derivatives(_bicycle_stage(z, k2, 0.5 * h), middle, params, options)
    k4 = _bicycle_state_derivatives(_bicycle_stage(z, k3, h), end, params, options)
    w = h / 6.0
    out = np.empty(6)
    for i in range(6):
        out[i] = z[i] + w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return out


@jit
def _target_moves(tables):
    """Whether the target's tables change its straight, constant-speed path before contact."""
    return has_table(tables, TARGET_STEER) or has_table(tables, TARGET_BRAKE) \
        or has_table(tables, TARGET_THROTTLE)


@jit
def _target_before(zt, time, h, scenario, target_params, options, tables):
    """The target h after ``time``: straight at its speed (exactly), or its bicycle model."""
    if _target_moves(tables):
        return _bicycle_rk4(zt, time, h, 0, scenario, target_params, options, tables)
    z = zt.copy()
    z[0] = scenario.speed * (time + h)
    return z


@jit
def _clearance(z, scenario, target_params, pursuer_params):
    """Eq. 2 for the pursuer's state z, mirrored for side = -1."""
    d, xi = corner_geometry(pursuer_params.a + pursuer_params.front_overhang,
                            pursuer_params.half_width)
    start_y = _start_y(scenario, target_params, pursuer_params)
    return clearance_eq2(scenario.lateral_clearance, pursuer_params.half_width,
                         scenario.side * (z[1] - start_y), scenario.side * z[2], d, xi)


@jit
def _window_end_state(state, vx, vy, yaw_rate, roll_rate, duration):
    """Pose and roll angle after the window by the trapezoid rule on the velocities."""
    half = 0.5 * duration
    heading = state.heading + half * (state.yaw_rate + yaw_rate)
    dX0, dY0, _ = pose_rates(state.heading, state.vx, state.vy, state.yaw_rate)
    dX1, dY1, _ = pose_rates(heading, vx, vy, yaw_rate)
    return VehicleState(state.X + half * (dX0 + dX1), state.Y + half * (dY0 + dY1), heading,
                        vx, vy, yaw_rate, roll_rate,
                        state.roll_angle + half * (state.roll_rate + roll_rate))


@jit
def _record(out, k, time, y, steer_target, steer_pursuer, gap, force, pressures, drive):
    target, pursuer = _unpack(y)
    _record_states(out, k, time, target, pursuer, steer_target, steer_pursuer, gap, force,
                   pressures, drive)


@jit
def _record_states(out, k, time, target, pursuer, steer_target, steer_pursuer, gap, force,
                   pressures, drive):
    """Sample k of a RunOutput."""
    out.time[k] = time
    out.drive_force[k] = drive
    for i in range(4):
        out.brake_pressure[k, i] = pressures[i]
    for i in range(8):
        out.target[k, i] = target[i]
        out.pursuer[k, i] = pursuer[i]
    out.target_steer[k] = steer_target
    out.pursuer_steer[k] = steer_pursuer
    out.gap[k] = gap
    out.contact_force[k] = force


@jit
def _write_contact(contacts, k, time, episode, geometry, closing_speed, impulse_x, impulse_y,
                   pursuer_impulse_x, pursuer_impulse_y, target_pre, target_post, pursuer_pre,
                   pursuer_post, iterations, residual, duration, model, peak_force):
    row = ContactRow(
        time, float(episode), geometry.gamma, geometry.theta2, closing_speed,
        impulse_x, impulse_y, pursuer_impulse_x, pursuer_impulse_y,
        geometry.target_x, geometry.target_y, geometry.target_z,
        geometry.pursuer_x, geometry.pursuer_y, geometry.pursuer_z,
        target_pre.vx, target_pre.vy, target_pre.yaw_rate, target_pre.roll_rate,
        target_post.vx, target_post.vy, target_post.yaw_rate, target_post.roll_rate,
        pursuer_pre.vx, pursuer_pre.vy, pursuer_pre.yaw_rate, pursuer_pre.roll_rate,
        pursuer_post.vx, pursuer_post.vy, pursuer_post.yaw_rate, pursuer_post.roll_rate,
        float(iterations), residual, duration, model, peak_force,
    )
    for i in range(len(row)):
        contacts[k, i] = row[i]


@jit
def _geometric_contact(y, px, py, nx, ny, impact_height):
    """ContactGeometry of a contact found from the outlines (global point and normal)."""
    target, pursuer = _unpack(y)
    tx, ty = to_body_frame(target.X, target.Y, target.heading, px, py)
    qx, qy = to_body_frame(pursuer.X, pursuer.Y, pursuer.heading, px, py)
    gamma = atan2(ny, nx) - target.heading
    gamma = atan2(sin(gamma), cos(gamma))
    return ContactGeometry(tx, ty, impact_height, qx, qy, impact_height, gamma,
                           pursuer.heading - target.heading)


@jit
def _bicycle_state(z, steer, params, options, shift):
    """The VehicleState of a bicycle-model state z moved by ``shift`` along X, with the
    quasi-static roll of its lateral acceleration (quasi_static_roll)."""
    dvy, _ = bicycle_derivatives(z[5], z[3], z[4], steer, params, options.road_friction,
                                 options.slip_model, options.collision_model)
    roll = quasi_static_roll(dvy + z[5] * z[4], params)
    return VehicleState(z[0] + shift, z[1], z[2], z[5], z[3], z[4], 0.0, roll)


@jit
def _contact_function(zt, zp, outline, scenario, target_params, pursuer_params):
    """The function whose zero is the first contact: the clearance of Eq. 2 (the paper's
    set-up: the target straight on Y = 0, the pursuer aligned), or the gap of the outlines
    (the pursuer's start given, or the target steering before the contact)."""
    if not outline:
        return _clearance(zp, scenario, target_params, pursuer_params)
    y = _pack(VehicleState(zt[0], zt[1], zt[2], zt[5], zt[3], zt[4], 0.0, 0.0),
              VehicleState(zp[0], zp[1], zp[2], zp[5], zp[3], zp[4], 0.0, 0.0))
    gap, _, _, _, _ = _outline_contact_of(y, target_params, pursuer_params)
    return gap


@jit
def _find_first_contact(scenario, target_params, pursuer_params, options, tables, outline,
                        pre_t, pre_zt, pre_zp):
    """Integrate both cars' bicycle models until the contact function reaches zero (located
    by bisection inside the RK4 step). pre_zt[0], pre_zp[0] hold the start; fills pre_t,
    pre_zt, pre_zp; returns (found, number of samples)."""
    dt = scenario.time_step
    t = 0.0
    k = 0
    # before steer_start, without tables, both cars drive straight: the state is exact
    exact = not _target_moves(tables) and not (has_table(tables, PURSUER_STEER)
                                               or has_table(tables, PURSUER_BRAKE)
                                               or has_table(tables, PURSUER_THROTTLE))
    while exact and t + dt <= scenario.steer_start and k < len(pre_t) - 2:
        t += dt
        k += 1
        pre_zp[k] = pre_zp[0]
        pre_zp[k, 0] = pre_zp[0, 0] + scenario.pursuer_speed * t
        pre_zt[k] = pre_zt[0]
        pre_zt[k, 0] = scenario.speed * t
        pre_t[k] = t
    zp = pre_zp[k].copy()
    zt = pre_zt[k].copy()
    # Eq. 2 needs no target state: a straight target is filled in at the end
    needed = outline or _target_moves(tables)
    t_limit = scenario.steer_start + scenario.max_time_to_contact
    while t < t_limit and k < len(pre_t) - 2:
        zp_new = _bicycle_rk4(zp, t, dt, 1, scenario, pursuer_params, options, tables)
        zt_new = zt
        if needed:
            zt_new = _target_before(zt, t, dt, scenario, target_params, options, tables)
        h = dt
        hit = _contact_function(zt_new, zp_new, outline, scenario, target_params,
                                pursuer_params) <= 0.0
        if hit:
            lo = 0.0
            while h - lo > EVENT_TIME_TOLERANCE:
                mid = 0.5 * (lo + h)
                zp_mid = _bicycle_rk4(zp, t, mid, 1, scenario, pursuer_params, options, tables)
                zt_mid = zt
                if needed:
                    zt_mid = _target_before(zt, t, mid, scenario, target_params, options,
                                            tables)
                if _contact_function(zt_mid, zp_mid, outline, scenario, target_params,
                                     pursuer_params) <= 0.0:
                    h = mid
                else:
                    lo = mid
            zp_new = _bicycle_rk4(zp, t, h, 1, scenario, pursuer_params, options, tables)
            if needed:
                zt_new = _target_before(zt, t, h, scenario, target_params, options, tables)
        zp = zp_new
        zt = zt_new
        t += h
        k += 1
        pre_zp[k] = zp
        pre_zt[k] = zt
        if not needed:
            pre_zt[k, 0] = scenario.speed * t
        pre_t[k] = t
        if hit:
            return True, k + 1
    return False, k + 1


@jit
def _aligned_start(scenario, target_params, pursuer_params, options, tables, n_max):
    """Where the pursuer starts (X of its CG, target's at 0) so that the two impact points
    (target_impact_offset, pursuer_impact_offset) meet at the first contact of Eq. 2, with
    the target's steering table left out; NaN if it never reaches the target."""
    pre_t, pre_zt, pre_zp = _pre_arrays(scenario, target_params, pursuer_params, 0.0, n_max)
    straight = tables.copy()
    straight[TARGET_STEER, 0] = 0.0
    found, n_pre = _find_first_contact(scenario, target_params, pursuer_params, options,
                                       straight, False, pre_t, pre_zt, pre_zp)
    if not found:
        return np.nan
    return _alignment_shift(pre_zt[n_pre - 1], pre_zp[n_pre - 1], scenario, target_params,
                            pursuer_params)


@jit
def _pre_arrays(scenario, target_params, pursuer_params, x0, n_max):
    """Times and both cars' bicycle states of the pre-impact stage, the start in row 0 (the
    pursuer's CG at X = x0). np.empty: rows are written before they are read."""
    pre_t = np.empty(n_max)
    pre_zt = np.empty((n_max, 6))
    pre_zp = np.empty((n_max, 6))
    pre_t[0] = 0.0
    pre_zt[0] = 0.0
    pre_zt[0, 5] = scenario.speed
    pre_zp[0] = 0.0
    pre_zp[0, 0] = x0
    pre_zp[0, 1] = _start_y(scenario, target_params, pursuer_params)
    pre_zp[0, 5] = scenario.pursuer_speed
    return pre_t, pre_zt, pre_zp


@jit
def _start_y(scenario, target_params, pursuer_params):
    """The pursuer's start Y [m]: lateral_clearance beside the target's struck side."""
    return -scenario.side * (target_params.half_width + scenario.lateral_clearance
                             + pursuer_params.half_width)


@jit
def _alignment_shift(zt, zp, scenario, target_params, pursuer_params):
    """The shift along X that makes the pursuer's impact point meet the target's at the
    first contact (the paper's set-up: both points given by the impact offsets)."""
    target_point_x = -(target_params.b + scenario.target_impact_offset)
    pursuer_point_x = pursuer_params.a + scenario.pursuer_impact_offset
    pursuer_point_y = scenario.side * pursuer_params.half_width
    psi = zp[2]
    pursuer_point_X = zp[0] + cos(psi) * pursuer_point_x - sin(psi) * pursuer_point_y
    return zt[0] + target_point_x - pursuer_point_X


@jit
def _pre_impact(out, scenario, target_params, pursuer_params, options, tables, n_max):
    """Stage 1: both cars from the start to the first contact, recorded into ``out``.

    Returns (status, last sample k, t_first, packed state at contact, ContactGeometry,
    closing speed [m/s])."""
    side = scenario.side
    outline = isfinite(scenario.pursuer_start_x) or has_table(tables, TARGET_STEER)
    x0 = scenario.pursuer_start_x
    if outline and not isfinite(x0):
        x0 = _aligned_start(scenario, target_params, pursuer_params, options, tables, n_max)
    if not outline:
        x0 = 0.0
    geometry = ContactGeometry(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    y = np.zeros(16)
    if not isfinite(x0):
        return STATUS_NO_CONTACT, 0, np.nan, y, geometry, 0.0
    pre_t, pre_zt, pre_zp = _pre_arrays(scenario, target_params, pursuer_params, x0, n_max)
    found, n_pre = _find_first_contact(scenario, target_params, pursuer_params, options,
                                       tables, outline, pre_t, pre_zt, pre_zp)
    if not found:
        return STATUS_NO_CONTACT, 0, np.nan, y, geometry, 0.0
    t_first = pre_t[n_pre - 1]
    shift = 0.0
    if not outline:
        shift = _alignment_shift(pre_zt[n_pre - 1], pre_zp[n_pre - 1], scenario,
                                 target_params, pursuer_params)
    moving = _target_moves(tables)
    pursuer = _bicycle_state(pre_zp[0], 0.0, pursuer_params, options, shift)
    target = pursuer
    last_steer = np.nan
    reusable = False
    last_dx = last_y = gap = np.nan
    for i in range(n_pre):
        ti = pre_t[i]
        steer, target_steer = _pre_impact_steering(ti, scenario, target_params,
                                                   pursuer_params, tables)
        target = VehicleState(pre_zt[i, 0], 0.0, 0.0, scenario.speed, 0.0, 0.0, 0.0, 0.0)
        if moving:
            target = _bicycle_state(_row6(pre_zt, i), target_steer, target_params, options,
                                    0.0)
        # while only its X changes (driving straight before steer_start) the pursuer's state
        # is the previous one moved along X: the same numbers without the tire model
        if steer == last_steer and _same_but_x(pre_zp, i):
            pursuer = VehicleState(pre_zp[i, 0] + shift, pursuer.Y, pursuer.heading,
                                   pursuer.vx, pursuer.vy, pursuer.yaw_rate, pursuer.roll_rate,
                                   pursuer.roll_angle)
        else:
            pursuer = _bicycle_state(_row6(pre_zp, i), steer, pursuer_params, options, shift)
        last_steer = steer
        # fast path: while both drive straight with the same relative pose (to 1e-9 m), the
        # gap is the previous one (the separating-axis test in full is most of this loop)
        dx = pursuer.X - target.X
        straight = not moving and pursuer.heading == 0.0
        if not (scenario.coarse_steps > 1 and straight and reusable
                and abs(dx - last_dx) < 1e-9 and pursuer.Y == last_y):
            gap, _, _, _, _ = _outline_contact(target, pursuer, target_params, pursuer_params)
        reusable = straight
        last_dx = dx
        last_y = pursuer.Y
        _record_states(out, i, ti, target, pursuer, target_steer, steer, gap, 0.0, NO_BRAKING,
                       0.0)
    y = _pack(target, pursuer)
    if outline:
        _, px, py, nx, ny = _outline_contact_of(y, target_params, pursuer_params)
        geometry = _geometric_contact(y, px, py, nx, ny, scenario.impact_height)
        closing, _ = _relative_point_velocity(y, px, py, nx, ny)
        return STATUS_OK, n_pre - 1, t_first, y, geometry, closing
    target_point_x = -(target_params.b + scenario.target_impact_offset)
    geometry = ContactGeometry(target_point_x, -side * target_params.half_width,
                               scenario.impact_height,
                               pursuer_params.a + scenario.pursuer_impact_offset,
                               side * pursuer_params.half_width, scenario.impact_height,
                               side * 0.5 * pi, pursuer.heading)
    closing, _ = _relative_point_velocity(y, target.X + target_point_x,
                                          target.Y - side * target_params.half_width, 0.0, side)
    return STATUS_OK, n_pre - 1, t_first, y, geometry, closing


@inline_jit
def _row6(z, i):
    """Row i of bicycle-model states as a tuple (no array view)."""
    return z[i, 0], z[i, 1], z[i, 2], z[i, 3], z[i, 4], z[i, 5]


@inline_jit
def _pre_impact_steering(time, scenario, target_params, pursuer_params, tables):
    """(pursuer's planned, target's) road-wheel angles [rad] before the contact (as
    _inputs_at, the array goes to a compiled call only if there are tables)."""
    if tables.shape[1] == 1:
        return _ramp_plan(time, scenario, pursuer_params), 0.0
    return (_pursuer_plan(time, scenario, pursuer_params, tables),
            _target_table_steer(tables, time, target_params))


@inline_jit
def _same_but_x(z, i):
    """Whether row i of bicycle states equals row i - 1 but for X (column 0)."""
    if i == 0:
        return False
    for c in range(1, z.shape[1]):
        if z[i, c] != z[i - 1, c]:
            return False
    return True


@jit
def _target_table_steer(tables, time, params):
    """The target's road-wheel angle from its steering table [rad] (0 without one)."""
    if not has_table(tables, TARGET_STEER):
        return 0.0
    return table_value(tables, TARGET_STEER, time) / params.steering_ratio


# --- 2. the first contact: the collision model (Eqs. 7-14) ---------------------------------

@jit
def _first_collision(out, contacts, k, t, y, geometry, closing, scenario, coefficients,
                     target_params, pursuer_params, options, tables):
    """Stage 2: the collision model takes the states from the contact instant t to the end
    of the window (poses by the trapezoid rule); the samples inside the window are linear in
    time with the half-sine force. Returns (status, k, t, y, crush [m], gap [m])."""
    dt = scenario.time_step
    n_max = len(out.time)
    contact_time = t
    target, pursuer = _unpack(y)
    steering = (_target_table_steer(tables, t, target_params),
                _target_table_steer(tables, t + coefficients.duration, target_params),
                _pursuer_steer(t, scenario, pursuer_params, tables, contact_time),
                _pursuer_steer(t + coefficients.duration, scenario, pursuer_params, tables,
                               contact_time))
    res = solve_impact(target, pursuer, geometry, coefficients, steering, target_params,
                       pursuer_params, options)
    duration = coefficients.duration
    t_post = _window_end_state(target, res.target_vx, res.target_vy, res.target_yaw_rate,
                               res.target_roll_rate, duration)
    p_post = _window_end_state(pursuer, res.pursuer_vx, res.pursuer_vy, res.pursuer_yaw_rate,
                               res.pursuer_roll_rate, duration)
    normal_impulse = res.impulse_x * cos(geometry.gamma) + res.impulse_y * sin(geometry.gamma)
    peak = half_sine_force(normal_impulse, duration, 0.5 * duration)
    if duration == 0.0:
        peak = inf
    _write_contact(contacts, 0, t, 0, geometry, closing, res.impulse_x, res.impulse_y,
                   res.pursuer_impulse_x, res.pursuer_impulse_y, target, t_post, pursuer,
                   p_post, res.iterations, res.residual, duration, MODEL_COLLISION, peak)
    if not res.converged:
        return STATUS_NOT_CONVERGED, k, t, y, 0.0, 0.0
    y_post = _pack(t_post, p_post)
    j = 1
    while j * dt < duration - 1e-12 and k < n_max - 3:
        yj = y + (y_post - y) * (j * dt / duration)
        gap, _, _, _, _ = _outline_contact_of(yj, target_params, pursuer_params)
        k += 1
        tj = t + j * dt
        _record(out, k, tj, yj, _target_table_steer(tables, tj, target_params),
                _pursuer_steer(tj, scenario, pursuer_params, tables, contact_time), gap,
                half_sine_force(normal_impulse, duration, j * dt), NO_BRAKING, 0.0)
        j += 1
    t = t + duration
    gap, _, _, _, _ = _outline_contact_of(y_post, target_params, pursuer_params)
    k += 1
    _record(out, k, t, y_post, _target_table_steer(tables, t, target_params),
            _pursuer_steer(t, scenario, pursuer_params, tables, contact_time), gap, 0.0,
            NO_BRAKING, scenario.target_drive_force)
    return STATUS_OK, k, t, y_post, max(0.0, -gap), gap


# --- 3. post-impact: 4-DOF models with compliant successive contacts -----------------------

class EpisodeTracker(NamedTuple):
    """The compliant contact in progress, and the count of impulses and episodes."""

    n_contacts: int  # impulses written to the contact table
    episode: int
    active: bool  # a compliant contact force acts
    start_time: float  # [s]
    start_closing: float  # [m/s]
    impulse_X: float  # on the target so far, global frame [N s]
    impulse_Y: float
    peak: float  # [N]
    force_x: float  # force of the last substep, for the trapezoid rule [N]
    force_y: float
    peak_geometry: ContactGeometry
    peak_headings: tuple  # (target, pursuer) headings at the peak force [rad]


@jit
def _track_contact(tr, separated, start_y, contacts, t, hs, y_before, y, gap_before, force,
                   crush, t_end, scenario):
    """Advance the tracker by one substep ending at t (force: the _compliant_force result at
    y) in which a force acts or a contact is open; separated: the outlines were apart by
    separation_distance since the last impulse. A contact starts when the force appears (its
    onset located inside the substep) and ends when the force vanishes or the run ends; it is
    then written to the contact table; start_y keeps the packed state at its start. Returns
    (tracker, separated, status)."""
    fx, fy, fn, px, py, nx, ny, gap, vn = force
    n_contacts = tr.n_contacts
    episode = tr.episode
    active = tr.active
    start_time = tr.start_time
    start_closing = tr.start_closing
    impulse_X = tr.impulse_X
    impulse_Y = tr.impulse_Y
    peak = tr.peak
    peak_geometry = tr.peak_geometry
    peak_headings = tr.peak_headings
    if fn > 0.0 and not active:
        if n_contacts >= scenario.max_contacts:
            return tr, separated, STATUS_TOO_MANY_CONTACTS
        if separated:
            episode += 1
            separated = False
        active = True
        # the onset inside the substep, where the penetration beyond the crush crosses zero
        # (linear between the two samples): independent of the step
        before = -gap_before - crush
        after = -gap - crush
        ramp = hs
        if before < 0.0 < after:
            ramp = hs * after / (after - before)
        start_time = t - ramp
        start_y[:] = y_before
        start_closing = vn
        impulse_X = 0.5 * ramp * fx
        impulse_Y = 0.5 * ramp * fy
        peak = 0.0
    elif active:
        impulse_X += 0.5 * hs * (tr.force_x + fx)
        impulse_Y += 0.5 * hs * (tr.force_y + fy)
    if active and fn > peak:
        peak = fn
        peak_geometry = _geometric_contact(y, px, py, nx, ny, scenario.impact_height)
        target, pursuer = _unpack(y)
        peak_headings = (target.heading, pursuer.heading)
    if active and (fn <= 0.0 or t >= t_end - 1e-12):
        active = False
        _close_compliant(contacts, n_contacts, start_time, episode, peak_geometry,
                         start_closing, impulse_X, impulse_Y, start_y, y, t - start_time, peak,
                         peak_headings)
        n_contacts += 1
    return EpisodeTracker(n_contacts, episode, active, start_time, start_closing, impulse_X,
                          impulse_Y, peak, fx, fy, peak_geometry,
                          peak_headings), separated, STATUS_OK


@jit
def _post_impact(out, contacts, k, t, y, crush, gap, geometry, t_first, scenario,
                 coefficients, target_params, pursuer_params, options, esc, driver, tables):
    """Stage 3: both cars on the 4-DOF model by RK4 until duration_after_contact, the
    controllers updated every control_period, successive contacts through the compliant
    force (RK4 substeps while one is possible). Returns (status, k, n_contacts)."""
    dt = scenario.time_step
    n_max = len(out.time)
    t_end = t_first + scenario.duration_after_contact
    tr = EpisodeTracker(1, 0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, geometry, (0.0, 0.0))
    separated = False
    start_y = y.copy()
    controls = NO_CONTROLS
    reached = _pursuer_plan(t_first, scenario, pursuer_params, tables)
    gap_now = gap
    next_control = t
    known = NO_FORCE  # the contact force at y, once a substep has computed it
    while t < t_end - 1e-12 and k < n_max - 2:
        h = min(dt, t_end - t)
        # no contact force is possible in this step if the outlines cannot close the gap:
        # the fixed path bounds the closing speed by the sum of the speeds (its reference
        # numbers depend on where it takes substeps), the fast one by the relative speed
        if scenario.coarse_steps > 1:
            bound = _relative_speed_bound(y, target_params, pursuer_params)
        else:
            bound = _closing_speed_bound(y, target_params, pursuer_params)
        step_crush = crush
        if gap_now + crush > 2.0 * h * bound + 1e-3:
            step_crush = -1.0
        if t >= next_control - 1e-12:
            next_control += scenario.control_period
            controls = _update_controls(controls, out, k, t, y, t_first, scenario,
                                        target_params, pursuer_params, options, esc, driver,
                                        tables)
        m = _coarse_count(t, t_end, next_control, gap_now, crush, tr.active, y, k, n_max,
                          scenario, target_params, pursuer_params)
        if m > 1:
            status, k, t, y, gap_now, apart = _coarse_step(
                out, k, t, y, m, crush, controls, reached, t_first, scenario, coefficients,
                target_params, pursuer_params, options, tables)
            if status != STATUS_OK:
                return status, k, tr.n_contacts
            separated = separated or apart
            known = NO_FORCE
            continue
        # while a contact force is possible, RK4 substeps resolve the compliant contact
        # (CONTACT_STEPS per recontact_duration: a 10 ms impulsive-limit recontact is not
        # left to a few steps of 2.5 ms); the state is recorded once per step
        substeps = 1
        if step_crush >= 0.0:
            substeps = max(1, int(ceil(h * CONTACT_STEPS / scenario.recontact_duration
                                       - 1e-9)))
        hs = h / substeps
        fn = 0.0
        gap = gap_now
        for _ in range(substeps):
            y_before = y
            gap_before = gap
            start = _inputs_at(t, controls, reached, t_first, scenario, target_params,
                               pursuer_params, tables)
            middle = _inputs_at(t + 0.5 * hs, controls, reached, t_first, scenario,
                                target_params, pursuer_params, tables)
            end = _inputs_at(t + hs, controls, reached, t_first, scenario, target_params,
                             pursuer_params, tables)
            y = _pair_rk4(y, hs, step_crush, start, middle, end, scenario, coefficients,
                          target_params, pursuer_params, options, known,
                          (gap + crush, 2.0 * bound))
            t = t + hs
            for i in range(16):
                if not isfinite(y[i]):
                    return STATUS_NOT_FINITE, k, tr.n_contacts
            force = _compliant_force(y, crush, scenario, coefficients, target_params,
                                     pursuer_params)
            known = KnownForce(True, force[0], force[1], force[2], force[3], force[4])
            fn = force[2]
            gap = force[7]
            if gap + crush > scenario.separation_distance:
                separated = True
            if fn > 0.0 or tr.active:
                tr, separated, status = _track_contact(tr, separated, start_y, contacts, t,
                                                       hs, y_before, y, gap_before, force,
                                                       crush, t_end, scenario)
                if status != STATUS_OK:
                    return status, k, tr.n_contacts
        gap_now = gap
        k += 1
        target_steer, pressures, drive, steer, _, _ = _inputs_at(
            t, controls, reached, t_first, scenario, target_params, pursuer_params, tables)
        _record(out, k, t, y, target_steer, steer, gap, fn, pressures, drive)
    return STATUS_OK, k, tr.n_contacts


@jit
def run_maneuver(scenario, coefficients, target_params, pursuer_params, options, esc, driver,
                 tables):
    """Simulate one PIT maneuver; returns a RunOutput (see the module docstring).

    esc: EscParams of the target; driver: DriverParams of the target after the contact;
    tables: InputTables of both cars (pitsim.core.control); the stages get them as one
    array (control.table_array).
    """
    tables = table_array(tables)
    n_max = int((scenario.steer_start + scenario.max_time_to_contact
                 + scenario.duration_after_contact + coefficients.duration)
                / scenario.time_step) + 16
    contacts = np.zeros((scenario.max_contacts, len(CONTACT_FIELDS)))
    # np.empty: rows are written before they are read, and untouched pages cost nothing
    out = RunOutput(STATUS_OK, 0, 0, np.nan, np.empty(n_max), np.empty((n_max, 8)),
                    np.empty((n_max, 8)), np.empty(n_max), np.empty(n_max), np.empty(n_max),
                    np.empty(n_max), np.empty((n_max, 4)), contacts, np.empty(n_max))
    status, k, t_first, y, geometry, closing = _pre_impact(
        out, scenario, target_params, pursuer_params, options, tables, n_max)
    if status != STATUS_OK:
        return _finish(out, status, 0, 0, np.nan)
    status, k, t, y, crush, gap = _first_collision(
        out, contacts, k, t_first, y, geometry, closing, scenario, coefficients, target_params,
        pursuer_params, options, tables)
    if status != STATUS_OK:
        return _finish(out, status, k + 1, 1, t_first)
    status, k, n_contacts = _post_impact(
        out, contacts, k, t, y, crush, gap, geometry, t_first, scenario, coefficients,
        target_params, pursuer_params, options, esc, driver, tables)
    return _finish(out, status, k + 1, n_contacts, t_first)


@jit
def _delayed_target(out, k, time):
    """The target's recorded state at ``time`` (linear between the samples 0..k, the first
    sample before them): what the driver reacts to, independent of the step."""
    j = max(0, np.searchsorted(out.time[: k + 1], time, side="right") - 1)
    w = 0.0
    if j < k and out.time[j + 1] > out.time[j]:
        w = min(1.0, max(0.0, (time - out.time[j]) / (out.time[j + 1] - out.time[j])))
    a = out.target[j]
    b = out.target[min(j + 1, k)]
    return VehicleState(a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]),
                        a[2] + w * (b[2] - a[2]), a[3] + w * (b[3] - a[3]),
                        a[4] + w * (b[4] - a[4]), a[5] + w * (b[5] - a[5]),
                        a[6] + w * (b[6] - a[6]), a[7] + w * (b[7] - a[7]))


@jit
def _finish(out, status, n_samples, n_contacts, first_contact_time):
    return RunOutput(status, n_samples, n_contacts, first_contact_time, out.time, out.target,
                     out.pursuer, out.target_steer, out.pursuer_steer, out.gap,
                     out.contact_force, out.brake_pressure, out.contacts, out.drive_force)


@jit
def _close_compliant(contacts, k, start_time, episode, geometry, closing, impulse_X, impulse_Y,
                     y_start, y_end, duration, peak, headings):
    """Write a finished compliant contact: its impulse in both body frames (at the headings
    of the peak force) and the states at its start and end."""
    target_pre, pursuer_pre = _unpack(y_start)
    target_post, pursuer_post = _unpack(y_end)
    c1 = cos(headings[0])
    s1 = sin(headings[0])
    c2 = cos(headings[1])
    s2 = sin(headings[1])
    _write_contact(contacts, k, start_time, episode, geometry, closing,
                   c1 * impulse_X + s1 * impulse_Y, -s1 * impulse_X + c1 * impulse_Y,
                   -(c2 * impulse_X + s2 * impulse_Y), -(-s2 * impulse_X + c2 * impulse_Y),
                   target_pre, target_post, pursuer_pre, pursuer_post, 0, 0.0, duration,
                   MODEL_COMPLIANT, peak)


class OpenLoopOutput(NamedTuple):
    """One car driven by a steering-wheel table (no second car), e.g. FMVSS 126."""

    time: np.ndarray  # (n,) [s]
    state: np.ndarray  # (n, 8) VehicleState rows
    steer: np.ndarray  # (n,) road-wheel angle [rad]
    brake_pressure: np.ndarray  # (n, 4) [Pa]


@jit
def run_open_loop(initial, steering_time, steering_wheel_angle, duration, time_step, params,
                  options, esc, control_period):
    """Integrate one car's 4-DOF model (Eqs. 3-6 with braking) under a steering-wheel angle
    table [s], [rad] (linear between points) and its ESC, by RK4; the ESC updates every
    control_period [s] and holds its pressures between. initial: VehicleState."""
    n = int(duration / time_step) + 1
    time = np.zeros(n)
    states = np.zeros((n, 8))
    steer = np.zeros(n)
    brake = np.zeros((n, 4))
    y = np.empty(8)
    for i in range(8):
        y[i] = initial[i]
    pressures = NO_BRAKING
    next_control = 0.0
    for k in range(n):
        t = k * time_step
        delta = np.interp(t, steering_time, steering_wheel_angle) / params.steering_ratio
        if t >= next_control - 1e-12:
            next_control += control_period
            state = VehicleState(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
            moment = esc_yaw_moment(state.vx, state.vy, state.yaw_rate, delta, params, esc,
                                    options.road_friction)
            command = esc_pressure_command(moment, state.yaw_rate, params, esc)
            pressures = (
                rate_limited(pressures[0], command[0], esc.pressure_rate, control_period),
                rate_limited(pressures[1], command[1], esc.pressure_rate, control_period),
                rate_limited(pressures[2], command[2], esc.pressure_rate, control_period),
                rate_limited(pressures[3], command[3], esc.pressure_rate, control_period))
        time[k] = t
        steer[k] = delta
        for i in range(8):
            states[k, i] = y[i]
        for i in range(4):
            brake[k, i] = pressures[i]
        if k == n - 1:
            break
        y = _single_rk4(y, t, time_step, steering_time, steering_wheel_angle, params, options,
                        pressures)
    return OpenLoopOutput(time, states, steer, brake)


@jit
def _single_derivatives(y, t, steering_time, steering_wheel_angle, params, options, pressures):
    delta = np.interp(t, steering_time, steering_wheel_angle) / params.steering_ratio
    state = VehicleState(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
    d = four_dof_derivatives(state, delta, pressures, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, params,
                             options.road_friction, options.slip_model, options.collision_model)
    out = np.empty(8)
    for i in range(8):
        out[i] = d[i]
    return out


@jit
def _single_rk4(y, t, h, steering_time, steering_wheel_angle, params, options, pressures):
    k1 = _single_derivatives(y, t, steering_time, steering_wheel_angle, params, options,
                             pressures)
    k2 = _single_derivatives(y + 0.5 * h * k1, t + 0.5 * h, steering_time,
                             steering_wheel_angle, params, options, pressures)
    k3 = _single_derivatives(y + 0.5 * h * k2, t + 0.5 * h, steering_time,
                             steering_wheel_angle, params, options, pressures)
    k4 = _single_derivatives(y + h * k3, t + h, steering_time, steering_wheel_angle, params,
                             options, pressures)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
