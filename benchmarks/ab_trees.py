"""Paired, interleaved CPU-time comparison of two checkouts of pitsim, stage by stage.

    .venv/bin/python benchmarks/ab_trees.py /path/to/old/src /path/to/new/src --pairs 4

Each pair runs one process per checkout (the same Python, ``PYTHONPATH`` set to the given
``src``), one after the other, so that a change of the machine's load hits both alike. A
process times, on one thread and as the best of 8 repetitions, the CPU time per case of 40
random PIT cases: each stage of the engine called on its own (pre-impact, the first
collision, post-impact), ``run_maneuver`` as a whole, and the parallel batch
(``run_batch``) on the same rows. The engine before issue 18 (``pitsim.core.engine``) and
after it (``pitsim.core.run``) are both understood. It prints one line per process and the
ratio new / old of each column's minimum over the pairs (issue 18: "no slower, paired runs,
same machine")."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

PROBE = r'''
import os, sys, time
os.environ["NUMBA_NUM_THREADS"] = "1"
import numpy as np
from pitsim import Scenario
from pitsim.simulation import pack_scenario
from pitsim.core.batch import run_batch, run_maneuver, stack_rows, unpack_case
from pitsim.core.control import table_array
try:
    from pitsim.core.run.context import RunContext
    from pitsim.core.run.first_collision import first_collision
    from pitsim.core.run.post_impact import post_impact
    from pitsim.core.run.pre_impact import pre_impact
    from pitsim.core.run.records import new_output
    OLD = False
except ImportError:  # the engine before issue 18
    from pitsim.core import engine
    OLD = True
rng = np.random.default_rng(3)
cases = [Scenario(speed=float(rng.uniform(15, 30)),
                  lateral_clearance=float(rng.uniform(0.3, 1.4)),
                  steering_rate=float(rng.uniform(150, 400)),
                  restitution=float(rng.uniform(0.1, 0.6)),
                  road_friction=float(rng.uniform(0.6, 1.0))) for _ in range(40)]
rows = stack_rows([pack_scenario(s) for s in cases])
unpacked = [unpack_case(rows[i]) for i in range(len(rows))]
best = np.full(5, np.inf)
for _ in range(8):
    total = np.zeros(5)
    t = time.process_time()
    run_batch(rows)
    total[4] = time.process_time() - t
    for m, c, tp, pp, o, e, d, tb in unpacked:
        tables = table_array(tb)
        n_max = int((m.steer_start + m.max_time_to_contact + m.duration_after_contact
                     + c.duration) / m.time_step) + 16
        if OLD:
            contacts = np.zeros((m.max_contacts, len(engine.CONTACT_FIELDS)))
            out = engine.RunOutput(0, 0, 0, np.nan, np.empty(n_max), np.empty((n_max, 8)),
                                   np.empty((n_max, 8)), np.empty(n_max), np.empty(n_max),
                                   np.empty(n_max), np.empty(n_max), np.empty((n_max, 4)),
                                   contacts, np.empty(n_max))
            t0 = time.process_time()
            _, k, t_first, y, g, cl = engine._pre_impact(out, m, tp, pp, o, tables, n_max)
            t1 = time.process_time()
            _, k, t, y, crush, gap = engine._first_collision(out, contacts, k, t_first, y, g,
                                                             cl, m, c, tp, pp, o, tables)
            t2 = time.process_time()
            engine._post_impact(out, contacts, k, t, y, crush, gap, g, t_first, m, c, tp, pp,
                                o, e, d, tables)
        else:
            ctx = RunContext(m, c, tp, pp, o, e, d)
            out = new_output(n_max, m.max_contacts)
            t0 = time.process_time()
            _, k, t_first, y, g, cl = pre_impact(out, ctx, tables)
            t1 = time.process_time()
            _, k, t, y, crush, gap = first_collision(out, k, t_first, y, g, cl, ctx, tables)
            t2 = time.process_time()
            post_impact(out, k, t, y, crush, gap, g, t_first, ctx, tables)
        t3 = time.process_time()
        run_maneuver(m, c, tp, pp, o, e, d, tb)
        t4 = time.process_time()
        total[:4] += (t1 - t0, t2 - t1, t3 - t2, t4 - t3)
    best = np.minimum(best, total)
print(" ".join(f"{v / len(unpacked) * 1e3:.4f}" for v in best))
'''

COLUMNS = ("pre-impact", "first collision", "post-impact", "run_maneuver", "run_batch")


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
        print(f"{name:16s} old {a:.4f}  new {b:.4f}  new/old {b / a:.3f}")


if __name__ == "__main__":
    main()
