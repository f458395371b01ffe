"""Vehicle models: the 2-DOF bicycle (pre-impact) and the 4-DOF long/lat/yaw/roll model (Eqs. 3-6).

Body frame ISO 8855: x forward, y left, z up. The impact force acts at (x_A, y_A, z_A) with
z_A measured upwards from the CG; the paper's roll moment F_y (z_A - h) is written for z_A
measured downwards, so here it reads -(h + z_A) F_y (zero for a force at the roll axis).

Tire forces act along each wheel's own axes in the CONSISTENT model: the front axle's lateral
force F_yf along the steered wheels' y axis, a wheel's brake or drive force along its own x
axis (``wheel_forces_in_body``). PAPER_LITERAL keeps the paper's body-axis form of Eqs. 3-5
(F_yf along body y, no longitudinal component). That angle of the front wheels' force axes is
the one difference of the two in the vehicle model: ``force_axes`` gives it, once, at the top
of ``bicycle_derivatives``, ``tire_forces`` and ``four_dof_derivatives``; every function
below them takes the angle. docs/design.md, "Tire law and vehicle model".
"""

from math import cos, sin, tanh

import numpy as np

from pitsim.core._jit import inline_jit, jit
from pitsim.core.tires import (
    axle_force_limits,
    locked_wheel_force,
    magic_formula_force,
    saturated_linear_force,
    slip_angle,
)
from pitsim.core.types import CONSISTENT, GRAVITY, PAPER_LITERAL, VehicleState

__all__ = [
    "LOAD_TRANSFER_ITERATIONS",
    "axle_forces",
    "bicycle_derivatives",
    "brake_forces",
    "combined_slip_axle_forces",
    "drive_forces",
    "force_axes",
    "four_dof_derivatives",
    "kinetic_energy",
    "linear_axle_forces",
    "load_transfer_ratio",
    "locked_wheels",
    "magic_formula_axle_forces",
    "pose_rates",
    "quasi_static_roll",
    "solve_roll_yaw_mass_matrix",
    "steady_state_sideslip_weight",
    "tire_forces",
    "wheel_forces_in_body",
    "wheel_loads",
    "wheel_velocity",
]


@jit
def axle_forces(vx, vy, yaw_rate, steer, params, road_friction, slip_model):
    """Saturated lateral forces of the front and rear axle, F_yf and F_yr [N] (Eq. 4).

    vx, vy [m/s], yaw_rate [rad/s]: body motion; steer [rad]: front road-wheel angle.
    """
    mass = params.mass_rolling + params.mass_nonrolling
    limit_front, limit_rear = axle_force_limits(mass, params.a, params.b, road_friction)
    alpha_front = slip_angle(vx, vy + params.a * yaw_rate, steer, slip_model)
    alpha_rear = slip_angle(vx, vy - params.b * yaw_rate, 0.0, slip_model)
    return (
        saturated_linear_force(alpha_front, params.cornering_front, limit_front),
        saturated_linear_force(alpha_rear, params.cornering_rear, limit_rear),
    )


@jit
def magic_formula_axle_forces(vx, vy, yaw_rate, steer, params, road_friction, slip_model):
    """Lateral forces of the front and rear axle, F_yf and F_yr [N], by the Magic Formula
    (``tires.magic_formula_force``) with Eq. 4's cornering stiffnesses and friction limits as
    slope and peak: Eq. 4 in its linear range, the tire's fall towards sliding friction past
    it (instead of Eq. 4's plateau at mu_R F_z up to 90 deg). The 4-DOF model's law after the
    impact in the CONSISTENT model (docs/design.md, "Tire law and vehicle model").

    vx, vy [m/s], yaw_rate [rad/s]: body motion; steer [rad]: front road-wheel angle.
    """
    mass = params.mass_rolling + params.mass_nonrolling
    limit_front, limit_rear = axle_force_limits(mass, params.a, params.b, road_friction)
    alpha_front = slip_angle(vx, vy + params.a * yaw_rate, steer, slip_model)
    alpha_rear = slip_angle(vx, vy - params.b * yaw_rate, 0.0, slip_model)
    return (
        magic_formula_force(alpha_front, params.cornering_front, limit_front),
        magic_formula_force(alpha_rear, params.cornering_rear, limit_rear),
    )


