"""The fast default (integration = "fast", issue 12) against the reference path on 200 varied
cases recorded by tests/speed_reference.py (integration = "fixed"): every metric within 1e-3,
and a batch of the same 200 cases bit for bit the single runs.

The tolerance of a metric, in its SI unit: 1e-3 x |reference| plus a floor far below any
physical meaning (1e-4 rad, rad/s, m/s; 1e-5 m; 1 J, the energy checks' own floor), for the
metrics that are differences or extremes near zero (a heading change of a car that does not
turn, the energy gain of a valid run). The smallest normal impulse (the check that no contact
pulls) is compared at 1e-3 of the run's largest impulse: a grazing recontact of a few hundred
N s, a difference of closing speeds, is where the merged steps' error shows most (case 191:
1.2e-3 of its own value, against 8e-3 for a fixed step of twice the length). Two refinements,
both measured, not assumed:

- where today's path is itself not converged to 1e-3 (its value moves by more when its step
  is halved: a chain of impulsive bounces), the fast path must lie within that path's own
  step error, 2 x |reference - half step| (the events make the convergence first order);
- a peak time is the sample where the peak is reached; when a second peak ties with the
  first to within the tolerance, either time is right, so a peak time that moved must have
  the fast run's own series at the reference time within 1e-3 of the peak.
Counts, flags and the validity bits must be equal.
"""

import json

import numpy as np
import pytest

from pitsim import Scenario, simulate
from pitsim.simulation import simulate_batch
from speed_reference import SPEED_REFERENCE_FILE

REFERENCE = json.loads(SPEED_REFERENCE_FILE.read_text())
RTOL = 1e-3
FLOORS = {"_rad": 1e-4, "_rad_s": 1e-4, "_m_s": 1e-4, "_m": 1e-5, "_J": 1.0,
          "peak_load_transfer": 1e-4}
EXACT = ("n_episodes", "n_impulses", "spin_out", "wheel_lift", "validity")
PEAK_SERIES = {"peak_yaw_rate_time_s": ("peak_yaw_rate_rad_s",
                                        lambda r: np.abs(r.target.yaw_rate)),
               "peak_j_time_s": ("peak_j_m_s", lambda r: r.j),
               "peak_load_transfer_time_s": ("peak_load_transfer",
                                             lambda r: np.abs(r.load_transfer))}


def _floor(name: str) -> float:
    for suffix, floor in FLOORS.items():
        if name.endswith(suffix):
            return floor
    return 0.0


def _tolerance(name: str, case: dict) -> float:
    ref = case["metrics"][name]
    tol = RTOL * abs(ref) + _floor(name)
    if name.endswith("_N_s"):
        tol = RTOL * max(abs(ref), case["impulse_scale_N_s"])
    if "half_step" in case:
        tol = max(tol, 2.0 * abs(ref - case["half_step"][name]))
    return tol


def _peak_tied(result, name: str, ref_time: float) -> bool:
    """The fast run's series at the reference's peak time reaches its own peak to 1e-3."""
    peak_name, series = PEAK_SERIES[name]
    peak = getattr(result.metrics, peak_name)
    at = series(result)[np.argmin(np.abs(result.time - ref_time))]
    return abs(at - peak) <= RTOL * abs(peak)


def test_reference_covers_the_input_space():
    """The recorded set is the one documented: 200 cases, with results, varied."""
    cases = REFERENCE["cases"]
    assert len(cases) == 200 and REFERENCE["integration"] == "fixed"
    ok = [c for c in cases if "metrics" in c]
    assert len(ok) >= 190
    spins = sum(c["metrics"]["spin_out"] for c in ok)
    assert 0.2 * len(ok) < spins < 0.9 * len(ok)  # both outcomes of a PIT are represented
    assert len({c["keys"]["pursuer_after_contact"] for c in cases}) == 5


@pytest.fixture(scope="module")
def fast_runs():
    """(scenario, Result or the exception) of every case on the default (fast) path."""
    runs = []
    for case in REFERENCE["cases"]:
        scenario = Scenario(**case["keys"])
        assert scenario.integration == "fast"  # the default path
        try:
            runs.append((scenario, simulate(scenario)))
        except Exception as exc:  # a case that failed on the reference must fail alike
            runs.append((scenario, exc))
    return runs


def test_fast_default_within_1e3_of_the_reference_path(fast_runs):
    failures = []
    for i, (case, (_, result)) in enumerate(zip(REFERENCE["cases"], fast_runs, strict=True)):
        if isinstance(result, Exception) or "error" in case:
            if not (isinstance(result, Exception) and "error" in case):
                failures.append(f"case {i}: {result!r} against the reference's "
                                f"{case.get('error', 'result')}")
            continue
        got = result.metrics.as_dict()
        for name, ref in case["metrics"].items():
            value = float(got[name])
            if name in EXACT:
                ok = value == ref
            else:
                ok = abs(value - ref) <= _tolerance(name, case)
                if not ok and name in PEAK_SERIES:
                    ok = _peak_tied(result, name, ref)
            if not ok:
                failures.append(f"case {i} {name}: {value!r} against {ref!r}")
    assert not failures, "\n".join(failures)


def test_batch_of_the_200_cases_equals_single_runs(fast_runs):
    """Bit for bit (the core is the same code in a batch and a single run)."""
    batch = simulate_batch([scenario for scenario, _ in fast_runs])
    for i, (_, result) in enumerate(fast_runs):
        assert batch.status[i] == 0, i
        assert batch.metrics(i) == result.metrics, i
