"""Control inputs: the pursuer's ramp steering (Eq. 1), input tables over time, the target's
driver, ESC, and the ABS of a braking pursuer."""

from math import atan2, cos, sin, sqrt
from typing import NamedTuple

import numpy as np

from pitsim.core._jit import jit
from pitsim.core.types import GRAVITY
from pitsim.core.vehicle import wheel_loads

__all__ = [
    "ABS_FRICTION_SHARE",
    "BRAKE_PRESSURE_RATE",
    "CHANNELS",
    "N_CHANNELS",
    "PURSUER_BRAKE",
    "PURSUER_STEER",
    "PURSUER_THROTTLE",
    "TARGET_BRAKE",
    "TARGET_STEER",
    "TARGET_THROTTLE",
    "InputTables",
    "abs_pressures",
    "brake_pressure_for",
    "driver_steering",
    "esc_pressure_command",
    "esc_yaw_moment",
    "has_table",
    "no_tables",
    "ramp_steering",
    "rate_limited",
    "reference_yaw_rate",
    "table_array",
    "table_value",
]

# channels of InputTables: what each car's table gives, as a function of time
TARGET_STEER = 0  # steering-wheel angle [rad]
TARGET_BRAKE = 1  # deceleration demand [m/s^2] (brake_pressure_for converts it)
TARGET_THROTTLE = 2  # traction demand as an acceleration [m/s^2] (drive force = M x this)
PURSUER_STEER = 3
PURSUER_BRAKE = 4
PURSUER_THROTTLE = 5
N_CHANNELS = 6
CHANNELS = ("target_steer", "target_brake", "target_throttle", "pursuer_steer",
            "pursuer_brake", "pursuer_throttle")

ABS_FRICTION_SHARE = 0.8  # an ABS holds each braked wheel at this share of mu_R F_z
BRAKE_PRESSURE_RATE = 1e8  # [Pa/s] build-up of the pursuer's full braking (1000 bar/s)


class InputTables(NamedTuple):
    """Piecewise-linear inputs of both cars over time: channel c has count[c] points
    (time[c, :count[c]] [s] ascending, value[c, :count[c]] in the channel's SI unit); a
    channel with no point is absent. Before its first and after its last point a table holds
    its end values (np.interp)."""

    time: np.ndarray  # (N_CHANNELS, m)
    value: np.ndarray  # (N_CHANNELS, m)
    count: np.ndarray  # (N_CHANNELS,) int64


def no_tables() -> InputTables:
    """InputTables with every channel absent."""
    return InputTables(np.zeros((N_CHANNELS, 1)), np.zeros((N_CHANNELS, 1)),
                       np.zeros(N_CHANNELS, dtype=np.int64))


@jit
def table_array(tables):
    """InputTables as one array, row c = (count, times..., values...) of channel c, as wide
    as the longest table needs (one column without any table): what a run passes
    around (one array, so that the integrator's inner loop does not reference count the
    three of InputTables at every access)."""
    width = tables.count.max()  # 0: no table at all, a single column
    out = np.zeros((N_CHANNELS, 1 + 2 * width))
    for c in range(N_CHANNELS):
        n = tables.count[c]
        out[c, 0] = n
        out[c, 1: 1 + n] = tables.time[c, :n]
        out[c, 1 + n: 1 + 2 * n] = tables.value[c, :n]
    return out


@jit
def has_table(tab, channel):
    """Whether channel has a table (tab: table_array)."""
    return tab[channel, 0] > 0.0


@jit
def table_value(tab, channel, time):
    """The value of a table at ``time``, linear between its points; 0 for an absent one
    (tab: table_array)."""
    n = int(tab[channel, 0])
    if n == 0:
        return 0.0
    return np.interp(time, tab[channel, 1: 1 + n], tab[channel, 1 + n: 1 + 2 * n])


@jit
def brake_pressure_for(deceleration, params):
    """Brake pressure [Pa], the same on all four wheels, whose brake forces add up to
    M x deceleration [m/s^2] while no wheel reaches mu_R F_z: 4 wheels, torque = gain x p,
    force = torque / r_w, so p = M a r_w / (2 (gain_front + gain_rear)). A wheel whose force
    would exceed mu_R F_z locks and slides, mu_R F_z against its sliding velocity
    (vehicle.locked_wheels): beyond the friction limit the car decelerates at most at
    mu_R g."""
    if deceleration <= 0.0:
        return 0.0
    mass = params.mass_rolling + params.mass_nonrolling
    return mass * deceleration * params.wheel_radius / (
        2.0 * (params.brake_gain_front + params.brake_gain_rear))


@jit
def abs_pressures(vx, yaw_rate, params, road_friction):
    """Full braking through an ABS: the pressures (FL, FR, RL, RR) [Pa] that hold each wheel's
    brake force at ABS_FRICTION_SHARE mu_R F_z, so that no wheel locks and each keeps
    sqrt(1 - share^2) = 60 % of its friction for side force (the friction ellipse of
    vehicle.combined_slip_axle_forces). The loads are estimated as an ABS does from the
    deceleration share mu_R g and the lateral acceleration vx r (vehicle.wheel_loads)."""
    mass = params.mass_rolling + params.mass_nonrolling
    share = ABS_FRICTION_SHARE
    loads = wheel_loads(mass, params.a, params.b, params.cg_height, params.track_width,
                        -share * road_friction * GRAVITY, vx * yaw_rate)
    out = [0.0, 0.0, 0.0, 0.0]
    for i in range(4):
        gain = params.brake_gain_front if i < 2 else params.brake_gain_rear
        if gain > 0.0:
            out[i] = share * road_friction * loads[i] * params.wheel_radius / gain
    return out[0], out[1], out[2], out[3]


