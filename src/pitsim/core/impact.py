"""Light-impact collision model (Eqs. 7-14, Annex A) with tire forces during the contact.

Twelve unknowns x = (V1x, V1y, O1z, O1x, V2x, V2y, O2z, O2x, Px, Py, P'x, P'y): the post-impact
body velocities and rates of the target (1) and the pursuer (2), the impulse on the target in
its frame and on the pursuer in its frame. Eqs. 7-10 for each car integrate Eqs. 3-6 over the
contact window by the trapezoid rule; Eq. 11 (restitution), Eq. 12 (tangential ratio) and
Eq. 13 (action = reaction) close the system. It is nonlinear (Erratum e), so it is solved by
Newton's method starting from the pre-impact states; the first step is the linear solve of
Eq. 14 with A evaluated at the pre-impact values.

Errata of the printed equations corrected here (docs/errata.md): the restitution row uses
the full normal velocities of both contact points (b, c, d); the tire integral is
dt F_pre + dt/2 (F_post - F_pre) (f); the (m_R g h - K_s) phi term of Eq. 6 is integrated (g);
the tangential impulse opposes the relative sliding (h); in the impulsive limit it follows
Brach's rule (sticking at the critical impulse ratio, no energy created). Beyond the errata
(docs/design.md),
the contact-point velocities of Eqs. 11-12 include the sideways motion of the rolling body
(the kinematics that goes with the roll moment of Eq. 6, so that e = 1 and mu = 0 conserve
energy), and the restitution compares the post-impact velocities in the relative heading
reached at the end of the window. ``PAPER_LITERAL`` keeps the printed Eqs. 8-12 (with a-e
corrected).
"""

from math import asin, cos, exp, pi, sin, tan, tanh
from typing import NamedTuple

import numpy as np
from numba.extending import overload

from pitsim.core._jit import OVERLOAD_OPTIONS, inline_jit, jit
from pitsim.core.tires import SLIP_PAPER, axle_force_limits
from pitsim.core.types import CONSISTENT, GRAVITY, PAPER_LITERAL, ImpactCoefficients
from pitsim.core.vehicle import (
    axle_forces,
    kinetic_energy,
    linear_axle_forces,
    wheel_forces_in_body,
)

__all__ = [
    "BRANCH_ENERGY_LIMITED",
    "BRANCH_SEPARATING",
    "BRANCH_SLIDING",
    "BRANCH_STICKING",
    "CLOSE_NO_IMPULSE",
    "CLOSE_RATIO",
    "CLOSE_STICK",
    "CONSISTENT",
    "ENERGY_CONTACT_WORK",
    "ENERGY_KINETIC",
    "LINEAR_INCREMENT",
    "NEWTON_MAX_ITERATIONS",
    "NEWTON_TOLERANCE",
    "PAPER_LITERAL",
    "PLANAR_NO_NORMAL_IMPULSE",
    "PLANAR_OK",
    "PLANAR_SEPARATING",
    "RATIO_COULOMB",
    "RATIO_PERCENT_CRITICAL",
    "RATIO_SIGNED",
    "SATURATED",
    "ImpactResult",
    "PlanarBody",
    "PlanarImpact",
    "compliant_contact_force",
    "compliant_contact_gains",
    "compliant_damping_ratio",
    "contact_levers",
    "contact_relative_velocity",
    "contact_work",
    "half_sine_force",
    "impact_residual",
    "impact_residual_consistent",
    "impact_residual_paper_literal",
    "motion_of",
    "planar_effective_mass",
    "planar_impact",
    "pre_impact_friction_sign",
    "roll_levers",
    "solve_impact",
    "solve_impact_ratio",
    "solve_linear",
    "tire_impulse",
    "tire_impulse_linear_increment",
    "tire_impulse_paper_literal",
    "tire_impulse_saturated",
    "window_residual_consistent",
    "window_residual_paper_literal",
]

LINEAR_INCREMENT = 0  # the paper's linear change of tire force over the window (Erratum i)
SATURATED = 1  # trapezoid of the saturated tire forces

RATIO_COULOMB = 0  # tangential_ratio is a friction bound mu >= 0 (Brach's rule)
RATIO_SIGNED = 1  # a signed impulse ratio Pt/Pn, any finite value
RATIO_PERCENT_CRITICAL = 2  # a percentage of the critical ratio mu_0
BRANCH_STICKING = 0  # the ratio is mu_0: the contact point stops sliding
BRANCH_SLIDING = 1  # the ratio as given (or the friction bound)
BRANCH_ENERGY_LIMITED = 2  # lowered so that the impact creates no kinetic energy
BRANCH_SEPARATING = 3  # Delta t > 0: the tires alone part the cars, no contact impulse
CLOSE_RATIO = 0  # Eqs. 11-12 close the system with the ratio given
CLOSE_STICK = 1  # Eq. 11 and no tangential sliding at separation (Brach's critical ratio)
CLOSE_NO_IMPULSE = 2  # Pn = Pt = 0 (complementarity: a contact that would pull is open)
ENERGY_KINETIC = 0  # bound the pair's kinetic energy change (the impulsive limit)
ENERGY_CONTACT_WORK = 1  # bound the contact impulse's work over the window (Delta t > 0)
PLANAR_OK = 0
PLANAR_SEPARATING = 1  # the contact points do not approach along the normal
PLANAR_NO_NORMAL_IMPULSE = 2  # this ratio would need Pn <= 0 (A - mu C <= 0)

NEWTON_TOLERANCE = 1e-11  # [m/s or rad/s], residuals are scaled to velocity units
NEWTON_MAX_ITERATIONS = 50


class ImpactResult(NamedTuple):
    """Post-impact body velocities of both cars and the impulses (SI units)."""

    target_vx: float
    target_vy: float
    target_yaw_rate: float
    target_roll_rate: float
    pursuer_vx: float
    pursuer_vy: float
    pursuer_yaw_rate: float
    pursuer_roll_rate: float
    impulse_x: float  # P on the target, target frame [N s]
    impulse_y: float
    pursuer_impulse_x: float  # P' on the pursuer, pursuer frame [N s]
    pursuer_impulse_y: float
    iterations: int
    residual: float  # largest scaled residual at the end [m/s or rad/s]
    converged: bool


# --- Eqs. 8-9: the tire impulse over the window, one function per law -----------------------
# Each returns (int T_x dt, int T_y dt [N s], int T_z dt [N m s]) in the body frame, T the
# road's force and yaw moment of ``wheel_forces_in_body``, from pre: the VehicleState before
# the window, post_* [m/s, rad/s] after it, the road-wheel angles steer_* [rad] at both ends
# and the window duration [s]; the laws take the same arguments.

