#!/usr/bin/env bash
# Installs every Debian 12 package shapedb needs to build, test and benchmark.
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends \
  build-essential cmake pkg-config zstd tar \
  librocksdb-dev libeigen3-dev libflann-dev liblz4-dev \
  libcapnp-dev capnproto libopenmesh-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  libcli11-dev nlohmann-json3-dev libfftw3-dev libtbb-dev \
  libspdlog-dev libfmt-dev libpng-dev \
  libcpp-httplib-dev chromium libmeshoptimizer-dev \
  libassimp-dev pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib \
  libopenmpi-dev openmpi-bin
# The web page's three.js and its browser test's puppeteer-core, from package.json (Node 20
# brings its own npm; without npm the page works without its 3D viewer and the browser test
# is skipped).
if command -v npm > /dev/null; then
  (cd "$(dirname "$0")/.." && npm ci --no-audit --no-fund)
else
  echo "install-deps: npm not found: skipping three.js and puppeteer-core" >&2
fi
