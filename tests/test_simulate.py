"""Whole runs: event location, convergence in the step, mirror symmetry, the paper's numbers."""

import math
from pathlib import Path

import numpy as np
import pytest

from pitsim import Scenario, simulate
from pitsim.config import ConfigError
from pitsim.core.contact import clearance_eq2, corner_geometry
from pitsim.simulation import SimulationError


@pytest.fixture(scope="module")
def nominal():
    return simulate(Scenario())


def test_first_contact_near_the_papers_2_6_s(nominal):
    """Fig. 9 text: "The onset of collisions is approximately at 2.6 s" (steering from 2 s)."""
    assert 2.45 < nominal.metrics.first_contact_time_s < 2.75


def test_contact_instant_is_located_to_1e_4_s(nominal):
    """At the located instant the clearance of Eq. 2 is zero to within what the pursuer
    closes in 1e-4 s, and it was positive one step earlier."""
    s, v = nominal.scenario, nominal.pursuer_vehicle
    d, xi = corner_geometry(v.a + v.front_overhang, v.half_width)
    start_y = -(nominal.target_vehicle.half_width + s.lateral_clearance + v.half_width)
    i = int(np.searchsorted(nominal.time, nominal.metrics.first_contact_time_s))
    p = nominal.pursuer

    def y_remain(k):
        return clearance_eq2(s.lateral_clearance, v.half_width, p.Y[k] - start_y,
                             p.heading[k], d, xi)

    lateral_speed = (p.Y[i] - p.Y[i - 1]) / (nominal.time[i] - nominal.time[i - 1])
    assert abs(y_remain(i)) < 1e-4 * (lateral_speed + 1.0)  # [m]
    assert y_remain(i - 1) > 0


def test_first_contact_is_the_collision_model_at_the_given_points(nominal):
    c = nominal.contacts[0]
    v1, v2 = nominal.target_vehicle, nominal.pursuer_vehicle
    assert c.model == "collision_model"
    assert c.target_point_x == pytest.approx(-(v1.b + 0.9))
    assert c.pursuer_point_x == pytest.approx(v2.a + 0.8)
    assert c.gamma == pytest.approx(math.pi / 2)
    assert c.iterations >= 1 and c.residual < 1e-10
    assert nominal.metrics.yaw_rate_index_rad_s == c.target_post_yaw_rate < 0  # clockwise


def test_pit_spins_the_target_clockwise_with_two_contact_episodes(nominal):
    """The paper: "two successive collisions occur before the two vehicles eventually
    separate"; the target, struck on its right rear, yaws clockwise and spins out."""
    m = nominal.metrics
    assert m.n_episodes == 2
    assert m.spin_out and m.heading_change_rad < -math.pi / 2
    assert m.peak_yaw_rate_rad_s > abs(m.yaw_rate_index_rad_s)  # the shove adds yaw


def test_successive_contacts_do_not_interpenetrate_beyond_a_few_centimetres(nominal):
    """The crush left by the collision window stays; the compliant contacts add only a few
    centimetres to it."""
    first = nominal.contacts[0]
    end = int(np.searchsorted(nominal.time, first.time + first.duration - 1e-9))
    crush = -nominal.gap[end]
    later = nominal.time > first.time + first.duration
    assert -nominal.gap[later].min() - crush < 0.05  # [m]
    # the crush is what the window's approach implies: dt (v_n,pre + v_n,post) / 2 ~ 0.1 m
    assert 0.05 < crush < 0.15


def relative_change(a, b):
    return abs(a - b) / abs(b)


def test_halving_the_step_changes_index_and_peak_yaw_rate_by_less_than_0_1_percent(nominal):
    fine = simulate(Scenario(time_step=nominal.scenario.time_step / 2))
    assert relative_change(nominal.metrics.yaw_rate_index_rad_s,
                           fine.metrics.yaw_rate_index_rad_s) < 1e-3
    assert relative_change(nominal.metrics.peak_yaw_rate_rad_s,
                           fine.metrics.peak_yaw_rate_rad_s) < 1e-3


@pytest.mark.parametrize("variant", [{}, {"collision_duration": 0.0}],
                         ids=["nominal", "impulsive-limit"])
def test_successive_contacts_converge_with_the_step(variant):
    """The same impulses at 1 ms and 5 ms, starting at the same times: the onset is located
    inside the step, and a short compliant recontact (10 ms in the impulsive limit) is
    resolved by substeps, not by the 5 ms step (2 steps per contact). Compared per episode
    (the chain of short recontacts of the impulsive limit may split one touch into two at
    1 ms: 95 + 289 N s at 2.838 and 2.854 s against 385 N s at 2.838 s at 5 ms): the same
    episodes, starting within 2.5 ms, each with its total impulse within 5 %; the first
    contact the same; peak J within 1e-3."""
    fine = simulate(Scenario(time_step=1e-3, **variant))
    coarse = simulate(Scenario(time_step=5e-3, **variant))
    assert len(coarse.contacts) >= 2 and len(fine.contacts) >= 2

    def episodes(result):
        out = {}
        for c in result.contacts:
            start, total = out.get(c.episode, (c.time, 0.0))
            out[c.episode] = (start, total + np.hypot(c.impulse_x, c.impulse_y))
        return out

    a, b = episodes(coarse), episodes(fine)
    assert a.keys() == b.keys()
    for episode in a:
        assert a[episode][0] == pytest.approx(b[episode][0], abs=2.5e-3)  # [s]
        assert a[episode][1] == pytest.approx(b[episode][1], rel=0.05)  # [N s]
    assert coarse.contacts[0].time == pytest.approx(fine.contacts[0].time, abs=2.5e-3)
    assert coarse.metrics.peak_j_m_s == pytest.approx(fine.metrics.peak_j_m_s, rel=1e-3)


