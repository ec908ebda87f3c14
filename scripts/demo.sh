#!/usr/bin/env bash
# Installs the dependencies, builds shapedb and runs its demo on generated data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/shapedb demo --out shapedb-demo
