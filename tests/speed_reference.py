"""The accuracy reference of the fast default (issue 12): 200 varied cases and their metrics
on the reference path, ``integration = "fixed"`` (every RK4 step is ``time_step``, no merged
steps: the engine as it was before the speed-ups). tests/test_speed_reference.py runs the
same cases on the default (fast) path and requires every metric within 1e-3 of these.

Re-record, one command (after a change of the physics, e.g. a merge that changes
core/vehicle.py or core/impact.py; say so in the commit):

    .venv/bin/python tests/speed_reference.py

It always records with ``integration = "fixed"``, whatever the default is, so the reference
never contains the speed-ups it checks. The 200 cases are a fixed list: ``CASES`` is drawn
from a seeded generator (below), and the file stores each case's keys with its result, so
the test runs exactly the recorded cases. 150 lie in the envelope of a realistic PIT (both
cars 20-60 mph, clearance up to 1.2 m, the paper's steering rates, dry to wet roads), 50 are
spread over the whole accepted input space (5-60 m/s, road friction 0.2-1.5, every pursuer
action, ESC, drivers, throttle, both vehicles, time steps 1-10 ms, the impulsive limit).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

SPEED_REFERENCE_FILE = Path(__file__).parent / "data" / "speed_reference.json"
SEED = 20261216
N_REALISTIC = 150
N_WIDE = 50
MPH = 0.44704


def _realistic(rng: np.random.Generator) -> dict:
    speed = rng.uniform(20, 60) * MPH
    keys = {
        "speed": f"{speed:.6g} m/s",
        "pursuer_speed": f"{speed * rng.uniform(0.97, 1.12):.6g} m/s",
        "lateral_clearance": f"{rng.uniform(0.15, 1.2):.4g} m",
        "steering_rate": f"{rng.uniform(60, 400):.5g} deg/s",
        "restitution": round(float(rng.uniform(0.05, 0.6)), 4),
        "road_friction": round(float(rng.uniform(0.5, 1.0)), 4),
        "tangential_ratio": round(float(rng.uniform(0.0, 0.3)), 4),
        "collision_duration": f"{rng.uniform(0.05, 0.15):.4g} s",
        "target_impact_offset": f"{rng.uniform(0.2, 1.0):.4g} m",
        "pursuer_impact_offset": f"{rng.uniform(0.2, 0.85):.4g} m",
        "side": str(rng.choice(["right", "left"])),
        "pursuer_after_contact": str(rng.choice(["continue", "hold", "release", "brake",
                                                 "evade"])),
        "duration_after_contact": f"{rng.uniform(2.0, 4.0):.4g} s",
    }
    if rng.uniform() < 0.3:
        keys["target_esc"] = "on"
    if rng.uniform() < 0.3:
        keys["target_driver"] = str(rng.choice(["skilled", "panic"]))
    return keys


def _wide(rng: np.random.Generator) -> dict:
    speed = rng.uniform(5, 60)
    keys = {
        "speed": f"{speed:.6g} m/s",
        "pursuer_speed": f"{min(70.0, speed * rng.uniform(0.9, 1.3)):.6g} m/s",
        "lateral_clearance": f"{rng.uniform(0.05, 2.0):.4g} m",
        "steering_rate": f"{rng.uniform(20, 700):.5g} deg/s",
        "steer_start": f"{rng.uniform(0.0, 3.0):.4g} s",
        "restitution": round(float(rng.uniform(0.0, 0.9)), 4),
        "road_friction": round(float(rng.uniform(0.2, 1.5)), 4),
        "tangential_ratio": round(float(rng.uniform(0.0, 0.6)), 4),
        "collision_duration": f"{rng.choice([0.0, rng.uniform(0.01, 0.25)]):.4g} s",
        "target_impact_offset": f"{rng.uniform(0.0, 1.05):.4g} m",
        "pursuer_impact_offset": f"{rng.uniform(0.0, 0.85):.4g} m",
        "impact_height": f"{rng.uniform(-0.3, 0.3):.3g} m",
        "side": str(rng.choice(["right", "left"])),
        "pursuer_after_contact": str(rng.choice(["continue", "hold", "release", "brake",
                                                 "evade"])),
        "target_esc": str(rng.choice(["off", "on"])),
        "target_driver": str(rng.choice(["none", "skilled", "panic"])),
        "target_throttle": f"{rng.choice([0.0, rng.uniform(0.0, 4.0)]):.4g} m/s^2",
        "target_drivetrain": str(rng.choice(["vehicle", "fwd", "rwd", "awd"])),
        "target_vehicle": str(rng.choice(["big_sedan", "suv"])),
        "pursuer_vehicle": str(rng.choice(["big_sedan", "suv"])),
        "time_step": f"{rng.choice([0.001, 0.002, 0.0025, 0.005, 0.01]):g} s",
        "duration_after_contact": f"{rng.uniform(1.0, 6.0):.4g} s",
    }
    if keys["target_vehicle"] == "suv":  # the SUV's rear overhang is 1.10 m, the sedan's 1.05
        keys["target_impact_offset"] = f"{rng.uniform(0.0, 1.1):.4g} m"
    return keys


def _cases() -> list[dict]:
    rng = np.random.default_rng(SEED)
    return [_realistic(rng) for _ in range(N_REALISTIC)] + [_wide(rng) for _ in range(N_WIDE)]


CASES = _cases()


def reference_scenario(keys: dict, integration: str):
    from pitsim import Scenario

    return Scenario(**keys, integration=integration)


def outcome(keys: dict, integration: str, step_factor: float = 1.0) -> dict:
    """{"metrics": {name: float}} of one case on a path (its time_step times step_factor),
    or {"error": the message}."""
    from pitsim import simulate
    from pitsim.simulation import SimulationError

    scenario = reference_scenario(keys, integration)
    if step_factor != 1.0:
        scenario = reference_scenario(
            {**keys, "time_step": f"{scenario.time_step * step_factor!r} s"}, integration)
    try:
        result = simulate(scenario)
    except SimulationError as exc:
        return {"error": str(exc)}
    return {"metrics": {k: float(v) for k, v in result.metrics.as_dict().items()
                        if not isinstance(v, str)},
            # the largest impulse of the run: the scale of its impulse metric
            "impulse_scale_N_s": max(math.hypot(c.impulse_x, c.impulse_y)
                                     for c in result.contacts)}


def record() -> dict:
    """Every case with its reference outcome (integration = "fixed"), and the metrics of the
    same path at half the step ("half_step"): how far today's path itself is converged."""
    cases = []
    for keys in CASES:
        case = {"keys": keys, **outcome(keys, "fixed")}
        half = outcome(keys, "fixed", 0.5)
        if "metrics" in half:
            case["half_step"] = half["metrics"]
        cases.append(case)
    return {"seed": SEED, "integration": "fixed", "cases": cases}


if __name__ == "__main__":
    data = record()
    SPEED_REFERENCE_FILE.write_text(json.dumps(data, indent=1) + "\n")
    ok = sum("metrics" in c for c in data["cases"])
    spins = sum(1 for c in data["cases"] if c.get("metrics", {}).get("spin_out"))
    print(f"wrote {SPEED_REFERENCE_FILE}: {len(data['cases'])} cases, {ok} with a result "
          f"(the others record their error), {spins} spin out")
