"""Speed of pitsim's compiled engine, against a straightforward scipy solve_ivp implementation
of the same model, and of a 100 000-case Monte Carlo.

    .venv/bin/python benchmarks/bench_engine.py            # everything (~3 min)
    .venv/bin/python benchmarks/bench_engine.py --quick    # a 10 000-case Monte Carlo

The solve_ivp reference integrates the same equations with scipy's RK45 (rtol = atol = 1e-9)
and event location, calling the same compiled laws from Python (bicycle model, Eq. 2, the
collision model, the outlines, the compliant contact, the 4-DOF model): it re-implements no
physics, only the orchestration a user would write around solve_ivp. Results go to stdout;
docs/performance.md holds a table of them.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from scipy.integrate import solve_ivp

from pitsim import Scenario, simulate
from pitsim.config import load_vehicle
from pitsim.simulation import core_inputs, pack_scenario, simulate_rows

CORE_MODULES = ("types", "tires", "vehicle", "contact", "control", "impact")


def core_namespace(modules) -> SimpleNamespace:
    """The laws the reference calls, from one copy of pitsim.core."""
    names = {}
    for module in modules.values():
        names.update({k: v for k, v in vars(module).items() if not k.startswith("__")})
    return SimpleNamespace(**names)


def compiled_core() -> SimpleNamespace:
    return core_namespace({m: importlib.import_module(f"pitsim.core.{m}") for m in CORE_MODULES})


def pure_python_core() -> SimpleNamespace:
    """A second copy of pitsim.core imported with numba's JIT disabled: the same model code
    running as plain Python and numpy, as a straightforward implementation would."""
    import numba

    saved = {k: v for k, v in sys.modules.items() if k.startswith("pitsim.core")}
    for k in saved:
        del sys.modules[k]
    numba.config.DISABLE_JIT = True
    try:
        modules = {m: importlib.import_module(f"pitsim.core.{m}") for m in CORE_MODULES}
    finally:
        numba.config.DISABLE_JIT = False
        for k in [k for k in sys.modules if k.startswith("pitsim.core")]:
            del sys.modules[k]
        sys.modules.update(saved)
    return core_namespace(modules)


def reference_run(scenario: Scenario, core: SimpleNamespace):
    """The nominal maneuver with scipy solve_ivp; returns (index, peak |yaw rate|) [rad/s].

    ``core``: the laws to call (compiled, or the same code as plain Python)."""
    ramp_steering = core.ramp_steering
    corner_geometry, clearance_eq2 = core.corner_geometry, core.clearance_eq2
    bicycle_derivatives, pose_rates = core.bicycle_derivatives, core.pose_rates
    quasi_static_roll, solve_impact = core.quasi_static_roll, core.solve_impact
    VehicleState, ContactGeometry = core.VehicleState, core.ContactGeometry
    outline_contact = core.outline_contact
    point_velocity_global = core.point_velocity_global
    compliant_contact_gains = core.compliant_contact_gains
    planar_effective_mass = core.planar_effective_mass
    compliant_contact_force = core.compliant_contact_force
    four_dof_derivatives, NO_BRAKING = core.four_dof_derivatives, core.NO_BRAKING
    vehicle = load_vehicle(scenario.target_vehicle)
    p = vehicle.params()
    m, coefficients, options = core_inputs(scenario, vehicle, vehicle)[:3]
    mu, slip = options.road_friction, options.slip_model
    speed = m.speed

    def steer(t):
        return ramp_steering(t, m.steer_start, m.steering_rate, p.steering_ratio,
                             p.max_steering_wheel_angle)

    d, xi = corner_geometry(p.a + p.front_overhang, p.half_width)
    start_y = -(p.half_width + m.lateral_clearance + p.half_width)

    def bicycle(t, z):
        dvy, dr = bicycle_derivatives(speed, z[3], z[4], steer(t), p, mu, slip)
        dX, dY, dpsi = pose_rates(z[2], speed, z[3], z[4])
        return [dX, dY, dpsi, dvy, dr]

    def clearance(t, z):
        return clearance_eq2(m.lateral_clearance, p.half_width, z[1] - start_y, z[2], d, xi)

    clearance.terminal = True
    clearance.direction = -1
    pre = solve_ivp(bicycle, (0.0, m.steer_start + m.max_time_to_contact),
                    [0.0, start_y, 0.0, 0.0, 0.0], method="RK45", rtol=1e-9, atol=1e-9,
                    events=clearance)
    t_c = pre.t_events[0][0]
    z = pre.y_events[0][0]
    # align the impact points, solve the first collision (Eqs. 7-14)
    xt, xp, yp = -(p.b + m.target_impact_offset), p.a + m.pursuer_impact_offset, p.half_width
    shift = speed * t_c + xt - (z[0] + math.cos(z[2]) * xp - math.sin(z[2]) * yp)
    dvy, _ = bicycle_derivatives(speed, z[3], z[4], steer(t_c), p, mu, slip)
    target = VehicleState(speed * t_c, 0.0, 0.0, speed, 0.0, 0.0, 0.0, 0.0)
    pursuer = VehicleState(z[0] + shift, z[1], z[2], speed, z[3], z[4], 0.0,
                           quasi_static_roll(dvy + speed * z[4], p))
    geometry = ContactGeometry(xt, -p.half_width, m.impact_height, xp, yp, m.impact_height,
                               math.pi / 2, z[2])
    dt = coefficients.duration
    res = solve_impact(target, pursuer, geometry, coefficients,
                       (0.0, 0.0, steer(t_c), steer(t_c + dt)), p, p, options)

    def after_window(s, vx, vy, r, q):
        heading = s.heading + dt / 2 * (s.yaw_rate + r)
        a = pose_rates(s.heading, s.vx, s.vy, s.yaw_rate)
        b = pose_rates(heading, vx, vy, r)
        return [s.X + dt / 2 * (a[0] + b[0]), s.Y + dt / 2 * (a[1] + b[1]), heading, vx, vy,
                r, q, s.roll_angle + dt / 2 * (s.roll_rate + q)]

    y0 = after_window(target, res.target_vx, res.target_vy, res.target_yaw_rate,
                      res.target_roll_rate) + \
        after_window(pursuer, res.pursuer_vx, res.pursuer_vy, res.pursuer_yaw_rate,
                     res.pursuer_roll_rate)
    length = (p.a + p.front_overhang, p.b + p.rear_overhang, p.half_width)

    def outlines(y):
        return ((y[0], y[1], y[2], *length), (y[8], y[9], y[10], *length))

    crush = max(0.0, -outline_contact(*outlines(y0), math.inf)[0])
    mass = p.mass_rolling + p.mass_nonrolling

    def pair(t, y):
        t1 = VehicleState(*y[:8])
        t2 = VehicleState(*y[8:])
        gap, px, py, nx, ny = outline_contact(*outlines(y), math.inf)
        f1 = f2 = (0.0, 0.0, 0.0, 0.0)
        if -gap - crush > 0.0:
            u1 = point_velocity_global(t1.X, t1.Y, t1.heading, t1.vx, t1.vy, t1.yaw_rate, px, py)
            u2 = point_velocity_global(t2.X, t2.Y, t2.heading, t2.vx, t2.vy, t2.yaw_rate, px, py)
            vn = (u1[0] - u2[0]) * nx + (u1[1] - u2[1]) * ny
            vt = -(u1[0] - u2[0]) * ny + (u1[1] - u2[1]) * nx
            arm1 = (px - t1.X) * ny - (py - t1.Y) * nx
            arm2 = (px - t2.X) * ny - (py - t2.Y) * nx
            k, c = compliant_contact_gains(
                planar_effective_mass(mass, p.yaw_inertia, arm1, mass, p.yaw_inertia, arm2),
                m.recontact_damping_ratio, m.recontact_duration)
            fn, ft = compliant_contact_force(-gap - crush, -vn, vt, k, c,
                                             coefficients.tangential_ratio, m.sliding_speed)
            if fn > 0.0:
                fx, fy = fn * nx - ft * ny, fn * ny + ft * nx
                f1 = _body(core, t1, fx, fy, px, py)
                f2 = _body(core, t2, -fx, -fy, px, py)
        d1 = four_dof_derivatives(t1, 0.0, NO_BRAKING, 0.0, *f1, m.impact_height, p, mu, slip)
        d2 = four_dof_derivatives(t2, steer(t), NO_BRAKING, 0.0, *f2, m.impact_height, p, mu, slip)
        return [*d1, *d2]

    t0 = t_c + dt
    t_end = t_c + m.duration_after_contact
    post = solve_ivp(pair, (t0, t_end), y0, method="RK45", rtol=1e-9, atol=1e-9,
                     t_eval=np.arange(t0, t_end, 1e-3))
    peak = max(abs(res.target_yaw_rate), float(np.max(np.abs(post.y[5]))))
    return res.target_yaw_rate, peak


def _body(core, state, fx, fy, px, py):
    c, s = math.cos(state.heading), math.sin(state.heading)
    x, y = core.to_body_frame(state.X, state.Y, state.heading, px, py)
    return c * fx + s * fy, -s * fx + c * fy, x, y


def compile_times() -> dict:
    """The first runs on a new machine, each in a fresh process from an empty numba cache
    [s], import included: ``first`` the first ``simulate()`` as a user gets it (the core
    interpreted, pitsim.core.interpret), ``cli`` the first ``pitsim run`` as a whole process
    (plots and files included), ``compile`` the first ``simulate()`` with the compiled core
    (PITSIM_CORE=compiled: what the first study pays), ``cached`` the first ``simulate()``
    of a new process after that compile (the core loaded from numba's cache)."""
    code = ("import time; t = time.perf_counter(); from pitsim import simulate; simulate(); "
            "print(time.perf_counter() - t)")

    def seconds(env: dict) -> float:
        return float(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                    capture_output=True, text=True).stdout)

    env = {k: v for k, v in os.environ.items() if k != "PITSIM_CORE"}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env["NUMBA_CACHE_DIR"] = cache
        times = {"first": seconds(env)}
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pitsim", "run", "--out", out, "--quiet"],
                       env=env, check=True, capture_output=True)
        times["cli"] = time.perf_counter() - start
        times["compile"] = seconds({**env, "PITSIM_CORE": "compiled"})
        times["cached"] = seconds(env)
    return times


