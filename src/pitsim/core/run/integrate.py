"""The classical RK4 of a run: one stage sum shared by the two cars after the first contact,
the bicycle models before it and the open-loop car (rk4_stage, rk4_sum), the continuous
extension of a step (rk4_dense), and the merged steps of ``integration = "fast"``
(merged_step_count, merged_step).

A state is a VehicleState or a tuple of floats; rk4_stage, rk4_sum and rk4_dense give the
state of the same kind, each component by one formula written once (compiled for each kind
of state, without heap allocation). ctx is the run's RunContext; tables the input tables
(control.table_array)."""

import functools
from math import isfinite

import numpy as np
from numba import types
from numba.extending import overload

from pitsim.core._jit import OVERLOAD_OPTIONS, inline_jit, jit
from pitsim.core.run.contact_force import NO_FORCE, outline_gap, relative_speed_bound
from pitsim.core.run.context import STATUS_NOT_FINITE, STATUS_OK
from pitsim.core.run.derivatives import (
    bicycle_state_derivatives,
    pair_derivatives,
    single_derivatives,
)
from pitsim.core.run.inputs import bicycle_inputs, inputs_at
from pitsim.core.run.records import pack_pair, record_states, unpack_pair

__all__ = [
    "COARSE_STIFFNESS",
    "MAX_COARSE_STEP",
    "bicycle_rk4",
    "merged_step",
    "merged_step_count",
    "pair_rk4",
    "pair_stages",
    "rk4_dense",
    "rk4_stage",
    "rk4_sum",
    "single_rk4",
]

MAX_COARSE_STEP = 0.01  # [s], the longest merged RK4 step (merged_step)
COARSE_STIFFNESS = 0.25  # a merged step times the fastest tire rate (_tire_rate) at most [-]


# --- the stage sum, written once for every kind of state ------------------------------------
# Each function below is declared by its arguments, the lines before the sum (setup) and the
# formula of component i; Python runs it as written, compiled code builds the state of the
# same kind from the formula (numba cannot build a tuple in a loop).

_RK4_STAGE = ("s, k, h", "", "s[{i}] + h * k[{i}]")
_RK4_SUM = ("s, k, h", "w = h / 6.0\n    k1, k2, k3, k4 = k",
            "s[{i}] + w * (k1[{i}] + 2.0 * k2[{i}] + 2.0 * k3[{i}] + k4[{i}])")
_RK4_DENSE = ("s, k, h, theta",
              "c1 = h * theta * (1.0 - theta * (1.5 - theta * (2.0 / 3.0)))\n"
              "    c2 = h * theta * theta * (1.0 - theta * (2.0 / 3.0))\n"
              "    c4 = h * theta * theta * (theta * (2.0 / 3.0) - 0.5)\n"
              "    k1, k2, k3, k4 = k",
              "s[{i}] + c1 * k1[{i}] + c2 * (k2[{i}] + k3[{i}]) + c4 * k4[{i}]")


@functools.cache
def _function(declaration, n, cls):
    """The function of a declaration for a state of n components: a ``cls`` (a NamedTuple
    class) or, with cls None, a tuple."""
    arguments, setup, component = declaration
    values = ", ".join(component.format(i=i) for i in range(n))
    build = f"({values},)" if cls is None else f"cls({values})"
    scope = {"cls": cls}
    exec(f"def impl({arguments}):\n    {setup or 'pass'}\n    return {build}\n", scope)  # noqa: S102
    return scope["impl"]


def _python(declaration):
    """The function of a declaration for Python (numba's JIT disabled, or a caller in
    Python)."""
    def run(s, *rest):
        return _function(declaration, len(s), type(s) if hasattr(s, "_fields") else None)(
            s, *rest)
    return run


def _compiled(declaration, s):
    """The compiled implementation of a declaration for the kind of state ``s`` (a numba
    type)."""
    named = isinstance(s, types.BaseNamedTuple)
    return _function(declaration, s.count, s.instance_class if named else None)


