"""The core run by the interpreter (pitsim.core.interpret): the same bits as the compiled core
for every kind of run, and a first run on a machine that compiles nothing."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from pitsim import Scenario, simulate
from pitsim.config.crash import CrashCase
from pitsim.core import interpret
from pitsim.core.impact import solve_linear
from pitsim.crash import simulate_crash

SRC = Path(__file__).resolve().parents[1] / "src"

# between them, every choice of model a scenario has: both collision models, both impact tire
# laws, both slip models, every pursuer action, ESC, both drivers, the drivetrains, both
# integrations, until rest, the compliant re-contact, input tables (np.interp), both sides and
# both vehicles; speeds, frictions and restitutions spread over their ranges
SCENARIOS = [
    {},
    {"collision_model": "paper_literal", "impact_tire_law": "saturated", "slip_model": "paper",
     "pursuer_after_contact": "hold", "speed": 30.0, "road_friction": 0.5, "side": "left"},
    {"target_esc": "on", "target_driver": "skilled", "pursuer_after_contact": "evade",
     "speed": 25.0, "until_rest": "on", "target_drivetrain": "fwd", "restitution": 0.1},
    {"target_driver": "panic", "pursuer_after_contact": "brake", "integration": "fixed",
     "target_vehicle": "suv", "target_throttle": 0.3, "target_drivetrain": "rwd",
     "recontact_duration": 0.05, "tangential_ratio": 0.3},
    {"pursuer_after_contact": "release", "pursuer_vehicle": "suv", "speed": 13.0,
     "lateral_clearance": 0.4, "restitution": 0.6, "road_friction": 1.0,
     "target_drivetrain": "awd",
     "target_inputs": {"time": [0.0, 2.7, 3.5], "steering_wheel_angle": [0.0, 0.0, -40.0]},
     "pursuer_inputs": {"time": [0.0, 2.0, 2.6, 4.0],
                        "steering_wheel_angle": [0.0, 0.0, 150.0, 0.0]}},
]

# a car at 15 m/s into the rear left quarter of a car crossing at 5 m/s (tests/test_crash.py)
SEDAN = {"name": "sedan", "mass_kg": 1500.0, "yaw_inertia_kg_m2": 2800.0, "cg_to_front_m": 2.0,
         "cg_to_rear_m": 2.6, "width_m": 1.8, "wheelbase_m": 2.7, "cg_to_front_axle_m": 1.1,
         "yaw_rate_deg_s": 0.0, "wheels": "locked"}
CRASH = {"case_id": "oblique", "road_friction": 0.8, "duration_s": 4.0,
         "v1": {**SEDAN, "x_m": -3.0, "y_m": -1.5, "heading_deg": 0.0, "speed_m_s": 15.0},
         "v2": {**SEDAN, "x_m": 0.0, "y_m": 0.0, "heading_deg": 90.0, "speed_m_s": 5.0,
                "mass_kg": 1200.0, "yaw_inertia_kg_m2": 2000.0}}


@njit(cache=True)
def _compiled_solve(a, b):
    return solve_linear(a, b)


def _numbers(result) -> dict:
    """Every array and every metric of a run, by name."""
    numbers = {f"{role}.{name}": value for role in ("target", "pursuer")
               for name, value in vars(getattr(result, role)).items()
               if isinstance(value, np.ndarray)}
    for name in ("time", "gap", "contact_force", "brake_pressure", "j", "load_transfer"):
        numbers[name] = getattr(result, name)
    summary = result.summary()
    numbers["metrics"] = json.dumps(summary["metrics"])
    numbers["contacts"] = json.dumps(summary["contacts"])
    return numbers


def _differing(a: dict, b: dict) -> list[str]:
    """The names whose numbers differ in any bit."""
    return [k for k in a if (a[k] if isinstance(a[k], str) else a[k].tobytes())
            != (b[k] if isinstance(b[k], str) else b[k].tobytes())]


@pytest.mark.parametrize("keys", SCENARIOS, ids=range(len(SCENARIOS)))
def test_interpreted_runs_give_the_compiled_bits(keys):
    scenario = Scenario(**keys)
    with interpret.using("compiled"):
        compiled = _numbers(simulate(scenario))
    with interpret.using("interpreted"):
        interpreted = _numbers(simulate(scenario))
    assert _differing(compiled, interpreted) == []


def test_an_interpreted_crash_gives_the_compiled_bits():
    case = CrashCase.model_validate(CRASH)
    with interpret.using("compiled"):
        compiled = simulate_crash(case)
    with interpret.using("interpreted"):
        interpreted = simulate_crash(case)
    for name in ("time", "car_1", "car_2", "contacts"):
        assert getattr(compiled, name).tobytes() == getattr(interpreted, name).tobytes(), name
    assert repr(compiled.metrics) == repr(interpreted.metrics)  # repr: every bit, NaN too
    assert (compiled.restitution, compiled.tangential_ratio, compiled.critical_ratio,
            compiled.contact_shift_s) == (interpreted.restitution, interpreted.tangential_ratio,
                                          interpreted.critical_ratio,
                                          interpreted.contact_shift_s)


def test_the_interpreted_newton_solve_uses_numbas_lapack():
    """The 12 x 12 Newton steps of the collision solve: solve_linear gives numba's bits (numpy's
    own solve differs in the last bits for about 1 matrix in 4)."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        a, b = rng.normal(size=(12, 12)), rng.normal(size=12)
        assert solve_linear(a, b).tobytes() == _compiled_solve(a, b).tobytes()
        assert np.allclose(a @ solve_linear(a, b), b, rtol=0, atol=1e-9)
    with pytest.raises(np.linalg.LinAlgError):
        solve_linear(np.zeros((12, 12)), np.ones(12))


