#!/usr/bin/env bash
# The costs of two PSB training databases built on different descriptors, measured one after
# the other in one run (docs/benchmarks.md, "Descriptors"): query latency by id and from files,
# the maintained state's memory (open + one insert), maintained inserts and removes. Each
# database is measured as it is (latency) or on a copy (the writes); nothing is changed.
#   bash bench/run_descriptor_costs.sh [--out DIR] NAME=DB ...
#   e.g. bash bench/run_descriptor_costs.sh hsd=.data/psb.db fsd51=.data/psb-fsd51.db
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=.data/descriptor-costs
if [ "${1:-}" = --out ]; then OUT=$2; shift 2; fi
[ $# -gt 0 ] || { echo "usage: bash bench/run_descriptor_costs.sh [--out DIR] NAME=DB ..." >&2; exit 2; }
[ -x build/bench/bench_query_latency ] || bash scripts/build.sh
mkdir -p "$OUT"
for pair in "$@"; do
  name=${pair%%=*}; db=${pair#*=}
  [ -d "$db" ] || { echo "no database at $db" >&2; exit 1; }
  echo "== $name ($db): latency"
  build/bench/bench_query_latency --db "$db" --sample 50 --files 10 > "$OUT/latency-$name.txt" 2>&1
  tail -n 8 "$OUT/latency-$name.txt"
done
for pair in "$@"; do
  name=${pair%%=*}; db=${pair#*=}
  echo "== $name ($db): maintained memory, then inserts and removes (on copies)"
  rm -rf "$OUT/copy.db" && cp -r "$db" "$OUT/copy.db"
  /usr/bin/time -v build/bench/bench_maintained_memory --db "$OUT/copy.db" --mode insert > "$OUT/memory-$name.txt" \
    2> "$OUT/memory-$name.time"
  grep -E "Maximum resident" "$OUT/memory-$name.time"
  tail -n 12 "$OUT/memory-$name.txt"
  rm -rf "$OUT/copy.db" && cp -r "$db" "$OUT/copy.db"
  /usr/bin/time -v build/bench/bench_db_maintenance --db "$OUT/copy.db" --held 30 > "$OUT/maint-$name.txt" \
    2> "$OUT/maint-$name.time"
  tail -n 12 "$OUT/maint-$name.txt"
done
rm -rf "$OUT/copy.db"