@jit
def tire_impulse_paper_literal(pre, post_vx, post_vy, post_yaw_rate, steer_pre, steer_post,
                               duration, params, options):
    """Eqs. 8-9 as printed (PAPER_LITERAL): dt/2 (F_post - F_pre) along the body y axis, with
    the paper's slip form and the steering at the start of the window, no x component."""
    half = 0.5 * duration
    f0, r0 = linear_axle_forces(pre.vx, pre.vy, pre.yaw_rate, steer_pre, params, SLIP_PAPER)
    f1, r1 = linear_axle_forces(post_vx, post_vy, post_yaw_rate, steer_pre, params,
                                SLIP_PAPER)
    front = half * (f1 - f0)
    rear = half * (r1 - r0)
    return 0.0, front + rear, params.a * front - params.b * rear


@jit
def tire_impulse_linear_increment(pre, post_vx, post_vy, post_yaw_rate, steer_pre,
                                  steer_post, duration, params, options):
    """Eqs. 8-9 with Errata f and i (LINEAR_INCREMENT): dt/2 (F_pre + F_post), F_post =
    F_pre + (F_lin,post - F_lin,pre) within the axle's friction limit, with F_pre the
    saturated force of the pre-impact state (Erratum f: dt F_pre + dt/2 (F_lin,post -
    F_lin,pre) while the limit is not reached; the increment is linear as in the paper,
    Erratum i; beyond the limit an unsaturated increment passed forces no tire can, 117 kN in
    a window in which the steering turned 49 deg). Each axle force along its wheels' y axis
    at the steering angle of its instant (``_window_tire_impulse``)."""
    half = 0.5 * duration
    fs, rs = axle_forces(pre.vx, pre.vy, pre.yaw_rate, steer_pre, params,
                         options.road_friction, options.slip_model)
    f0, r0 = linear_axle_forces(pre.vx, pre.vy, pre.yaw_rate, steer_pre, params,
                                options.slip_model)
    f1, r1 = linear_axle_forces(post_vx, post_vy, post_yaw_rate, steer_post, params,
                                options.slip_model)
    # the force after the window, F_pre + (F_lin,post - F_lin,pre), stays within the
    # axle's friction limit (a tire cannot pass more, Eq. 4); dt/2 F_pre at the angle
    # before, dt/2 F_post at the angle after
    mass = params.mass_rolling + params.mass_nonrolling
    limit_front, limit_rear = axle_force_limits(mass, params.a, params.b,
                                                options.road_friction)
    front_pre = half * fs
    rear_pre = half * rs
    front_post = half * min(limit_front, max(-limit_front, fs + f1 - f0))
    rear_post = half * min(limit_rear, max(-limit_rear, rs + r1 - r0))
    return _window_tire_impulse(front_pre, rear_pre, front_post, rear_post, steer_pre,
                                steer_post, params)


@jit
def tire_impulse_saturated(pre, post_vx, post_vy, post_yaw_rate, steer_pre, steer_post,
                           duration, params, options):
    """Eqs. 8-9 by the trapezoid rule of the saturated tire forces (SATURATED):
    dt/2 (F_pre + F_post), each axle force along its wheels' y axis at the steering angle of
    its instant (``_window_tire_impulse``)."""
    half = 0.5 * duration
    f0, r0 = axle_forces(pre.vx, pre.vy, pre.yaw_rate, steer_pre, params,
                         options.road_friction, options.slip_model)
    f1, r1 = axle_forces(post_vx, post_vy, post_yaw_rate, steer_post, params,
                         options.road_friction, options.slip_model)
    return _window_tire_impulse(half * f0, half * r0, half * f1, half * r1, steer_pre,
                                steer_post, params)


@inline_jit
def _window_tire_impulse(front_pre, rear_pre, front_post, rear_post, steer_pre, steer_post,
                         params):
    """The body-frame sum of the halves of the window's impulse [N s], each axle force along
    its wheels' y axis at the steering angle of its instant (F_pre at steer_pre, F_post at
    steer_post): so the front force also has the body x component -F_yf sin delta that
    enters Eq. 7 and the yaw moment a F_yf cos delta (a departure from the paper's Eqs. 7-9,
    docs/design.md)."""
    x0, y0, z0 = wheel_forces_in_body(front_pre, rear_pre, 0.0, 0.0, 0.0, 0.0, steer_pre,
                                      params)
    x1, y1, z1 = wheel_forces_in_body(front_post, rear_post, 0.0, 0.0, 0.0, 0.0, steer_post,
                                      params)
    return x0 + x1, y0 + y1, z0 + z1


@inline_jit
def tire_impulse(pre, post_vx, post_vy, post_yaw_rate, steer_pre, steer_post, duration, params,
                 options):
    """The tire impulse of the CONSISTENT model by the law ``options.impact_tire_law`` names:
    tire_impulse_linear_increment (LINEAR_INCREMENT) or tire_impulse_saturated (SATURATED).
    The options are fixed for a solve, so the law is too; numba cannot cache a function that
    is handed the law as a function argument (docs/design.md), so this is where the law's
    code selects it."""
    if options.impact_tire_law == SATURATED:
        return tire_impulse_saturated(pre, post_vx, post_vy, post_yaw_rate, steer_pre,
                                      steer_post, duration, params, options)
    return tire_impulse_linear_increment(pre, post_vx, post_vy, post_yaw_rate, steer_pre,
                                         steer_post, duration, params, options)


# --- Eqs. 7-10: each car over the window, one function per model ----------------------------

@jit
def window_residual_consistent(post, pre, impulse_x, impulse_y, point_x, point_y, point_z,
                               steer_pre, steer_post, duration, params, options):
    """Residuals of Eqs. 7-10 for one car, scaled to [m/s] and [rad/s] (4-tuple), CONSISTENT.

    post: (Vx, Vy, Oz, Ox) [m/s, rad/s] at the end of the window; pre: VehicleState at its
    start; impulse_x, impulse_y [N s] in the body frame at (point_x, point_y, point_z) [m],
    z up from the CG; steer_pre, steer_post [rad]; duration [s].

      M (Vx - vx) - M dt/2 (Vy Oz + vy wz) = Px + int T_x dt                             (7)
      M (Vy - vy) + M dt/2 (Vx Oz + vx wz) - m_R h (Ox - wx) = Py + int T_y dt           (8)
      I_zz (Oz - wz) + I_xz (Ox - wx) = x_A Py - y_A Px + int T_z dt                     (9)
      I_xxs (Ox - wx) + I_xz (Oz - wz) - m_R h (Vy - vy) - m_R h dt/2 (Vx Oz + vx wz)
          = -(h + z_A) Py + dt/2 (m_R g h - K_s)(phi + phi_post) - D_s dt/2 (Ox + wx)   (10)

    with phi_post = phi + dt/2 (wx + Ox) (the phi term integrated: Erratum g) and the tire
    impulses of ``tire_impulse`` (the options' law).
    """
    p = params
    mrh = p.mass_rolling * p.roll_arm
    half = 0.5 * duration
    vx_, vy_, r_, q_ = post
    tire = tire_impulse(pre, vx_, vy_, r_, steer_pre, steer_post, duration, p, options)
    roll_post = pre.roll_angle + half * (pre.roll_rate + q_)
    gravity = half * (mrh * GRAVITY - p.roll_stiffness) * (pre.roll_angle + roll_post)
    return _window_balance(post, pre, impulse_x, impulse_y, point_x, point_y, point_z, tire,
                           gravity, duration, p)


