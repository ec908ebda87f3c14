#!/usr/bin/env bash
# Times the exact batch distinction of the PSB training set (904 meshes x 128 points x 4
# scales, compressed HSD): every `shapedb build` recomputes it. Prints each run's seconds
# (lists and scores; likelihood models; writing) and the medians.
#   bash bench/run_distinction_bench.sh [--runs N]
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=3
[ "${1:-}" = "--runs" ] && RUNS=$2
DB=.data/psb.db
[ -d "$DB" ] || { echo "build the PSB database first: bash bench/run_psb_eval.sh" >&2; exit 1; }
[ -x build/shapedb ] || bash scripts/build.sh
for i in $(seq "$RUNS"); do
  /usr/bin/time -f "%e" -o /tmp/shapedb_build_wall build/shapedb --db "$DB" build --mode exact --json > /tmp/shapedb_build_$i.json
  python3 - "$i" /tmp/shapedb_build_$i.json "$(cat /tmp/shapedb_build_wall)" <<'PY'
import json, sys
r = json.load(open(sys.argv[2]))
print(f"run {sys.argv[1]}: distinction {r['distinction_seconds']:.1f} s, likelihood {r['model_seconds']:.1f} s, "
      f"write {r.get('write_seconds', 0):.1f} s, build wall {float(sys.argv[3]):.1f} s ({r['classified_meshes']} meshes)")
PY
done
python3 - "$RUNS" <<'PY'
import json, statistics, sys
rs = [json.load(open(f"/tmp/shapedb_build_{i+1}.json")) for i in range(int(sys.argv[1]))]
print("median distinction %.1f s, median likelihood %.1f s" % (statistics.median(r["distinction_seconds"] for r in rs),
      statistics.median(r["model_seconds"] for r in rs)))
PY
