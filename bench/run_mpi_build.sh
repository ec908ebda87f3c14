#!/usr/bin/env bash
# Strong scaling of the sharded build (issue 22) on this machine: the same collection imported
# into a sharded database of P shards and built under mpirun -np P, for each P given; prints
# the build's wall time, its phases on rank 0 and the bytes the ranks sent.
#   bash bench/run_mpi_build.sh [--cla F --models DIR] [--out DIR] [--descriptor hsd|fsd] [P ...]
# Defaults: the PSB mini set (../shared/data/psb/mini, 72 models), out .data/mpi-build, HSD (the
# descriptor docs/scaling.md's figures were measured on), P = 1 2.
set -euo pipefail
cd "$(dirname "$0")/.."
PSB=${SHAPEDB_PSB:-../shared/data/psb}
CLA=$PSB/mini/mini.cla
MODELS=$PSB/mini
OUT=.data/mpi-build
DESCRIPTOR=hsd
RANKS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --cla) CLA=$2; shift 2 ;;
    --models) MODELS=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --descriptor) DESCRIPTOR=$2; shift 2 ;;
    *) RANKS+=("$1"); shift ;;
  esac
done
[ ${#RANKS[@]} -gt 0 ] || RANKS=(1 2)
[ -x build/shapedb-mpi ] || bash scripts/build.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$OUT"
for p in "${RANKS[@]}"; do
  dir=$OUT/p$p
  rm -rf "$dir"
  mpirun --oversubscribe -np "$p" build/shapedb-mpi --shards "$dir" init > /dev/null
  mpirun --oversubscribe -np "$p" build/shapedb-mpi --shards "$dir" --json import "$CLA" "$MODELS" > "$OUT/import-p$p.json"
  start=$(date +%s.%N)
  mpirun --oversubscribe -np "$p" build/shapedb-mpi --shards "$dir" --json build --descriptor "$DESCRIPTOR" > "$OUT/build-p$p.json"
  end=$(date +%s.%N)
  echo "P=$p build wall $(awk "BEGIN { printf \"%.2f\", $end - $start }") s: $(cat "$OUT/build-p$p.json")"
done