@inline_jit
def force_axes(steer, collision_model):
    """The angle [rad] of the front wheels' force axes from the body axes at the road-wheel
    angle steer [rad] (Eqs. 3-5): steer itself in the CONSISTENT model (each tire force along
    its own wheel's axes), 0 in PAPER_LITERAL (the paper's body-axis form, F_yf along body y
    and no longitudinal component)."""
    if collision_model == PAPER_LITERAL:
        return 0.0
    return steer


@jit
def wheel_forces_in_body(front, rear, fl, fr, rl, rr, axes, params):
    """The road's forces on the car as one body-frame resultant: (F_x, F_y [N], M_z [N m]
    about the CG), the tire terms of Eqs. 3-5.

    front, rear [N]: the axle lateral forces F_yf, F_yr of Eq. 4, each along its wheels' own
    y axis; fl, fr, rl, rr [N]: each wheel's longitudinal (brake or drive) force along its own
    x axis; axes [rad]: the angle d of the front wheels' force axes (``force_axes``: the front
    road-wheel angle, or 0). The wheels sit at (a, +-T/2) and (-b, +-T/2). The front forces
    are turned by d,

      F_x = (F_xFL + F_xFR) cos d - F_yf sin d + F_xRL + F_xRR                      (3)
      F_y = F_yf cos d + (F_xFL + F_xFR) sin d + F_yr                               (4)
      M_z = a (F_yf cos d + (F_xFL + F_xFR) sin d) - b F_yr
            - T/2 ((F_xFL - F_xFR) cos d + F_xRL - F_xRR)                           (5)

    so that, with d the steering angle, a tire force does no work on the car along its
    wheel's rolling direction (the bicycle model of Rajamani, Vehicle Dynamics and Control,
    2012, eq. 2.27); d = 0 is the paper's body-axis form of Eqs. 3-5 (F_yf along body y).
    """
    c = 1.0
    s = 0.0
    if axes != 0.0:  # cos 0 = 1, sin 0 = 0 exactly
        c = cos(axes)
        s = sin(axes)
    front_x = fl + fr
    front_y = c * front + s * front_x
    force_x = c * front_x - s * front + rl + rr
    moment = params.a * front_y - params.b * rear \
        - 0.5 * params.track_width * (c * fl - c * fr + rl - rr)
    return force_x, front_y + rear, moment


@jit
def wheel_loads(mass, a, b, cg_height, track_width, longitudinal_acceleration,
                lateral_acceleration):
    """Normal loads of the four wheels [N] (FL, FR, RL, RR): static axle loads split evenly,
    plus longitudinal transfer M a_x h_CG / L to the front when braking and lateral transfer
    M a_y h_CG / T to the outer wheels, shared between the axles as their static loads.

    mass [kg]; a, b, cg_height, track_width [m]; accelerations [m/s^2], body frame. Loads
    are floored at zero (a lifted wheel).
    """
    wheelbase = a + b
    front = mass * GRAVITY * b / wheelbase - mass * longitudinal_acceleration * cg_height \
        / wheelbase
    rear = mass * GRAVITY * a / wheelbase + mass * longitudinal_acceleration * cg_height \
        / wheelbase
    lateral = mass * lateral_acceleration * cg_height / track_width
    shift_front = lateral * b / wheelbase
    shift_rear = lateral * a / wheelbase
    # turning left (a_y > 0) loads the right wheels
    return (max(0.0, 0.5 * front - 0.5 * shift_front), max(0.0, 0.5 * front + 0.5 * shift_front),
            max(0.0, 0.5 * rear - 0.5 * shift_rear), max(0.0, 0.5 * rear + 0.5 * shift_rear))


@inline_jit
def wheel_velocity(vx, vy, yaw_rate, wheel, steer, params):
    """Velocity (u, v) [m/s] of the contact patch of wheel 0-3 (FL, FR, RL, RR) in that
    wheel's own frame: (vx - r y_i, vy + r x_i) at (x_i, y_i) = (a, +-T/2), (-b, +-T/2),
    turned by the front wheels' angle steer [rad] (0 gives body axes)."""
    y = 0.5 * params.track_width if wheel % 2 == 0 else -0.5 * params.track_width
    x = params.a if wheel < 2 else -params.b
    u = vx - yaw_rate * y
    v = vy + yaw_rate * x
    if wheel < 2 and steer != 0.0:
        c = cos(steer)
        s = sin(steer)
        return c * u + s * v, -s * u + c * v
    return u, v


