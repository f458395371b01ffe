"""pitsim crash: any collision from first contact to rest. The impact conserves momentum
and creates no energy, a mirrored collision rests mirrored, the rule gives the documented
restitution, the batch path equals single crashes, bad rows are one line each."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pitsim.config.crash import CrashCase
from pitsim.core.measures import INVALID_IMPACT_ENERGY, METRIC_NAMES
from pitsim.core.run import CONTACT_FIELDS
from pitsim.core.run.crash import rule_restitution
from pitsim.crash import (
    IMPACT_RULE,
    case_columns,
    case_rule,
    crash_case_from_row,
    crash_inputs,
    crash_outputs,
    read_crash_table,
    simulate_crash,
    simulate_crash_batch,
)
from pitsim.metrics import Metrics

ROOT = Path(__file__).resolve().parents[1]
STAGED = ROOT / "src" / "pitsim" / "validation" / "staged_tests.csv"
C = {name: i for i, name in enumerate(CONTACT_FIELDS)}


def car(**change):
    base = {"name": "sedan", "mass_kg": 1500.0, "yaw_inertia_kg_m2": 2800.0,
            "cg_to_front_m": 2.0, "cg_to_rear_m": 2.6, "width_m": 1.8, "wheelbase_m": 2.7,
            "cg_to_front_axle_m": 1.1, "x_m": 0.0, "y_m": 0.0, "heading_deg": 0.0,
            "speed_m_s": 0.0, "wheels": "locked"}
    return {**base, **change}


# a car at 15 m/s into the rear left quarter of a car crossing at 5 m/s (an offset T-bone)
OBLIQUE = {"case_id": "oblique", "road_friction": 0.8, "duration_s": 20.0,
           "v1": car(x_m=-3.0, y_m=-1.5, heading_deg=0.0, speed_m_s=15.0),
           "v2": car(x_m=0.0, y_m=0.0, heading_deg=90.0, speed_m_s=5.0, mass_kg=1200.0,
                     yaw_inertia_kg_m2=2000.0)}


def mirrored(case):
    out = dict(case)
    for prefix in ("v1", "v2"):
        c = dict(case[prefix])
        c["y_m"] = -c["y_m"]
        c["heading_deg"] = -c["heading_deg"]
        c["yaw_rate_deg_s"] = -c.get("yaw_rate_deg_s", 0.0)
        out[prefix] = c
    return out


@pytest.fixture(scope="module")
def oblique():
    return simulate_crash(CrashCase.model_validate(OBLIQUE))


def ground(row, prefix, heading, params):
    """The mass centre's velocity in the ground frame: vy - (m_R h / M) p in the body frame
    (the sprung mass swings sideways as it rolls)."""
    swing = params.mass_rolling * params.roll_arm / (params.mass_rolling + params.mass_nonrolling)
    vx = row[C[f"{prefix}_vx"]]
    vy = row[C[f"{prefix}_vy"]] - swing * row[C[f"{prefix}_roll_rate"]]
    c, s = math.cos(heading), math.sin(heading)
    return np.array([c * vx - s * vy, s * vx + c * vy])


def test_the_impulsive_impact_conserves_momentum_and_creates_no_energy():
    """With Delta t = 0 no tire acts across the impact: sum M V is the same after it (to
    round-off), and the pair's kinetic energy falls."""
    case = CrashCase.model_validate(OBLIQUE)
    result = simulate_crash(case, IMPACT_RULE._replace(duration=0.0))
    row = result.contacts[0]
    cars = crash_inputs(case)[2:4]
    headings = (result.car_1[0, 2], result.car_2[0, 2])

    def momentum(when):
        return sum((p.mass_rolling + p.mass_nonrolling) * ground(row, f"{role}_{when}", h, p)
                   for p, role, h in zip(cars, ("target", "pursuer"), headings, strict=True))

    before, after = momentum("pre"), momentum("post")
    assert np.linalg.norm(before - after) < 1e-9 * np.linalg.norm(before)
    assert np.linalg.norm(after) > 1000.0  # a real impact
    assert result.metrics.impact_energy_gain_J < 0.0
    assert not result.metrics.validity & INVALID_IMPACT_ENERGY


def test_the_rule_predicts_restitution_and_the_tangential_impulse(oblique):
    rule = IMPACT_RULE
    assert rule_restitution(1.0, rule) == 0.3 and rule_restitution(-12.0, rule) == 0.1
    middle = 0.5 * (rule.closing_slow + rule.closing_fast)
    assert rule_restitution(middle, rule) == pytest.approx(0.2, abs=1e-12)
    closing = abs(oblique.contacts[0, C["closing_speed"]])
    assert oblique.restitution == rule_restitution(closing, rule)
    assert oblique.tangential_ratio == min(abs(oblique.critical_ratio), rule.contact_friction)
    assert oblique.metrics.impact_energy_gain_J < 0.0
    assert not oblique.metrics.validity & INVALID_IMPACT_ENERGY


def test_both_cars_come_to_rest_and_a_mirrored_collision_rests_mirrored(oblique):
    m = oblique.metrics
    assert m.target_at_rest and m.pursuer_at_rest
    assert oblique.time[-1] < 20.0  # ended at rest, before the cap
    mirror = simulate_crash(CrashCase.model_validate(mirrored(OBLIQUE))).metrics
    for role in ("target", "pursuer"):
        assert getattr(mirror, f"{role}_rest_x_m") == pytest.approx(
            getattr(m, f"{role}_rest_x_m"), abs=0.01)
        assert getattr(mirror, f"{role}_rest_y_m") == pytest.approx(
            -getattr(m, f"{role}_rest_y_m"), abs=0.01)
        assert getattr(mirror, f"{role}_rest_heading_rad") == pytest.approx(
            -getattr(m, f"{role}_rest_heading_rad"), abs=1e-3)
    assert abs(m.pursuer_rest_heading_rad - math.pi / 2) > 0.1  # the hit turned car 2


