#!/bin/bash
# The runs of docs/bench/lobovsky-convergence.txt: the lobovsky preset in the reference's tall tank,
# at H/dx = 50, 100 (and 200, 400 where a machine allows), both solvers; then each run's figures
# (all six re-run on 2026-12-25 at 4570421, whose contact guard holds a particle off the wall line;
# `--wall-contact surface` gives the runs before, WCSPH's of b96c65f and DFSPH's of 01b05a4)
# against TrixiParticles.jl's H/400 WCSPH trace. Usage: lobovsky-convergence.sh SPH2D REFERENCE_DIR
set -e
sph2d=${1:-sph2d}
reference=${2:-../shared/peers/trixi-lobovsky}
cat > tall.toml <<'TOML'
[scenario]
name = "lobovsky"

[geometry]
tank_height_m = 2.0
TOML
for job in "wcsph 0.006 50" "wcsph 0.003 100" "dfsph 0.006 50" "dfsph 0.003 100" "dfsph 0.0015 200" "wcsph 0.0015 200"; do
  set -- $job
  "$sph2d" run --config tall.toml --solver "$1" --spacing "$2" --out "$1-$3" --checkpoint-every 0.2 --quiet
  # Beside the run's folder, not in it: a run's folder holds that run's files alone.
  "$sph2d" plot-pressure "$1-$3" -o "$1-$3.svg" --reference "$reference/trixi_lobovsky_wcsph_400.csv"
done
# REPORT 5.8's figure: every run's peaks against H/dx beside the references'.
"$sph2d" plot-peaks wcsph-50 wcsph-100 wcsph-200 dfsph-50 dfsph-100 dfsph-200 -o peaks.svg \
  --reference "$reference/trixi_lobovsky_wcsph_400.csv" --reference "$reference/trixi_lobovsky_edac_400.csv"