rk4_stage = _python(_RK4_STAGE)
rk4_stage.__doc__ = """s + h k: the state a step h [s] along the derivative k from s, where RK4
evaluates its next stage (k1 from s, k2 at rk4_stage(s, k1, h/2), ...)."""
rk4_sum = _python(_RK4_SUM)
rk4_sum.__doc__ = """s + h/6 (k1 + 2 k2 + 2 k3 + k4): one classical RK4 step h [s] from s with
its four stage derivatives k = (k1, k2, k3, k4)."""
rk4_dense = _python(_RK4_DENSE)
rk4_dense.__doc__ = """The state a fraction theta of an RK4 step h after s, from the step's
stages k: the continuous extension of order 3 of the classical RK4 (Hairer, Norsett & Wanner,
Solving ODEs I, 2nd ed., Sec. II.6, Eq. 6.7); theta = 1 is the step itself to round-off."""

# compiled into each caller and cached with it (a function made by exec has no file to cache in)
@overload(rk4_stage, jit_options=OVERLOAD_OPTIONS)
def _rk4_stage_compiled(s, k, h):
    return _compiled(_RK4_STAGE, s)


@overload(rk4_sum, jit_options=OVERLOAD_OPTIONS)
def _rk4_sum_compiled(s, k, h):
    return _compiled(_RK4_SUM, s)


@overload(rk4_dense, jit_options=OVERLOAD_OPTIONS)
def _rk4_dense_compiled(s, k, h, theta):
    return _compiled(_RK4_DENSE, s)


# --- both cars after the first contact ------------------------------------------------------

@jit
def pair_stages(y, h, crushes, inputs, known, ctx):
    """Both cars' states at the start of an RK4 step h [s] from the packed state y and the
    four stage derivatives of each (target a, pursuer b); crushes: the crush for the stage at
    the start, the two in the middle and the one at the end (< 0: no contact force possible
    there); inputs: both cars' inputs (inputs.inputs_at) at the start, middle and end of the
    step (the controllers' outputs held, the tables following time); known: the contact
    force at y if already computed (contact_force.KnownForce)."""
    first, middle_crush, last = crushes
    start, middle, end = inputs
    t0, p0 = unpack_pair(y)
    a1, b1 = pair_derivatives(t0, p0, start, first, known, ctx)
    a2, b2 = pair_derivatives(rk4_stage(t0, a1, 0.5 * h), rk4_stage(p0, b1, 0.5 * h), middle,
                              middle_crush, NO_FORCE, ctx)
    a3, b3 = pair_derivatives(rk4_stage(t0, a2, 0.5 * h), rk4_stage(p0, b2, 0.5 * h), middle,
                              middle_crush, NO_FORCE, ctx)
    a4, b4 = pair_derivatives(rk4_stage(t0, a3, h), rk4_stage(p0, b3, h), end, last, NO_FORCE,
                              ctx)
    return t0, p0, (a1, a2, a3, a4), (b1, b2, b3, b4)


@jit
def pair_rk4(y, h, crush, inputs, known, reach, ctx):
    """One classical RK4 step h [s] of both cars' 4-DOF models with the compliant contact
    from the packed state y (pair_stages; crush [m] < 0: no contact force possible in the
    step); reach: (gap + crush at y [m], 2 x a bound of the closing speed [m/s]): a stage a
    time tau into the step looks for a contact force only if gap + crush <= reach tau + 1e-3
    (the test that post_impact makes for the whole step). Returns the packed state."""
    margin, rate = reach
    half = crush if margin <= rate * 0.5 * h + 1e-3 else -1.0
    t0, p0, a, b = pair_stages(y, h, (crush, half, crush), inputs, known, ctx)
    return pack_pair(rk4_sum(t0, a, h), rk4_sum(p0, b, h))


# --- a car's bicycle model before the first contact -----------------------------------------

@jit
def bicycle_rk4(z, time, h, car, ctx, tables):
    """One classical RK4 step h [s] at ``time`` of a car's bicycle model from the state z
    (array of 6, derivatives.bicycle_state_derivatives); car 0 is the target, 1 the
    pursuer. Returns the new state as an array of 6."""
    params = ctx.target_params if car == 0 else ctx.pursuer_params
    options = ctx.options
    start = bicycle_inputs(time, car, ctx, tables)
    middle = bicycle_inputs(time + 0.5 * h, car, ctx, tables)
    end = bicycle_inputs(time + h, car, ctx, tables)
    s = (z[0], z[1], z[2], z[3], z[4], z[5])
    k1 = bicycle_state_derivatives(s, start, params, options)
    k2 = bicycle_state_derivatives(rk4_stage(s, k1, 0.5 * h), middle, params, options)
    k3 = bicycle_state_derivatives(rk4_stage(s, k2, 0.5 * h), middle, params, options)
    k4 = bicycle_state_derivatives(rk4_stage(s, k3, h), end, params, options)
    new = rk4_sum(s, (k1, k2, k3, k4), h)
    out = np.empty(6)
    for i in range(6):
        out[i] = new[i]
    return out


