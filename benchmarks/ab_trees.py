"""Paired, interleaved CPU-time comparison of two checkouts of pitsim, stage by stage.

    .venv/bin/python benchmarks/ab_trees.py /path/to/old/src /path/to/new/src --pairs 4

Each pair runs one process per checkout (the same Python, ``PYTHONPATH`` set to the given
``src``), one after the other, so that a change of the machine's load hits both alike. A
process times, on one thread and as the best of 8 repetitions, the CPU time per case of 40
random PIT cases, every column inside compiled loops (no call from Python per case, whose
unboxing of the records would be timed with the stage): the stages of the engine (a loop
running the stages up to the first, the second and the third; their differences),
``run_maneuver`` as a whole, the load-transfer series and the summary of its output (each
repeated 10 and 50 times), and the parallel batch (``run_batch``) on the same rows. The engine
before issue 18 (``pitsim.core.engine``) and after it (``pitsim.core.run``) are both
understood. It prints one line per process and the
ratio new / old of each column's minimum over the pairs (issue 18: "no slower, paired runs,
same machine")."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

PROBE = r"""
import os, time
os.environ["NUMBA_NUM_THREADS"] = "1"
import numpy as np
from numba import njit
from pitsim import Scenario
from pitsim.simulation import pack_scenario
from pitsim.core.batch import run_batch, run_maneuver, stack_rows, unpack_case
from pitsim.core.control import table_array
from pitsim.core.measures import load_transfer_series, run_summary
try:
    from pitsim.core.run.context import RunContext
    from pitsim.core.run.first_collision import first_collision
    from pitsim.core.run.post_impact import post_impact
    from pitsim.core.run.pre_impact import pre_impact
    from pitsim.core.run.records import new_output

    @njit
    def stages(rows, last):  # the stages up to ``last`` (1, 2, 3) of every case
        acc = 0
        for i in range(rows.shape[0]):
            m, c, tp, pp, o, e, d, tb = unpack_case(rows[i])
            ctx = RunContext(m, c, tp, pp, o, e, d)
            tables = table_array(tb)
            n_max = int((m.steer_start + m.max_time_to_contact + m.duration_after_contact
                         + c.duration) / m.time_step) + 16
            out = new_output(n_max, m.max_contacts)
            status, k, t_first, y, g, cl = pre_impact(out, ctx, tables)
            if last == 1 or status != 0:
                acc += k
                continue
            status, k, t, y, crush, gap = first_collision(out, k, t_first, y, g, cl, ctx,
                                                          tables)
            if last == 2 or status != 0:
                acc += k
                continue
            status, k, _ = post_impact(out, k, t, y, crush, gap, g, t_first, ctx, tables)
            acc += k
        return acc
except ImportError:  # the engine before issue 18
    from pitsim.core import engine

    @njit
    def stages(rows, last):
        acc = 0
        for i in range(rows.shape[0]):
            m, c, tp, pp, o, e, d, tb = unpack_case(rows[i])
            tables = table_array(tb)
            n_max = int((m.steer_start + m.max_time_to_contact + m.duration_after_contact
                         + c.duration) / m.time_step) + 16
            contacts = np.zeros((m.max_contacts, len(engine.CONTACT_FIELDS)))
            out = engine.RunOutput(0, 0, 0, np.nan, np.empty(n_max), np.empty((n_max, 8)),
                                   np.empty((n_max, 8)), np.empty(n_max), np.empty(n_max),
                                   np.empty(n_max), np.empty(n_max), np.empty((n_max, 4)),
                                   contacts, np.empty(n_max))
            status, k, t_first, y, g, cl = engine._pre_impact(out, m, tp, pp, o, tables, n_max)
            if last == 1 or status != 0:
                acc += k
                continue
            status, k, t, y, crush, gap = engine._first_collision(
                out, contacts, k, t_first, y, g, cl, m, c, tp, pp, o, tables)
            if last == 2 or status != 0:
                acc += k
                continue
            status, k, _ = engine._post_impact(out, contacts, k, t, y, crush, gap, g, t_first,
                                               m, c, tp, pp, o, e, d, tables)
            acc += k
        return acc


@njit
def runs(rows, ltr_times, summary_times):  # run_maneuver, then the LTR and summary repeated
    acc = 0.0
    for i in range(rows.shape[0]):
        m, c, tp, pp, o, e, d, tb = unpack_case(rows[i])
        raw = run_maneuver(m, c, tp, pp, o, e, d, tb)
        if raw.status == 0:
            ltr = load_transfer_series(raw, tp, o)
            for _ in range(ltr_times):
                ltr = load_transfer_series(raw, tp, o)
            for _ in range(summary_times):
                acc += run_summary(raw, tp, pp, ltr)[0]
    return acc


rng = np.random.default_rng(3)
cases = [Scenario(speed=float(rng.uniform(15, 30)),
                  lateral_clearance=float(rng.uniform(0.3, 1.4)),
                  steering_rate=float(rng.uniform(150, 400)),
                  restitution=float(rng.uniform(0.1, 0.6)),
                  road_friction=float(rng.uniform(0.6, 1.0))) for _ in range(40)]
rows = stack_rows([pack_scenario(s) for s in cases])
calls = [lambda: stages(rows, 1), lambda: stages(rows, 2), lambda: stages(rows, 3),
         lambda: runs(rows, 0, 0), lambda: runs(rows, 10, 0), lambda: runs(rows, 0, 50),
         lambda: run_batch(rows)]
for call in calls:  # compiled (or loaded) before any timing
    call()
best = np.full(len(calls), np.inf)
for _ in range(8):
    for j, call in enumerate(calls):
        t = time.process_time()
        call()
        best[j] = min(best[j], time.process_time() - t)
pre, first, post, run, ltr, summary, batch = best
columns = (pre, first - pre, post - first, run, (ltr - run) / 10, (summary - run) / 50, batch)
print(" ".join(f"{v / len(rows) * 1e3:.4f}" for v in columns))
"""

COLUMNS = ("pre-impact", "first collision", "post-impact", "run_maneuver", "LTR series",
           "summary", "run_batch")


def probe(src: str) -> list[float]:
    """One process on the checkout ``src``: ms of CPU per case of each column."""
    env = {**os.environ, "PYTHONPATH": os.path.abspath(src)}
    done = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                          text=True, check=True)
    return [float(v) for v in done.stdout.split()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", help="the src folder of the reference checkout")
    parser.add_argument("new", help="the src folder of the checkout to compare")
    parser.add_argument("--pairs", type=int, default=4)
    args = parser.parse_args()
    print("ms of CPU per case, one thread:", ", ".join(COLUMNS))
    runs = {"old": [], "new": []}
    for _ in range(args.pairs):
        for name in ("old", "new"):
            runs[name].append(probe(getattr(args, name)))
            print(f"{name:4s}", " ".join(f"{v:8.4f}" for v in runs[name][-1]), flush=True)
    old = [min(r[i] for r in runs["old"]) for i in range(len(COLUMNS))]
    new = [min(r[i] for r in runs["new"]) for i in range(len(COLUMNS))]
    for name, a, b in zip(COLUMNS, old, new, strict=True):
        ratio = f"{b / a:.3f}" if a > 0 else "-"
        print(f"{name:16s} old {a:.4f}  new {b:.4f}  new/old {ratio}")


if __name__ == "__main__":
    main()
