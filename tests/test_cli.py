"""The command line as a user meets it: outputs, the example, and clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pitsim(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pitsim", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def nominal_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    proc = pitsim("run", "--out", out)
    return proc, out


def test_run_prints_the_summary_and_writes_the_files(nominal_run):
    proc, out = nominal_run
    assert proc.returncode == 0, proc.stderr
    assert "yaw-rate index" in proc.stdout
    for name in ("summary.json", "timeseries.csv", "trajectory.png", "states.png"):
        assert (out / name).stat().st_size > 1000
    for name in ("trajectory.png", "states.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_summary_json_holds_metrics_scenario_and_contacts(nominal_run):
    from pitsim import simulate

    _, out = nominal_run
    summary = json.loads((out / "summary.json").read_text())
    result = simulate()
    assert summary["metrics"]["yaw_rate_index_rad_s"] == pytest.approx(
        result.metrics.yaw_rate_index_rad_s, rel=1e-12)
    assert summary["scenario"]["steering_rate"] == pytest.approx(4.537856, rel=1e-6)  # rad/s
    contact = summary["contacts"][0]
    for key in ("time_s", "gamma_rad", "theta2_rad", "impulse_x_N_s", "pursuer_impulse_y_N_s",
                "target_pre_vx_m_s", "target_post_yaw_rate_rad_s", "pursuer_post_roll_rate_rad_s",
                "target_point_x_m", "pursuer_point_y_m", "episode"):
        assert key in contact
    assert len({c["episode"] for c in summary["contacts"]}) == summary["metrics"]["n_episodes"]


def test_timeseries_csv_has_both_cars_and_j(nominal_run):
    _, out = nominal_run
    lines = (out / "timeseries.csv").read_text().splitlines()
    header = lines[0].split(",")
    for car in ("target", "pursuer"):
        for q in ("X_m", "Y_m", "heading_rad", "vx_m_s", "vy_m_s", "yaw_rate_rad_s",
                  "roll_rate_rad_s", "roll_angle_rad", "steer_rad"):
            assert f"{car}_{q}" in header
    assert "J_m_s" in header and header[0] == "time_s"
    assert len(lines) > 400  # 0.01 s sampling over ~5.6 s


def test_set_accepts_units():
    proc = pitsim("run", "--set", "speed='50 mph'", "--set", "duration_after_contact=1",
                  "--out", "/dev/null/x")
    assert proc.returncode == 2  # the folder cannot be made: a clear error, not a traceback
    assert "--out" in proc.stderr and "Traceback" not in proc.stderr


def test_impact_example(tmp_path):
    proc = pitsim("impact", ROOT / "examples" / "impact.toml", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["solver"]["converged"]
    # the example is the nominal run's first contact (inputs rounded to 4-5 digits)
    from pitsim import simulate

    index = simulate().metrics.yaw_rate_index_rad_s
    assert data["target"]["post"]["yaw_rate"] == pytest.approx(index, abs=2e-3)  # [rad/s]
    table = pitsim("impact", ROOT / "examples" / "impact.toml")
    assert table.returncode == 0 and "post yaw rate" in table.stdout


def test_help_lists_every_scenario_key_with_unit_and_default():
    from pitsim.config import Scenario

    proc = pitsim("run", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    for name in Scenario.model_fields:
        assert name in text
    assert "steering_rate [deg/s] = 260" in text


def one_clear_error(proc, *needles):
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_unknown_key():
    one_clear_error(pitsim("run", "--set", "speeed=20"), "unknown key 'speeed'",
                    "did you mean 'speed'")


def test_restitution_out_of_range():
    one_clear_error(pitsim("run", "--set", "restitution=1.5"), "restitution", "between 0 and 1")


def test_zero_speed():
    one_clear_error(pitsim("run", "--set", "speed=0"), "speed", "between 0.1 m/s and 70 m/s")


def test_wrong_unit():
    one_clear_error(pitsim("run", "--set", "speed='3 kg'"), "speed", "m/s")


def test_negative_mass_in_a_vehicle_file(tmp_path):
    preset = (ROOT / "src" / "pitsim" / "vehicles" / "big_sedan.toml").read_text()
    bad = tmp_path / "car.toml"
    bad.write_text(preset.replace("mass_rolling = 1527", "mass_rolling = -5"))
    one_clear_error(pitsim("run", "--set", f"target_vehicle='{bad}'"), "mass_rolling", "> 0 kg")


def test_file_that_is_not_toml(tmp_path):
    bad = tmp_path / "scenario.toml"
    bad.write_text("speed = = fast\n[[[")
    one_clear_error(pitsim("run", bad), "not a valid TOML file")


def test_missing_file(tmp_path):
    one_clear_error(pitsim("run", tmp_path / "nope.toml"), "no such file")


def test_unknown_vehicle():
    one_clear_error(pitsim("run", "--set", "pursuer_vehicle=tank"), "pursuer_vehicle",
                    "big_sedan")


def test_impact_file_with_bad_restitution(tmp_path):
    text = (ROOT / "examples" / "impact.toml").read_text()
    bad = tmp_path / "impact.toml"
    bad.write_text(text.replace("restitution = 0.45", "restitution = -0.1"))
    one_clear_error(pitsim("impact", bad), "restitution", "between 0 and 1")


def test_collision_solve_that_cannot_converge_is_a_clear_error(tmp_path):
    """The paper's slip form divides by vx: with the target at rest the solve cannot converge,
    and the user is told so, in one line, instead of getting NaNs."""
    text = (ROOT / "examples" / "impact.toml").read_text()
    text = text.replace('collision_model = "consistent"   # or "paper_literal"',
                        'collision_model = "consistent"\nslip_model = "paper"')
    text = text.replace("vx = 17.88                  # m/s (40 mph, as the paper rounds it)",
                        "vx = 0.0")
    bad = tmp_path / "impact.toml"
    bad.write_text(text)
    one_clear_error(pitsim("impact", bad), "did not converge")


def test_version_and_short_help():
    from importlib.metadata import version

    proc = pitsim("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"pitsim {version('pitsim')}"
    for args in (("-h",), ("run", "-h"), ("study", "-h"), ("study", "grid", "-h")):
        proc = pitsim(*args)
        assert proc.returncode == 0, (args, proc.stderr)
        assert proc.stdout.startswith("Usage: "), args


def test_a_ctrl_c_swallowed_by_a_callback_from_c_is_raised_again(monkeypatch):
    """A KeyboardInterrupt raised inside a ctypes callback (numba's, while the core compiles)
    cannot propagate: Python prints "Exception ignored ..." and goes on. The CLI's
    unraisablehook raises it again in the main thread, so that the command ends as
    interrupted instead of running on."""
    import ctypes
    import time

    from pitsim import cli

    def callback():
        raise KeyboardInterrupt

    monkeypatch.setattr(sys, "unraisablehook", cli._reraise_swallowed_interrupt)
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        ctypes.CFUNCTYPE(None)(callback)()  # swallowed by ctypes, handed to the hook
        while time.monotonic() - started < 5:
            time.sleep(0.01)
    assert time.monotonic() - started < 2  # raised again within a moment [s]