# --- one car without a second (the open-loop runner) ----------------------------------------

@jit
def single_rk4(state, t, h, steering_time, steering_wheel_angle, params, options, pressures):
    """One classical RK4 step h [s] at time t of one car's 4-DOF model from the VehicleState
    ``state`` (derivatives.single_derivatives)."""
    k1 = single_derivatives(state, t, steering_time, steering_wheel_angle, params, options,
                            pressures)
    k2 = single_derivatives(rk4_stage(state, k1, 0.5 * h), t + 0.5 * h, steering_time,
                            steering_wheel_angle, params, options, pressures)
    k3 = single_derivatives(rk4_stage(state, k2, 0.5 * h), t + 0.5 * h, steering_time,
                            steering_wheel_angle, params, options, pressures)
    k4 = single_derivatives(rk4_stage(state, k3, h), t + h, steering_time,
                            steering_wheel_angle, params, options, pressures)
    return rk4_sum(state, (k1, k2, k3, k4), h)


# --- merged steps (integration = "fast") ----------------------------------------------------

@jit
def merged_step_count(t, t_end, next_control, gap, crush, active, y, k, n_max, ctx):
    """How many steps of time_step the next RK4 step may merge (1: none): at most
    ``coarse_steps`` and MAX_COARSE_STEP, ending by t_end and by the next controller update,
    at most COARSE_STIFFNESS over the fastest tire rate of either car (a slow car's tires
    make its dynamics stiff: RK4's error grows as (step x rate)^4), and only while no
    contact is open and no contact force is possible within it (the gap cannot close at
    twice the bound of the relative speed, contact_force.relative_speed_bound)."""
    m_ = ctx.maneuver
    dt = m_.time_step
    m = min(m_.coarse_steps, int(MAX_COARSE_STEP / dt + 1e-9), n_max - 3 - k)
    if m <= 1 or active:
        return 1
    bound = relative_speed_bound(y, ctx)
    target, pursuer = unpack_pair(y)
    longest = COARSE_STIFFNESS / max(_tire_rate(target.vx, target.vy, ctx.target_params),
                                     _tire_rate(pursuer.vx, pursuer.vy, ctx.pursuer_params))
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
def merged_step(out, k, t, y, m, crush, controls, reached, t_first, ctx, tables):
    """One RK4 step of H = m time_step without contact force (merged_step_count allows it),
    the m samples inside it recorded every time_step from the step's continuous extension
    (rk4_dense), as the fixed-step path records them. Returns (status, k, t, y, gap at the
    end, whether the outlines were apart by separation_distance at a sample). Inlined into
    post_impact: a call would count a reference to each of the record's 13 arrays."""
    dt = ctx.maneuver.time_step
    big = m * dt
    start = inputs_at(t, controls, reached, t_first, ctx, tables)
    middle = inputs_at(t + 0.5 * big, controls, reached, t_first, ctx, tables)
    end = inputs_at(t + big, controls, reached, t_first, ctx, tables)
    t0, p0, a, b = pair_stages(y, big, (-1.0, -1.0, -1.0), (start, middle, end), NO_FORCE,
                               ctx)
    separated = False
    gap = 0.0
    target = t0
    pursuer = p0
    for j in range(1, m + 1):
        theta = j / m
        target = rk4_dense(t0, a, big, theta)
        pursuer = rk4_dense(p0, b, big, theta)
        for i in range(8):
            if not (isfinite(target[i]) and isfinite(pursuer[i])):
                return STATUS_NOT_FINITE, k, t, y, gap, separated
        tj = t + j * dt
        gap, _, _, _, _ = outline_gap(target, pursuer, ctx)
        if gap + crush > ctx.maneuver.separation_distance:
            separated = True
        k += 1
        target_steer, pressures, drive, steer, _, _ = inputs_at(tj, controls, reached, t_first,
                                                                ctx, tables)
        record_states(out, k, tj, target, pursuer, target_steer, steer, gap, 0.0, pressures,
                      drive)
    return STATUS_OK, k, t + big, pack_pair(target, pursuer), gap, separated