@jit
def brake_forces(vx, vy, yaw_rate, steer, pressures, loads, params, road_friction):
    """Longitudinal brake forces of the four wheels [N] (FL, FR, RL, RR) while they roll,
    each along its wheel's x axis (steer [rad]: the front wheels' angle; 0 gives body x).

    Torque = gain x pressure [Pa]; force = torque / wheel radius, against the wheel's
    rolling velocity u_i (``wheel_velocity``; smoothed by tanh over 0.3 m/s so that a car at
    rest is not pushed), at most mu_R F_z. A wheel whose brake would pass more is locked
    (``locked_wheels``) and slides (``tires.locked_wheel_force``).
    """
    forces = np.zeros(4)
    for i in range(4):
        gain = params.brake_gain_front if i < 2 else params.brake_gain_rear
        wheel_speed, _ = wheel_velocity(vx, vy, yaw_rate, i, steer, params)
        force = gain * pressures[i] / params.wheel_radius
        force = min(force, road_friction * loads[i])
        forces[i] = -force * tanh(wheel_speed / 0.3)
    return forces


@jit
def locked_wheels(pressures, drive, loads, params, road_friction):
    """Which wheels (FL, FR, RL, RR) are locked: those whose brake force demand
    gain p / r_w [N], less their traction drive [N], passes what the road can react,
    mu_R F_z. The brake then holds the wheel still against the road's torque and the wheel
    slides (Wong, Theory of Ground Vehicles, 4th ed., 2008, section 1.4). pressures [Pa],
    loads [N]. A wheel without load is not locked (it carries no force either way)."""
    locked = np.zeros(4, dtype=np.bool_)
    for i in range(4):
        gain = params.brake_gain_front if i < 2 else params.brake_gain_rear
        limit = road_friction * loads[i]
        demand = gain * pressures[i] / params.wheel_radius - drive[i]
        locked[i] = limit > 0.0 and pressures[i] > 0.0 and demand >= limit
    return locked


@jit
def drive_forces(drive_force, front_share, loads, road_friction):
    """Traction of the four wheels [N] (FL, FR, RL, RR), along each wheel's x axis, forward
    positive.

    The drive force demand [N] is split front_share : 1 - front_share between the axles and
    equally between an axle's wheels, as an open differential does: equal torque on both,
    so each wheel passes at most the traction of the less loaded one, mu_R min(F_z,L, F_z,R)
    (Gillespie, Fundamentals of Vehicle Dynamics, 1992, ch. 2). loads [N]: wheel loads.
    """
    forces = np.zeros(4)
    if drive_force <= 0.0:
        return forces
    for axle in range(2):
        share = front_share if axle == 0 else 1.0 - front_share
        limit = road_friction * min(loads[2 * axle], loads[2 * axle + 1])
        wheel = min(0.5 * share * drive_force, limit)
        forces[2 * axle] = wheel
        forces[2 * axle + 1] = wheel
    return forces


