#!/usr/bin/env bash
# Installs every Debian 12 package batvision needs to build, test and run. Idempotent: when all are
# present it does nothing (and needs no root); otherwise it runs apt-get update once and installs
# the missing ones.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake pkg-config ccache git
  # libraries (see docs/design.md, "Dependencies")
  libembree-dev libeigen3-dev libfftw3-dev libsndfile1-dev libopenexr-dev libtorch-dev
  # (libmysofa-dev depends on libmysofa1, which ships the default HRTF file
  #  /usr/share/libmysofa/MIT_KEMAR_normal_pinna.sofa)
  libassimp-dev libmysofa-dev libtbb-dev libcli11-dev nlohmann-json3-dev libspdlog-dev
  libstb-dev librandom123-dev libqhull-dev libtinygltf-dev
  # data-parallel training: the headers libtorch's c10d ProcessGroupGloo includes
  libgloo-dev
  # a font for the text of gnuplot's pictures (below)
  fonts-dejavu-core
  # plots with axes and text in the sim-vs-real report (SVG, embedded in the HTML page)
  gnuplot-nox
  # the report test opens report.html in headless Chromium
  chromium
  # the PyTorch reference model (bench/reference_model.py), the C++ networks' oracle in the tests
  python3-torch
  # tests and benchmarks; clang-format 14 checks the sources' format (scripts/format.sh)
  libgtest-dev libbenchmark-dev clang-format-14
  # cluster generation: the test starts a one-node Slurm cluster (scripts/slurm/)
  slurm-wlm munge
)

missing=()
for p in "${PACKAGES[@]}"; do
  if [ "$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null)" != "installed" ]; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: missing ${#missing[@]} package(s): ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: error: installing packages needs root; run as root or: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends "${missing[@]}"
echo "install-deps: done"
