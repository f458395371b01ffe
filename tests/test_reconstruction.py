"""Impact reconstruction: Brach's planar impact against an independent closed form, a barrier,
the impulse ratio as the field gives it, the per-car outputs, and the published crash tests."""

import csv
import json
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pitsim.config import ImpactCase, load_impact_case, load_scenario
from pitsim.core.impact import (
    BRANCH_ENERGY_LIMITED,
    CONSISTENT,
    LINEAR_INCREMENT,
    RATIO_COULOMB,
    RATIO_PERCENT_CRITICAL,
    RATIO_SIGNED,
    PlanarBody,
    planar_impact,
    solve_impact_ratio,
)
from pitsim.core.tires import SLIP_BOUNDED
from pitsim.core.types import ContactGeometry, ImpactCoefficients, ModelOptions, VehicleState
from pitsim.reconstruction import (
    MIN_CONTACT_DISTANCE,
    clock_position,
    principal_direction_of_force,
    solve_case_table,
    solve_impact_case,
)
from pitsim.validation import case_table

OPTIONS = ModelOptions(0.8, SLIP_BOUNDED, CONSISTENT, LINEAR_INCREMENT)


def rot(angle, x, y):
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


def rigid_body_impact(cars, n, e, rule, value):
    """Planar rigid-body impact written out as the momentum equations of both bodies, in one
    frame, solved as one linear system (independent of pitsim's compliance-matrix form).

    cars: two dicts (m, i, r, v, w), m = None for a fixed barrier. Unknowns: v1', w1', v2',
    w2', P (the impulse on body 1). Rows: m1 (v1' - v1) = P, i1 (w1' - w1) = r1 x P, the same
    for body 2 with -P (or v2' = 0, w2' = 0 for a barrier), (u'.n) = -e (u.n), and either
    u'.t = 0 (sticking) or P.t = mu P.n. rule: "pct" (value % of the sticking ratio),
    "signed" (mu = value) or "coulomb" (|mu| <= value, Coulomb friction). Then, if the impact
    would create kinetic energy, mu is lowered towards 0 by bisection until it does not.
    Returns (post velocities [(vx, vy, w)] * 2, mu_0, mu used, P).
    """
    t = (-n[1], n[0])

    def solve(mu):
        a = np.zeros((8, 8))
        rhs = np.zeros(8)
        for k, car in enumerate(cars):
            o = 3 * k
            sign = 1.0 if k == 0 else -1.0
            if car["m"] is None:
                a[o, o] = a[o + 1, o + 1] = a[o + 2, o + 2] = 1.0
                continue
            a[o, o] = a[o + 1, o + 1] = car["m"]
            a[o, 6] = -sign
            a[o + 1, 7] = -sign
            rhs[o] = car["m"] * car["v"][0]
            rhs[o + 1] = car["m"] * car["v"][1]
            a[o + 2, o + 2] = car["i"]
            a[o + 2, 6] = sign * car["r"][1]  # -(r x P) = -(rx Py - ry Px)
            a[o + 2, 7] = -sign * car["r"][0]
            rhs[o + 2] = car["i"] * car["w"]

        def point_row(k, direction):  # coefficients of (v', w') in point velocity . dir
            row = np.zeros(8)
            o = 3 * k
            r = cars[k]["r"]
            row[o], row[o + 1] = direction
            row[o + 2] = -r[1] * direction[0] + r[0] * direction[1]
            return row

        def point_velocity(k, direction):
            c = cars[k]
            if c["m"] is None:
                return 0.0
            return ((c["v"][0] - c["w"] * c["r"][1]) * direction[0]
                    + (c["v"][1] + c["w"] * c["r"][0]) * direction[1])

        a[6] = point_row(0, n) - point_row(1, n)
        rhs[6] = -e * (point_velocity(0, n) - point_velocity(1, n))
        if mu is None:
            a[7] = point_row(0, t) - point_row(1, t)
        else:
            a[7, 6], a[7, 7] = t[0] - mu * n[0], t[1] - mu * n[1]
        z = np.linalg.solve(a, rhs)
        return z

    def normal_tangential(z):
        return z[6] * n[0] + z[7] * n[1], z[6] * t[0] + z[7] * t[1]

    def energy(z):
        total = 0.0
        for k, c in enumerate(cars):
            if c["m"] is not None:
                o = 3 * k
                total += 0.5 * c["m"] * (z[o] ** 2 + z[o + 1] ** 2) + 0.5 * c["i"] * z[o + 2] ** 2
                total -= 0.5 * c["m"] * (c["v"][0] ** 2 + c["v"][1] ** 2) + 0.5 * c["i"] * c[
                    "w"] ** 2
        return total

    stick = solve(None)
    pn, pt = normal_tangential(stick)
    mu0 = pt / pn
    if rule == "pct":
        mu = value / 100 * mu0
    elif rule == "signed":
        mu = value
    elif pn > 0 and abs(pt) <= value * pn:
        mu = mu0
    else:
        mu = math.copysign(value, pt)
    z = solve(mu)
    if energy(z) > 0:
        lo, hi = 0.0, mu
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if energy(solve(mid)) <= 0:
                lo = mid
            else:
                hi = mid
        mu = lo
        z = solve(mu)
    return [tuple(z[0:3]), tuple(z[3:6])], mu0, mu, tuple(z[6:8])


