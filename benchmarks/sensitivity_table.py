"""The sensitivity table of docs/reproduction.md and docs/design.md (nominal case, one
modelling option changed at a time): python benchmarks/sensitivity_table.py"""

import math

from pitsim import Scenario, simulate

VARIANTS = [
    ("consistent, Δt = 0.1 s (default)", {}),
    ('`collision_model = "paper_literal"`', {"collision_model": "paper_literal"}),
    ("Δt = 0.05 s", {"collision_duration": 0.05}),
    ("Δt = 0.2 s", {"collision_duration": 0.2}),
    ("Δt = 0 (impulsive limit)", {"collision_duration": 0.0}),
    ('`impact_tire_law = "saturated"`', {"impact_tire_law": "saturated"}),
    ('`slip_model = "paper"`', {"slip_model": "paper"}),
    ('`pursuer_after_contact = "hold"`', {"pursuer_after_contact": "hold"}),
]

print("| variant | abs(index) [deg/s] | peak abs(yaw rate) [deg/s] | episodes / impulses | "
      "heading change [deg] | valid |")
print("|---|---|---|---|---|---|")
for label, keys in VARIANTS:
    m = simulate(Scenario(**keys)).metrics
    print(f"| {label} | {abs(math.degrees(m.yaw_rate_index_rad_s)):.2f} | "
          f"{math.degrees(m.peak_yaw_rate_rad_s):.2f} | {m.n_episodes} / {m.n_impulses} | "
          f"{math.degrees(m.heading_change_rad):.0f} | {m.invalid_reasons or 'yes'} |")
