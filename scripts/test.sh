#!/usr/bin/env bash
# Install, build, and run every test (unit and multi-process integration).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure --timeout 600 -j2