def case_dict(c):
    """An ImpactCase (SI numbers) of a drawn configuration."""
    rule_key = {"pct": "impulse_ratio_pct_critical", "signed": "impulse_ratio",
                "coulomb": "tangential_ratio"}[c["rule"]]
    car2 = ({"vehicle": "barrier"} if c["barrier"] else
            {"mass": c["m2"], "yaw_inertia": c["i2"], "vx": c["v2x"], "vy": c["v2y"],
             "yaw_rate": math.degrees(c["w2"]), "contact_x": c["x2"], "contact_y": c["y2"]})
    return ImpactCase.model_validate({
        "normal_angle": c["gamma"], "relative_heading": c["theta2"], "restitution": c["e"],
        rule_key: c["value"],
        "car1": {"mass": c["m1"], "yaw_inertia": c["i1"], "vx": c["v1x"], "vy": c["v1y"],
                 "yaw_rate": math.degrees(c["w1"]), "contact_x": c["x1"], "contact_y": c["y1"]},
        "car2": car2})


def independent(c):
    """rigid_body_impact of a drawn configuration, in car 1's frame; car 2's results turned
    back into its own frame."""
    theta = math.radians(c["theta2"])
    cars = [{"m": c["m1"], "i": c["i1"], "r": (c["x1"], c["y1"]), "v": (c["v1x"], c["v1y"]),
             "w": c["w1"]}]
    if c["barrier"]:
        cars.append({"m": None, "i": None, "r": (0.0, 0.0), "v": (0.0, 0.0), "w": 0.0})
    else:
        cars.append({"m": c["m2"], "i": c["i2"], "r": rot(theta, c["x2"], c["y2"]),
                     "v": rot(theta, c["v2x"], c["v2y"]), "w": c["w2"]})
    gamma = math.radians(c["gamma"])
    (post_1, post_2), mu0, mu, impulse = rigid_body_impact(
        cars, (math.cos(gamma), math.sin(gamma)), c["e"], c["rule"], c["value"])
    if not c["barrier"]:
        post_2 = (*rot(-theta, post_2[0], post_2[1]), post_2[2])
    return post_1, post_2, mu0, mu, impulse


def approach_speed(c):
    """Normal velocity of car 1's contact point relative to car 2's (< 0: approaching)."""
    theta = math.radians(c["theta2"])
    gamma = math.radians(c["gamma"])
    u1 = (c["v1x"] - c["w1"] * c["y1"], c["v1y"] + c["w1"] * c["x1"])
    if c["barrier"]:
        u2 = (0.0, 0.0)
    else:
        u2 = rot(theta, c["v2x"] - c["w2"] * c["y2"], c["v2y"] + c["w2"] * c["x2"])
    return (u1[0] - u2[0]) * math.cos(gamma) + (u1[1] - u2[1]) * math.sin(gamma)


impacts = st.fixed_dictionaries({
    "m1": st.floats(800, 3000), "i1": st.floats(800, 6000),
    "m2": st.floats(800, 3000), "i2": st.floats(800, 6000),
    "x1": st.floats(-2.5, 2.5), "y1": st.floats(-1, 1),
    "x2": st.floats(-2.5, 2.5), "y2": st.floats(-1, 1),
    "v1x": st.floats(-30, 30), "v1y": st.floats(-5, 5), "w1": st.floats(-1.5, 1.5),
    "v2x": st.floats(-30, 30), "v2y": st.floats(-5, 5), "w2": st.floats(-1.5, 1.5),
    "gamma": st.floats(-180, 180), "theta2": st.floats(-180, 180), "e": st.floats(0, 0.95),
    "barrier": st.booleans(),
    "rule": st.sampled_from(["pct", "signed", "coulomb"]),
    "value": st.floats(0, 100),
}).map(lambda c: {**c, "value": {"pct": c["value"], "signed": c["value"] / 10 - 5,
                                 "coulomb": c["value"] / 40}[c["rule"]]})


@settings(max_examples=400)
@given(impacts)
def test_planar_solve_equals_the_rigid_body_closed_form(c):
    """Sticking and sliding, barrier and two cars, |ratio| up to 5, 0-100 % of mu0: pitsim's
    planar impact equals the momentum equations solved independently (to 1e-9 m/s, rad/s)."""
    assume(approach_speed(c) < -0.1)
    # an impact centre lies on a car's body, not within MIN_CONTACT_DISTANCE of its CG
    assume(math.hypot(c["x1"], c["y1"]) >= MIN_CONTACT_DISTANCE)
    assume(c["barrier"] or math.hypot(c["x2"], c["y2"]) >= MIN_CONTACT_DISTANCE)
    post_1, post_2, mu0, mu, impulse = independent(c)
    pn = impulse[0] * math.cos(math.radians(c["gamma"])) + \
        impulse[1] * math.sin(math.radians(c["gamma"]))
    assume(pn > 1.0)  # [N s]: a ratio that needs a pulling normal impulse is refused (below)
    out = solve_impact_case(case_dict(c))
    for car, post in (("target", post_1), ("pursuer", post_2)):
        got = out[car]["post"]
        assert abs(got["vx"] - post[0]) < 1e-9 and abs(got["vy"] - post[1]) < 1e-9
        assert abs(got["yaw_rate"] - post[2]) < 1e-9
    assert abs(out["ratio"]["critical_ratio"] - mu0) < 1e-9 * max(1.0, abs(mu0))
    assert abs(out["ratio"]["ratio_used"] - mu) < 1e-9 * max(1.0, abs(mu))
    if c["rule"] == "pct" and c["value"] == 100 and out["ratio"]["branch"] == "sticking":
        assert abs(mu - mu0) < 1e-12