@jit
def window_residual_paper_literal(post, pre, impulse_x, impulse_y, point_x, point_y, point_z,
                                  steer_pre, steer_post, duration, params, options):
    """Residuals of Eqs. 7-10 for one car as printed (PAPER_LITERAL, errata a-e corrected):
    the arguments and equations of ``window_residual_consistent`` with the printed tire
    impulses T_x = 0, T_y = F_yf + F_yr, T_z = a F_yf - b F_yr (``tire_impulse_paper_literal``)
    and without the phi term of Eq. 10 (Erratum g not applied)."""
    tire = tire_impulse_paper_literal(pre, post[0], post[1], post[2], steer_pre, steer_post,
                                      duration, params, options)
    return _window_balance(post, pre, impulse_x, impulse_y, point_x, point_y, point_z, tire,
                           0.0, duration, params)


@inline_jit
def _window_balance(post, pre, impulse_x, impulse_y, point_x, point_y, point_z, tire,
                    roll_moment, duration, params):
    """Eqs. 7-10 (window_residual_consistent) with the tire impulses ``tire`` [N s, N m s]
    and the integral of the roll moment (m_R g h - K_s) phi over the window [N m s]."""
    p = params
    mass = p.mass_rolling + p.mass_nonrolling
    mrh = p.mass_rolling * p.roll_arm
    half = 0.5 * duration
    vx_, vy_, r_, q_ = post
    tire_x, tire_y, tire_z = tire
    turn = half * (vx_ * r_ + pre.vx * pre.yaw_rate)
    eq7 = (mass * (vx_ - pre.vx) - mass * half * (vy_ * r_ + pre.vy * pre.yaw_rate) - impulse_x
           - tire_x)
    eq8 = (mass * (vy_ - pre.vy) + mass * turn - mrh * (q_ - pre.roll_rate)
           - impulse_y - tire_y)
    eq9 = (p.yaw_inertia * (r_ - pre.yaw_rate) + p.product_inertia * (q_ - pre.roll_rate)
           - (point_x * impulse_y - point_y * impulse_x) - tire_z)
    eq10 = (p.roll_inertia * (q_ - pre.roll_rate) + p.product_inertia * (r_ - pre.yaw_rate)
            - mrh * (vy_ - pre.vy) - mrh * turn + (p.roll_arm + point_z) * impulse_y
            - roll_moment + p.roll_damping * half * (q_ + pre.roll_rate))
    return eq7 / mass, eq8 / mass, eq9 / p.yaw_inertia, eq10 / p.roll_inertia


# --- Eqs. 11-13: the contact ------------------------------------------------------------------

@jit
def contact_relative_velocity(target_motion, pursuer_motion, geometry, theta2, target_lever,
                              pursuer_lever):
    """Normal and tangential velocity [m/s] of the target's contact point relative to the
    pursuer's, (v1 - v2).n and (v1 - v2).t, in the target frame (Eq. 11).

    *_motion: (vx, vy, yaw rate, roll rate) [m/s, rad/s] in the car's body frame. A point of the
    sprung body at height ``lever`` above the roll axis moves sideways by -lever * roll rate,
    so its velocity is (vx - r y_A, vy + r x_A - lever p): the kinematics that goes with the
    roll moment -(h + z_A) F_y of Eq. 6 (lever = h + z_A); lever = 0 gives the paper's planar
    point velocity. n = (cos G, sin G) points from the pursuer into the target,
    t = (-sin G, cos G); the pursuer's point velocity is rotated by the relative heading
    theta2 [rad] into the target frame.
    """
    g = geometry
    vx1, vy1, r1, p1 = target_motion
    vx2, vy2, r2, p2 = pursuer_motion
    u1x = vx1 - r1 * g.target_y
    u1y = vy1 + r1 * g.target_x - target_lever * p1
    w2x = vx2 - r2 * g.pursuer_y
    w2y = vy2 + r2 * g.pursuer_x - pursuer_lever * p2
    c = cos(theta2)
    s = sin(theta2)
    dx = u1x - (c * w2x - s * w2y)
    dy = u1y - (s * w2x + c * w2y)
    cg = cos(g.gamma)
    sg = sin(g.gamma)
    return dx * cg + dy * sg, -dx * sg + dy * cg


@inline_jit
def roll_levers(geometry, target_params, pursuer_params):
    """Heights [m] of the contact above each car's roll axis, h + z_A: the levers of the
    contact points' sideways motion in Eq. 11 of the CONSISTENT model."""
    return (target_params.roll_arm + geometry.target_z,
            pursuer_params.roll_arm + geometry.pursuer_z)


@jit
def contact_levers(geometry, target_params, pursuer_params, collision_model):
    """The levers [m] of Eq. 11 in the model ``collision_model``: ``roll_levers`` (CONSISTENT)
    or 0 (PAPER_LITERAL, whose Eq. 11 uses the planar point velocities)."""
    if collision_model == PAPER_LITERAL:
        return 0.0, 0.0
    return roll_levers(geometry, target_params, pursuer_params)


@jit
def motion_of(state):
    """(vx, vy, yaw rate, roll rate) of a VehicleState."""
    return state.vx, state.vy, state.yaw_rate, state.roll_rate


# --- Eq. 14: the 12 residuals, one function per model ------------------------------------------
# x: the 12 unknowns; pre_*: VehicleState before the window; geometry: ContactGeometry;
# coefficients: ImpactCoefficients; steering: (target pre, target post, pursuer pre, pursuer
# post) road-wheel angles [rad]; friction_sign: s in Pt = s mu Pn (Eq. 12); closure:
# CLOSE_RATIO (Eqs. 11-12), CLOSE_STICK (Eq. 12 replaced by "no tangential sliding at
# separation", Brach's critical ratio) or CLOSE_NO_IMPULSE (Eqs. 11-12 replaced by Pn = Pt = 0:
# the window with the tires alone). Every residual is scaled to velocity units.

