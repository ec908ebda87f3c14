#!/usr/bin/env bash
# Maintained distinction on the PSB training set, end to end: copies .data/psb.db to
# .data/psb-maintained.db, builds maintained distinction with R (default 128), then runs
# bench_db_maintenance (HELD held-back meshes inserted and removed through the Database: time
# per insert and remove, R-lists changed, rebuild at open), check --deep, and a strict
# leave-one-out over SAMPLE queries (removed, queried from geometry, inserted back). At R = 128
# on the PSB set each maintained write takes seconds, hence the small defaults (~25 min).
#   bash bench/run_maintenance_bench.sh [R] [SAMPLE] [HELD]
set -euo pipefail
cd "$(dirname "$0")/.."
R=${1:-128}
SAMPLE=${2:-10}
HELD=${3:-10}
SRC=.data/psb.db
DB=.data/psb-maintained.db
CLA=${SHAPEDB_PSB:-../shared/data/psb}/cla/train.cla  # $SHAPEDB_PSB: the benchmark data folder
[ -d "$SRC" ] || { echo "build the PSB database first: bash bench/run_psb_eval.sh" >&2; exit 1; }
[ -x build/bench/bench_db_maintenance ] || bash scripts/build.sh
rm -rf "$DB"
cp -r "$SRC" "$DB"
/usr/bin/time -f "maintained build wall %e s, max RSS %M kB" build/shapedb --db "$DB" build --mode maintained --truncation "$R"
build/bench/bench_db_maintenance --db "$DB" --held "$HELD"
/usr/bin/time -f "check --deep wall %e s" build/shapedb --db "$DB" check --deep
build/bench/bench_strict_loo --db "$DB" --cla "$CLA" --sample "$SAMPLE"