@jit
def combined_slip_axle_forces(alpha_front, alpha_rear, brake, locked_lateral, locked, loads,
                              params, road_friction, magic_formula):
    """Lateral axle forces [N] under braking or traction: per rolling wheel the lateral law
    (Eq. 4, or the Magic Formula when magic_formula), within a friction ellipse shared with
    the longitudinal force ``brake``; a locked wheel adds its sliding force locked_lateral
    (``tires.locked_wheel_force``) instead. locked: ``locked_wheels``.

    Wheel i of an axle has the cornering stiffness C_axle F_z,i / F_z,axle (load-proportional),
    the peak mu_R F_z,i and the lateral limit sqrt((mu_R F_z,i)^2 - F_x,i^2) (the friction
    ellipse, e.g. Pacejka, Tire and Vehicle Dynamics, 2012, section 4.3.2). Without brake
    force the two wheels have the same law scaled by their load, and their sum is exactly the
    axle law (``axle_forces``, ``magic_formula_axle_forces``) with the axle's load, whatever
    the lateral load transfer.
    """
    total = np.zeros(2)
    for axle in range(2):
        alpha = alpha_front if axle == 0 else alpha_rear
        stiffness = params.cornering_front if axle == 0 else params.cornering_rear
        axle_load = loads[2 * axle] + loads[2 * axle + 1]
        if axle_load <= 0.0:
            continue
        for side in range(2):
            i = 2 * axle + side
            if locked[i]:
                total[axle] += locked_lateral[i]
                continue
            peak = road_friction * loads[i]
            limit2 = peak * peak - brake[i] * brake[i]
            limit = np.sqrt(limit2) if limit2 > 0.0 else 0.0
            wheel_stiffness = stiffness * loads[i] / axle_load
            if magic_formula:
                force = magic_formula_force(alpha, wheel_stiffness, peak)
                total[axle] += min(limit, max(-limit, force))
            else:
                total[axle] += saturated_linear_force(alpha, wheel_stiffness, limit)
    return total[0], total[1]


@jit
def linear_axle_forces(vx, vy, yaw_rate, steer, params, slip_model):
    """Unsaturated lateral axle forces C alpha [N]: the paper's increment in Eqs. 8-9."""
    alpha_front = slip_angle(vx, vy + params.a * yaw_rate, steer, slip_model)
    alpha_rear = slip_angle(vx, vy - params.b * yaw_rate, 0.0, slip_model)
    return params.cornering_front * alpha_front, params.cornering_rear * alpha_rear


@jit
def bicycle_derivatives(vx, vy, yaw_rate, steer, params, road_friction, slip_model,
                        collision_model=CONSISTENT):
    """2-DOF bicycle model at constant speed: (dvy/dt [m/s^2], dyaw_rate/dt [rad/s^2]).

    M (dvy/dt + vx r) = F_y,  I_zz dr/dt = M_z  (Eqs. 4-5 without roll and impact force),
    with the saturated axle law of Eq. 4 and F_y, M_z of ``wheel_forces_in_body``:
    F_yf cos delta + F_yr and a F_yf cos delta - b F_yr (CONSISTENT), the paper's
    F_yf + F_yr and a F_yf - b F_yr (PAPER_LITERAL). The speed is held: the drag
    -F_yf sin delta of a steered wheel along x is what the driver's throttle makes up. Used
    before the impact.
    """
    mass = params.mass_rolling + params.mass_nonrolling
    front, rear = axle_forces(vx, vy, yaw_rate, steer, params, road_friction, slip_model)
    _, force_y, moment = wheel_forces_in_body(front, rear, 0.0, 0.0, 0.0, 0.0,
                                              force_axes(steer, collision_model), params)
    dvy = force_y / mass - vx * yaw_rate
    dyaw = moment / params.yaw_inertia
    return dvy, dyaw


@jit
def quasi_static_roll(lateral_acceleration, params):
    """Roll angle [rad] at which the suspension balances a lateral acceleration [m/s^2].

    From Eq. 6 with the roll rate and its derivative zero: phi = m_R h a_y / (K_s - m_R g h).
    Hands the bicycle model's state over to the 4-DOF model at the first contact.
    """
    mrh = params.mass_rolling * params.roll_arm
    return mrh * lateral_acceleration / (params.roll_stiffness - mrh * GRAVITY)


@jit
def pose_rates(heading, vx, vy, yaw_rate):
    """Global kinematics: (dX/dt, dY/dt [m/s], dpsi/dt [rad/s]) of a body moving at (vx, vy)."""
    c = cos(heading)
    s = sin(heading)
    return c * vx - s * vy, s * vx + c * vy, yaw_rate


LOAD_TRANSFER_ITERATIONS = 30  # at most; 1e-6 N is reached in under 15


