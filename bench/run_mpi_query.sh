#!/usr/bin/env bash
# Sharded queries against one database (issue 22, item 3): every mesh of a collection queried
# by id, exhaustive and with the candidate stage, through `shapedb query` on one database (a
# one-shard database's shard is one) and `shapedb-mpi query` under mpirun -np P; prints the
# median search time per query (the results' "seconds": candidates and search, rank 0's view)
# and the command's wall time per query (start-up, the sharded candidate index's build and
# the features' transfers included), and whether every result list equals one database's.
#   bash bench/run_mpi_query.sh [--out DIR] [--candidates C] [P ...]
# Uses the sharded databases bench/run_mpi_build.sh leaves in DIR/pP (made with it when
# missing; default DIR .data/mpi-build, the PSB mini set). Default P = 2, C = 16.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=.data/mpi-build
CANDIDATES=16
RANKS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --candidates) CANDIDATES=$2; shift 2 ;;
    *) RANKS+=("$1"); shift ;;
  esac
done
[ ${#RANKS[@]} -gt 0 ] || RANKS=(2)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for p in 1 "${RANKS[@]}"; do
  [ -f "$OUT/p$p/manifest.json" ] || bash bench/run_mpi_build.sh --out "$OUT" "$p"
done
PY=/usr/bin/python3
single=$OUT/p1/shard-000
ids=$(build/shapedb --db "$single" list --json | $PY -c 'import json,sys; print(" ".join("--id %d" % m["id"] for m in json.load(sys.stdin)))')
n=$(echo "$ids" | wc -w); n=$((n / 2))
summary() {  # label, wall seconds, JSON Lines or one array of results
  $PY -c '
import json, statistics, sys
label, wall, n = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
text = open(sys.argv[4]).read().strip()
rows = json.loads(text) if text.startswith("[") else [json.loads(l) for l in text.splitlines()]
s = [r["seconds"] for r in rows]
print("%-34s %4d queries  search median %7.2f ms  wall %7.2f ms/query  candidates median %d" % (
    label, len(rows), 1e3 * statistics.median(s), 1e3 * wall / n, statistics.median(r["candidates"] for r in rows)))
' "$@"
}
same() {  # two result files: the same ids in the same order for every query?
  $PY -c '
import json, sys
def load(p):
    t = open(p).read().strip()
    rows = json.loads(t) if t.startswith("[") else [json.loads(l) for l in t.splitlines()]
    return [[(m["id"], m["cost"]) for m in r["matches"]] for r in rows]
a, b = load(sys.argv[1]), load(sys.argv[2])
print("  equal to one database:", a == b, "(%d of %d queries equal)" % (sum(x == y for x, y in zip(a, b)), len(a)))
' "$1" "$2"
}
for mode in "--exhaustive" "--candidates $CANDIDATES"; do
  start=$(date +%s.%N)
  # shellcheck disable=SC2086
  build/shapedb --db "$single" query --json --top 10 $mode $ids > "$OUT/query-single.jsonl"
  end=$(date +%s.%N)
  summary "one database $mode" "$(awk "BEGIN { print $end - $start }")" "$n" "$OUT/query-single.jsonl"
  for p in "${RANKS[@]}"; do
    start=$(date +%s.%N)
    # shellcheck disable=SC2086
    mpirun --oversubscribe -np "$p" build/shapedb-mpi --shards "$OUT/p$p" --json query -n 10 $mode $ids \
      > "$OUT/query-p$p.json"
    end=$(date +%s.%N)
    summary "P=$p $mode" "$(awk "BEGIN { print $end - $start }")" "$n" "$OUT/query-p$p.json"
    same "$OUT/query-single.jsonl" "$OUT/query-p$p.json"
  done
done
