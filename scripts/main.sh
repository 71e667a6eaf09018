#!/usr/bin/env bash
# The main job: install, build, and run Calandra et al.'s experiment on the
# simulated iCub arm, every component its own process on Fast DDS — train
# the learned ID model and the GP contact model from recorded runs, compare
# PD, PD+ID and PD+ID+CM over 20 repetitions without obstacle, with the 1 L
# bottle and with a novel obstacle, print Tables I-III and write Figs. 4-8
# as SVG into calandra_results/. Extra arguments go to
# `skinwbc_experiment calandra` (e.g. --reps 3 for a quick look).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
exec ./build/bin/skinwbc_experiment calandra "$@"