@jit
def _longitudinal_forces(vx, vy, yaw_rate, steer, pressures, drive_force, loads, params,
                         road_friction):
    """Each wheel's force along its x axis [N], its side force if it is locked [N], and
    which are locked (``locked_wheels``): a rolling wheel's brake force plus traction, at
    most mu_R F_z either way; a locked wheel's sliding force (``tires.locked_wheel_force``)
    at its contact patch's velocity in the frame of the force axes steer [rad]."""
    drive = drive_forces(drive_force, params.drive_front_share, loads, road_friction)
    forces = brake_forces(vx, vy, yaw_rate, steer, pressures, loads, params, road_friction) \
        + drive
    locked = locked_wheels(pressures, drive, loads, params, road_friction)
    lateral = np.zeros(4)
    for i in range(4):
        limit = road_friction * loads[i]
        if locked[i]:
            u, v = wheel_velocity(vx, vy, yaw_rate, i, steer, params)
            forces[i], lateral[i] = locked_wheel_force(u, v, limit)
        else:
            forces[i] = min(limit, max(-limit, forces[i]))
    return forces, lateral, locked


@jit
def tire_forces(state, steer, pressures, drive_force, params, road_friction, slip_model,
                collision_model=CONSISTENT):
    """The road's forces on the car in Eqs. 3-5 as a body-frame resultant (F_x, F_y [N],
    M_z [N m] about the CG), ``wheel_forces_in_body`` of the wheels' forces.

    Without braking or traction the axle forces are the paper's saturated law
    (``axle_forces``, CONSISTENT: ``magic_formula_axle_forces``). With them, per wheel: brake
    forces (``brake_forces``) plus traction (``drive_forces``; drive_force [N] is the demand),
    at most mu_R F_z, on the wheel loads with load transfer, the combined-slip lateral law
    (``combined_slip_axle_forces``), and a locked wheel sliding (``locked_wheels``).
    collision_model: CONSISTENT or PAPER_LITERAL (``force_axes``; PAPER_LITERAL keeps the
    paper's Eq. 4 for the lateral law).
    """
    axes = force_axes(steer, collision_model)
    magic_formula = collision_model == CONSISTENT
    if magic_formula:
        front, rear = magic_formula_axle_forces(state.vx, state.vy, state.yaw_rate, steer,
                                                params, road_friction, slip_model)
    else:
        front, rear = axle_forces(state.vx, state.vy, state.yaw_rate, steer, params,
                                  road_friction, slip_model)
    if pressures[0] > 0.0 or pressures[1] > 0.0 or pressures[2] > 0.0 or pressures[3] > 0.0 \
            or drive_force > 0.0:
        return _tire_forces_with_longitudinal(state, steer, axes, pressures, drive_force,
                                              params, road_friction, slip_model, front, rear,
                                              magic_formula)
    return wheel_forces_in_body(front, rear, 0.0, 0.0, 0.0, 0.0, axes, params)


@jit
def _tire_forces_with_longitudinal(state, steer, axes, pressures, drive_force, params,
                                   road_friction, slip_model, front, rear, magic_formula):
    """tire_forces with brake or drive forces. steer [rad]: the road-wheel angle of the slip;
    axes [rad]: the front wheels' force axes (``force_axes``), along which each wheel's brake
    or drive force acts; front, rear [N]: F_yf, F_yr of the axle law, for the load transfer;
    magic_formula: the lateral law of ``combined_slip_axle_forces``."""
    p = params
    vx = state.vx
    vy = state.vy
    r = state.yaw_rate
    mass = p.mass_rolling + p.mass_nonrolling
    wheel_steer = axes
    # the wheel loads depend on the longitudinal forces (load transfer M a_x h_CG / L) and
    # these on the loads at the friction limit: the fixed point, a contraction of factor
    # mu_R h_CG / L < 1, to 1e-6 N
    force_x, force_y, _ = wheel_forces_in_body(front, rear, 0.0, 0.0, 0.0, 0.0, axes, p)
    loads = wheel_loads(mass, p.a, p.b, p.cg_height, p.track_width, force_x / mass,
                        force_y / mass)
    longitudinal = np.zeros(4)
    for _ in range(LOAD_TRANSFER_ITERATIONS):
        longitudinal, _, _ = _longitudinal_forces(vx, vy, r, wheel_steer, pressures,
                                                  drive_force, loads, p, road_friction)
        previous = force_x
        force_x, force_y, _ = wheel_forces_in_body(
            front, rear, longitudinal[0], longitudinal[1], longitudinal[2], longitudinal[3],
            axes, p)
        loads = wheel_loads(mass, p.a, p.b, p.cg_height, p.track_width, force_x / mass,
                            force_y / mass)
        if abs(force_x - previous) < 1e-6:
            break
    longitudinal, locked_lateral, locked = _longitudinal_forces(
        vx, vy, r, wheel_steer, pressures, drive_force, loads, p, road_friction)
    alpha_front = slip_angle(vx, vy + p.a * r, steer, slip_model)
    alpha_rear = slip_angle(vx, vy - p.b * r, 0.0, slip_model)
    front, rear = combined_slip_axle_forces(alpha_front, alpha_rear, longitudinal,
                                            locked_lateral, locked, loads, p, road_friction,
                                            magic_formula)
    return wheel_forces_in_body(front, rear, longitudinal[0], longitudinal[1],
                                longitudinal[2], longitudinal[3], axes, p)


