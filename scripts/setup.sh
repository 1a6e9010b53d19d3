#!/usr/bin/env bash
# Installs every Debian package softmpc needs (Debian 12, as root), then configures and builds
# it with Ninja in Release. Idempotent: when everything is installed it only builds.
#   scripts/setup.sh [BUILD_DIR]        (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build}

packages=(
  g++ cmake ninja-build pkg-config git
  libeigen3-dev liborocos-kdl-dev libyaml-cpp-dev libfmt-dev nlohmann-json3-dev libcli11-dev
  coinor-libipopt-dev libceres-dev libsundials-dev libbullet-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox
  libzmq3-dev cppzmq-dev python3-zmq
  python3-dev pybind11-dev python3-pybind11 python3-numpy python3-pytest
  slurm-wlm munge               # tests/cluster: a single-node Slurm runs scripts/slurm_suite.sh
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: missing packages and not root; run as root or install: ${missing[*]}" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

jobs=$(nproc 2>/dev/null || echo 2)
cmake -G Ninja -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
echo "setup: building in $build_dir ($jobs jobs)" >&2
ninja -C "$build_dir" -j "$jobs"
