"""Existing scenarios give the results recorded before the engine was split into stages and
the scenario features of issue 9 were added (tests/reference_cases.py).

They run with ``integration = "fixed"`` (every RK4 step time_step, the speed-ups of issue 12
off): that path is kept bit for bit, so this test stays exact (1e-12) and guards the path the
accuracy reference of the fast default is recorded on (tests/speed_reference.py). The fast
default is compared against that reference at 1e-3 (tests/test_speed_reference.py)."""

import json

import numpy as np
import pytest

from pitsim import simulate
from reference_cases import CASES, REFERENCE_FILE, fingerprint, scenario_of

AFTER_KEY = "pursuer_after_contact"  # pursuer_steering_after_contact when recorded
REFERENCE = json.loads(REFERENCE_FILE.read_text())


def _close(actual, expected, where):
    # bit-identical up to 1e-12 relative (the recorded values are exact float64 reprs)
    np.testing.assert_allclose(np.asarray(actual, dtype=float),
                               np.asarray(expected, dtype=float), rtol=1e-12, atol=1e-12,
                               err_msg=where)


@pytest.mark.parametrize("explicit_speed", [False, True])
@pytest.mark.parametrize("name", sorted(CASES))
def test_existing_scenarios_are_unchanged(name, explicit_speed):
    """Every recorded result, also with pursuer_speed = speed given explicitly."""
    scenario = scenario_of(name, AFTER_KEY).model_copy(update={"integration": "fixed"})
    if explicit_speed:
        scenario = scenario.model_copy(update={"pursuer_speed": scenario.speed})
    got = fingerprint(simulate(scenario))
    ref = REFERENCE[name]
    assert got["n_samples"] == ref["n_samples"]
    assert got["metrics"].keys() >= ref["metrics"].keys()
    for key, value in ref["metrics"].items():
        _close(got["metrics"][key], value, f"{name}: metric {key}")
    assert len(got["contacts"]) == len(ref["contacts"]), name
    for i, (a, b) in enumerate(zip(got["contacts"], ref["contacts"], strict=True)):
        for key, value in b.items():
            _close(a[key], value, f"{name}: contact {i} {key}")
    for key, value in ref["samples"].items():
        _close(got["samples"][key], value, f"{name}: {key} samples")
        _close(got["sums"][key], ref["sums"][key], f"{name}: {key} sum")