def per_run(function, repeats: int) -> float:
    function()
    t = time.perf_counter()
    for _ in range(repeats):
        function()
    return (time.perf_counter() - t) / repeats


def monte_carlo(n: int) -> tuple[float, Path]:
    from pitsim.studies.montecarlo import Sample, run_montecarlo, statistics

    out = Path(tempfile.mkdtemp(prefix="pitsim-bench-mc-"))
    samples = [Sample.parse("restitution=uniform(0.1,0.6)"),
               Sample.parse("road_friction=normal(0.8,0.1)")]
    t = time.perf_counter()
    store = run_montecarlo(samples, n, 1, out, {}, chunk=2000, progress=False)
    statistics(store, 15.0)
    return time.perf_counter() - t, store


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 000 Monte Carlo cases")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    first = compile_times()
    print(f"first run in a fresh process: {first['first']:.1f} s (the core interpreted), "
          f"{first['compile']:.1f} s compiling, {first['cached']:.2f} s from the cache")
    scenario = Scenario()
    engine = per_run(lambda: simulate(scenario), 50)
    m = simulate(scenario).metrics
    print("nominal scenario (pre-impact, every contact, 3 s after the first contact):")
    step = f"{scenario.time_step * 1e3:g} ms"
    print(f"  pitsim engine (RK4, {step}, compiled):{' ' * (16 - len(step))}"
          f"{engine * 1e3:9.2f} ms per run")
    for label, core in (("scipy solve_ivp, plain-Python model", pure_python_core()),
                        ("scipy solve_ivp, compiled laws", compiled_core())):
        t = time.perf_counter()
        ref_index, ref_peak = reference_run(scenario, core)
        reference = time.perf_counter() - t
        d_index = abs(m.yaw_rate_index_rad_s / ref_index - 1)
        d_peak = abs(m.peak_yaw_rate_rad_s / ref_peak - 1)
        if "plain" in label:
            reference_plain = reference
        print(f"  {label + ':':42s} {reference * 1e3:9.1f} ms per run, pitsim "
              f"{reference / engine:.0f} x faster; index {math.degrees(ref_index):.3f} deg/s "
              f"({100 * d_index:.3f} %), peak yaw rate {math.degrees(ref_peak):.3f} deg/s "
              f"({100 * d_peak:.3f} %)")
    print(f"  pitsim: index {math.degrees(m.yaw_rate_index_rad_s):.3f} deg/s, peak yaw rate "
          f"{math.degrees(m.peak_yaw_rate_rad_s):.3f} deg/s")
    rows = np.stack([pack_scenario(scenario)] * 2000)
    simulate_rows(rows[:2])
    t = time.perf_counter()
    simulate_rows(rows)
    batch = (time.perf_counter() - t) / len(rows)
    print(f"  pitsim batch path, both cores:              {batch * 1e3:9.2f} ms per run "
          f"({1 / batch:.0f} runs/s): throughput {reference_plain / batch:.0f} x the "
          f"plain-Python solve_ivp reference")
    n = 10_000 if args.quick else 100_000
    elapsed, store = monte_carlo(n)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    size = sum(f.stat().st_size for f in store.rglob("*") if f.is_file()) / 2**20
    print(f"Monte Carlo of {n} cases (e ~ U(0.1, 0.6), mu_R ~ N(0.8, 0.1), time step {step}, "
          f"local cluster of 2 workers): {elapsed:.1f} s ({n / elapsed:.0f} cases/s), "
          f"client peak memory {rss:.0f} MiB, store {size:.1f} MiB")


if __name__ == "__main__":
    main()
