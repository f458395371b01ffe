"""The paper's measures of a PIT: the yaw-rate index, J (Eqs. 15-16), episodes, spin-out."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pitsim.core.types import VehicleParams
from pitsim.core.vehicle import steady_state_sideslip_weight

SPIN_OUT_HEADING = np.pi / 2  # [rad], heading change beyond which the target has spun out


def yaw_weight(vx: np.ndarray, params: VehicleParams) -> np.ndarray:
    """W(vx) = b - a M vx^2 / (L C_r) [m], the steady-state vy / yaw rate (Eq. 16)."""
    return np.asarray(steady_state_sideslip_weight(np.asarray(vx, dtype=float), params))


def index_j(vy: np.ndarray, yaw_rate: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """J = |vy| + |W yaw_rate| [m/s]: skidding plus weighted spinning (Eq. 15)."""
    return np.abs(vy) + np.abs(weight * yaw_rate)


@dataclass(frozen=True)
class Metrics:
    """What one run shows about the PIT (SI units; the unit is in each name)."""

    yaw_rate_index_rad_s: float  # target Omega_1z straight out of the first collision solve
    peak_yaw_rate_rad_s: float  # largest |target yaw rate| of the run
    peak_yaw_rate_time_s: float
    heading_change_rad: float  # target heading at the end minus at the start (signed)
    max_heading_change_rad: float  # largest |heading change| during the run
    peak_j_m_s: float  # largest J of the run (Eq. 15)
    peak_j_time_s: float
    first_contact_time_s: float
    last_contact_end_s: float
    n_episodes: int  # contacts separated by a true separation
    n_impulses: int
    max_overlap_m: float  # deepest interpenetration of the outlines
    spin_out: bool  # |heading change| beyond 90 deg

    def as_dict(self) -> dict:
        return asdict(self)


def compute_metrics(time, target_heading, target_yaw_rate, j, gap, contacts,
                    first_contact_time) -> Metrics:
    """Metrics of one run from its time series and its contact list (pitsim.simulate)."""
    heading = target_heading - target_heading[0]
    i_yaw = int(np.argmax(np.abs(target_yaw_rate)))
    i_j = int(np.argmax(j))
    ends = [c.time + c.duration for c in contacts]
    max_heading = float(np.max(np.abs(heading)))
    return Metrics(
        yaw_rate_index_rad_s=float(contacts[0].target_post_yaw_rate),
        peak_yaw_rate_rad_s=float(abs(target_yaw_rate[i_yaw])),
        peak_yaw_rate_time_s=float(time[i_yaw]),
        heading_change_rad=float(heading[-1]),
        max_heading_change_rad=max_heading,
        peak_j_m_s=float(j[i_j]),
        peak_j_time_s=float(time[i_j]),
        first_contact_time_s=float(first_contact_time),
        last_contact_end_s=float(max(ends)),
        n_episodes=len({c.episode for c in contacts}),
        n_impulses=len(contacts),
        max_overlap_m=float(max(0.0, -np.min(gap))),
        spin_out=bool(max_heading > SPIN_OUT_HEADING),
    )