@jit
def impact_residual_consistent(x, pre_target, pre_pursuer, geometry, coefficients, steering,
                               target_params, pursuer_params, options, friction_sign, closure):
    """The 12 residuals of Eqs. 7-13 (Eq. 14) of the CONSISTENT model: Eqs. 7-10 for each car
    (``window_residual_consistent``), Eq. 13, and Eq. 11 with the contact points' roll
    motion (``roll_levers``) and the post-impact velocities compared in the relative heading
    at the end of the window (the trapezoid of the yaw rates), where the cars separate;
    Eq. 12 or the closure's rows."""
    g = geometry
    out = np.empty(12)
    px, py, ppx, ppy = x[8], x[9], x[10], x[11]
    res = window_residual_consistent((x[0], x[1], x[2], x[3]), pre_target, px, py, g.target_x,
                                     g.target_y, g.target_z, steering[0], steering[1],
                                     coefficients.duration, target_params, options)
    for i in range(4):
        out[i] = res[i]
    res = window_residual_consistent((x[4], x[5], x[6], x[7]), pre_pursuer, ppx, ppy,
                                     g.pursuer_x, g.pursuer_y, g.pursuer_z, steering[2],
                                     steering[3], coefficients.duration, pursuer_params,
                                     options)
    for i in range(4):
        out[4 + i] = res[i]
    theta2_post = g.theta2
    theta2_post += 0.5 * coefficients.duration * (
        pre_pursuer.yaw_rate + x[6] - pre_target.yaw_rate - x[2])
    lever_1, lever_2 = roll_levers(g, target_params, pursuer_params)
    post_normal, post_tangential = contact_relative_velocity(
        (x[0], x[1], x[2], x[3]), (x[4], x[5], x[6], x[7]), g, theta2_post, lever_1, lever_2)
    pre_normal, _ = contact_relative_velocity(motion_of(pre_target), motion_of(pre_pursuer), g,
                                              g.theta2, lever_1, lever_2)
    _contact_rows(out, x, g, coefficients, target_params, post_normal, post_tangential,
                  pre_normal, friction_sign, closure)
    return out


@jit
def impact_residual_paper_literal(x, pre_target, pre_pursuer, geometry, coefficients,
                                  steering, target_params, pursuer_params, options,
                                  friction_sign, closure):
    """The 12 residuals of Eqs. 7-13 (Eq. 14) as printed (PAPER_LITERAL, errata a-e
    corrected): Eqs. 7-10 for each car (``window_residual_paper_literal``), Eq. 13, and
    Eq. 11 with the planar point velocities, compared in theta_2 of the instant of contact;
    Eq. 12 or the closure's rows (arguments as ``impact_residual_consistent``)."""
    g = geometry
    out = np.empty(12)
    px, py, ppx, ppy = x[8], x[9], x[10], x[11]
    res = window_residual_paper_literal((x[0], x[1], x[2], x[3]), pre_target, px, py,
                                        g.target_x, g.target_y, g.target_z, steering[0],
                                        steering[1], coefficients.duration, target_params,
                                        options)
    for i in range(4):
        out[i] = res[i]
    res = window_residual_paper_literal((x[4], x[5], x[6], x[7]), pre_pursuer, ppx, ppy,
                                        g.pursuer_x, g.pursuer_y, g.pursuer_z, steering[2],
                                        steering[3], coefficients.duration, pursuer_params,
                                        options)
    for i in range(4):
        out[4 + i] = res[i]
    post_normal, post_tangential = contact_relative_velocity(
        (x[0], x[1], x[2], x[3]), (x[4], x[5], x[6], x[7]), g, g.theta2, 0.0, 0.0)
    pre_normal, _ = contact_relative_velocity(motion_of(pre_target), motion_of(pre_pursuer), g,
                                              g.theta2, 0.0, 0.0)
    _contact_rows(out, x, g, coefficients, target_params, post_normal, post_tangential,
                  pre_normal, friction_sign, closure)
    return out


@inline_jit
def _contact_rows(out, x, geometry, coefficients, target_params, post_normal,
                  post_tangential, pre_normal, friction_sign, closure):
    """Rows 8-11 of Eq. 14 into out: Eq. 13 (P = -R(theta_2) P'), Eq. 11
    ((V1n - V2n) = -e (v1n - v2n), from the normal velocities [m/s] before and after) and
    Eq. 12 (Pt = s mu Pn), or the closure's rows."""
    g = geometry
    ct = cos(g.theta2)
    st = sin(g.theta2)
    cg = cos(g.gamma)
    sg = sin(g.gamma)
    px, py, ppx, ppy = x[8], x[9], x[10], x[11]
    mass = target_params.mass_rolling + target_params.mass_nonrolling
    out[8] = (px + ct * ppx - st * ppy) / mass
    out[9] = (py + st * ppx + ct * ppy) / mass
    out[10] = post_normal + coefficients.restitution * pre_normal
    normal = px * cg + py * sg
    tangential = -px * sg + py * cg
    if closure == CLOSE_STICK:
        out[11] = post_tangential
    elif closure == CLOSE_NO_IMPULSE:
        out[10] = normal / mass
        out[11] = tangential / mass
    else:
        out[11] = (tangential - friction_sign * coefficients.tangential_ratio * normal) / mass


@jit
def impact_residual(x, pre_target, pre_pursuer, geometry, coefficients, steering,
                    target_params, pursuer_params, options, friction_sign, closure):
    """The 12 residuals of Eq. 14 of the model ``options.collision_model`` names
    (impact_residual_consistent or impact_residual_paper_literal). solve_impact_ratio picks
    the model's solve once; the one Newton loop reaches that model's residual through here
    (numba cannot cache a loop handed its residual as a function, docs/design.md)."""
    if options.collision_model == PAPER_LITERAL:
        return impact_residual_paper_literal(x, pre_target, pre_pursuer, geometry, coefficients,
                                             steering, target_params, pursuer_params, options,
                                             friction_sign, closure)
    return impact_residual_consistent(x, pre_target, pre_pursuer, geometry, coefficients,
                                      steering, target_params, pursuer_params, options,
                                      friction_sign, closure)


def solve_linear(a, b):
    """x with a x = b, by LAPACK's dgesv (LU with partial pivoting) from scipy's LAPACK, the
    one numba's np.linalg.solve calls: the same bits interpreted and compiled (numpy's solve
    links another LAPACK and differs in the last bits; core.interpret)."""
    from scipy.linalg import lapack

    _, _, x, info = lapack.dgesv(a, b)
    if info > 0:
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")
    return x


