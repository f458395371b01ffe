"""The scenarios whose results are recorded in tests/data/reference_results.json before the
engine was split into stages (issue 9), and the fingerprint of a run compared against them.

Regenerate (only when a change of the physics is intended, and say so in the commit):
    python tests/reference_cases.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

REFERENCE_FILE = Path(__file__).parent / "data" / "reference_results.json"
MPH = 0.44704
_ESC = {"speed": 50 * MPH, "steer_start": 13.45, "duration_after_contact": 6.0,
        "target_driver": "skilled"}
_MILD = {"lateral_clearance": 0.3, "steering_rate": "120 deg/s"}

# name -> scenario keys (with the rename of issue 9 applied to the after-contact key)
CASES = {
    "nominal": {},
    "esc_mild_on": {**_ESC, **_MILD, "target_esc": "on", "after": "release"},
    "esc_mild_off": {**_ESC, **_MILD, "target_esc": "off", "after": "release"},
    "esc_severe_on": {**_ESC, "target_esc": "on", "after": "release"},
    "esc_severe_off": {**_ESC, "target_esc": "off", "after": "release"},
    "rollover_suv_70mph": {"target_vehicle": "suv", "speed": 70 * MPH},
    "drivetrain_rwd_severe": {"speed": 50 * MPH, "after": "release",
                              "duration_after_contact": 5.0, "target_throttle": 2.0,
                              "target_drivetrain": "rwd"},
    "drivetrain_fwd_mild": {"speed": 50 * MPH, "after": "release", **_MILD,
                            "duration_after_contact": 5.0, "target_throttle": 2.0,
                            "target_drivetrain": "fwd"},
    "paper_literal": {"collision_model": "paper_literal", "slip_model": "paper"},
    "impulsive": {"collision_duration": 0.0},
    "left": {"side": "left"},
    "release": {"after": "release"},
    "hold": {"after": "hold"},
    "panic_driver": {"target_driver": "panic", "duration_after_contact": 4.0},
}
N_SAMPLES = 25  # evenly spaced samples of every time series


def scenario_of(name: str, after_key: str):
    from pitsim import Scenario

    keys = dict(CASES[name])
    if "after" in keys:
        keys[after_key] = keys.pop("after")
    return Scenario(**keys)


def fingerprint(result) -> dict:
    """Metrics, every contact row, and samples plus sums of every time series of a Result."""
    n = len(result.time)
    index = np.unique(np.linspace(0, n - 1, N_SAMPLES).astype(int))
    series = {"time": result.time, "gap": result.gap, "contact_force": result.contact_force,
              "load_transfer": result.load_transfer}
    for car in ("target", "pursuer"):
        track = getattr(result, car)
        for name in ("X", "Y", "heading", "vx", "vy", "yaw_rate", "roll_rate", "roll_angle",
                     "steer"):
            series[f"{car}_{name}"] = getattr(track, name)
    for w in range(4):
        series[f"brake_{w}"] = result.brake_pressure[:, w]
    return {
        "n_samples": n,
        "metrics": {k: float(v) for k, v in result.metrics.as_dict().items()
                    if not isinstance(v, str)},
        "contacts": [{k: float(v) for k, v in c.as_dict().items() if not isinstance(v, str)}
                     for c in result.contacts],
        "samples": {k: [float(x) for x in v[index]] for k, v in series.items()},
        "sums": {k: float(np.sum(v)) for k, v in series.items()},
    }


if __name__ == "__main__":
    import sys

    from pitsim import simulate

    after = sys.argv[1] if len(sys.argv) > 1 else "pursuer_after_contact"
    # the path tests/test_reference.py runs (the fast default is checked at 1e-3 elsewhere)
    data = {name: fingerprint(simulate(scenario_of(name, after).model_copy(
        update={"integration": "fixed"}))) for name in CASES}
    REFERENCE_FILE.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {REFERENCE_FILE}")
