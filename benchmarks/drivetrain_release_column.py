"""The bracketed first-version numbers of docs/drivetrain.md (the pursuer releasing its
steering and rolling on at 50 mph): |heading change| after 5 s [deg] per PIT, throttle and
drivetrain. python benchmarks/drivetrain_release_column.py"""

import math

from pitsim import Scenario, simulate
from pitsim.studies.drivetrain import COMMON, DRIVETRAINS, SEVERITY, THROTTLES

for severity, keys in SEVERITY.items():
    for throttle in THROTTLES:
        cells = []
        for drivetrain in DRIVETRAINS:
            result = simulate(Scenario(**{**COMMON, "pursuer_after_contact": "release"}, **keys,
                                       target_throttle=throttle, target_drivetrain=drivetrain))
            late = [c.time for c in result.contacts if c.time - result.contacts[0].time > 1.0]
            cells.append(f"{abs(math.degrees(result.metrics.heading_change_rad)):.0f}"
                         + (f" (late contact at {late[0]:.2f} s)" if late else ""))
        print(severity, throttle, " | ".join(cells))
