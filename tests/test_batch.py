"""The batch path: many scenarios in parallel give exactly the single-run results."""

import math

import numpy as np

from pitsim import Scenario, simulate
from pitsim.simulation import simulate_batch


def test_batch_equals_single_runs():
    scenarios = [Scenario(),
                 Scenario(speed="60 mph", lateral_clearance=0.4),
                 Scenario(restitution=0.2, road_friction=0.5, side="left"),
                 Scenario(collision_duration=0.0, steering_rate="120 deg/s"),
                 Scenario(target_esc="on", target_driver="skilled", speed="50 mph"),
                 Scenario(collision_model="paper_literal",
                          pursuer_after_contact="release"),
                 Scenario(max_time_to_contact=0.2)]  # fails: no contact
    batch = simulate_batch(scenarios)
    for i, scenario in enumerate(scenarios[:-1]):
        assert batch.status[i] == 0
        assert batch.metrics(i) == simulate(scenario).metrics  # bit for bit
    assert batch.status[-1] != 0 and "never reached" in batch.error(len(scenarios) - 1)
    assert np.isnan(batch.summaries[-1]).all()
    assert math.isfinite(batch.metrics(0).peak_j_m_s)
