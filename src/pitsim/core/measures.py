"""Measures of a run computed in the core, so that a single run and a batch share them."""

from typing import NamedTuple

import numpy as np

from pitsim.core._jit import jit
from pitsim.core.engine import COL_DURATION, COL_EPISODE, COL_TARGET_POST_YAW_RATE, COL_TIME
from pitsim.core.vehicle import steady_state_sideslip_weight

SPIN_OUT_HEADING = np.pi / 2  # [rad], heading change beyond which the target has spun out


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


@jit
def run_summary(raw, target_params):
    """RunSummary of a RunOutput (pitsim.core.engine) whose status is OK."""
    n = raw.n_samples
    contacts = raw.contacts
    peak_yaw = 0.0
    peak_yaw_time = raw.time[0]
    peak_j = 0.0
    peak_j_time = raw.time[0]
    max_heading = 0.0
    min_gap = np.inf
    heading_0 = raw.target[0, 2]
    for k in range(n):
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
    episodes = 0.0
    for i in range(raw.n_contacts):
        last_end = max(last_end, contacts[i, COL_TIME] + contacts[i, COL_DURATION])
        episodes = max(episodes, contacts[i, COL_EPISODE] + 1.0)
    return RunSummary(contacts[0, COL_TARGET_POST_YAW_RATE], peak_yaw, peak_yaw_time,
                      raw.target[n - 1, 2] - heading_0, max_heading, peak_j, peak_j_time,
                      raw.first_contact_time, last_end, episodes, float(raw.n_contacts),
                      max(0.0, -min_gap), 1.0 if max_heading > SPIN_OUT_HEADING else 0.0)