@overload(solve_linear, jit_options=OVERLOAD_OPTIONS)
def _solve_linear_compiled(a, b):
    """solve_linear in compiled code: numba's np.linalg.solve (scipy's LAPACK dgesv)."""
    return lambda a, b: np.linalg.solve(a, b)


@jit
def _newton(x, args):
    """Damped Newton iteration on ``impact_residual(x, *args)``; returns (x, iterations,
    largest scaled residual).

    The Jacobian is by central differences; each step is halved until the largest residual
    falls, which keeps the iteration from cycling across the kinks of the saturated tire law.
    """
    jac = np.empty((12, 12))
    f = impact_residual(x, *args)
    norm = np.max(np.abs(f))
    iterations = 0
    while norm >= NEWTON_TOLERANCE and iterations < NEWTON_MAX_ITERATIONS \
            and np.isfinite(norm):
        for j in range(12):
            h = 1e-6 * (1.0 + abs(x[j]))
            keep = x[j]
            x[j] = keep + h
            up = impact_residual(x, *args)
            x[j] = keep - h
            down = impact_residual(x, *args)
            x[j] = keep
            for i in range(12):
                jac[i, j] = (up[i] - down[i]) / (2.0 * h)
        step = solve_linear(jac, f)
        alpha = 1.0
        trial = x - step
        f_trial = impact_residual(trial, *args)
        norm_trial = np.max(np.abs(f_trial))
        for _ in range(30):
            if norm_trial < norm:
                break
            alpha *= 0.5
            trial = x - alpha * step
            f_trial = impact_residual(trial, *args)
            norm_trial = np.max(np.abs(f_trial))
        x = trial
        f = f_trial
        norm = norm_trial
        iterations += 1
    return x, iterations, norm


@jit
def pre_impact_friction_sign(pre_target, pre_pursuer, geometry, target_params, pursuer_params):
    """Sign s of Pt = s mu Pn against the pre-impact sliding of the target's contact point
    relative to the pursuer's (Erratum h); 0 when there is no sliding."""
    lever_1, lever_2 = roll_levers(geometry, target_params, pursuer_params)
    _, sliding = contact_relative_velocity(motion_of(pre_target), motion_of(pre_pursuer),
                                           geometry, geometry.theta2, lever_1, lever_2)
    if sliding > 0.0:
        return -1.0
    if sliding < 0.0:
        return 1.0
    return 0.0


@jit
def _energy_change(x, pre_target, pre_pursuer, target_params, pursuer_params):
    """Kinetic energy after minus before the impulse [J]."""
    before = (kinetic_energy(pre_target.vx, pre_target.vy, pre_target.yaw_rate,
                             pre_target.roll_rate, target_params)
              + kinetic_energy(pre_pursuer.vx, pre_pursuer.vy, pre_pursuer.yaw_rate,
                               pre_pursuer.roll_rate, pursuer_params))
    after = (kinetic_energy(x[0], x[1], x[2], x[3], target_params)
             + kinetic_energy(x[4], x[5], x[6], x[7], pursuer_params))
    return after - before


@jit
def contact_work(x, pre_target, pre_pursuer, geometry, duration, target_params,
                 pursuer_params):
    """Work [J] of the contact impulse on the relative motion of the contact points, as
    Eqs. 11-12 of the CONSISTENT model see it (the energy bound of its solve; PAPER_LITERAL
    has none): the trapezoid rule of the window applied to the contact force's power,

        W_c = Pn (u_n + U_n)/2 + Pt (u_t + U_t)/2,

    with (Pn, Pt) the impulse of x on the target along n and t, and u, U the normal and
    tangential velocity of the target's contact point relative to the pursuer's before and
    after the window (``contact_relative_velocity``, with the roll term; U in the relative
    heading at the end of the window, where Eq. 11 compares them). Since Eq. 11 makes
    U_n = -e u_n, the normal part is Pn u_n (1 - e)/2 <= 0 for Pn >= 0, e <= 1: only a
    friction impulse along the mean sliding makes W_c positive. The tires' and the
    suspension's work over the window are not in it. In the impulsive limit W_c is the pair's
    kinetic energy change exactly (the rigid-body identity dT = P . (u + u')/2).
    """
    g = geometry
    lever_1, lever_2 = roll_levers(g, target_params, pursuer_params)
    theta2_post = g.theta2
    theta2_post += 0.5 * duration * (pre_pursuer.yaw_rate + x[6] - pre_target.yaw_rate - x[2])
    pre_n, pre_t = contact_relative_velocity(motion_of(pre_target), motion_of(pre_pursuer), g,
                                             g.theta2, lever_1, lever_2)
    post_n, post_t = contact_relative_velocity((x[0], x[1], x[2], x[3]),
                                               (x[4], x[5], x[6], x[7]), g, theta2_post,
                                               lever_1, lever_2)
    normal, tangential = _normal_tangential(x, g.gamma)
    return 0.5 * (normal * (pre_n + post_n) + tangential * (pre_t + post_t))


@jit
def _limit_to_no_energy_gain(x, base, sign, ratio, target_params, pursuer_params, measure):
    """The largest impulse ratio <= ``ratio`` whose impulse creates no energy; returns (x,
    iterations, residual, the ratio found >= 0).

    measure: ENERGY_KINETIC (the impulsive limit: the pair's kinetic energy may not rise) or
    ENERGY_CONTACT_WORK (a window: the contact impulse's work ``contact_work`` may not be
    positive; the tires may still add or take energy through the steering). Newton's
    (kinematic) restitution with a friction impulse can create energy in eccentric, oblique
    impacts at high e (Kane & Levinson 1985; Stronge 1990). Brach (J. Appl. Mech. 56, 1989)
    bounds the admissible ratio by the energy loss as well as by mu and mu_0; at ratio 0 the
    impact creates no energy for e <= 1, so bisection finds the bound (if even ratio 0
    creates some, ratio 0 is returned: the run's validity check reports it).
    """
    lo = 0.0
    hi = ratio
    best = x.copy()
    iterations = 0
    found = False
    norm = np.inf
    for _ in range(60):
        if hi - lo < 1e-10:
            break
        mid = 0.5 * (lo + hi)
        trial, more, trial_norm = _newton(best.copy(),
                                          _with_ratio(base, mid) + (sign, CLOSE_RATIO))
        iterations += more
        if _created_energy(trial, base, target_params, pursuer_params, measure) <= 0.0:
            lo = mid
            best = trial
            norm = trial_norm
            found = True
        else:
            hi = mid
    if not found:
        best, more, norm = _newton(best.copy(), _with_ratio(base, 0.0) + (sign, CLOSE_RATIO))
        iterations += more
    return best, iterations, norm, lo