def test_a_ratio_that_needs_a_pulling_normal_impulse_is_a_clear_error():
    """A case found by random search: mu = -3.32 lies beyond the pole A - mu C = 0 of
    Pn = -(1 + e) u_n / (A - mu C), where the impact would create no energy only with a
    pulling (negative) normal impulse: refused with the critical ratio for guidance."""
    from pitsim.config import ConfigError

    case = ImpactCase.model_validate({
        "normal_angle": -127.4246, "restitution": 0.2, "impulse_ratio": -3.3208,
        "car1": {"mass": 1500, "yaw_inertia": 2500, "vx": -4.0677, "vy": 2.7583,
                 "yaw_rate": math.degrees(-0.28684), "contact_x": -1.9481,
                 "contact_y": -0.7375},
        "car2": {"vehicle": "barrier"}})
    with pytest.raises(ConfigError, match="pulling normal impulse.*critical ratio -1.498"):
        solve_impact_case(case)


@settings(max_examples=200)
@given(impacts)
def test_momentum_is_conserved_and_energy_is_not_created(c):
    """Two cars: linear momentum and the angular momentum about the contact point are kept;
    the kinetic energy never grows (Brach's bound of the ratio); the shares add up."""
    assume(approach_speed(c) < -0.1)
    c = {**c, "barrier": False}
    assume(approach_speed(c) < -0.1)
    try:
        out = solve_impact_case(case_dict(c))
    except ValueError:  # a ratio that needs Pn < 0: tested above
        return
    theta = math.radians(c["theta2"])
    pre_1, post_1 = out["target"]["pre"], out["target"]["post"]
    pre_2, post_2 = out["pursuer"]["pre"], out["pursuer"]["post"]

    def momentum(pre_or_post_1, pre_or_post_2):
        v2 = rot(theta, pre_or_post_2["vx"], pre_or_post_2["vy"])
        return np.array([c["m1"] * pre_or_post_1["vx"] + c["m2"] * v2[0],
                         c["m1"] * pre_or_post_1["vy"] + c["m2"] * v2[1]])

    np.testing.assert_allclose(momentum(post_1, post_2), momentum(pre_1, pre_2), atol=1e-6)

    def angular_momentum(s1, s2):  # about the contact point, car 1's frame [kg m^2/s]
        r1 = (-c["x1"], -c["y1"])  # CG from the contact point
        r2 = tuple(-v for v in rot(theta, c["x2"], c["y2"]))
        v2 = rot(theta, s2["vx"], s2["vy"])
        return (c["m1"] * (r1[0] * s1["vy"] - r1[1] * s1["vx"]) + c["i1"] * s1["yaw_rate"]
                + c["m2"] * (r2[0] * v2[1] - r2[1] * v2[0]) + c["i2"] * s2["yaw_rate"])

    assert abs(angular_momentum(post_1, post_2) - angular_momentum(pre_1, pre_2)) < 1e-6
    assert out["energy_dissipated_J"] >= -1e-6  # [J]
    shares = out["target"]["energy_dissipated_share_J"] + \
        out["pursuer"]["energy_dissipated_share_J"]
    assert abs(shares - out["energy_dissipated_J"]) < 1e-6 * max(1.0, out["energy_dissipated_J"])


def barrier_case(car2, **ratio):
    return ImpactCase.model_validate({
        "normal_angle": "-105.4 deg", "restitution": 0.1, **ratio,
        "car1": {"vehicle": "ford_fusion_2008", "vx": "40 mph", "vy": "1 mph",
                 "yaw_rate": "5 deg/s", "contact_distance": "4.6 ft",
                 "contact_angle": "23.8 deg"},
        "car2": car2})


@pytest.mark.parametrize(("kind", "value"), [(RATIO_PERCENT_CRITICAL, 100.0),
                                           (RATIO_PERCENT_CRITICAL, 60.0),
                                           (RATIO_SIGNED, -1.0), (RATIO_COULOMB, 0.5)])
def test_barrier_is_the_limit_of_a_very_heavy_car(kind, value):
    """A body of 1e12 kg and 1e13 kg m^2 at rest, struck anywhere, gives the barrier's impulse
    to 1e-6 relative (the difference is of the order of the mass ratio, 1.6e-9)."""
    car = PlanarBody(1 / 1621.2, 1 / 3167.6, 1.28, 0.57, 17.9, 0.4, 0.1)
    gamma = math.radians(-105.4)
    barrier = planar_impact(car, PlanarBody(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), gamma, 0.1,
                            kind, value)
    heavy = planar_impact(car, PlanarBody(1e-12, 1e-13, -0.8, 1.9, 0.0, 0.0, 0.0), gamma, 0.1,
                          kind, value)
    for key in ("normal_impulse", "tangential_impulse", "critical_ratio", "ratio"):
        assert getattr(heavy, key) == pytest.approx(getattr(barrier, key), rel=1e-6)
    assert barrier.branch == heavy.branch