@jit
def ramp_steering(time, steer_start, steering_wheel_rate, steering_ratio, max_steering_wheel_angle):
    """Front road-wheel angle [rad] of the ramp steering input (Eq. 1).

    delta_SW(t) = k_delta (t - steer_start) for t >= steer_start, 0 before, limited to the
    steering lock; the road wheels turn delta_SW / i_SW. time, steer_start [s];
    steering_wheel_rate k_delta [rad/s] (sign = direction); steering_ratio i_SW [-];
    max_steering_wheel_angle [rad].
    """
    if time <= steer_start:
        return 0.0
    wheel = steering_wheel_rate * (time - steer_start)
    if wheel > max_steering_wheel_angle:
        wheel = max_steering_wheel_angle
    elif wheel < -max_steering_wheel_angle:
        wheel = -max_steering_wheel_angle
    return wheel / steering_ratio


@jit
def reference_yaw_rate(vx, steer, params, friction_fraction, road_friction):
    """The yaw rate the driver asks for [rad/s]: the steady state of the linear bicycle model,
    vx delta / (L + K vx^2) with K = M (b/C_f - a/C_r) / L, bounded by
    friction_fraction mu_R g / vx (what the road can give; van Zanten, SAE 2000-01-1633;
    Rajamani, Vehicle Dynamics and Control, 2012, section 8.5)."""
    mass = params.mass_rolling + params.mass_nonrolling
    wheelbase = params.a + params.b
    k = mass * (params.b / params.cornering_front - params.a / params.cornering_rear) / wheelbase
    desired = vx * steer / (wheelbase + k * vx * vx)
    bound = friction_fraction * road_friction * GRAVITY / max(abs(vx), 1e-3)
    return max(-bound, min(bound, desired))


@jit
def esc_yaw_moment(vx, vy, yaw_rate, steer, params, esc, road_friction):
    """Corrective yaw moment [N m] demanded by the ESC.

    -K_r (r - r_ref) beyond a dead-band on the yaw-rate error, plus K_beta (beta - beta_lim)
    beyond the sideslip limit (it turns the nose back towards the velocity); zero below
    ``min_speed`` or when disabled. beta = atan2(vy, vx).
    """
    if not esc.enabled or vx < esc.min_speed:
        return 0.0
    error = yaw_rate - reference_yaw_rate(vx, steer, params, esc.friction_fraction,
                                          road_friction)
    moment = 0.0
    if error > esc.yaw_deadband:
        moment -= esc.yaw_gain * (error - esc.yaw_deadband)
    elif error < -esc.yaw_deadband:
        moment -= esc.yaw_gain * (error + esc.yaw_deadband)
    beta = atan2(vy, vx)
    if beta > esc.sideslip_limit:
        moment += esc.sideslip_gain * (beta - esc.sideslip_limit)
    elif beta < -esc.sideslip_limit:
        moment += esc.sideslip_gain * (beta + esc.sideslip_limit)
    return moment


@jit
def esc_pressure_command(moment, yaw_rate, params, esc):
    """Brake pressures (FL, FR, RL, RR) [Pa] that produce a yaw moment [N m] on one wheel.

    A moment against the present yaw rate (oversteer) brakes the outer front wheel, one along
    it (understeer) the inner rear wheel; the braked side is the one whose brake force turns
    the car the demanded way (left wheels for a counter-clockwise moment). Pressure =
    |M| r_w / (gain T/2), at most max_pressure.
    """
    if moment == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    oversteer = moment * yaw_rate < 0.0
    left = moment > 0.0
    gain = params.brake_gain_front if oversteer else params.brake_gain_rear
    if gain <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    pressure = min(esc.max_pressure,
                   abs(moment) * params.wheel_radius / (gain * 0.5 * params.track_width))
    if oversteer:
        return (pressure, 0.0, 0.0, 0.0) if left else (0.0, pressure, 0.0, 0.0)
    return (0.0, 0.0, pressure, 0.0) if left else (0.0, 0.0, 0.0, pressure)


@jit
def rate_limited(previous, command, rate, dt):
    """previous moved towards command by at most rate * dt."""
    step = rate * dt
    if command > previous + step:
        return previous + step
    if command < previous - step:
        return previous - step
    return command


@jit
def driver_steering(delayed, lane_y, lane_heading, previous_steer, params, driver, dt):
    """Road-wheel angle [rad] of a path-following driver with preview (after MacAdam, IEEE
    SMC-11, 1981; Sharp, Casanova & Symonds, Vehicle Syst. Dyn. 33, 2000).

    From the delayed state (what the driver perceived ``reaction_delay`` ago), the preview point
    L_p = max(speed T_p, L_min) ahead along the heading; steer
    delta = K_y (lane_y - Y_preview) / L_p + K_psi (lane_heading - psi), limited in
    steering-wheel angle and rate (``driver.max_angle``, ``driver.max_rate``).
    """
    if not driver.active:
        return previous_steer
    speed = sqrt(delayed.vx * delayed.vx + delayed.vy * delayed.vy)
    preview = max(speed * driver.preview_time, driver.min_preview)
    heading_error = lane_heading - delayed.heading
    heading_error = atan2(sin(heading_error), cos(heading_error))
    lateral_error = lane_y - (delayed.Y + preview * sin(delayed.heading))
    wheel = params.steering_ratio * (driver.lateral_gain * lateral_error / preview
                                     + driver.heading_gain * heading_error)
    wheel = max(-driver.max_angle, min(driver.max_angle, wheel))
    wheel = rate_limited(previous_steer * params.steering_ratio, wheel, driver.max_rate, dt)
    return wheel / params.steering_ratio


