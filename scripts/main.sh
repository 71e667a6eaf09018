#!/usr/bin/env bash
# The main job: install, build, and run the default graph in simulation —
# the 4-DoF iCub-like arm tracking its reference under PD control, every
# component its own process on Fast DDS — and print the tracking error per
# joint. Extra arguments go to skinwbc_launch (e.g. --graph deploy/other.xml).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
graph=deploy/arm_pd.xml
exec ./build/bin/skinwbc_launch --graph "$graph" "$@"