def test_barrier_takes_the_whole_energy_loss():
    out = solve_impact_case(barrier_case({"vehicle": "barrier"},
                                         impulse_ratio_pct_critical=80))
    assert out["pursuer"]["delta_v_m_s"] == 0.0 and out["pursuer"]["pdof_deg"] is not None
    assert out["target"]["energy_dissipated_share_J"] == pytest.approx(
        out["energy_dissipated_J"], rel=1e-12)


def test_signed_ratio_convention_and_branches():
    """A positive ratio pushes car 1 along t = n turned +90 deg; 100 % of mu0 sticks (the
    contact point stops sliding: u_t' = 0); 0 % is frictionless; a ratio beyond mu0 that
    would create energy is lowered."""
    base = barrier_case({"vehicle": "barrier"}, impulse_ratio_pct_critical=100)
    stick = solve_impact_case(base)
    assert stick["ratio"]["branch"] == "sticking"
    mu0 = stick["ratio"]["critical_ratio"]
    assert -2.5 < mu0 < -1.5  # small overlap: the large rearward impulse is tangential
    assert stick["tangential_impulse_N_s"] < 0
    gamma = math.radians(-105.4)
    post = stick["target"]["post"]
    point = (4.6 * 0.3048 * math.cos(math.radians(23.8)),
             4.6 * 0.3048 * math.sin(math.radians(23.8)))
    ux = post["vx"] - post["yaw_rate"] * point[1]
    uy = post["vy"] + post["yaw_rate"] * point[0]
    assert abs(-ux * math.sin(gamma) + uy * math.cos(gamma)) < 1e-9  # [m/s], sticks
    free = solve_impact_case(barrier_case({"vehicle": "barrier"},
                                          impulse_ratio_pct_critical=0))
    assert abs(free["tangential_impulse_N_s"]) < 1e-9
    positive = solve_impact_case(barrier_case({"vehicle": "barrier"}, impulse_ratio=0.3))
    assert positive["tangential_impulse_N_s"] > 0
    beyond = solve_impact_case(barrier_case({"vehicle": "barrier"}, impulse_ratio=3 * mu0))
    assert beyond["ratio"]["branch"] == "lowered to create no energy"
    assert abs(beyond["energy_dissipated_J"]) < 1e-6  # [J]: at the bound, none created
    assert abs(beyond["ratio"]["ratio_used"]) < 3 * abs(mu0)


def sedan_state(vx, vy, r):
    return VehicleState(0.0, 0.0, 0.0, vx, vy, r, 0.0, 0.0)


def test_percentage_of_mu0_over_a_window(sedan_params):
    """Delta t > 0: a percentage is of mu0 of the impulsive solve of the same pre-impact state
    (reported as the critical ratio), acting as a fixed signed ratio over the window; as
    Delta t -> 0 it becomes the impulsive solve at that percentage."""
    target, pursuer = sedan_state(17.88, 0.0, 0.0), sedan_state(17.0, 0.6, 0.4)
    g = ContactGeometry(-2.557, -0.93, 0.0, 1.833, 0.93, 0.0, math.radians(95),
                        math.radians(8))
    steering = (0.0, 0.0, 0.15, 0.16)

    def solve(kind, value, duration):
        return solve_impact_ratio(target, pursuer, g, ImpactCoefficients(0.3, value, duration),
                                  kind, steering, sedan_params, sedan_params, OPTIONS)

    impulsive, mu0, _, _ = solve(RATIO_PERCENT_CRITICAL, 70.0, 0.0)
    window, critical, used, _ = solve(RATIO_PERCENT_CRITICAL, 70.0, 0.1)
    assert window.converged and critical == pytest.approx(mu0, rel=1e-12)
    assert used == pytest.approx(0.7 * mu0, rel=1e-12)
    signed, _, _, _ = solve(RATIO_SIGNED, 0.7 * mu0, 0.1)
    assert abs(signed.target_yaw_rate - window.target_yaw_rate) < 1e-10
    pn = window.impulse_x * math.cos(g.gamma) + window.impulse_y * math.sin(g.gamma)
    pt = -window.impulse_x * math.sin(g.gamma) + window.impulse_y * math.cos(g.gamma)
    assert pt / pn == pytest.approx(0.7 * mu0, rel=1e-9)  # Eq. 12 with the signed ratio
    short, _, _, _ = solve(RATIO_PERCENT_CRITICAL, 70.0, 1e-5)
    for key in ("target_vx", "target_vy", "target_yaw_rate", "pursuer_yaw_rate"):
        assert abs(getattr(short, key) - getattr(impulsive, key)) < 1e-3  # [m/s, rad/s]


two_cars = impacts.filter(lambda c: c["rule"] != "coulomb").map(
    lambda c: {**c, "barrier": False})


@settings(max_examples=100, suppress_health_check=[HealthCheck.filter_too_much,
                                                   HealthCheck.too_slow])