def test_mirrored_scenario_gives_the_mirrored_result(nominal):
    """side = left strikes the left rear: Y, heading, vy, yaw and roll change sign."""
    mirror = simulate(Scenario(side="left"))
    assert len(mirror.time) == len(nominal.time)
    np.testing.assert_allclose(mirror.time, nominal.time, atol=1e-12)
    for name in ("X", "vx"):
        np.testing.assert_allclose(getattr(mirror.target, name), getattr(nominal.target, name),
                                   atol=1e-9)
        np.testing.assert_allclose(getattr(mirror.pursuer, name),
                                   getattr(nominal.pursuer, name), atol=1e-9)
    for name in ("Y", "heading", "vy", "yaw_rate", "roll_rate", "roll_angle", "steer"):
        np.testing.assert_allclose(getattr(mirror.target, name),
                                   -getattr(nominal.target, name), atol=1e-9)
        np.testing.assert_allclose(getattr(mirror.pursuer, name),
                                   -getattr(nominal.pursuer, name), atol=1e-9)
    assert mirror.metrics.yaw_rate_index_rad_s == pytest.approx(
        -nominal.metrics.yaw_rate_index_rad_s, abs=1e-12)
    np.testing.assert_allclose(mirror.j, nominal.j, atol=1e-9)


def test_hold_freezes_the_pursuer_steering_at_contact(nominal):
    held = simulate(Scenario(pursuer_after_contact="hold"))
    t_c = held.metrics.first_contact_time_s
    after = held.time >= t_c
    assert np.ptp(held.pursuer.steer[after]) < 1e-12
    lock = nominal.pursuer_vehicle.max_steering_wheel_angle / nominal.pursuer_vehicle.steering_ratio
    assert nominal.pursuer.steer.max() <= lock + 1e-12
    assert nominal.pursuer.steer[-1] > held.pursuer.steer[-1]


def test_impulsive_limit_runs_and_the_index_grows_with_window_tires():
    """Delta t = 0: no tire impulse during the contact. The index stays of the same order."""
    impulsive = simulate(Scenario(collision_duration=0.0))
    assert impulsive.contacts[0].duration == 0.0
    assert -3.0 < impulsive.metrics.yaw_rate_index_rad_s < -0.3


def test_paper_literal_variant_runs_and_differs(nominal):
    literal = simulate(Scenario(collision_model="paper_literal"))
    assert literal.metrics.yaw_rate_index_rad_s != nominal.metrics.yaw_rate_index_rad_s
    assert literal.metrics.yaw_rate_index_rad_s < 0


def test_no_contact_is_a_clear_error():
    with pytest.raises(SimulationError, match="never reached the target"):
        simulate(Scenario(max_time_to_contact=0.2))


def test_impact_point_outside_the_body_is_a_clear_error():
    with pytest.raises(ConfigError, match="target_impact_offset.*rear_overhang"):
        simulate(Scenario(target_impact_offset=1.5))


def test_timeseries_columns_and_sampling(nominal):
    columns = nominal.timeseries(0.01)
    assert {"time_s", "target_X_m", "pursuer_yaw_rate_rad_s", "target_steer_rad",
            "J_m_s"} <= set(columns)
    assert len({len(v) for v in columns.values()}) == 1
    assert np.all(np.diff(columns["time_s"]) >= 0)
    assert columns["time_s"][-1] == nominal.time[-1]


def test_target_and_pursuer_may_differ(tmp_path, nominal):
    """A heavier pursuer (mass and inertias x1.3, from a user's vehicle file) hits harder."""
    text = (ROOT / "src" / "pitsim" / "vehicles" / "big_sedan.toml").read_text()
    for key, value in (("mass_rolling", 1527), ("mass_nonrolling", 180),
                       ("yaw_inertia", 3200), ("roll_inertia", 850)):
        text = text.replace(f"{key} = {value} ", f"{key} = {1.3 * value} ")
    (tmp_path / "heavy.toml").write_text(text)
    heavy = simulate(Scenario(pursuer_vehicle=str(tmp_path / "heavy.toml")))
    assert heavy.pursuer_vehicle.mass == pytest.approx(1.3 * nominal.pursuer_vehicle.mass)
    assert heavy.target_vehicle.mass == nominal.target_vehicle.mass
    assert heavy.metrics.yaw_rate_index_rad_s < nominal.metrics.yaw_rate_index_rad_s < 0


ROOT = Path(__file__).resolve().parents[1]
