#!/usr/bin/env bash
# Builds (or reuses) a database of the PSB training set in .data/psb.db and prints the
# leave-one-out table of the global baselines and local L2 matching with and without
# selected target features, then the distinction correlation table (§4.2.3).
set -euo pipefail
cd "$(dirname "$0")/.."
PSB=${SHAPEDB_PSB:-../shared/data/psb}  # the benchmark data folder
if [ ! -d .data/psb/db ]; then
  mkdir -p .data/psb
  zstd -dc "$PSB/train-db.tar.zst" | tar -x -C .data/psb
fi
[ -x build/shapedb ] || bash scripts/build.sh
DB=.data/psb.db
if [ ! -d "$DB" ]; then
  build/shapedb --db "$DB" init
  build/shapedb --db "$DB" import "$PSB/cla/train.cla" .data/psb
fi
time build/shapedb --db "$DB" build --mode exact --descriptor hsd  # the figures of docs/benchmarks.md are HSD's
build/shapedb --db "$DB" eval --cla "$PSB/cla/train.cla" \
  --method ghsd --method d2 --method shells \
  --method local-l2 --method local-l2-distinct --method local-l2-random --method local-l2-likely "$@"
build/bench/bench_distinction_correlations --db "$DB"
