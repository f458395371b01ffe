"""The paper's measures of a PIT: the yaw-rate index, J (Eqs. 15-16), episodes, spin-out.

The numbers are computed by the compiled core (``pitsim.core.measures``), so that a single
run and a batch of a million give them identically; this module names them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from pitsim.core.measures import SPIN_OUT_HEADING, RunSummary, run_summary, skid_spin_index
from pitsim.core.types import VehicleParams
from pitsim.core.vehicle import steady_state_sideslip_weight

__all__ = ["SPIN_OUT_HEADING", "Metrics", "index_j", "metrics_of", "yaw_weight"]


def yaw_weight(vx: np.ndarray, params: VehicleParams) -> np.ndarray:
    """W(vx) = b - a M vx^2 / (L C_r) [m], the steady-state vy / yaw rate (Eq. 16)."""
    return np.asarray(steady_state_sideslip_weight(np.asarray(vx, dtype=float), params))


def index_j(vy: np.ndarray, yaw_rate: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """J = |vy| + |W yaw_rate| [m/s]: skidding plus weighted spinning (Eq. 15)."""
    return np.asarray(skid_spin_index(np.asarray(vy, dtype=float),
                                      np.asarray(yaw_rate, dtype=float),
                                      np.asarray(weight, dtype=float)))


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
    peak_load_transfer: float  # largest |LTR| of the target: 1 = the wheels of one side lift
    peak_load_transfer_time_s: float
    wheel_lift: bool  # |LTR| reached 1: two-wheel lift, the onset of rollover
    last_contact_time_s: float  # start of the last impulse (n_impulses counts them)

    def as_dict(self) -> dict:
        """Give the metrics as a dict.

        Returns
        -------
        dict
            Every field by name (the unit ends each name).
        """
        return asdict(self)

    @classmethod
    def from_summary(cls, summary: Sequence[float]) -> Metrics:
        """Name a RunSummary of the core.

        Parameters
        ----------
        summary : RunSummary or sequence of float
            The core's summary of one run, or a batch row of its values in field order.

        Returns
        -------
        Metrics
            Counts as int, flags as bool.
        """
        values = [float(v) for v in summary]
        for i in (9, 10):
            values[i] = int(values[i])
        values[12] = bool(values[12])
        values[15] = bool(values[15])
        return cls(*values)


assert len(RunSummary._fields) == len(Metrics.__dataclass_fields__)


def metrics_of(raw, target_params: VehicleParams, load_transfer: np.ndarray) -> Metrics:
    """Metrics of a successful core run (pitsim.core.engine.RunOutput); load_transfer: its
    target's LTR series (pitsim.core.measures.load_transfer_series)."""
    return Metrics.from_summary(run_summary(raw, target_params, load_transfer))