def test_overlapping_poses_are_moved_back_to_first_contact(oblique):
    pushed = dict(OBLIQUE, v1=car(**{**OBLIQUE["v1"], "x_m": -2.5}))  # 0.5 m into car 2
    result = simulate_crash(CrashCase.model_validate(pushed))
    assert result.contact_shift_s == pytest.approx(-0.5 / 15.0, abs=0.02)
    assert result.car_1[0, 0] == pytest.approx(oblique.car_1[0, 0], abs=0.05)


def test_the_batch_path_gives_the_single_crashes_bit_for_bit(oblique):
    cases = [CrashCase.model_validate(OBLIQUE), CrashCase.model_validate(mirrored(OBLIQUE))]
    status, metrics, impacts = simulate_crash_batch(cases)
    assert list(status) == [0, 0]
    single = Metrics.from_summary([metrics[name][0] for name in METRIC_NAMES])
    assert single == oblique.metrics
    assert impacts["restitution"][0] == oblique.restitution
    assert impacts["impulse_x"][0] == oblique.contacts[0, C["impulse_x"]]
    out = crash_outputs(oblique)  # Delta V and the heading change to rest, as results.csv's
    for car in ("v1", "v2"):
        assert metrics[f"{car}_dv_m_s"][0] == out[f"{car}_dv_m_s"] > 0
        assert math.degrees(metrics[f"{car}_heading_change_rad"][0]) == out[f"{car}_dyaw_deg"]


def test_a_given_restitution_replaces_the_rules(oblique):
    given = CrashCase.model_validate({**OBLIQUE, "restitution": 0.25})
    assert case_rule(given).restitution_slow == case_rule(given).restitution_fast == 0.25
    assert case_rule(CrashCase.model_validate(OBLIQUE)) == IMPACT_RULE
    assert simulate_crash(given).restitution == 0.25 != oblique.restitution
    assert crash_case_from_row({k: str(v) for k, v in case_columns(given).items()},
                               "here") == given  # a case's columns load back to the case


def test_the_staged_tests_run():
    items = read_crash_table(STAGED)
    assert len(items) >= 5 and all(not problems for *_, problems in items)


def test_a_bad_row_is_one_line_naming_case_and_column(tmp_path):
    text = STAGED.read_text().splitlines()
    bad = text[0] + "\n" + text[1].replace(",1400.0,2914.0,", ",-5,2914.0,", 1) + "\n"
    table = tmp_path / "bad.csv"
    table.write_text(bad)
    proc = subprocess.run([sys.executable, "-m", "pitsim", "crash", str(table), "--out",
                           str(tmp_path / "out"), "--quiet"], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "gidlewski_0.04" in lines[0] and "v1_mass_kg" in lines[0]
    assert "Traceback" not in proc.stderr


def test_a_crash_from_a_runs_first_contact_reproduces_the_run_after_it():
    """pitsim run with a given pursuer start (the first contact from the outlines, as in a
    crash), the pursuer holding its steering: a crash started from the run's states at its
    first contact, with a rule that gives the run's e = 0.45 and mu = 0.12, the same
    wheels (rolling freely) and road-wheel angles, follows the same motion to the end."""
    from pitsim import Scenario, simulate
    from pitsim.core.run.crash import CrashParams, ImpactRule, run_crash
    from pitsim.simulation import core_inputs

    scenario = Scenario(pursuer_start_x=-4.5, pursuer_after_contact="hold")
    run = simulate(scenario)
    k0 = int(np.flatnonzero(run.time == run.metrics.first_contact_time_s)[0])
    t, p = run.target, run.pursuer
    target, pursuer = run.target_vehicle.params(), run.pursuer_vehicle.params()
    _, _, options, _, _, _ = core_inputs(scenario, run.target_vehicle, run.pursuer_vehicle)
    crash = CrashParams(
        t.X[k0], t.Y[k0], t.heading[k0], t.vx[k0], t.vy[k0], t.yaw_rate[k0], 0.0,
        p.X[k0], p.Y[k0], p.heading[k0], p.vx[k0], p.vy[k0], p.yaw_rate[k0], 0.0,
        scenario.duration_after_contact, False, scenario.time_step,
        scenario.separation_distance, 200, scenario.collision_duration, 0.05,
        scenario.control_period, 4, t.roll_angle[k0], p.roll_angle[k0], t.steer[k0],
        p.steer[k0])
    rule = ImpactRule(0.45, 1.0, 0.45, 2.0, 0.12, scenario.collision_duration)
    raw, coefficients, critical, shift = run_crash(crash, rule, target, pursuer, options)
    assert raw.status == 0 and coefficients.restitution == 0.45
    assert coefficients.tangential_ratio == 0.12 < abs(critical)  # the run's mu as the bound
    assert abs(shift) < 1e-6 and raw.n_contacts == len(run.contacts)
    n = raw.n_samples
    assert raw.time[n - 1] == pytest.approx(run.time[-1] - run.time[k0], abs=1e-9)
    for states, track in ((raw.target, t), (raw.pursuer, p)):
        for i, name in enumerate(("X", "Y", "heading", "vx", "vy", "yaw_rate")):
            assert states[n - 1, i] == pytest.approx(getattr(track, name)[-1], abs=1e-4), name
