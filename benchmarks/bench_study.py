"""Everything issues 12 and 19 ask to measure, in one run; writes the tables of
docs/performance.md (the summary and the cost per case against n).

    .venv/bin/python benchmarks/bench_study.py                 # ~5 min on 2 quiet cores
    .venv/bin/python benchmarks/bench_study.py --million       # + 10^6 cases (~10-15 min)
    .venv/bin/python benchmarks/bench_study.py --write-doc     # also replace the table in
                                                                # docs/performance.md

1. First run of a fresh install: ``simulate()`` in a new process with an empty numba cache
   (the core interpreted: nothing compiles), against a 10^7-iteration Python loop timed in
   the same run (issue 19: at most 8 x); the first ``pitsim run`` as a whole process; the
   compile of the core (what the first study pays) and a first run from numba's cache.
2. Warm single-run latency: ``simulate()`` of the nominal scenario, median of 200 (the
   interactive app's case; target <= 10 ms).
3. Where one case's time goes (one core, nominal case): the stages of the engine, the
   load-transfer series and summary, the packing of a case; the same engine with
   ``integration = "fixed"`` (the speed-ups off) side by side.
4. The bare-dynamics floor: classical RK4 of both cars' 4-DOF models (no contact, no
   controllers, nothing recorded) over as many steps of 2.5 ms as the nominal case records.
5. The scipy baseline: the plain-Python ``solve_ivp`` implementation of bench_engine.py.
6. The README's Monte Carlo, 100 000 cases (restitution ~ U(0.1, 0.6), road friction ~
   N(0.8, 0.1)), as a whole process: the ``pitsim study montecarlo`` command (local cluster
   of 2 workers, store, statistics.json, results.csv, histograms and risk map); its ratio per
   case to the baseline and to the floor on 2 cores; the peak RSS of the process tree.
7. The cost per case against n: the same study of 10^4 cases before the 10^5 one (and the
   10^6 one with --million), each per case against the floor on 2 cores (the second table).
8. With --million: the same study with 10^6 cases (wall time, peak RSS of the tree, the
   statistics file copied to docs/data/million_statistics.json with --write-doc).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil
from numba import njit

sys.path.insert(0, str(Path(__file__).parent))
from bench_engine import compile_times, pure_python_core, reference_run  # noqa: E402

from pitsim import Scenario, simulate  # noqa: E402
from pitsim.core.measures import load_transfer_series, run_summary  # noqa: E402
from pitsim.core.run import run_maneuver  # noqa: E402
from pitsim.core.run.integrate import rk4_stage, rk4_sum  # noqa: E402
from pitsim.core.types import NO_BRAKING, VehicleState  # noqa: E402
from pitsim.core.vehicle import four_dof_derivatives  # noqa: E402
from pitsim.simulation import (  # noqa: E402
    cached_vehicle,
    core_inputs,
    pack_scenario,
    target_params,
)

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- bench_study:begin -->", "<!-- bench_study:end -->"
PER_N_BEGIN, PER_N_END = "<!-- bench_study:per-n:begin -->", "<!-- bench_study:per-n:end -->"
FIRST_RUN_TARGET = 8.0  # issue 19: the first run in at most 8 x a 10^7-iteration Python loop
SAMPLES = ("--sample", "restitution=uniform(0.1,0.6)", "--sample",
           "road_friction=normal(0.8,0.1)")


def _engine_inputs(scenario: Scenario):
    target = cached_vehicle(scenario.target_vehicle, "target_vehicle")
    pursuer = cached_vehicle(scenario.pursuer_vehicle, "pursuer_vehicle")
    i = core_inputs(scenario, target, pursuer)
    return (i[0], i[1], target_params(scenario, target), pursuer.params(), *i[2:])


def best_of(function, repeats: int = 9, inner: int = 20) -> float:
    """The smallest mean time of ``inner`` calls over ``repeats`` tries [s] (least disturbed
    by other processes on a shared machine)."""
    function()
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            function()
        best = min(best, (time.perf_counter() - t) / inner)
    return best


@njit(cache=True)
def _free_rk4(s, h, params, road_friction, slip_model):
    """One classical RK4 step of a free 4-DOF car (no inputs), on VehicleStates."""
    def f(x):
        return four_dof_derivatives(x, 0.0, NO_BRAKING, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, params,
                                    road_friction, slip_model)
    k1 = f(s)
    k2 = f(rk4_stage(s, k1, 0.5 * h))
    k3 = f(rk4_stage(s, k2, 0.5 * h))
    k4 = f(rk4_stage(s, k3, h))
    return rk4_sum(s, (k1, k2, k3, k4), h)


@njit(cache=True)
def _bare_pair_rk4(target, pursuer, steps, h, params, road_friction, slip_model):
    """The floor: RK4 of two free 4-DOF cars (no contact, no inputs), nothing recorded, no
    heap allocation."""
    for _ in range(steps):
        target = _free_rk4(target, h, params, road_friction, slip_model)
        pursuer = _free_rk4(pursuer, h, params, road_friction, slip_model)
    return target, pursuer


def floor_per_case(steps: int) -> float:
    """[s] of the bare two-car RK4 over ``steps`` steps of 2.5 ms on one core."""
    scenario = Scenario()
    inputs = _engine_inputs(scenario)
    params, options = inputs[2], inputs[4]
    target = VehicleState(0.0, 0.0, 0.0, scenario.speed, 0.5, 0.8, 0.0, 0.0)
    pursuer = VehicleState(-3.0, -2.0, 0.3, scenario.speed, -0.5, 0.2, 0.0, 0.0)
    return best_of(lambda: _bare_pair_rk4(target, pursuer, steps, 2.5e-3, params,
                                          options.road_friction, options.slip_model))


def case_profile() -> dict:
    """Where one nominal case's time goes on one core [s], fast and fixed."""
    out = {}
    for integration in ("fast", "fixed"):
        full = _engine_inputs(Scenario(integration=integration))
        pre = _engine_inputs(Scenario(integration=integration, duration_after_contact=1e-3))
        raw = run_maneuver(*full)
        ltr = load_transfer_series(raw, full[2], full[4])
        out[integration] = {
            "run": best_of(lambda: run_maneuver(*full)),  # noqa: B023
            "pre": best_of(lambda: run_maneuver(*pre)),  # noqa: B023
            "ltr": best_of(lambda: load_transfer_series(raw, full[2], full[4])),  # noqa: B023
            "summary": best_of(lambda: run_summary(raw, full[2], full[3], ltr)),  # noqa: B023
            "samples": raw.n_samples}
    scenario = Scenario(restitution=0.3)
    out["pack"] = best_of(lambda: pack_scenario(scenario), inner=200)
    return out


