#!/usr/bin/env bash
# Unpacks the PSB training set into .data/psb (git-ignored) if needed and runs the import bench.
set -euo pipefail
cd "$(dirname "$0")/.."
PSB=${SHAPEDB_PSB:-../shared/data/psb}  # the benchmark data folder
if [ ! -d .data/psb/db ]; then
  mkdir -p .data/psb
  zstd -dc "$PSB/train-db.tar.zst" | tar -x -C .data/psb
fi
[ -x build/bench/bench_import ] || bash scripts/build.sh
build/bench/bench_import --cla "$PSB/cla/train.cla" --models .data/psb "$@"
