#!/usr/bin/env bash
# Regenerates the scenarios made by `babble-sim scenario` (the thesis layouts
# keep their gen_*.py generators). Each arm gets two: a task region in front
# of it (a box a user would give, 0.1 m grid) and its whole reachable
# workspace (default spacing, with [discovery]: the learner opens its own
# branches there).
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build -q --release -p babble-sim
g() { ./target/release/babble-sim scenario "$@"; }
d=robots/data
g --urdf $d/ur5e/ur5e.urdf --base base_link --tip tool0 \
  --box 0.25,0.75,-0.3,0.3,0.0,0.45 --spacing 0.1 --out sim/scenarios/ur5e.toml
g --urdf $d/panda/panda.urdf --base panda_link0 --tip panda_link8 \
  --box 0.25,0.7,-0.3,0.3,0.1,0.6 --spacing 0.1 --out sim/scenarios/panda.toml
g --urdf $d/gen3/gen3.urdf --base base_link --tip tool_frame \
  --box 0.25,0.7,-0.3,0.3,0.1,0.6 --spacing 0.1 --out sim/scenarios/gen3.toml
g --urdf $d/ur5e/ur5e.urdf --base base_link --tip tool0 --out sim/scenarios/ur5e-whole.toml
g --urdf $d/panda/panda.urdf --base panda_link0 --tip panda_link8 --out sim/scenarios/panda-whole.toml
g --urdf $d/gen3/gen3.urdf --base base_link --tip tool_frame --out sim/scenarios/gen3-whole.toml
# A planar arm of the kind explauto's SimpleArm benchmark uses: 10 equal
# links, every joint within ±60°, its whole reachable region.
g --planar 0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1 --limits -1.0471975511965976,1.0471975511965976 \
  --out sim/scenarios/planar10-60deg-whole.toml
# explauto's SimpleArm "mid_dimensional" arm: 7 links shrinking by 1.5,
# 1 m in all, every joint within ±60°, its whole reachable region.
g --planar 0.354055,0.236037,0.157358,0.104905,0.069937,0.046625,0.031083 --limits -1.0471975511965976,1.0471975511965976 \
  --out sim/scenarios/planar7-60deg-whole.toml