@jit
def _created_energy(x, base, target_params, pursuer_params, measure):
    """The energy [J] the impulse of x creates, by ``measure`` (_limit_to_no_energy_gain)."""
    if measure == ENERGY_KINETIC:
        return _energy_change(x, base[0], base[1], target_params, pursuer_params)
    return contact_work(x, base[0], base[1], base[2], base[3].duration, target_params,
                        pursuer_params)


@jit
def _with_ratio(base, ratio):
    c = base[3]
    return (base[0], base[1], base[2], ImpactCoefficients(c.restitution, ratio, c.duration),
            base[4], base[5], base[6], base[7])


@jit
def _impulsive(base):
    """The same inputs with Delta t = 0."""
    c = base[3]
    return (base[0], base[1], base[2], ImpactCoefficients(c.restitution, c.tangential_ratio,
                                                          0.0),
            base[4], base[5], base[6], base[7])


@jit
def _normal_tangential(x, gamma):
    """(Pn, Pt) [N s] of the impulse on the target in x (Pt along t = n turned +90 deg)."""
    cg = cos(gamma)
    sg = sin(gamma)
    return x[8] * cg + x[9] * sg, -x[8] * sg + x[9] * cg


@jit
def solve_impact(pre_target, pre_pursuer, geometry, coefficients, steering, target_params,
                 pursuer_params, options):
    """Solve the collision model (Eq. 14) with the tangential ratio of ``coefficients`` as a
    friction bound (RATIO_COULOMB, the rule of ``pitsim run``); returns an ImpactResult.
    ``solve_impact_ratio`` gives the other ratio kinds and reports mu_0 and the branch."""
    return solve_impact_ratio(pre_target, pre_pursuer, geometry, coefficients, RATIO_COULOMB,
                              steering, target_params, pursuer_params, options)[0]


@jit
def solve_impact_ratio(pre_target, pre_pursuer, geometry, coefficients, ratio_kind, steering,
                       target_params, pursuer_params, options):
    """Solve the collision model (Eq. 14) by damped Newton iteration; returns (ImpactResult,
    critical ratio mu_0, ratio used, branch).

    Newton starts from the pre-impact states with zero impulse, so its first step is the
    linear solve with A at the pre-impact values. mu_0 = Pt/Pn is the ratio of the impulsive
    (Delta t = 0) solve of the same pre-impact states that stops the sliding at separation
    (Brach's critical ratio; NaN when Delta t > 0 and the ratio is not a percentage of it,
    which it then does not need); Pt is along t = n turned +90 deg, so a positive ratio pushes the
    target along +t. ``coefficients.tangential_ratio`` is read by ``ratio_kind``:

    - RATIO_COULOMB: a friction bound mu >= 0. Delta t > 0 (CONSISTENT): Pt = s mu Pn with s
      against the pre-impact sliding (Erratum h); over a window the frames of both cars turn
      (4 deg in the nominal case), so the sliding at separation is not the Coulomb criterion of
      an instantaneous impact. Delta t = 0: Brach's planar impact model (Brach, Mechanical
      Impact Dynamics, 1991; J. Appl. Mech. 56, 1989), the rigid-body rule of accident
      reconstruction: if |mu_0| <= mu (and Pn > 0) the contact sticks, otherwise it slides
      with |Pt| = mu Pn in the direction of the sticking Pt.
    - RATIO_SIGNED: Pt = mu Pn with mu signed, any finite value.
    - RATIO_PERCENT_CRITICAL: Pt = (mu / 100) mu_0 Pn; 100 sticks in the impulsive limit.
      With Delta t > 0 the same ratio (of mu_0 of the impulsive solve) acts over the window.

    The ratio is then further limited so that the contact creates no energy
    (``_limit_to_no_energy_gain``; branch BRANCH_ENERGY_LIMITED). In the impulsive limit the
    pair's kinetic energy may not rise. Over a window (Delta t > 0) the bounded balance is the
    contact impulse's own work ``contact_work`` W_c <= 0: the pair's kinetic energy change is
    W_c plus the work of the tires (which the steering of the window may make either sign in
    the trapezoid rule) and of the suspension, which are not the contact's to bound. Then,
    over a window, complementarity on the normal impulse (Pn >= 0, and Pn = 0 where the
    post-impact normal velocity exceeds -e v_n): if the solve needs Pn < 0 the tires alone
    part the cars faster than restitution asks, so there is no contact impulse, Pn = Pt = 0
    (CLOSE_NO_IMPULSE; branch BRANCH_SEPARATING, ratio used 0). PAPER_LITERAL keeps the
    printed Pt = mu Pn (RATIO_COULOMB and RATIO_SIGNED alike) with neither bound.
    Converged when the largest scaled residual is below NEWTON_TOLERANCE.

    The model is picked here, once: ``_solve_paper_literal`` or ``_solve_consistent``.
    """
    x0 = np.zeros(12)
    x0[0], x0[1], x0[2], x0[3] = motion_of(pre_target)
    x0[4], x0[5], x0[6], x0[7] = motion_of(pre_pursuer)
    base = (pre_target, pre_pursuer, geometry, coefficients, steering, target_params,
            pursuer_params, options)
    if options.collision_model == PAPER_LITERAL:
        return _solve_paper_literal(x0, base)
    return _solve_consistent(x0, base, ratio_kind)


@inline_jit
def _solve_paper_literal(x0, base):
    """solve_impact_ratio of PAPER_LITERAL: Eq. 14 as printed with Pt = mu Pn, from the
    unknowns x0 (the pre-impact states, no impulse); base: the solve's inputs (as
    ``impact_residual`` takes them, up to the options)."""
    value = base[3].tangential_ratio
    x, iterations, norm = _newton(x0, (*base, 1.0, CLOSE_RATIO))
    return _result(x, iterations, norm), np.nan, value, BRANCH_SLIDING