@jit
def load_transfer_ratio(roll_angle, roll_rate, lateral_tire_force, params):
    """Lateral load transfer ratio LTR = (F_z,right - F_z,left) / (F_z,right + F_z,left): 0
    level, +-1 when the wheels of one side carry no load (two-wheel lift, the onset of
    rollover; Odenthal, Bunte & Ackermann, ECC 1999). Positive when the right wheels are the
    loaded ones (a left turn, positive roll).

    From the moment balance of the axles about the roll axis (Gillespie, Fundamentals of
    Vehicle Dynamics, 1992, ch. 9), with the suspension moment of Eq. 6 and the tires' lateral
    force reacted at the roll-axis height h_RA = h_CG - m_R h / M:

        LTR = 2 (K_s phi + D_s p + (F_yf + F_yr) h_RA) / (M g T)

    phi [rad], p [rad/s]: roll angle and rate; lateral_tire_force [N]: F_yf + F_yr. With a
    rigid suspension it is a_y / (g SSF), SSF = T / (2 h_CG) the static stability factor.
    """
    p = params
    mass = p.mass_rolling + p.mass_nonrolling
    roll_axis_height = p.cg_height - p.mass_rolling * p.roll_arm / mass
    moment = p.roll_stiffness * roll_angle + p.roll_damping * roll_rate \
        + lateral_tire_force * roll_axis_height
    return 2.0 * moment / (mass * GRAVITY * p.track_width)


