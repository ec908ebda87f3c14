#!/usr/bin/env bash
# Table 6.2: leave-one-out DCG of priority-driven search on the PSB training set with the
# maintained form of distinction (scores over the first R meshes of each retrieval list, RTD
# prefixes up to rank R: what a live database keeps), for R = 16, 32, 64, 128, next to exact
# distinction, in one run. Each R rebuilds the distinction of .data/psb.db (build
# --mode maintained); the last (exact) build leaves the database as it was.
#   bash bench/run_truncation_table.sh [R ...]
set -euo pipefail
cd "$(dirname "$0")/.."
DB=.data/psb.db
CLA=${SHAPEDB_PSB:-../shared/data/psb}/cla/train.cla  # $SHAPEDB_PSB: the benchmark data folder
[ -d "$DB" ] || { echo "build the PSB database first: bash bench/run_psb_eval.sh" >&2; exit 1; }
[ -x build/shapedb ] || bash scripts/build.sh
RS=${*:-16 32 64 128}
OUT=$(mktemp -d)
for R in $RS 0; do
  if [ "$R" = 0 ]; then MODE="--mode exact"; else MODE="--mode maintained"; fi
  build/shapedb --db "$DB" build $MODE --truncation "$R" --json > "$OUT/build_$R.json"
  build/shapedb --db "$DB" eval --cla "$CLA" --method pds --json > "$OUT/eval_$R.json"
done
python3 - "$OUT" $RS 0 <<'PY'
import json, sys
out = sys.argv[1]
print("%-18s %6s %7s %7s %6s %6s" % ("distinction", "NN", "1-Tier", "2-Tier", "E", "DCG"))
for r in sys.argv[2:]:
    s = json.load(open(f"{out}/eval_{r}.json"))[0]
    name = "exact" if r == "0" else f"maintained R = {r}"
    print("%-18s %6.1f %7.1f %7.1f %6.1f %6.1f" % (name, 100*s["nn"], 100*s["first_tier"], 100*s["second_tier"],
                                                 100*s["e_measure"], 100*s["dcg"]))
PY
