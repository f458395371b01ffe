"""pitsim reconstruct: the posterior recovers a truth, says what the evidence cannot tell,
is reproducible and resumable, and refuses bad evidence files cleanly."""

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import zarr

from pitsim import Scenario, simulate
from pitsim.config import ConfigError
from pitsim.core.measures import METRIC_NAMES
from pitsim.studies.reconstruct.evidence import load_evidence
from pitsim.studies.reconstruct.forward import ManeuverForward
from pitsim.studies.reconstruct.run import reconstruct
from pitsim.studies.reconstruct.sampler import STORE

ROOT = Path(__file__).resolve().parents[1]

KNOWN = {"duration_after_contact": 1.0}
TRUTH = {"lateral_clearance": 0.8, "steering_rate": math.radians(260)}  # SI
SIGMA_CONTACT = 0.01  # [s] a sharp likelihood: the clearance is found to a few mm


def truth_metrics():
    return simulate(Scenario(**KNOWN, **TRUTH, units="SI")).metrics


def evidence_toml(path: Path, unknowns: dict, evidence: dict, sampler: dict | None = None,
                  known: dict | None = None) -> Path:
    def value(v):
        return json.dumps(v) if isinstance(v, str) else repr(v)

    lines = ["[scenario]"] + [f"{k} = {value(v)}" for k, v in (known or KNOWN).items()]
    lines += ["[unknowns]"] + [f'{k} = "{v}"' for k, v in unknowns.items()]
    lines += ["[evidence]"] + [f"{k} = {{ value = {v!r}, sigma = {s!r} }}"
                               for k, (v, s) in evidence.items()]
    if sampler:
        lines += ["[sampler]"] + [f"{k} = {value(v)}" for k, v in sampler.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


SMALL = {"walkers": 8, "block": 40, "max_runs": 1500, "seed": 3}


@pytest.fixture(scope="module")
def sharp(tmp_path_factory):
    """One identified unknown (the clearance, from the first-contact time) and one that no
    evidence depends on (the pursuer's reaction delay: the pursuer continues)."""
    folder = tmp_path_factory.mktemp("sharp")
    m = truth_metrics()
    path = evidence_toml(folder / "evidence.toml",
                         {"lateral_clearance": "uniform(0.4,1.2)",
                          "pursuer_reaction_delay": "uniform(0.2,1.5)"},
                         {"first_contact_time_s": (m.first_contact_time_s, SIGMA_CONTACT)},
                         SMALL, {**KNOWN, "steering_rate": 260})
    made = reconstruct(path, folder / "out")
    return path, folder / "out", made


def test_a_sharp_likelihood_recovers_its_truth_inside_ci90(sharp):
    _, out, made = sharp
    u = made.summary["unknowns"]["lateral_clearance"]
    assert u["ci90"][0] <= TRUTH["lateral_clearance"] <= u["ci90"][1]
    assert u["ci90"][1] - u["ci90"][0] < 0.2  # the prior's ci90 is 0.72 m wide
    assert u["unit"] == "m" and u["verdict"] == "identified"
    e = made.summary["evidence"]["first_contact_time_s"]
    assert abs(e["z_best_fit"]) < 2.0
    written = json.loads((out / "reconstruction.json").read_text())
    assert written["unknowns"]["lateral_clearance"]["median"] == u["median"]
    for name in ("corner.png", "best_fit.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_unknown_no_evidence_depends_on_stays_at_its_prior_and_is_warned_about(sharp):
    _, _, made = sharp
    u = made.summary["unknowns"]["pursuer_reaction_delay"]
    assert u["verdict"] == "not identified" and u["sd_ratio"] > 0.9
    assert u["ci90"][0] < 0.2 + 0.15 * 1.3 and u["ci90"][1] > 1.5 - 0.15 * 1.3
    assert any(w.startswith("pursuer_reaction_delay: not identified")
               for w in made.summary["warnings"])
    assert not any(w.startswith("lateral_clearance") and "identified" in w
                   for w in made.summary["warnings"])


def test_the_best_fit_scenario_runs_with_pitsim_run_and_reproduces_its_prediction(sharp):
    from pitsim.config import load_scenario

    _, out, made = sharp
    best = simulate(load_scenario(out / "best_fit" / "scenario.toml"))
    predicted = made.summary["evidence"]["first_contact_time_s"]["best_fit"]
    assert best.metrics.first_contact_time_s == predicted


def test_the_packed_rows_are_those_of_pitsim_run(sharp):
    from pitsim.simulation import pack_scenario

    path, _, _ = sharp
    evidence = load_evidence(path)
    forward = ManeuverForward(evidence)
    theta = evidence.prior_draws(20, 11)
    rows, packed = forward.rows(theta)
    assert packed.all()
    for row, point in zip(rows, theta, strict=True):
        assert np.array_equal(row, pack_scenario(evidence.scenario(point)), equal_nan=True)


def _store(out: Path):
    group = zarr.open_group(str(out / STORE), mode="r")
    done = json.loads(group.attrs["commit"])["steps_done"]
    return group["theta"][:, :done, :], group["log_posterior"][:, :done]


def test_the_same_seed_gives_the_same_posterior(tmp_path):
    m = truth_metrics()
    path = evidence_toml(tmp_path / "e.toml", {"lateral_clearance": "uniform(0.4,1.2)"},
                         {"first_contact_time_s": (m.first_contact_time_s, 0.05)},
                         {**SMALL, "max_runs": 600}, {**KNOWN, "steering_rate": 260})
    a = reconstruct(path, tmp_path / "a")
    b = reconstruct(path, tmp_path / "b")
    assert a.summary["unknowns"] == b.summary["unknowns"]
    theta_a, lp_a = _store(tmp_path / "a")
    theta_b, lp_b = _store(tmp_path / "b")
    assert np.array_equal(theta_a, theta_b) and np.array_equal(lp_a, lp_b)
    reconstruct(path, tmp_path / "c", seed=4)
    assert not np.array_equal(_store(tmp_path / "c")[0], theta_a)


def test_resume_after_ctrl_c_continues_bit_for_bit(tmp_path):
    m = truth_metrics()
    path = evidence_toml(tmp_path / "e.toml", {"lateral_clearance": "uniform(0.4,1.2)"},
                         {"first_contact_time_s": (m.first_contact_time_s, 0.05)},
                         {**SMALL, "max_runs": 900}, {**KNOWN, "steering_rate": 260})
    whole = reconstruct(path, tmp_path / "whole")
    blocks = []

    def ctrl_c_after_the_first_block(progress):
        blocks.append(progress["steps"])
        os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C in the terminal

    with pytest.raises(KeyboardInterrupt):
        reconstruct(path, tmp_path / "cut", progress=ctrl_c_after_the_first_block)
    assert blocks == [SMALL["block"]]
    assert not (tmp_path / "cut" / "reconstruction.json").exists()
    with pytest.raises(ConfigError, match="--resume continues it"):
        reconstruct(path, tmp_path / "cut")
    resumed = reconstruct(path, tmp_path / "cut", resume=True)
    assert resumed.summary["convergence"]["forward_runs"] == \
        whole.summary["convergence"]["forward_runs"]
    for x, y in zip(_store(tmp_path / "whole"), _store(tmp_path / "cut"), strict=True):
        assert np.array_equal(x, y)
    assert resumed.summary["unknowns"] == whole.summary["unknowns"]


GOOD = {"unknowns": {"speed": "uniform(13,27)"},
        "evidence": {"first_contact_time_s": (2.5, 0.05)}}


@pytest.mark.parametrize("unknowns, evidence, message", [
    ({"sped": "uniform(13,27)"}, GOOD["evidence"],
     "[unknowns] sped: not a numeric scenario key"),
    (GOOD["unknowns"], {"first_contact_s": (2.5, 0.05)},
     "[evidence] first_contact_s: not a metric pitsim reports"),
    ({"speed": "uniform(-5,27)"}, GOOD["evidence"],
     "[unknowns] speed = 'uniform(-5,27)': the prior reaches outside the key's range"),
    (GOOD["unknowns"], {"first_contact_time_s": (2.5, 0.0)},
     "[evidence] first_contact_time_s: sigma = 0.0: must be > 0"),
    ({"speed": "gauss(20,2)"}, GOOD["evidence"], "expected KEY=uniform(a,b)"),
], ids=["unknown-key", "not-a-metric", "prior-outside-range", "sigma-0", "bad-prior"])
def test_bad_evidence_files_give_one_clean_line_and_exit_2(tmp_path, unknowns, evidence,
                                                           message):
    path = evidence_toml(tmp_path / "bad.toml", unknowns, evidence)
    with pytest.raises(ConfigError) as caught:
        load_evidence(path)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "pitsim", "reconstruct", path, "--out", out],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()  # nothing half-written


def test_a_known_and_unknown_key_and_an_empty_table_are_refused(tmp_path):
    path = evidence_toml(tmp_path / "both.toml", GOOD["unknowns"], GOOD["evidence"],
                         known={"speed": 20})
    with pytest.raises(ConfigError, match="also given in \\[scenario\\]"):
        load_evidence(path)
    (tmp_path / "empty.toml").write_text("[unknowns]\nspeed = 'uniform(13,27)'\n")
    with pytest.raises(ConfigError, match="\\[evidence\\] is empty"):
        load_evidence(tmp_path / "empty.toml")


def test_no_prior_draw_with_a_result_exits_3(tmp_path):
    # a clearance far beyond what the steering closes within max_time_to_contact: no contact
    path = evidence_toml(tmp_path / "e.toml", {"lateral_clearance": "uniform(4.0,4.5)"},
                         GOOD["evidence"], {"walkers": 8},
                         {**KNOWN, "steering_rate": 20, "max_time_to_contact": 0.5})
    proc = subprocess.run([sys.executable, "-m", "pitsim", "reconstruct", path, "--out",
                           tmp_path / "out", "--quiet"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert "give a result" in proc.stderr and "never reached the target" in proc.stderr


def test_the_forward_runs_on_a_dask_cluster_are_those_of_this_process(sharp):
    from pitsim.studies.cluster import dask_client
    from pitsim.studies.reconstruct.forward import DaskForward

    path, _, _ = sharp
    evidence = load_evidence(path)
    forward = ManeuverForward(evidence)
    theta = evidence.prior_draws(6, 5)
    here = forward(theta)
    with dask_client(None, 1) as client:
        there = DaskForward(forward, client, parts=2)(theta)
    assert np.array_equal(here[0], there[0])
    assert np.array_equal(here[1], there[1], equal_nan=True)


def test_rest_poses_are_evidence_and_their_predictions_are_the_runs_metrics():
    path = ROOT / "examples" / "reconstruct_rest.toml"
    evidence = load_evidence(path)
    assert "pursuer_rest_x_m" in evidence.names
    forward = ManeuverForward(evidence)
    theta = evidence.prior_draws(3, 2)
    status, metrics = forward(theta)
    for point, s, row in zip(theta, status, metrics, strict=True):
        if s == 0:
            m = simulate(evidence.scenario(point)).metrics
            for name in evidence.names:
                assert row[METRIC_NAMES.index(name)] == getattr(m, name)


# --- the crash forward model (pitsim crash): RICSAC 1 --------------------------------------

RICSAC = ROOT / "examples" / "reconstruct_ricsac1.toml"
RICSAC_TRUTH = {"v1_speed_m_s": 8.8514, "v2_speed_m_s": 8.8514}  # the test's, m/s
RICSAC_SIGMAS = {"v1_rest_x_m": 0.3, "v1_rest_y_m": 0.3, "v2_rest_x_m": 0.3,
                 "v2_rest_y_m": 0.3, "v1_heading_change_rad": 0.09,
                 "v2_heading_change_rad": 0.09, "v1_dv_m_s": 0.5, "v2_dv_m_s": 0.5}


def crash_evidence_toml(path: Path, unknowns: dict, evidence: dict, sampler: dict | None = None,
                        known: dict | None = None) -> Path:
    known = {"case_table": "staged_tests.csv", "case_id": "ricsac_1", "v1_wheels": "locked",
             "v2_wheels": "locked", **(known or {})}
    evidence_toml(path, unknowns, evidence, sampler, known)
    path.write_text('model = "crash"\n' + path.read_text())
    return path


def test_the_crash_forward_runs_are_those_of_pitsim_crash(tmp_path):
    """Same case, same metrics: the forward model's runs against pitsim crash's own
    results.csv for the same cases (each written as the case file pitsim crash takes)."""
    import csv

    from pitsim.crash import case_columns
    from pitsim.studies.reconstruct.forward import CrashForward

    evidence = load_evidence(RICSAC)
    forward = CrashForward(evidence)
    theta = np.vstack([[8.8514, 8.8514, 0.87, 0.1], evidence.prior_draws(2, 7)])
    status, metrics = forward(theta)
    assert list(status) == [0, 0, 0]
    names = evidence.metric_names
    for i, point in enumerate(theta):
        case = evidence.scenario(point)
        lines = [f"{k} = {json.dumps(v)}" for k, v in case_columns(case).items()]
        (tmp_path / f"case{i}.toml").write_text("\n".join(lines) + "\n")
        proc = subprocess.run([sys.executable, "-m", "pitsim", "crash", tmp_path / f"case{i}.toml",
                               "--out", tmp_path / f"out{i}", "--quiet"],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        with open(tmp_path / f"out{i}" / "results.csv") as stream:
            row = next(csv.DictReader(stream))
        for car in ("v1", "v2"):
            for name in ("rest_x_m", "rest_y_m", "dv_m_s", "rest_time_s"):
                assert metrics[i, names.index(f"{car}_{name}")] == float(row[f"{car}_{name}"])
            assert math.degrees(metrics[i, names.index(f"{car}_heading_change_rad")]) == \
                pytest.approx(float(row[f"{car}_dyaw_deg"]), rel=1e-12)
        assert metrics[i, names.index("validity")] == float(row["validity"])
    # the unknowns reach the runs: a faster car 1 carries both cars further
    assert metrics[0, names.index("v1_dv_m_s")] != metrics[1, names.index("v1_dv_m_s")]


@pytest.mark.parametrize("unknowns, evidence, known, message", [
    ({"v1_sped_m_s": "uniform(3,15)"}, {"v1_dv_m_s": (5.0, 0.5)}, {},
     "[unknowns] v1_sped_m_s: not a numeric crash-case key"),
    ({"v1_speed_m_s": "uniform(3,15)"}, {"target_rest_x_m": (5.0, 0.5)}, {},
     "[evidence] target_rest_x_m: not a metric pitsim reports (the metrics of a crash:"),
    ({"v1_speed_m_s": "uniform(-3,15)"}, {"v1_dv_m_s": (5.0, 0.5)}, {},
     "[unknowns] v1_speed_m_s = 'uniform(-3,15)': the prior reaches outside the key's range"),
    ({"restitution": "uniform(0,1.5)"}, {"v1_dv_m_s": (5.0, 0.5)}, {},
     "[unknowns] restitution = 'uniform(0,1.5)': the prior reaches outside the key's range"),
    ({"v1_speed_m_s": "uniform(3,15)"}, {"v1_dv_m_s": (5.0, -0.5)}, {},
     "[evidence] v1_dv_m_s: sigma = -0.5: must be > 0"),
    ({"v1_speed_m_s": "uniform(3,15)"}, {"v1_dv_m_s": (5.0, 0.5)}, {"case_id": "ricsac_9"},
     "[scenario] case_id = 'ricsac_9': not a case of staged_tests.csv"),
    ({"v1_speed_m_s": "uniform(3,15)"}, {"v1_dv_m_s": (5.0, 0.5)}, {"v1_wheels": "flat"},
     "[scenario] with the unknowns at their priors' medians (v1_speed_m_s = 9.339, SI): "
     "column v1_wheels = 'flat': must be 'rolling', 'braked' or 'locked'"),
], ids=["unknown-key", "not-a-crash-metric", "prior-outside-range", "restitution-range",
        "sigma-negative", "unknown-case", "bad-known-column"])
def test_bad_crash_evidence_files_give_one_clean_line_and_exit_2(tmp_path, unknowns, evidence,
                                                                 known, message):
    path = crash_evidence_toml(tmp_path / "bad.toml", unknowns, evidence, known=known)
    with pytest.raises(ConfigError) as caught:
        load_evidence(path)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "pitsim", "reconstruct", path, "--out", out],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_a_crash_reconstruction_from_its_own_prediction_finds_the_impact_speeds(tmp_path):
    """RICSAC 1's evidence items, made by the model at the test's speeds (synthetic, no
    noise): both speeds' ci90 hold the truth and are far narrower than the prior."""
    from pitsim.studies.reconstruct.forward import CrashForward

    known = {"road_friction": 0.87, "restitution": 0.1}
    unknowns = {"v1_speed_m_s": "uniform(3,15)", "v2_speed_m_s": "uniform(3,15)"}
    probe = crash_evidence_toml(tmp_path / "probe.toml", unknowns,
                                {"v1_dv_m_s": (5.0, 0.5)}, known=known)
    evidence = load_evidence(probe)
    status, metrics = CrashForward(evidence)(np.array([list(RICSAC_TRUTH.values())]))
    assert status[0] == 0
    made = {name: (float(metrics[0, evidence.metric_names.index(name)]), sigma)
            for name, sigma in RICSAC_SIGMAS.items()}
    # 1200 forward runs (8 walkers): ci90 1.05 and 1.60 m/s wide, as narrow as after
    # 2400 (1.08, 1.50 m/s), for 40 % less time
    path = crash_evidence_toml(tmp_path / "e.toml", unknowns, made,
                               {"walkers": 8, "block": 50, "max_runs": 1200, "seed": 2}, known)
    result = reconstruct(path, tmp_path / "out", include_invalid=True)  # RICSAC: all invalid
    for key, truth in RICSAC_TRUTH.items():
        u = result.summary["unknowns"][key]
        assert u["ci90"][0] <= truth <= u["ci90"][1], (key, u["ci90"])
        assert u["ci90"][1] - u["ci90"][0] < 0.3 * 12 * 0.9  # the prior's ci90: 10.8 m/s
        assert u["listed_unit"] == "m/s"
    assert (tmp_path / "out" / "best_fit" / "case.toml").is_file()


# --- heading residuals -------------------------------------------------------------------

class _Fixed:
    """A forward model that returns given metrics (the likelihood alone is under test)."""

    def __init__(self, evidence, values: dict):
        self.keys = evidence.keys
        self.row = np.zeros(len(evidence.metric_names))
        for name, value in values.items():
            self.row[evidence.metric_names.index(name)] = value
        self.runs, self.physics_s = 0, 0.0

    def __call__(self, theta):
        return np.zeros(len(theta), dtype=np.int64), np.tile(self.row, (len(theta), 1))


@pytest.mark.parametrize("given, predicted, residual", [
    (math.radians(179), math.radians(-179), math.radians(2)),  # across +-pi: 2 deg
    (math.radians(-179), math.radians(179), math.radians(-2)),
    (1.0, 1.0 + 4 * math.pi + 0.1, 0.1),  # two more turns: the same pose
    (0.3, 0.2, -0.1),
])
def test_a_rest_heading_is_compared_on_the_circle(tmp_path, given, predicted, residual):
    from pitsim.studies.reconstruct.posterior import Posterior

    sigma = 0.05
    path = evidence_toml(tmp_path / "e.toml", {"speed": "uniform(13,27)"},
                         {"pursuer_rest_heading_rad": (given, sigma),
                          "heading_change_rad": (given, sigma)})
    evidence = load_evidence(path)
    assert list(evidence.wrapped) == [True, False]
    posterior = Posterior(evidence, _Fixed(evidence, {"pursuer_rest_heading_rad": predicted,
                                                      "heading_change_rad": given}))
    out = posterior(np.array([[20.0]]))
    assert out[0, 0] == pytest.approx(-0.5 * (residual / sigma) ** 2, rel=1e-9)
    assert out[0, 1] == pytest.approx(given + residual, abs=1e-12)  # reported on given's branch


def test_a_heading_change_is_compared_as_it_is(tmp_path):
    """A spin of one more turn is another outcome: 2 pi apart is 2 pi apart."""
    from pitsim.studies.reconstruct.posterior import Posterior

    path = evidence_toml(tmp_path / "e.toml", {"speed": "uniform(13,27)"},
                         {"heading_change_rad": (-3.4, 0.1)})
    evidence = load_evidence(path)
    posterior = Posterior(evidence, _Fixed(evidence, {"heading_change_rad": -3.4 + 2 * math.pi}))
    out = posterior(np.array([[20.0]]))
    assert out[0, 0] == pytest.approx(-0.5 * (2 * math.pi / 0.1) ** 2)
    assert out[0, 1] == pytest.approx(-3.4 + 2 * math.pi)


def test_the_facade_runs_the_command_s_reconstruction(tmp_path, capsys):
    import pitsim

    m = truth_metrics()
    path = evidence_toml(tmp_path / "e.toml", {"lateral_clearance": "uniform(0.4,1.2)"},
                         {"first_contact_time_s": (m.first_contact_time_s, 0.05)},
                         {**SMALL, "max_runs": 600}, {**KNOWN, "steering_rate": 260})
    made = pitsim.reconstruct(path, out=tmp_path / "a", progress=True)
    assert made["unknowns"] == reconstruct(path, tmp_path / "b").summary["unknowns"]
    assert made == json.loads((tmp_path / "a" / "reconstruction.json").read_text())
    assert "R-hat" in capsys.readouterr().err
    with pytest.raises(pitsim.ConfigError, match="holds a reconstruction"):
        pitsim.reconstruct(path, out=tmp_path / "a")