@given(two_cars)
def test_collision_model_at_zero_duration_equals_the_closed_form(planar_params, c):
    """The 12-unknown model of full vehicles (roll decoupled: a planar body) at Delta t = 0,
    signed ratios and percentages of mu0: the same independent closed form."""
    m = planar_params.mass_rolling + planar_params.mass_nonrolling
    c = {**c, "m1": m, "m2": m, "i1": planar_params.yaw_inertia,
         "i2": planar_params.yaw_inertia}  # (the Coulomb rule is tested in test_impact.py)
    assume(approach_speed(c) < -0.1 and abs(c["v1x"]) > 1 and abs(c["v2x"]) > 1)
    post_1, post_2, mu0, mu, impulse = independent(c)
    pn = impulse[0] * math.cos(math.radians(c["gamma"])) + \
        impulse[1] * math.sin(math.radians(c["gamma"]))
    assume(pn > 1.0)
    g = ContactGeometry(c["x1"], c["y1"], 0.0, c["x2"], c["y2"], 0.0,
                        math.radians(c["gamma"]), math.radians(c["theta2"]))
    kind = RATIO_PERCENT_CRITICAL if c["rule"] == "pct" else RATIO_SIGNED
    res, critical, used, branch = solve_impact_ratio(
        sedan_state(c["v1x"], c["v1y"], c["w1"]), sedan_state(c["v2x"], c["v2y"], c["w2"]), g,
        ImpactCoefficients(c["e"], c["value"], 0.0), kind, (0.0, 0.0, 0.0, 0.0),
        planar_params, planar_params, OPTIONS)
    assert res.converged
    # the energy bound is found by bisection in the 12-unknown model, to 1e-10 in the ratio
    tol = 1e-8 if branch == BRANCH_ENERGY_LIMITED else 1e-9  # [m/s, rad/s]
    assert abs(res.target_vx - post_1[0]) < tol and abs(res.target_vy - post_1[1]) < tol
    assert abs(res.target_yaw_rate - post_1[2]) < tol
    assert abs(res.pursuer_vx - post_2[0]) < tol and abs(res.pursuer_vy - post_2[1]) < tol
    assert abs(res.pursuer_yaw_rate - post_2[2]) < tol
    assert abs(critical - mu0) < 1e-9 * max(1.0, abs(mu0))
    assert abs(used - mu) < 1e-8 * max(1.0, abs(mu))


# --- the published crash tests -------------------------------------------------------------

# Tolerances, computed minus published. The Rose et al. cases are their own planar-impact
# results for rounded inputs (ft and deg to 0.1, outputs to 3-4 digits): |dV| to 0.5 %,
# |dyaw| to 1.5 deg/s. The IIHS cases are measured: Brach's fitted e, % of mu0 and geometry
# (printed to 3 digits) reproduce the measured |dV| within 1.5 % and its direction within
# 2.5 deg, the yaw-rate change within 5 deg/s, except where the fit itself is off: CF10017
# (-9.3 deg/s) and CF10023 (+5.9 % |dV|, -50 deg/s: the fitted parameters give 146 deg/s for
# the measured 196; docs/validation.md).
TOLERANCE = {"published planar-impact analysis": (0.5, 1.5),
             "measured in the crash test": (1.5, 5.0)}
FIT_MISFIT = {"brach_CF10017": (1.5, 10.0), "brach_CF10023": (6.0, 51.0)}


def test_every_published_case_is_reproduced():
    rows, errors = solve_case_table(case_table())
    assert errors == [] and len(rows) == 9
    for row in rows:
        dv_pct, dyaw = FIT_MISFIT.get(row["case_id"], TOLERANCE[row["reference_kind"]])
        for car in ("v1", "v2"):
            if row.get(f"ref_{car}_dv_m_s") is None:
                continue
            assert abs(row[f"err_{car}_dv_pct"]) < dv_pct, row["case_id"]
            assert abs(row[f"err_{car}_dyaw_rate_deg_s"]) < dyaw, row["case_id"]
        if row.get("err_v1_dv_direction_deg") is not None:
            assert abs(row["err_v1_dv_direction_deg"]) < 2.5, row["case_id"]  # [deg]
    # the sign the source lists for Rose 4363's car 1 (+31 deg/s) is not the planar model's
    rose = next(r for r in rows if r["case_id"] == "rose_4363")
    assert rose["v1_dyaw_rate_deg_s"] == pytest.approx(-31.4, abs=0.05)


@pytest.mark.parametrize(("preset", "case_id", "car"), [
    ("ford_fusion_2008", "brach_CF10017", "v1"), ("ford_fusion_2009", "brach_CF11016", "v1"),
    ("honda_accord_1997", "rose_4363", "v1"), ("chevy_blazer_1997", "rose_4363", "v2"),
    ("chevy_trailblazer_2002", "rose_4364", "v2")])
def test_presets_are_the_vehicles_of_the_tests(preset, case_id, car):
    from pitsim.config import load_impact_vehicle

    vehicle = load_impact_vehicle(preset)
    with case_table().open() as stream:
        row = next(r for r in csv.DictReader(stream) if r["case_id"] == case_id)
    assert vehicle.mass == pytest.approx(float(row[f"{car}_mass_kg"]), rel=1e-9)
    assert vehicle.yaw_inertia == pytest.approx(float(row[f"{car}_yaw_inertia_kg_m2"]),
                                                rel=1e-9)
    assert "SAE 2006-01-0908" in vehicle.source or "Brach" in vehicle.source


def test_validate_writes_the_table_figure_and_summary(tmp_path):
    from pitsim.validation import run_validation

    made = run_validation(tmp_path)
    for name in ("results.csv", "validation.csv", "validation.md", "validation.png",
                 "validation_summary.json"):
        assert (tmp_path / name).stat().st_size > 200
    groups = json.loads((tmp_path / "validation_summary.json").read_text())["groups"]
    assert set(groups) == {"measured IIHS tests", "published analyses"}
    assert groups["published analyses"]["dv_pct"]["largest"] < 0.5  # [%]
    assert groups["measured IIHS tests"]["dv_pct"]["median"] < 1.5  # [%]
    assert len(made["comparison"]) == 11  # 7 IIHS cars, 2 x 2 NHTSA cars