@pytest.mark.parametrize("command", [["run", "--quiet", "--out", "{out}"],
                                     ["impact", "examples/impact.toml", "--json"]],
                         ids=["run", "impact"])
def test_a_first_single_run_on_a_new_machine_compiles_nothing(tmp_path, command):
    """Issue 19: `pitsim run` and `pitsim impact` with an empty numba cache run the core
    interpreted (no "compiling the core" line, nothing cached), and give what the compiled
    core gives, number for number (summary.json; the impact's JSON)."""
    outputs = {}
    for mode in ("auto", "compiled"):
        env = {**os.environ, "PYTHONPATH": str(SRC), "PITSIM_CORE": mode}
        if mode == "auto":
            env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")  # empty: a new machine
        out = tmp_path / mode
        done = subprocess.run([sys.executable, "-m", "pitsim",
                               *(arg.format(out=out) for arg in command)],
                              capture_output=True, text=True, env=env, cwd=SRC.parent,
                              timeout=900)
        assert done.returncode == 0, done.stderr
        if mode == "auto":
            assert "compiling" not in done.stdout + done.stderr
            assert not any((tmp_path / "cache").rglob("*.nbi"))  # nothing compiled
        text = (out / "summary.json").read_text() if out.exists() else done.stdout
        outputs[mode] = json.loads(text)
    assert json.dumps(outputs["auto"]) == json.dumps(outputs["compiled"])


def test_a_process_compiles_once_its_interpreted_runs_cost_the_budget(monkeypatch):
    from pitsim.core import run as core_run

    monkeypatch.setattr(interpret, "compiled_ready", lambda function: False)
    monkeypatch.setattr(interpret, "_spent", [0.0])
    assert not interpret.will_compile(core_run.run_maneuver)  # interpreted: nothing compiles
    interpret._spent[0] = interpret.INTERPRETED_BUDGET_S
    assert interpret.will_compile(core_run.run_maneuver)
    with interpret.using("interpreted"):
        assert not interpret.will_compile(core_run.run_maneuver)


def test_where_python_raises_and_compiled_code_gives_inf_the_compiled_core_answers(
        monkeypatch):
    """A contact of zero duration: omega_n = 2 / T is a ZeroDivisionError in Python and inf
    in the compiled core (error_model="numpy"), which the run detects; the interpreted call
    hands it to the compiled core and compiles from then on."""
    from pitsim.core.impact import compliant_contact_gains

    monkeypatch.setattr(interpret, "_spent", [0.0])
    monkeypatch.setattr(interpret, "compiled_ready", lambda function: False)
    with pytest.raises(ZeroDivisionError):
        interpret.interpreted(compliant_contact_gains)(1500.0, 0.3, 0.0)
    stiffness, damping = interpret.call(compliant_contact_gains, 1500.0, 0.3, 0.0)
    assert stiffness == damping == np.inf
    assert interpret.will_compile(compliant_contact_gains)
    with interpret.using("interpreted"), pytest.raises(ZeroDivisionError):
        interpret.call(compliant_contact_gains, 1500.0, 0.3, 0.0)


def test_a_bad_pitsim_core_is_one_line_and_exit_2(tmp_path):
    env = {**os.environ, "PITSIM_CORE": "fast", "PYTHONPATH": str(SRC)}
    done = subprocess.run([sys.executable, "-m", "pitsim", "run", "--out", str(tmp_path)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "error: PITSIM_CORE must be one of auto, compiled, interpreted, not 'fast'"]
