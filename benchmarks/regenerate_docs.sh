#!/usr/bin/env bash
# Regenerate every number and figure the README and docs/ show, after a change that moves
# results (the physics of issue 10, or an engine change that moves them by ~1e-3). Run from
# the repository root with the project's venv; outputs go to build/docs-numbers/ (not kept).
# Then copy the printed tables into the docs named on each line and look at the figures.
set -euo pipefail
PITSIM=${PITSIM:-.venv/bin/pitsim}
PY=${PY:-.venv/bin/python}
OUT=${OUT:-build/docs-numbers}
mkdir -p "$OUT"
# tests/data/reference_results.json (tests/test_reference.py); say which cases moved
"$PY" tests/reference_cases.py
# README "It prints" (tests/test_readme.py checks it) and its Python examples
COLUMNS=100 "$PITSIM" run --out "$OUT/run" > "$OUT/readme_run.txt"
# docs/reproduction.md: Figs. 6-9 and the sensitivity table (tables.md), docs/img figures
"$PITSIM" figures --out "$OUT/figures"
# docs/esc.md: Figs. 10-13, the case table (braking pursuer and the first version, release)
"$PITSIM" esc --out "$OUT/esc"
"$PITSIM" esc --out "$OUT/esc-v1" --pursuer release
# docs/esc.md: the ESC effectiveness threshold grid, braking and releasing pursuer
for after in brake release; do
  "$PITSIM" study grid --vary lateral_clearance=0.2,0.3,0.4,0.5,0.6,0.8 \
    --vary steering_rate=80,120,160,200,260deg/s --set target_esc=on \
    --set target_driver=skilled --set speed='50 mph' --set steer_start=13.45 \
    --set duration_after_contact=6 --set pursuer_after_contact=$after \
    --out "$OUT/esc-map-$after" --quiet
done
# docs/rollover.md and docs/drivetrain.md
"$PITSIM" rollover --out "$OUT/rollover"
"$PITSIM" run --set target_vehicle=suv --set speed="70 mph" --out "$OUT/suv70" > "$OUT/suv70.txt"
"$PITSIM" drivetrain --out "$OUT/drivetrain"
# docs/validation.md (Brach's impulsive impact: must not move)
"$PITSIM" validate --out "$OUT/validation" > "$OUT/validation.txt"
echo "done: $OUT"
