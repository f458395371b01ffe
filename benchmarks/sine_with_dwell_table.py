"""The FMVSS 126 sine-with-dwell table of docs/esc.md: python benchmarks/sine_with_dwell_table.py"""

import math

from pitsim.studies.esc import sine_with_dwell_test

print("| amplitude | ESC off: at 1.0 s / 1.75 s | ESC on: at 1.0 s / 1.75 s |")
print("|---|---|---|")
for amplitude in (60, 90, 180, 270):
    cells = []
    for esc in ("off", "on"):
        r = sine_with_dwell_test(math.radians(amplitude), esc)
        spins = ", spins" if abs(r["heading_change_rad"]) > math.pi / 2 else ""
        cells.append(f"{100 * r['ratio_1_0_s']:.0f} % / {100 * r['ratio_1_75_s']:.0f} %{spins} "
                     f"({'pass' if r['passes'] else 'fail'})")
    print(f"| {amplitude}° | {cells[0]} | {cells[1]} |")