class TreeMemory:
    """The peak of the summed RSS of a process and all its descendants, sampled every 0.2 s."""

    def __init__(self, pid: int):
        self.process = psutil.Process(pid)
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            total = 0
            try:
                for p in [self.process, *self.process.children(recursive=True)]:
                    try:
                        total += p.memory_info().rss
                    except psutil.Error:
                        pass
            except psutil.Error:
                return
            self.peak = max(self.peak, total)
            time.sleep(0.2)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return self.peak


def study(n: int, out: Path) -> dict:
    """The README's Monte Carlo as a whole process: (wall time [s], peak RSS of the tree)."""
    pitsim = Path(sys.executable).with_name("pitsim")
    command = [str(pitsim), "study", "montecarlo", *SAMPLES, "--n", str(n), "--seed", "1",
               "--out", str(out), "--quiet"]
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    memory = TreeMemory(process.pid)
    _, err = process.communicate()
    wall = time.perf_counter() - start
    peak = memory.stop()
    if process.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {err.decode()[-2000:]}")
    stats = json.loads((out / "statistics.json").read_text())
    return {"n": n, "wall": wall, "peak_rss": peak, "stats": stats,
            "store_mib": sum(f.stat().st_size for f in (out / "results.zarr").rglob("*")
                             if f.is_file()) / 2**20}


def python_loop() -> float:
    """The machine's yardstick: a 10^7-iteration Python loop (an addition each), best of 3
    [s]."""
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        s = 0
        for i in range(10_000_000):
            s += i
        best = min(best, time.perf_counter() - t)
    return best


