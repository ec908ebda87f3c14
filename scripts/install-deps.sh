#!/usr/bin/env bash
# Installs the Debian 12 packages shapedb's build, tests and benchmarks use, and no others;
# then the npm packages of package.json.
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
# Each line names what uses it:
#   toolchain; zstd and tar unpack the benchmark data (bench/, tests/cli)
#   storage (RocksDB, Cap'n Proto), engine (Eigen, OpenMesh, meshoptimizer, Assimp, libpng),
#   index (TBB; hnswlib's HNSW graph for approximate retrieval lists)
#   the front ends (CLI11, nlohmann-json, Boost.Beast for the server) and the Python module
#   (pybind11, numpy; venv, pip, setuptools, wheel and build for its package, pyproject.toml)
#   tests (GoogleTest/GoogleMock, pytest, matplotlib for the Python tour, Chromium for the
#   page's browser test, cpp-httplib as the server tests' client), the sharded database
#   (Open MPI), bench_index's FLANN and bench_ann_lists' faiss side-by-sides
PACKAGES=(
  build-essential cmake pkg-config zstd tar
  librocksdb-dev libcapnp-dev capnproto
  libeigen3-dev libopenmesh-dev libmeshoptimizer-dev libassimp-dev libpng-dev libtbb-dev
  libcli11-dev nlohmann-json3-dev libboost-dev pybind11-dev python3-dev python3-numpy
  python3-venv python3-pip python3-setuptools python3-wheel python3-build libcpp-httplib-dev
  libgtest-dev libgmock-dev python3-pytest python3-matplotlib chromium
  libopenmpi-dev openmpi-bin libflann-dev libhnswlib-dev libfaiss-dev
)
# Node's npm fetches three.js (the page's 3D viewer) and puppeteer-core (its browser test);
# Debian's nodejs and npm where no Node is installed (a Node from elsewhere brings its own npm).
if ! command -v npm > /dev/null; then PACKAGES+=(nodejs npm); fi
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${PACKAGES[@]}"
if command -v npm > /dev/null; then
  (cd "$(dirname "$0")/.." && npm ci --no-audit --no-fund)
else
  echo "install-deps: npm is still missing: skipping three.js and puppeteer-core" >&2
fi