@inline_jit
def _solve_consistent(x0, base, ratio_kind):
    """solve_impact_ratio of the CONSISTENT model (Brach's rule in the impulsive limit, the
    window's friction against the sliding, the energy bounds, complementarity), from the
    unknowns x0; base: as ``_solve_paper_literal``."""
    pre_target, pre_pursuer, geometry, coefficients, _, target_params, pursuer_params, _ = base
    value = coefficients.tangential_ratio
    critical = np.nan
    iterations = 0
    if coefficients.duration == 0.0 or ratio_kind == RATIO_PERCENT_CRITICAL:
        x, iterations, norm = _newton(x0.copy(), (*_impulsive(base), 0.0, CLOSE_STICK))
        normal, tangential = _normal_tangential(x, geometry.gamma)
        critical = tangential / normal
    ratio = 0.01 * value * critical if ratio_kind == RATIO_PERCENT_CRITICAL else value
    if coefficients.duration > 0.0:
        sign = 1.0
        if ratio_kind == RATIO_COULOMB:
            sign = pre_impact_friction_sign(pre_target, pre_pursuer, geometry, target_params,
                                            pursuer_params)
        if ratio < 0.0:
            sign = -sign
        ratio = abs(ratio)
        x, more, norm = _newton(x0.copy(), (*_with_ratio(base, ratio), sign, CLOSE_RATIO))
        iterations += more
        branch = BRANCH_SLIDING
        if _normal_tangential(x, geometry.gamma)[0] >= 0.0 and contact_work(
                x, pre_target, pre_pursuer, geometry, coefficients.duration, target_params,
                pursuer_params) > 0.0:
            x, more, norm, ratio = _limit_to_no_energy_gain(
                x, base, sign, ratio, target_params, pursuer_params, ENERGY_CONTACT_WORK)
            iterations += more
            branch = BRANCH_ENERGY_LIMITED
        if _normal_tangential(x, geometry.gamma)[0] < 0.0:
            x, more, norm = _newton(x0, (*base, 0.0, CLOSE_NO_IMPULSE))
            iterations += more
            return _result(x, iterations, norm), critical, 0.0, BRANCH_SEPARATING
        return _result(x, iterations, norm), critical, sign * ratio, branch
    branch = BRANCH_STICKING
    if ratio_kind == RATIO_COULOMB:
        sign = 1.0 if tangential > 0.0 else -1.0  # the direction that stops the sliding
        if normal <= 0.0 or abs(tangential) > value * normal:
            x, more, norm = _newton(x, (*base, sign, CLOSE_RATIO))  # sliding: |Pt| = mu Pn
            iterations += more
            ratio = sign * value
            branch = BRANCH_SLIDING
        else:
            ratio = critical
    elif not (ratio_kind == RATIO_PERCENT_CRITICAL and value == 100.0):
        x, more, norm = _newton(x, (*_with_ratio(base, ratio), 1.0, CLOSE_RATIO))
        iterations += more
        branch = BRANCH_SLIDING
    if _energy_change(x, pre_target, pre_pursuer, target_params, pursuer_params) > 0.0:
        sign = 1.0 if ratio > 0.0 else -1.0
        x, more, norm, lowered = _limit_to_no_energy_gain(x, base, sign, abs(ratio),
                                                          target_params, pursuer_params,
                                                          ENERGY_KINETIC)
        iterations += more
        ratio = sign * lowered
        branch = BRANCH_ENERGY_LIMITED
    return _result(x, iterations, norm), critical, ratio, branch


@jit
def _result(x, iterations, norm):
    return ImpactResult(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10],
                        x[11], iterations, norm, norm < NEWTON_TOLERANCE)


class PlanarBody(NamedTuple):
    """A rigid body in the plane for the impulsive limit, everything in one frame (SI).

    A fixed barrier has inverse_mass = inverse_yaw_inertia = 0 and no velocity.
    """

    inverse_mass: float  # 1/M [1/kg]
    inverse_yaw_inertia: float  # 1/I_zz [1/(kg m^2)]
    point_x: float  # contact point from the CG [m]
    point_y: float
    vx: float  # velocity of the CG [m/s]
    vy: float
    yaw_rate: float  # [rad/s]


class PlanarImpact(NamedTuple):
    """Result of ``planar_impact``: the impulse on body 1 and how its ratio was chosen."""

    normal_impulse: float  # Pn [N s] along n (from body 2 into body 1)
    tangential_impulse: float  # Pt [N s] along t = n turned +90 deg
    critical_ratio: float  # mu_0 = Pt/Pn that stops the sliding at separation [-]
    ratio: float  # Pt/Pn used [-]
    branch: int  # BRANCH_STICKING, BRANCH_SLIDING or BRANCH_ENERGY_LIMITED
    closing_speed: float  # normal velocity of point 1 relative to point 2 before, < 0 [m/s]
    status: int  # PLANAR_OK, PLANAR_SEPARATING or PLANAR_NO_NORMAL_IMPULSE


@jit
def planar_impact(body_1, body_2, gamma, restitution, ratio_kind, value):
    """Brach's planar impact model for two rigid bodies (Brach, Mechanical Impact Dynamics,
    1991, ch. 4; Brach & Brach, Vehicle Accident Analysis and Reconstruction Methods, 2011).

    n = (cos gamma, sin gamma) points from body 2 into body 1, t = (-sin gamma, cos gamma).
    The impulse P = Pn n + Pt t on body 1 (-P on body 2) changes the relative velocity of the
    contact points u = (u_n, u_t) by K P, K = [[A, -C], [-C, B]] with
    A = sum 1/M + r_t^2/I, B = sum 1/M + r_n^2/I, C = sum r_n r_t/I. Restitution gives
    u_n' = -e u_n; the critical ratio mu_0 solves u_t' = 0 as well; a ratio mu gives
    Pn = -(1 + e) u_n / (A - mu C), Pt = mu Pn. The ratio (kind as in solve_impact_ratio) is
    then lowered if needed so that the energy change dT = P.u + P^T K P / 2 is not positive:
    dT (A - mu C)^2 / k = q(mu) = a2 mu^2 + a1 mu + a0, k = -(1 + e) u_n, with
    a0 = A u_n (1 - e)/2 <= 0, so the bound is the root of q between 0 and mu.
    """
    cg = cos(gamma)
    sg = sin(gamma)
    ux = (body_1.vx - body_1.yaw_rate * body_1.point_y
          - body_2.vx + body_2.yaw_rate * body_2.point_y)
    uy = (body_1.vy + body_1.yaw_rate * body_1.point_x
          - body_2.vy - body_2.yaw_rate * body_2.point_x)
    un = ux * cg + uy * sg
    ut = -ux * sg + uy * cg
    a1, b1, c1 = _compliance(body_1, cg, sg)
    a2_, b2, c2 = _compliance(body_2, cg, sg)
    a = a1 + a2_
    b = b1 + b2
    c = c1 + c2
    k = -(1.0 + restitution) * un
    # sticking: A Pn - C Pt = k, -C Pn + B Pt = -u_t
    det = a * b - c * c
    pn_stick = (b * k - c * ut) / det
    pt_stick = (c * k - a * ut) / det
    critical = pt_stick / pn_stick
    if un >= 0.0:
        return PlanarImpact(0.0, 0.0, critical, 0.0, BRANCH_SLIDING, un, PLANAR_SEPARATING)
    branch = BRANCH_SLIDING
    if ratio_kind == RATIO_COULOMB:
        if pn_stick > 0.0 and abs(pt_stick) <= value * pn_stick:
            ratio = critical
            branch = BRANCH_STICKING
        else:
            ratio = value if pt_stick > 0.0 else -value
    elif ratio_kind == RATIO_SIGNED:
        ratio = value
    else:
        ratio = 0.01 * value * critical
        if value == 100.0:
            branch = BRANCH_STICKING
    a2 = 0.5 * k * b - c * ut
    a1 = a * ut - c * un - k * c
    a0 = a * (un + 0.5 * k)
    if a2 * ratio * ratio + a1 * ratio + a0 > 0.0:  # the ratio would create energy
        ratio = _energy_bound(a2, a1, a0, ratio)
        branch = BRANCH_ENERGY_LIMITED
    if a - ratio * c <= 0.0:
        return PlanarImpact(0.0, 0.0, critical, ratio, branch, un, PLANAR_NO_NORMAL_IMPULSE)
    if branch == BRANCH_STICKING:
        return PlanarImpact(pn_stick, pt_stick, critical, critical, branch, un, PLANAR_OK)
    pn = k / (a - ratio * c)
    return PlanarImpact(pn, ratio * pn, critical, ratio, branch, un, PLANAR_OK)