def per_n_table(r: dict) -> str:
    """The README's Monte Carlo at each n of the run: wall time per case against the
    bare-dynamics floor on 2 cores, measured in the same run."""
    floor2 = r["floor"] / 2
    reference = next((s for s in r["studies"] if s["n"] == 100_000), r["studies"][-1])
    base = reference["wall"] / reference["n"]
    lines = [
        f"Measured {r['date']} by `benchmarks/bench_study.py` on {r['machine']}"
        f"{'; ' + r['note'] if r['note'] else ''}; the floor (two free cars' RK4, 2 cores) "
        f"{floor2 * 1e3:.3f} ms per case in the same run.",
        "",
        f"| cases | wall | per case | against the floor (2 cores) | against {reference['n']:,} |",
        "|---|---|---|---|---|",
    ]
    for s in r["studies"]:
        per_case = s["wall"] / s["n"]
        lines.append(f"| {s['n']:,} | {s['wall']:.1f} s | {per_case * 1e3:.3f} ms | "
                     f"{per_case / floor2:.2f} × | {per_case / base:.2f} × |")
    return "\n".join(lines)


def table(r: dict) -> str:
    fast, fixed = r["profile"]["fast"], r["profile"]["fixed"]
    first = r["first"]
    ms = 1e3
    lines = [
        f"Measured {r['date']} by `benchmarks/bench_study.py` on {r['machine']}"
        f"{'; ' + r['note'] if r['note'] else ''}.",
        "",
        "| what | result |",
        "|---|---|",
        f"| **first run of a fresh install** (`simulate()` in a new process, import included, "
        f"empty numba cache: the core interpreted, nothing compiled) | "
        f"**{first['first']:.2f} s = {first['first'] / r['loop']:.1f} × a 10^7-iteration "
        f"Python loop** ({r['loop']:.2f} s here; target ≤ {FIRST_RUN_TARGET:g} ×) |",
        f"| the first `pitsim run` as a whole process (the table, summary.json, timeseries.csv, "
        f"trajectory.png, states.png), empty cache | {first['cli']:.1f} s |",
        f"| compiling the core (what the first study pays; `simulate()` with "
        f"PITSIM_CORE=compiled, empty cache) | {first['compile']:.1f} s = "
        f"{first['compile'] / r['loop']:.0f} × the loop |",
        f"| first `simulate()` in a new process, from numba's on-disk cache | "
        f"{first['cached']:.2f} s |",
        f"| warm nominal `simulate()` (median of 200; target ≤ 10 ms) | "
        f"**{r['latency'] * ms:.2f} ms** |",
        f"| one nominal case in the core, one core: fast (default) / fixed step | "
        f"{fast['run'] * ms:.3f} / {fixed['run'] * ms:.3f} ms |",
        f"| of which pre-impact and the first collision | {fast['pre'] * ms:.3f} ms |",
        f"| load-transfer series + summary of a case ({fast['samples']} samples) | "
        f"{fast['ltr'] * ms:.3f} + {fast['summary'] * ms:.3f} ms |",
        f"| packing one case (validated scenario → row) | {r['profile']['pack'] * ms:.3f} ms |",
        f"| bare-dynamics floor: RK4 of two free 4-DOF cars, {fast['samples']} steps of 2.5 ms,"
        f" one core | {r['floor'] * ms:.3f} ms per case |",
        f"| scipy `solve_ivp` baseline (RK45, plain-Python model), nominal case | "
        f"{r['baseline'] * ms:.1f} ms per case |",
        f"| one nominal case in the core (fast) against the floor, one core | "
        f"{fast['run'] / r['floor']:.2f} × the floor, {r['baseline'] / fast['run']:.0f} × "
        f"faster than the baseline |",
    ]
    mc = r["mc"]
    per_case = mc["wall"] / mc["n"]
    lines += [
        f"| **Monte Carlo, {mc['n']:,} cases** (README: e ~ U(0.1, 0.6), μ_R ~ N(0.8, 0.1)), "
        f"`pitsim study montecarlo` as a whole process, 2 workers | **{mc['wall']:.1f} s** "
        f"({mc['n'] / mc['wall']:.0f} cases/s), peak RSS of the process tree "
        f"{mc['peak_rss'] / 2**20:.0f} MiB, store {mc['store_mib']:.1f} MiB |",
        f"| per case against the scipy baseline (one core) | "
        f"{r['baseline'] / per_case:.0f} × faster |",
        f"| per case against the bare-dynamics floor on 2 cores | "
        f"{per_case / (r['floor'] / 2):.2f} × the floor |",
    ]
    if "million" in r:
        m = r["million"]
        lines.append(
            f"| **Monte Carlo, {m['n']:,} cases**, the same study | **{m['wall']:.0f} s** "
            f"({m['n'] / m['wall']:.0f} cases/s), peak RSS of the process tree "
            f"{m['peak_rss'] / 2**20:.0f} MiB, store {m['store_mib']:.0f} MiB, "
            f"statistics: docs/data/million_statistics.json |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="cases of the Monte Carlo")
    parser.add_argument("--million", action="store_true", help="also run 10^6 cases")
    parser.add_argument("--write-doc", action="store_true",
                        help="replace the table in docs/performance.md (and the 10^6 "
                             "statistics in docs/data/)")
    parser.add_argument("--note", default="", help="a remark for the table (e.g. the load)")
    args = parser.parse_args()
    sys.stdout.reconfigure(line_buffering=True)  # progress shows also when piped to a file
    r = {"date": datetime.date.today().isoformat(), "note": args.note,
         "machine": f"{os.cpu_count()} cores ({platform.processor() or platform.machine()}), "
                    f"Python {platform.python_version()}"}
    r["loop"] = python_loop()
    print(f"10^7-iteration Python loop: {r['loop']:.2f} s")
    r["first"] = compile_times()
    print(f"first run: {r['first']['first']:.2f} s ({r['first']['first'] / r['loop']:.1f} × "
          f"the loop; `pitsim run` {r['first']['cli']:.1f} s), compiling "
          f"{r['first']['compile']:.1f} s, {r['first']['cached']:.2f} s from the cache")
    scenario = Scenario()
    simulate(scenario)
    times = []
    for _ in range(200):
        t = time.perf_counter()
        simulate(scenario)
        times.append(time.perf_counter() - t)
    r["latency"] = float(np.median(times))
    print(f"warm simulate(): {r['latency'] * 1e3:.2f} ms (median of 200)")
    r["profile"] = case_profile()
    print("case profile [ms]:", {k: ({kk: round(vv * 1e3, 3) if kk != "samples" else vv
                                      for kk, vv in v.items()} if isinstance(v, dict)
                                     else round(v * 1e3, 3))
                                 for k, v in r["profile"].items()})
    r["floor"] = floor_per_case(r["profile"]["fast"]["samples"])
    print(f"bare-dynamics floor: {r['floor'] * 1e3:.3f} ms per case on one core")
    t = time.perf_counter()
    reference_run(scenario, pure_python_core())
    r["baseline"] = time.perf_counter() - t
    print(f"scipy baseline: {r['baseline'] * 1e3:.1f} ms per case")
    with tempfile.TemporaryDirectory(prefix="pitsim-bench-study-") as tmp:
        study(200, Path(tmp) / "warm-up")  # the workers' numba cache is filled
        r["studies"] = []
        for n in (10_000,) if args.n > 10_000 else ():  # the cost per case against n
            r["studies"].append(study(n, Path(tmp) / f"mc-{n}"))
            print(f"Monte Carlo {n}: {r['studies'][-1]['wall']:.1f} s")
        r["mc"] = study(args.n, Path(tmp) / "mc")
        r["studies"].append(r["mc"])
        print(f"Monte Carlo {args.n}: {r['mc']['wall']:.1f} s, peak RSS "
              f"{r['mc']['peak_rss'] / 2**20:.0f} MiB")
        if args.million:
            r["million"] = study(1_000_000, Path(tmp) / "million")
            r["studies"].append(r["million"])
            print(f"Monte Carlo 10^6: {r['million']['wall']:.0f} s, peak RSS "
                  f"{r['million']['peak_rss'] / 2**20:.0f} MiB")
            if args.write_doc:
                target = ROOT / "docs" / "data" / "million_statistics.json"
                target.parent.mkdir(exist_ok=True)
                shutil.copy(Path(tmp) / "million" / "statistics.json", target)
    text, per_n = table(r), per_n_table(r)
    print(text)
    print(per_n)
    if args.write_doc:
        for begin, end, block in ((BEGIN, END, text), (PER_N_BEGIN, PER_N_END, per_n)):
            doc = DOC.read_text()
            head, rest = doc.split(begin)
            _, tail = rest.split(end)
            DOC.write_text(f"{head}{begin}\n{block}\n{end}{tail}")
        print(f"wrote the tables into {DOC}")


if __name__ == "__main__":
    main()