# --- the command line ---------------------------------------------------------------------

def cli(*args):
    from typer.testing import CliRunner

    from pitsim.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def row_toml(row):
    """One case-table row written as an impact TOML file ([car1], [car2], SI numbers)."""
    def car(prefix):
        if row[f"{prefix}_name"] == "barrier":
            return 'vehicle = "barrier"\n'
        return "".join(f"{key} = {row[f'{prefix}_{column}']}\n" for key, column in (
            ("mass", "mass_kg"), ("yaw_inertia", "yaw_inertia_kg_m2"), ("vx", "vx_m_s"),
            ("vy", "vy_m_s"), ("yaw_rate", "yaw_rate_deg_s"), ("contact_x", "impact_x_m"),
            ("contact_y", "impact_y_m")))
    return (f"normal_angle = {row['normal_angle_deg']}\n"
            f"relative_heading = {row['relative_heading_deg']}\n"
            f"restitution = {row['restitution']}\n"
            f"impulse_ratio_pct_critical = {row['impulse_ratio_pct_critical']}\n"
            f"[car1]\n{car('v1')}[car2]\n{car('v2')}")


def test_case_table_round_trips(tmp_path):
    """pitsim impact CASES.csv gives, per case, the numbers of pitsim impact CASE.toml."""
    result = cli("impact", case_table(), "--out", tmp_path)
    assert result.exit_code == 0, result.output
    with (tmp_path / "results.csv").open() as stream:
        table = {r["case_id"]: r for r in csv.DictReader(stream)}
    with case_table().open() as stream:
        cases = list(csv.DictReader(stream))
    assert set(table) == {r["case_id"] for r in cases}
    for row in cases:
        path = tmp_path / f"{row['case_id']}.toml"
        path.write_text(row_toml(row))
        single = cli("impact", path, "--json")
        assert single.exit_code == 0, single.output
        data = json.loads(single.output)
        got = table[row["case_id"]]
        for prefix, car in (("v1", "target"), ("v2", "pursuer")):
            for column, key in (("dv_m_s", "delta_v_m_s"), ("pdof_deg", "pdof_deg"),
                                ("dyaw_rate_deg_s", "delta_yaw_rate_deg_s"),
                                ("energy_dissipated_share_J", "energy_dissipated_share_J")):
                expected = data[car][key]
                if expected is None:
                    assert got[f"{prefix}_{column}"] == ""
                else:
                    assert float(got[f"{prefix}_{column}"]) == pytest.approx(expected,
                                                                             rel=1e-12,
                                                                             abs=1e-9)
        assert float(got["critical_ratio"]) == pytest.approx(
            data["ratio"]["critical_ratio"], rel=1e-12)


def test_bad_rows_are_named_by_case_and_column_and_the_others_computed(tmp_path):
    with case_table().open() as stream:
        reader = csv.DictReader(stream)
        columns = reader.fieldnames
        rows = list(reader)
    rows[0]["v1_vx_m_s"] = "fast"
    rows[2]["restitution"] = "1.4"
    rows[3]["v1_mass_kg"] = ""
    bad = tmp_path / "cases.csv"
    with bad.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    result = cli("impact", bad, "--out", tmp_path / "out")
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 3, result.stderr
    assert "case rose_4363: column v1_vx_m_s: cannot read 'fast' as a quantity in m/s" in \
        lines[0]
    assert "case brach_CF10017: column restitution = 1.4 is out of range: must be between " \
           "0 and 1" in lines[1]
    assert "case brach_CF10023: column v1_mass_kg: missing" in lines[2]
    with (tmp_path / "out" / "results.csv").open() as stream:
        out = list(csv.DictReader(stream))
    assert [r["error"] != "" for r in out] == [True, False, True, True] + [False] * 5
    assert float(out[1]["v1_dv_m_s"]) > 10  # the good rows are computed


def test_a_table_with_a_missing_column_is_one_clear_error(tmp_path):
    bad = tmp_path / "cases.csv"
    text = case_table().read_text().splitlines()
    bad.write_text("\n".join([text[0].replace(",restitution", ",restitutio"), *text[1:]]))
    result = cli("impact", bad, "--out", tmp_path)
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "missing column(s) restitution" in lines[0]
    assert "unknown column(s) restitutio" in lines[0]


@pytest.mark.parametrize(("change", "needles"), [
    ("impulse_ratio_pct_critical = 100", ("impulse_ratio_pct_critical = 100\nimpulse_ratio "
                                          "= -2", "give one impulse ratio")),
    ("impulse_ratio_pct_critical = 100", ("impulse_ratio = inf", "finite")),
    ("impulse_ratio_pct_critical = 100", ("impulse_ratio_pct_critical = 120",
                                          "between 0 and 100")),
    ('vx = "58.69 ft/s"', ('vx = "58.69 kg"', "not convertible to m/s")),
    ('contact_angle = "23.8 deg"', ("", "contact_angle: missing")),
    ('vehicle = "barrier"', ('vehicle = "barrier"\nvx = 3', "a barrier is at rest")),
    ('vx = "58.69 ft/s"', ('vx = "58.69 ft/s"\nroll_rate = 5', "car1.roll_rate: a planar")),
    ("restitution = 0.0", ("restitution = 0.0\ncollision_duration = 0.1",
                           "only the impulsive limit")),
    ('normal_angle = "-105.4 deg"', ('normal_angle = "74.6 deg"', "do not approach")),
])
def test_bad_values_in_an_impact_file_are_one_clear_line(tmp_path, change, needles):
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "impact_barrier.toml"
    text = example.read_text()
    replacement, needle = needles
    lines = [replacement if line.split("#")[0].strip() == change else line
             for line in text.splitlines()]
    bad = tmp_path / "impact.toml"
    bad.write_text("\n".join(lines))
    result = cli("impact", bad)
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and needle in errors[0], result.stderr
    assert "Traceback" not in result.output


