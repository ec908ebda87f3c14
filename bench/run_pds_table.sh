#!/usr/bin/env bash
# Issue 5's leave-one-out table on the PSB training set, in one run: priority-driven search
# with HSD (base configuration, §5.2), its Table 5.2 ablations (no distinctive target
# features, L2 instead of the rank cost, scale 1.0 only), fast mode and GHSD, all from one
# HSD build; then PDS with FSD after an FSD build. The last step rebuilds HSD distinction,
# leaving the database as it was.
#   bash bench/run_pds_table.sh [DB]     (default .data/psb.db)
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${1:-.data/psb.db}
CLA=${SHAPEDB_PSB:-../shared/data/psb}/cla/train.cla  # $SHAPEDB_PSB: the benchmark data folder
[ -d "$DB" ] || { echo "build the PSB database first: bash bench/run_psb_eval.sh" >&2; exit 1; }
[ -x build/shapedb ] || bash scripts/build.sh
OUT=$(mktemp -d)
build/shapedb --db "$DB" build --mode exact --descriptor hsd --json > "$OUT/build_hsd.json"
build/shapedb --db "$DB" eval --cla "$CLA" --method pds --method pds-nodistinct --method pds-l2 --method pds-scale1 \
  --method pds-fast --method pds-fast64 --method ghsd --json > "$OUT/eval_hsd.json"
build/shapedb --db "$DB" build --mode exact --descriptor fsd --json > "$OUT/build_fsd.json"
build/shapedb --db "$DB" eval --cla "$CLA" --method pds --json > "$OUT/eval_fsd.json"
build/shapedb --db "$DB" build --mode exact --descriptor hsd --json > /dev/null
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
rows = [("PDS (HSD) " + s["method"], s) for s in json.load(open(f"{out}/eval_hsd.json"))]
rows += [("PDS (FSD) " + s["method"], s) for s in json.load(open(f"{out}/eval_fsd.json"))]
print("%-28s %6s %7s %7s %6s %6s %9s" % ("method", "NN", "1-Tier", "2-Tier", "E", "DCG", "s/query"))
for name, s in rows:
    if s["method"] == "ghsd": name = "GHSD"
    print("%-28s %6.1f %7.1f %7.1f %6.1f %6.1f %9.3f" % (name, 100*s["nn"], 100*s["first_tier"], 100*s["second_tier"],
          100*s["e_measure"], 100*s["dcg"], s["seconds"] / max(1, s["queries"])))
for d in ("hsd", "fsd"):
    b = json.load(open(f"{out}/build_{d}.json"))
    print(f"{d} distinction build: lists and scores {b['distinction_seconds']:.1f} s, models {b['model_seconds']:.1f} s, write {b['write_seconds']:.1f} s")
PY
