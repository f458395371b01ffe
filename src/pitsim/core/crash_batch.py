"""Many collisions in parallel across cores (``pitsim crash``, and the forward model of a
reconstruction): the same run_crash and run_summary as a single crash, over rows of packed
inputs. A row is the NamedTuples of CRASH_PARTS in order, each field a float (the packing is
defined here only; batch.from_row converts back to the declared types)."""

from math import cos, hypot, sin

import numpy as np
from numba import prange

from pitsim.core._jit import core_njit, jit
from pitsim.core.batch import from_row
from pitsim.core.measures import METRIC_NAMES, load_transfer_series, run_summary
from pitsim.core.run import CONTACT_FIELDS
from pitsim.core.run.crash import CrashParams, ImpactRule, run_crash
from pitsim.core.types import ModelOptions, VehicleParams

__all__ = ["CRASH_LENGTH", "CRASH_MOTION", "CRASH_PARTS", "CRASH_PART_STARTS", "IMPACT_USED",
           "first_episode_delta_v", "pack_crash", "run_crash_batch", "unpack_crash"]

CRASH_PARTS = (CrashParams, ImpactRule, VehicleParams, VehicleParams, ModelOptions)
CRASH_LENGTH = sum(len(p._fields) for p in CRASH_PARTS)
CRASH_PART_STARTS = tuple(int(o) for o in np.cumsum([0] + [len(p._fields) for p in CRASH_PARTS]))
# what the rule chose for each case (run_crash_batch's third array), in this order
IMPACT_USED = ("restitution", "tangential_ratio", "critical_ratio", "contact_shift_s")
# each car's motion over the crash (run_crash_batch's fourth array), in this order: |Delta V|
# over the first contact episode (first_episode_delta_v) and the heading change from first
# contact to rest (or the end), not wrapped
CRASH_MOTION = ("v1_dv_m_s", "v2_dv_m_s", "v1_heading_change_rad", "v2_heading_change_rad")
_EPISODE = CONTACT_FIELDS.index("episode")
_START = CONTACT_FIELDS.index("time")
_LENGTH = CONTACT_FIELDS.index("duration")


@jit
def first_episode_delta_v(time, states, contacts, n_samples, n_contacts):
    """|Change of a car's CG velocity| [m/s], ground frame, over the first contact episode:
    from the first sample (first contact) to the first sample at or after the end of the
    episode's last contact (the collision window and the compliant contacts that follow
    before the cars separate). A measure of the run (the crash tests' Delta V), not an
    equation of the paper; states are VehicleState rows (X, Y, heading, vx, vy, ...)."""
    end = -np.inf
    for j in range(n_contacts):
        if contacts[j, _EPISODE] == 0.0:
            end = max(end, contacts[j, _START] + contacts[j, _LENGTH])
    k = min(int(np.searchsorted(time[:n_samples], end - 1e-9)), n_samples - 1)
    dvx = (cos(states[k, 2]) * states[k, 3] - sin(states[k, 2]) * states[k, 4]
           - (cos(states[0, 2]) * states[0, 3] - sin(states[0, 2]) * states[0, 4]))
    dvy = (sin(states[k, 2]) * states[k, 3] + cos(states[k, 2]) * states[k, 4]
           - (sin(states[0, 2]) * states[0, 3] + cos(states[0, 2]) * states[0, 4]))
    return hypot(dvx, dvy)


def pack_crash(crash, rule, target, pursuer, options) -> np.ndarray:
    """One collision's core inputs as a float row (CRASH_PARTS in order)."""
    row = np.concatenate([np.asarray(part, dtype=np.float64)
                          for part in (crash, rule, target, pursuer, options)])
    assert len(row) == CRASH_LENGTH
    return row


@core_njit()
def unpack_crash(r):
    """The core inputs of a packed crash row, with the types of a single crash."""
    return (from_row(CrashParams, r, CRASH_PART_STARTS[0]),
            from_row(ImpactRule, r, CRASH_PART_STARTS[1]),
            from_row(VehicleParams, r, CRASH_PART_STARTS[2]),
            from_row(VehicleParams, r, CRASH_PART_STARTS[3]),
            from_row(ModelOptions, r, CRASH_PART_STARTS[4]))


@core_njit(parallel=True)
def run_crash_batch(rows):
    """Run every packed collision; returns (status (n,), summaries (n, len(METRIC_NAMES)): a
    RunSummary per row, the first contact's row of the contact table (n, len(CONTACT_FIELDS)),
    what the impact rule chose (n, len(IMPACT_USED)), each car's motion (n,
    len(CRASH_MOTION))); NaN where nothing was computed."""
    n = rows.shape[0]
    status = np.zeros(n, dtype=np.int64)
    summaries = np.full((n, len(METRIC_NAMES)), np.nan)
    impacts = np.full((n, len(CONTACT_FIELDS)), np.nan)
    used = np.full((n, len(IMPACT_USED)), np.nan)
    motion = np.full((n, len(CRASH_MOTION)), np.nan)
    for i in prange(n):
        crash, rule, target, pursuer, options = unpack_crash(rows[i])
        raw, coefficients, critical, shift = run_crash(crash, rule, target, pursuer, options)
        status[i] = raw.status
        used[i, 0] = coefficients.restitution
        used[i, 1] = coefficients.tangential_ratio
        used[i, 2] = critical
        used[i, 3] = shift
        if raw.n_contacts > 0:
            for j in range(len(CONTACT_FIELDS)):
                impacts[i, j] = raw.contacts[0, j]
        if raw.status == 0:
            s = run_summary(raw, target, pursuer, load_transfer_series(raw, target, options))
            for j in range(len(METRIC_NAMES)):
                summaries[i, j] = s[j]
            m = raw.n_samples
            motion[i, 0] = first_episode_delta_v(raw.time, raw.target, raw.contacts, m,
                                                 raw.n_contacts)
            motion[i, 1] = first_episode_delta_v(raw.time, raw.pursuer, raw.contacts, m,
                                                 raw.n_contacts)
            motion[i, 2] = s.target_rest_heading_rad - raw.target[0, 2]
            motion[i, 3] = s.pursuer_rest_heading_rad - raw.pursuer[0, 2]
    return status, summaries, impacts, used, motion
