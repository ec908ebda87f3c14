#!/usr/bin/env bash
# Leave-one-out table of GHSD, D2 and Shells on the PSB training set.
set -euo pipefail
cd "$(dirname "$0")/.."
PSB=${SHAPEDB_PSB:-../shared/data/psb}  # the benchmark data folder
if [ ! -d .data/psb/db ]; then
  mkdir -p .data/psb
  zstd -dc "$PSB/train-db.tar.zst" | tar -x -C .data/psb
fi
[ -x build/bench/bench_global_baselines ] || bash scripts/build.sh
build/bench/bench_global_baselines --cla "$PSB/cla/train.cla" --models .data/psb "$@"