def test_impact_json_is_strict_at_zero_duration(tmp_path):
    """Full vehicles in the impulsive limit: no peak force (null, not Infinity)."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "impact.toml"
    path = tmp_path / "impact.toml"
    path.write_text(example.read_text().replace("collision_duration = 0.1",
                                                "collision_duration = 0.0"))
    result = cli("impact", path, "--json")
    assert result.exit_code == 0, result.output

    def refuse(name):
        raise AssertionError(f"{name} in JSON")

    data = json.loads(result.stdout, parse_constant=refuse)
    assert data["peak_force_N"] is None
    assert data["model"].startswith("collision model")
    # full 4-DOF vehicles: the energy includes the roll motion; nothing is created
    assert data["energy_dissipated_J"] > 0


def test_pdof_and_clock_position():
    """SAE J224 convention: the direction the force comes from, clockwise from ahead."""
    assert principal_direction_of_force(-1.0, 0.0) == 0.0 and clock_position(0.0) == 12
    assert principal_direction_of_force(0.0, 1.0) == 90.0 and clock_position(90.0) == 3
    assert principal_direction_of_force(1.0, 0.0) == 180.0 and clock_position(180.0) == 6
    assert principal_direction_of_force(0.0, -1.0) == 270.0 and clock_position(270.0) == 9
    assert principal_direction_of_force(0.0, 0.0) is None and clock_position(None) is None
    assert clock_position(345.0) == 12 and clock_position(344.0) == 11


def test_run_summary_has_the_impact_outputs():
    """pitsim run, impulsive first contact: the target's delta-V (of its mass centre, the
    sprung mass swinging as it rolls) is the impulse over its mass (no tire force acts in
    zero time), pushed from the right rear (PDOF 90-180 deg, about
    4-5 o'clock), and the energy shares add up to the loss."""
    from pitsim.config import Scenario
    from pitsim.simulation import simulate

    result = simulate(Scenario(collision_duration=0.0, duration_after_contact=0.5))
    contact = result.summary()["contacts"][0]
    mass = result.target_vehicle.mass
    assert contact["target_delta_v_x_m_s"] == pytest.approx(contact["impulse_x_N_s"] / mass,
                                                            abs=1e-9)
    assert contact["target_delta_v_y_m_s"] == pytest.approx(contact["impulse_y_N_s"] / mass,
                                                            abs=1e-9)
    assert 90 < contact["target_pdof_deg"] < 180
    assert contact["energy_dissipated_J"] > 0
    assert contact["target_energy_dissipated_share_J"] + contact[
        "pursuer_energy_dissipated_share_J"] == pytest.approx(contact["energy_dissipated_J"])
    json.dumps(result.summary(), allow_nan=True)


# --- files named in a TOML and planar vehicles ----------------------------------------------

def test_files_in_a_toml_resolve_from_its_folder(tmp_path, monkeypatch):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    folder = tmp_path / "case"
    folder.mkdir()
    preset = (root / "src" / "pitsim" / "vehicles" / "big_sedan.toml").read_text()
    (folder / "heavy.toml").write_text(preset.replace("mass_rolling = 1527",
                                                      "mass_rolling = 1827"))
    (folder / "run.toml").write_text('target_vehicle = "heavy.toml"\n'
                                     'pursuer_vehicle = "big_sedan"\n')
    monkeypatch.chdir(tmp_path)  # not the TOML's folder
    scenario = load_scenario(folder / "run.toml")
    assert Path(scenario.target_vehicle) == folder / "heavy.toml"
    assert scenario.pursuer_vehicle == "big_sedan"  # then presets
    (folder / "planar.toml").write_text('mass = "3000 lb"\nyaw_inertia = "2000 slug*ft**2"\n')
    (folder / "impact.toml").write_text(
        'normal_angle = 180\nrestitution = 0.1\n[car1]\nvehicle = "planar.toml"\nvx = 10\n'
        'contact_x = 2\ncontact_y = 0\n[car2]\nvehicle = "barrier"\n')
    out = solve_impact_case(load_impact_case(folder / "impact.toml"))
    assert out["target"]["delta_v_m_s"] == pytest.approx(11.0, rel=1e-9)  # head-on: (1+e) v
    missing = tmp_path / "other.toml"
    missing.write_text('target_vehicle = "cars/nope.toml"\n')
    from pitsim.config import ConfigError
    from pitsim.config.files import shown_name
    from pitsim.simulation import simulate

    # the path from the TOML's folder, as error messages show a file name (cut to 80
    # characters: under pytest-xdist the temporary folder is longer)
    shown = shown_name(tmp_path / "cars" / "nope.toml")
    with pytest.raises(ConfigError, match=re.escape(f"target_vehicle = {shown}: neither")):
        simulate(load_scenario(missing))


def test_a_planar_vehicle_is_refused_by_pitsim_run():
    result = cli("run", "--set", "target_vehicle=ford_fusion_2008", "--out", "/dev/null/x")
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "planar body" in lines[0]


def test_the_readme_example_in_a_reconstructionists_units():
    """examples/impact_barrier.toml (IIHS CF10017 in ft/s, ft and deg, a preset in lb and
    slug ft^2) prints what the README quotes, and equals the SI row of the shipped table."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "impact_barrier.toml"
    result = cli("impact", example)
    assert result.exit_code == 0, result.output
    text = " ".join(result.stdout.split())
    for needle in ("16.758", "-16.428", "-3.313", "348.6", "147.95", "sticking",
                   "mu0 = -1.98", "238.22 kJ"):
        assert needle in text, needle
    rows, _ = solve_case_table(case_table())
    row = next(r for r in rows if r["case_id"] == "brach_CF10017")
    data = solve_impact_case(load_impact_case(example))
    assert data["target"]["delta_v_m_s"] == pytest.approx(row["v1_dv_m_s"], rel=1e-7)
    assert data["target"]["pdof_clock"] == 12


def test_full_vehicles_that_separate_are_refused(tmp_path):
    """The nominal first contact with the normal reversed: the points separate along it."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "impact.toml"
    path = tmp_path / "impact.toml"
    path.write_text(example.read_text().replace("gamma = 90 ", "gamma = -90 "))
    result = cli("impact", path)
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and "do not approach" in errors[0], result.stderr


def _long_table(path, repeats: int) -> list[dict]:
    """The shipped table repeated ``repeats`` times (case ids made unique) in ``path``;
    returns the shipped rows."""
    with case_table().open(newline="") as stream:
        reader = csv.DictReader(stream)
        columns, rows = reader.fieldnames, list(reader)
    with path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, columns)
        writer.writeheader()
        for i in range(repeats):
            writer.writerows({**r, "case_id": f"{r['case_id']}#{i}"} for r in rows)
    return rows


