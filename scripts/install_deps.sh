#!/usr/bin/env bash
# Install everything skinwbc needs to build, run and test, from Debian 12's
# own packages. Run as root on a fresh machine; safe to run again.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libfastrtps-dev libfastcdr-dev fastddsgen   # Fast DDS 2.9 and its IDL generator
  libsimbody-dev                              # the robot emulator's physics
  libeigen3-dev libtinyxml2-dev libcli11-dev liblbfgspp-dev libsvm-dev
  libspdlog-dev                               # found by CMake (find_package spdlog)
  liburdfdom-dev                              # the humanoid's URDF (Atlas v4)
  libgtest-dev libbenchmark-dev
  procps iproute2                             # pgrep in tests; netns for multi-host tests
  python3-sklearn                             # GP benchmark peer
  python3-cvxopt                              # independent QP solver the humanoid's QP is checked against
  graphviz                                    # `dot -Tsvg` for `skinwbc graph --svg`
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "skinwbc: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