@jit
def _compliance(body, cg, sg):
    """One body's terms of K: (1/M + r_t^2/I, 1/M + r_n^2/I, r_n r_t/I)."""
    rn = body.point_x * cg + body.point_y * sg
    rt = -body.point_x * sg + body.point_y * cg
    return (body.inverse_mass + rt * rt * body.inverse_yaw_inertia,
            body.inverse_mass + rn * rn * body.inverse_yaw_inertia,
            rn * rt * body.inverse_yaw_inertia)


@jit
def _energy_bound(a2, a1, a0, ratio):
    """The root of a2 m^2 + a1 m + a0 between 0 and ratio farthest from 0 (q(0) <= 0 <
    q(ratio)): the admissible ratio of largest magnitude in the direction of ``ratio``."""
    if a2 == 0.0:
        return -a0 / a1
    disc = max(a1 * a1 - 4.0 * a2 * a0, 0.0)
    best = 0.0
    for root in ((-a1 + np.sqrt(disc)) / (2.0 * a2), (-a1 - np.sqrt(disc)) / (2.0 * a2)):
        if 0.0 <= root / ratio <= 1.0 and abs(root) > abs(best):
            best = root
    return best


@jit
def half_sine_force(impulse, duration, time):
    """Contact force [N] implied by an impulse [N s] spread over the window [s].

    F(t) = pi P / (2 dt) sin(pi t / dt) for 0 <= t <= dt (zero outside): a half-sine pulse,
    the usual shape of a light impact, whose integral is P. Its peak is pi P / (2 dt).
    """
    if duration <= 0.0 or time < 0.0 or time > duration:
        return 0.0
    return pi * impulse / (2.0 * duration) * sin(pi * time / duration)


@jit
def compliant_damping_ratio(restitution):
    """Damping ratio zeta [-] of the no-pull linear spring-dashpot with restitution e [-].

    A Kelvin-Voigt contact that releases when its force vanishes (it never pulls) separates
    before the overlap closes; with zeta = sin(beta) its restitution is
    e = exp(-tan(beta) (pi - 2 beta)) (Schwager & Poeschel, Phys. Rev. E 78, 051304, 2008),
    which falls from 1 at zeta = 0 to exp(-2) = 0.135 as zeta -> 1. Solved for beta by
    bisection; e below 0.135 gets the critically damped limit.
    """
    lo = 0.0
    hi = 0.5 * pi - 1e-9
    for _ in range(80):
        beta = 0.5 * (lo + hi)
        if exp(-tan(beta) * (pi - 2.0 * beta)) > restitution:
            lo = beta
        else:
            hi = beta
    return sin(0.5 * (lo + hi))


@jit
def compliant_contact_gains(effective_mass, damping_ratio, duration):
    """Stiffness [N/m] and damping [N s/m] of the no-pull linear spring-dashpot of mass
    effective_mass [kg] and damping ratio [-] whose isolated contact lasts duration [s].

    The force k x + c x' vanishes at omega_d t = pi - 2 beta (zeta = sin beta), so
    omega_n = (pi - 2 beta) / (T cos beta); k = m omega_n^2 and c = 2 zeta m omega_n. With
    eps = pi/2 - beta this is 2 eps / (T sin eps), which tends to 2 / T in the critically
    damped limit zeta = 1 (e <= exp(-2)); the quotient itself is 0/0 there, and gave a
    contact without stiffness (the cars passed through each other, issue 10).
    """
    beta = asin(min(1.0, damping_ratio))
    omega_n = 2.0 / duration
    if 0.5 * pi - beta > 1e-6:
        omega_n = (pi - 2.0 * beta) / (duration * cos(beta))
    return (effective_mass * omega_n * omega_n,
            2.0 * damping_ratio * effective_mass * omega_n)


@jit
def compliant_contact_force(penetration, penetration_rate, tangential_speed, stiffness, damping,
                            tangential_ratio, sliding_speed):
    """Normal and tangential contact force [N] of the compliant re-contact model.

    F_n = max(0, k delta + c d(delta)/dt) for penetration delta > 0 [m] (no pull), and
    F_t = -mu F_n tanh(v_t / v_s): the inter-vehicle friction of Eq. 12 (mu = Pt/Pn) opposing
    the tangential sliding speed v_t [m/s], regularised over sliding_speed v_s [m/s].
    """
    if penetration <= 0.0:
        return 0.0, 0.0
    normal = stiffness * penetration + damping * penetration_rate
    if normal <= 0.0:
        return 0.0, 0.0
    return normal, -tangential_ratio * normal * tanh(tangential_speed / sliding_speed)


@jit
def planar_effective_mass(mass_1, yaw_inertia_1, arm_1, mass_2, yaw_inertia_2, arm_2):
    """Effective mass [kg] of two planar bodies along a contact normal.

    1/m_eff = 1/M1 + (r1 x n)^2/I1 + 1/M2 + (r2 x n)^2/I2, with arm_i = r_i x n [m].
    """
    inverse = (1.0 / mass_1 + arm_1 * arm_1 / yaw_inertia_1 + 1.0 / mass_2
               + arm_2 * arm_2 / yaw_inertia_2)
    return 1.0 / inverse
