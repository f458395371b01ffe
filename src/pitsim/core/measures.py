"""Measures of a run computed in the core, so that a single run and a batch share them."""

from typing import NamedTuple

import numpy as np

from pitsim.core._jit import jit
from pitsim.core.engine import COL_DURATION, COL_EPISODE, COL_TARGET_POST_YAW_RATE, COL_TIME
from pitsim.core.types import VehicleState
from pitsim.core.vehicle import load_transfer_ratio, steady_state_sideslip_weight, tire_forces

SPIN_OUT_HEADING = np.pi / 2  # [rad], heading change beyond which the target has spun out
WHEEL_LIFT_LTR = 1.0  # |LTR| at which the wheels of one side carry no load


@jit
def skid_spin_index(vy, yaw_rate, weight):
    """J = |vy| + |W yaw_rate| [m/s]: skidding plus weighted spinning (Eq. 15).

    vy [m/s], yaw_rate [rad/s], weight W [m] (Eq. 16); scalars or arrays."""
    return np.abs(vy) + np.abs(weight * yaw_rate)


class RunSummary(NamedTuple):
    """The metrics of one run (SI); pitsim.metrics.Metrics names them for people."""

    yaw_rate_index: float  # target Omega_1z out of the first collision solve [rad/s]
    peak_yaw_rate: float  # [rad/s]
    peak_yaw_rate_time: float  # [s]
    heading_change: float  # end minus start [rad]
    max_heading_change: float  # [rad]
    peak_j: float  # [m/s]
    peak_j_time: float  # [s]
    first_contact_time: float  # [s]
    last_contact_end: float  # [s]
    n_episodes: float
    n_impulses: float
    max_overlap: float  # [m]
    spin_out: float  # 1.0 or 0.0
    peak_load_transfer: float  # largest |LTR| of the target [-]
    peak_load_transfer_time: float  # [s]
    wheel_lift: float  # 1.0 when |LTR| reached 1 (two-wheel lift), else 0.0
    last_contact_time: float  # start of the last impulse [s]


@jit
def target_load_transfer(raw, k, target_params, options):
    """The target's LTR at sample k of a RunOutput, from its recorded state, steering, brake
    pressures and traction (the tire forces of Eqs. 4-5 and the roll state of Eq. 6)."""
    row = raw.target[k]
    state = VehicleState(row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7])
    pressures = (raw.brake_pressure[k, 0], raw.brake_pressure[k, 1], raw.brake_pressure[k, 2],
                 raw.brake_pressure[k, 3])
    front, rear, _, _ = tire_forces(state, raw.target_steer[k], pressures, raw.drive_force[k],
                                    target_params, options.road_friction, options.slip_model)
    return load_transfer_ratio(row[7], row[6], front + rear, target_params)


@jit
def load_transfer_series(raw, target_params, options):
    """The target's LTR at every sample of a RunOutput [-]."""
    out = np.empty(raw.n_samples)
    for k in range(raw.n_samples):
        out[k] = target_load_transfer(raw, k, target_params, options)
    return out


@jit
def run_summary(raw, target_params, load_transfer):
    """RunSummary of a RunOutput (pitsim.core.engine) whose status is OK; load_transfer: its
    ``load_transfer_series``."""
    n = raw.n_samples
    contacts = raw.contacts
    peak_yaw = 0.0
    peak_yaw_time = raw.time[0]
    peak_j = 0.0
    peak_j_time = raw.time[0]
    max_heading = 0.0
    min_gap = np.inf
    peak_ltr = 0.0
    peak_ltr_time = raw.time[0]
    heading_0 = raw.target[0, 2]
    for k in range(n):
        ltr = abs(load_transfer[k])
        if ltr > peak_ltr:
            peak_ltr = ltr
            peak_ltr_time = raw.time[k]
        r = raw.target[k, 5]
        if abs(r) > peak_yaw:
            peak_yaw = abs(r)
            peak_yaw_time = raw.time[k]
        j = skid_spin_index(raw.target[k, 4], r,
                            steady_state_sideslip_weight(raw.target[k, 3], target_params))
        if j > peak_j:
            peak_j = j
            peak_j_time = raw.time[k]
        heading = abs(raw.target[k, 2] - heading_0)
        if heading > max_heading:
            max_heading = heading
        if raw.gap[k] < min_gap:
            min_gap = raw.gap[k]
    last_end = 0.0
    last_start = 0.0
    episodes = 0.0
    for i in range(raw.n_contacts):
        last_end = max(last_end, contacts[i, COL_TIME] + contacts[i, COL_DURATION])
        last_start = max(last_start, contacts[i, COL_TIME])
        episodes = max(episodes, contacts[i, COL_EPISODE] + 1.0)
    return RunSummary(contacts[0, COL_TARGET_POST_YAW_RATE], peak_yaw, peak_yaw_time,
                      raw.target[n - 1, 2] - heading_0, max_heading, peak_j, peak_j_time,
                      raw.first_contact_time, last_end, episodes, float(raw.n_contacts),
                      max(0.0, -min_gap), 1.0 if max_heading > SPIN_OUT_HEADING else 0.0,
                      peak_ltr, peak_ltr_time, 1.0 if peak_ltr >= WHEEL_LIFT_LTR else 0.0,
                      last_start)