@jit
def four_dof_derivatives(
    state, steer, pressures, drive_force, force_x, force_y, point_x, point_y, point_z, params,
    road_friction, slip_model, collision_model=CONSISTENT
):
    """Time derivative of a VehicleState under the 4-DOF model (Eqs. 3-6), with braking.

    state: VehicleState; steer [rad]: front road-wheel angle; pressures: brake pressures
    (FL, FR, RL, RR) [Pa]; drive_force [N]: traction demand; force_x, force_y [N]: external
    (impact) force in the body frame at (point_x, point_y, point_z) [m] from the CG, z up;
    collision_model: CONSISTENT or PAPER_LITERAL (the axes of the tire forces, ``force_axes``).

      M (dvx - vy r)                 = F_x + T_x                                          (3)
      M (dvy + vx r) - m_R h dp      = F_y + T_y                                          (4)
      I_zz dr + I_xz dp              = x_A F_y - y_A F_x + T_z                            (5)
      I_xxs dp + I_xz dr - m_R h (dvy + vx r) = -(h + z_A) F_y + (m_R g h - K_s) phi - D_s p (6)

    with r the yaw rate, p the roll rate and (T_x, T_y, T_z) the road's forces and yaw moment
    (``tire_forces``, ``wheel_forces_in_body``). PAPER_LITERAL gives the printed
    T_x = sum F_xi, T_y = F_yf + F_yr, T_z = a F_yf - b F_yr - sum y_i F_xi; CONSISTENT turns
    the front wheels' forces by the steering angle, so T_x also holds -F_yf sin delta and
    T_z holds a F_yf cos delta (a departure from the paper, docs/design.md). The coupled
    (vy, r, p) equations share one symmetric mass matrix, solved here in closed form.
    """
    p = params
    mass = p.mass_rolling + p.mass_nonrolling
    mrh = p.mass_rolling * p.roll_arm
    vx = state.vx
    vy = state.vy
    r = state.yaw_rate
    axes = force_axes(steer, collision_model)
    # the road's forces: tire_forces, written out here because the call through it costs
    # 12 % of the whole run (46 against 53 ns per evaluation; numba does not inline it)
    magic_formula = collision_model == CONSISTENT
    if magic_formula:
        front, rear = magic_formula_axle_forces(vx, vy, r, steer, p, road_friction, slip_model)
    else:
        front, rear = axle_forces(vx, vy, r, steer, p, road_friction, slip_model)
    if pressures[0] > 0.0 or pressures[1] > 0.0 or pressures[2] > 0.0 or pressures[3] > 0.0 \
            or drive_force > 0.0:
        tire_x, tire_y, tire_z = _tire_forces_with_longitudinal(
            state, steer, axes, pressures, drive_force, p, road_friction, slip_model, front,
            rear, magic_formula)
    else:
        tire_x, tire_y, tire_z = wheel_forces_in_body(front, rear, 0.0, 0.0, 0.0, 0.0, axes,
                                                      p)
    dvx = vy * r + (force_x + tire_x) / mass
    rhs_y = force_y + tire_y - mass * vx * r
    rhs_z = point_x * force_y - point_y * force_x + tire_z
    rhs_x = (
        -(p.roll_arm + point_z) * force_y
        + (mrh * GRAVITY - p.roll_stiffness) * state.roll_angle
        - p.roll_damping * state.roll_rate
        + mrh * vx * r
    )
    dvy, dr, dp = solve_roll_yaw_mass_matrix(
        mass, mrh, p.yaw_inertia, p.product_inertia, p.roll_inertia, rhs_y, rhs_z, rhs_x
    )
    dX, dY, dpsi = pose_rates(state.heading, vx, vy, r)
    return VehicleState(dX, dY, dpsi, dvx, dvy, dr, dp, state.roll_rate)


@jit
def solve_roll_yaw_mass_matrix(mass, mrh, izz, ixz, ixxs, rhs_y, rhs_z, rhs_x):
    """Solve [[M, 0, -mRh], [0, Izz, Ixz], [-mRh, Ixz, Ixxs]] (dvy, dr, dp) = rhs (Eqs. 4-6)."""
    det = mass * (izz * ixxs - ixz * ixz) - mrh * mrh * izz
    dvy = ((izz * ixxs - ixz * ixz) * rhs_y - mrh * ixz * rhs_z + mrh * izz * rhs_x) / det
    dr = (-mrh * ixz * rhs_y + (mass * ixxs - mrh * mrh) * rhs_z - mass * ixz * rhs_x) / det
    dp = (mrh * izz * rhs_y - mass * ixz * rhs_z + mass * izz * rhs_x) / det
    return dvy, dr, dp


@jit
def steady_state_sideslip_weight(vx, params):
    """W(vx) = vy/r at steady state of the linear bicycle model [m] (Eq. 16).

    W = b - a M vx^2 / (L C_r); it converts the yaw rate into m/s in the index J (Eq. 15).
    """
    mass = params.mass_rolling + params.mass_nonrolling
    wheelbase = params.a + params.b
    return params.b - params.a * mass * vx * vx / (wheelbase * params.cornering_rear)


@jit
def kinetic_energy(vx, vy, yaw_rate, roll_rate, params):
    """Kinetic energy [J] of the 4-DOF model: M vx^2/2 + q^T M3 q / 2, q = (vy, r, p), with the
    symmetric mass matrix M3 of Eqs. 4-6 (the sprung mass swinging about the roll axis)."""
    p = params
    mass = p.mass_rolling + p.mass_nonrolling
    mrh = p.mass_rolling * p.roll_arm
    return 0.5 * (mass * vx * vx + mass * vy * vy + p.yaw_inertia * yaw_rate * yaw_rate
                  + p.roll_inertia * roll_rate * roll_rate) \
        - mrh * vy * roll_rate + p.product_inertia * yaw_rate * roll_rate
