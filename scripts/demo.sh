#!/usr/bin/env bash
# Installs the dependencies, builds shapedb and runs its demo on generated data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/shapedb demo --out shapedb-demo
echo
echo "Search the demo database in a browser: ./build/shapedb --db shapedb-demo/db serve"
echo "then open http://127.0.0.1:8080/ (Ctrl-C stops the server)."