def _pitsim(*args, **kwargs):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "pitsim", *map(str, args)],
                          capture_output=True, text=True, timeout=600, **kwargs)


def test_a_long_case_table_is_streamed_in_batches_with_the_numbers_of_a_short_one(tmp_path):
    """A table longer than one batch (pitsim.cli.IMPACT_BATCH) is solved, written and let go
    a batch at a time, with a progress bar on stderr: every case has, cell for cell, the
    numbers of the same case in the short table, and --json prints the same rows."""
    from pitsim.cli import IMPACT_BATCH

    repeats = IMPACT_BATCH // 9 + 30  # 1.3 batches of the 9 shipped cases
    long = tmp_path / "long.csv"
    shipped = _long_table(long, repeats)
    short = _pitsim("impact", case_table(), "--out", tmp_path / "short")
    streamed = _pitsim("impact", long, "--out", tmp_path / "long")
    assert short.returncode == streamed.returncode == 0, streamed.stderr
    n = 9 * repeats
    assert f"{n}/{n}" in streamed.stderr  # the progress bar's end
    assert streamed.stdout == f"wrote {tmp_path / 'long'}/results.csv ({n} of {n} cases " \
                              "computed)\n"
    with (tmp_path / "short" / "results.csv").open() as stream:
        expected = {r["case_id"]: r for r in csv.DictReader(stream)}
    with (tmp_path / "long" / "results.csv").open() as stream:
        got = list(csv.DictReader(stream))
    assert [r["case_id"] for r in got] == [f"{r['case_id']}#{i}" for i in range(repeats)
                                           for r in shipped]
    for row in got:
        case = expected[row["case_id"].split("#")[0]]
        assert {**row, "case_id": case["case_id"]} == case  # the same text in every cell
    assert not (tmp_path / "long" / "results.csv.partial").exists()
    printed = _pitsim("impact", long, "--json", "--out", tmp_path / "json")
    assert printed.returncode == 0
    rows = json.loads(printed.stdout)
    assert len(rows) == n and rows[-1]["case_id"] == got[-1]["case_id"]
    assert rows[-1]["v1_dv_m_s"] == float(got[-1]["v1_dv_m_s"])


def test_ctrl_c_in_a_long_case_table_keeps_every_batch_written(tmp_path):
    """Ctrl-C while a long table is solved: results.csv holds every batch written before
    it (nothing computed is lost, every row complete), one line says so, exit code 130."""
    import signal
    import subprocess
    import sys
    import time

    from pitsim.cli import IMPACT_BATCH

    long = tmp_path / "long.csv"
    _long_table(long, 40 * IMPACT_BATCH // 9)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "pitsim", "impact", str(long), "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    partial = out / "results.csv.partial"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if partial.is_file() and partial.read_text().count("\n") > 2 * IMPACT_BATCH:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert lines[-1].startswith(f"interrupted: {out}/results.csv holds the ")
    with (out / "results.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) >= 2 * IMPACT_BATCH
    assert all(r["error"] == "" and r["v1_post_yaw_rate_deg_s"] != "" for r in rows)
    assert f"holds the {len(rows)} cases computed of the first {len(rows)} " in lines[-1]
    assert not partial.exists() and "Traceback" not in stderr
