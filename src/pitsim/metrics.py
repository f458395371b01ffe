"""The paper's measures of a PIT: the yaw-rate index, J (Eqs. 15-16), episodes, spin-out.

The numbers are computed by the compiled core (``pitsim.core.measures``), so that a single
run and a batch of a million give them identically; this module names them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, make_dataclass

import numpy as np

from pitsim.core import interpret
from pitsim.core.measures import (
    METRIC_FIELDS,
    SPIN_OUT_HEADING,
    VALIDITY_REASONS,
    run_summary,
    skid_spin_index,
)
from pitsim.core.types import VehicleParams
from pitsim.core.vehicle import steady_state_sideslip_weight

__all__ = ["SPIN_OUT_HEADING", "Metrics", "index_j", "invalid_reasons", "metrics_of",
           "validity_record", "yaw_weight"]


def yaw_weight(vx: np.ndarray, params: VehicleParams) -> np.ndarray:
    """W(vx) = b - a M vx^2 / (L C_r) [m], the steady-state vy / yaw rate (Eq. 16)."""
    return np.asarray(interpret.call(steady_state_sideslip_weight,
                                     np.asarray(vx, dtype=float), params))


def index_j(vy: np.ndarray, yaw_rate: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """J = |vy| + |W yaw_rate| [m/s]: skidding plus weighted spinning (Eq. 15)."""
    return np.asarray(interpret.call(skid_spin_index, np.asarray(vy, dtype=float),
                                     np.asarray(yaw_rate, dtype=float),
                                     np.asarray(weight, dtype=float)))


# The fields of Metrics: the core's declaration of the metrics (METRIC_FIELDS: name, unit,
# long name, type), in its order; Metrics adds what a person reads from them.
_MetricFields = make_dataclass("_MetricFields", [(f.name, f.kind) for f in METRIC_FIELDS],
                               frozen=True)
_MetricFields.__module__ = __name__


class Metrics(_MetricFields):
    """What one run shows about the PIT (SI units; the unit is in each name).

    The fields, their units, long names and types are declared once in the core
    (``pitsim.core.measures.METRIC_FIELDS``), in the order of a batch's summary columns;
    ``pitsim.results.metric_attrs`` gives each one's ``units`` and ``long_name``.
    """

    @property
    def valid(self) -> bool:
        """Whether the physics of this run is valid (no reason in ``invalid_reasons``)."""
        return self.validity == 0

    @property
    def invalid_reasons(self) -> str:
        """Why the physics of this run is not valid ('' when it is), e.g.
        'energy_created_at_impact; pulling_impulse'."""
        return invalid_reasons(self.validity)

    def as_dict(self) -> dict:
        """Give the metrics as a dict.

        Returns
        -------
        dict
            Every field by name (the unit ends each name), with ``valid`` and
            ``invalid_reasons`` (text) after ``validity``.
        """
        return {**asdict(self), "valid": self.valid, "invalid_reasons": self.invalid_reasons}

    @classmethod
    def from_summary(cls, summary: Sequence[float]) -> Metrics:
        """Name a RunSummary of the core (or a batch's summary row).

        Parameters
        ----------
        summary : RunSummary or sequence of float
            The core's summary of one run, or a batch row of its values in the order of
            ``METRIC_FIELDS``.

        Returns
        -------
        Metrics
            Counts as int, flags as bool.
        """
        values = {f.name: f.kind(v) if f.kind is not bool else bool(v != 0.0)
                  for f, v in zip(METRIC_FIELDS, summary, strict=True)}
        return cls(**values)


def invalid_reasons(validity: int) -> str:
    """The reasons named by a validity bitmask, '; '-separated ('' for 0)."""
    validity = int(validity)
    return "; ".join(name for bit, name in VALIDITY_REASONS if validity & bit)


def validity_record(metrics: Metrics) -> dict:
    """The validity block of summary.json: the verdict, its reasons and the thresholds."""
    from pitsim.core import measures as m

    return {
        "valid": metrics.valid,
        "reasons": [r for r in metrics.invalid_reasons.split("; ") if r],
        "thresholds": {
            "impact_energy_tolerance": f"{m.ENERGY_TOLERANCE_FRACTION:g} x the pair's kinetic "
                                       f"energy + {m.ENERGY_TOLERANCE_ABS:g} J",
            "pulling_impulse_N_s": -m.PULL_TOLERANCE,
            "crush_limit_m": m.CRUSH_LIMIT,
            "roll_angle_limit_rad": m.ROLL_ANGLE_LIMIT,
            "load_transfer_limit": m.LOAD_TRANSFER_LIMIT,
            "window_turn_limit_rad": m.WINDOW_TURN_LIMIT,
            "window_slide_limit_m": m.WINDOW_SLIDE_LIMIT,
        },
        "see": "README, 'What valid means'",
    }


def metrics_of(raw, target_params: VehicleParams, pursuer_params: VehicleParams,
               load_transfer: np.ndarray) -> Metrics:
    """Metrics of a successful core run (pitsim.core.run.RunOutput); load_transfer: its
    target's LTR series (pitsim.core.measures.load_transfer_series)."""
    return Metrics.from_summary(interpret.call(run_summary, raw, target_params, pursuer_params,
                                               load_transfer))
