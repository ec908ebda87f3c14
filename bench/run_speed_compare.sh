#!/usr/bin/env bash
# Speed before and after a change, measured in one run on the same machine (issue 35): two
# builds take turns at the same measurements, each on its own copy of the database:
#   1. the PSB leave-one-out table of `eval --method pds` (NN / 1-T / 2-T / E / DCG, s/query);
#   2. bench_query_latency (median and p90 ms per query by mode);
#   3. bench_db_maintenance (median ms per insert and remove under the writer lock);
#   4. sharded queries at P = 2: the PSB mini set in a database of two shards, every mesh
#      queried by id with the candidate stage (median search ms, wall ms per query).
#   bash bench/run_speed_compare.sh BASE_BUILD NEW_BUILD [--db DB] [--steps 1234] [--base-mpi-flags]
# DB: a built PSB training-half database (default .data/psb-base.db); it is copied, never
# written. A build directory's binaries run with its own libshapedb (LD_LIBRARY_PATH).
# --base-mpi-flags: BASE_BUILD's shapedb-mpi takes round 2's flags (--shards DIR, --json before
# the command, query -n), NEW_BUILD's shapedb's own (--db DIR, query --json --top).
set -euo pipefail
cd "$(dirname "$0")/.."
BASE=$(realpath "$1")
NEW=$(realpath "$2")
shift 2
DB=.data/psb-base.db
STEPS=1234
BASE_MPI_FLAGS=0
while [ $# -gt 0 ]; do
  case "$1" in
    --db) DB=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --base-mpi-flags) BASE_MPI_FLAGS=1; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
PSB=${SHAPEDB_PSB:-../shared/data/psb}
WORK=.data/speed-compare
mkdir -p "$WORK"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
run() {  # build, program, arguments...
  local build=$1 program=$2
  shift 2
  LD_LIBRARY_PATH=$build "$build/$program" "$@"
}
fresh_copy() {  # label -> a copy of DB for one build
  rm -rf "$WORK/$1.db"
  cp -r "$DB" "$WORK/$1.db"
  echo "$WORK/$1.db"
}
labels=(base new)
builds=("$BASE" "$NEW")

if [[ $STEPS == *1* ]]; then
  echo "== 1. leave-one-out, eval --method pds ($DB)"
  for i in 0 1; do
    db=$(fresh_copy "${labels[$i]}")
    /usr/bin/time -f "   ${labels[$i]}: %e s wall, %M KB peak" \
      env LD_LIBRARY_PATH="${builds[$i]}" "${builds[$i]}/shapedb" --db "$db" eval --cla "$PSB/cla/train.cla" \
      --method pds 2>&1 | sed "s/^/   ${labels[$i]}: /"
  done
fi

# Runs one bench binary of both builds, each on a fresh copy of the database.
bench_both() {
  echo "== $1. $2"
  for i in 0 1; do
    db=$(fresh_copy "${labels[$i]}")
    run "${builds[$i]}" "bench/$2" --db "$db" 2>&1 | sed "s/^/   ${labels[$i]}: /"
  done
}
if [[ $STEPS == *2* ]]; then bench_both 2 bench_query_latency; fi
if [[ $STEPS == *3* ]]; then bench_both 3 bench_db_maintenance; fi

if [[ $STEPS == *4* ]]; then
  echo "== 4. sharded queries, P = 2 (the PSB mini set, HSD)"
  for i in 0 1; do
    dir=$WORK/${labels[$i]}-p2
    rm -rf "$dir"
    mpi=(mpirun --oversubscribe -np 2 env LD_LIBRARY_PATH="${builds[$i]}" "${builds[$i]}/shapedb-mpi")
    if [ "$i" = 0 ] && [ "$BASE_MPI_FLAGS" = 1 ]; then
      "${mpi[@]}" --shards "$dir" init > /dev/null
      "${mpi[@]}" --shards "$dir" import "$PSB/mini/mini.cla" "$PSB/mini" > /dev/null
      "${mpi[@]}" --shards "$dir" build --descriptor hsd > /dev/null
      ids=$(seq 1 72 | sed 's/^/--id /' | tr '\n' ' ')
      start=$(date +%s.%N)
      # shellcheck disable=SC2086
      "${mpi[@]}" --shards "$dir" --json query -n 10 --candidates 16 $ids > "$WORK/q-${labels[$i]}.json"
    else
      "${mpi[@]}" --db "$dir" init > /dev/null
      "${mpi[@]}" --db "$dir" import "$PSB/mini/mini.cla" "$PSB/mini" > /dev/null
      "${mpi[@]}" --db "$dir" build --descriptor hsd > /dev/null
      ids=$(seq 1 72 | sed 's/^/--id /' | tr '\n' ' ')
      start=$(date +%s.%N)
      # shellcheck disable=SC2086
      "${mpi[@]}" --db "$dir" query --json --top 10 --candidates 16 $ids > "$WORK/q-${labels[$i]}.json"
    fi
    end=$(date +%s.%N)
    /usr/bin/python3 - "$WORK/q-${labels[$i]}.json" "${labels[$i]}" "$start" "$end" <<'EOF'
import json, statistics, sys
text = open(sys.argv[1]).read().strip()
if text.startswith("["):  # round 2's shapedb-mpi: one array (mpirun may add lines after it)
    rows = json.JSONDecoder().raw_decode(text)[0]
else:  # shapedb's JSON Lines, one result per query
    rows = [json.loads(l) for l in text.splitlines() if l.startswith("{")]
s = [r["seconds"] for r in rows]
wall = float(sys.argv[4]) - float(sys.argv[3])
print("   %s: %d queries, search median %.2f ms, wall %.2f ms per query (one mpirun, start-up included)" % (
    sys.argv[2], len(rows), 1e3 * statistics.median(s), 1e3 * wall / len(rows)))
EOF
  done
fi
