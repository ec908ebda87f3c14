#!/usr/bin/env bash
# Issue 20's table in one run: leave-one-out over the PSB training half with distinction
# (maintained, R = 128) computed in memory for each descriptor, every row through the query
# path with its candidate stage unless it says -exhaustive: the old defaults, each change on
# its own, the final defaults (the database's descriptor, FSD on a database built by
# default, and HSD), the final defaults less one change, their ablations, GHSD and local-l2;
# and the precision-recall curves of the main rows in one plot. The database is only read.
#   bash bench/run_retrieval_table.sh [DB] [PLOT]   (defaults .data/psb-fsd51.db, docs/pr-training.svg)
# DB: a PSB training database that describes FSDs, built by default (bash bench/run_psb_eval.sh
# then `shapedb build --refit --descriptor fsd` for one built before FSD at 51 coordinates).
set -euo pipefail
cd "$(dirname "$0")/.."
DB=${1:-.data/psb-fsd51.db}
PLOT=${2:-docs/pr-training.svg}
CLA=${SHAPEDB_PSB:-../shared/data/psb}/cla/train.cla  # $SHAPEDB_PSB: the benchmark data folder
[ -d "$DB" ] || { echo "build the PSB database first (see the header)" >&2; exit 1; }
[ -x build/shapedb ] || bash scripts/build.sh
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
# name|method, in table order; the plot takes the rows marked with a *.
ROWS=(
  "*old defaults (HSD, max_rank 256, gamma 4, matched first)|pds-hsd-maxrank256-gamma4-miss0"
  "  each change on its own: FSD|pds-fsd-maxrank256-gamma4-miss0"
  "  max_rank 64|pds-hsd-gamma4-miss0"
  "  gamma 1|pds-hsd-maxrank256-miss0"
  "  a price, 0.01 x 256^4|pds-hsd-maxrank256-gamma4-miss43000000"
  "*final defaults (pds: FSD, max_rank 64, gamma 1, price 0.7)|pds"
  "*final defaults on HSD|pds-hsd"
  "  final less one change: max_rank 256, price 2.56|pds-maxrank256-miss2.56"
  "  gamma 4, price 1e5|pds-gamma4-miss100000"
  "  no price|pds-miss0"
  "  ablations: exhaustive|pds-exhaustive"
  "*  L2 instead of the rank cost|pds-l2"
  "  all target points|pds-nodistinct"
  "  scale 1 only|pds-scale1"
  "  fast mode, 64 query features|pds-fast64"
  "*GHSD|ghsd"
  "*local-l2|local-l2"
)
ARGS=()
for row in "${ROWS[@]}"; do
  method=${row#*|}
  ARGS+=(--method "$method")
  [ "${row:0:1}" = "*" ] && ARGS+=(--plot-method "$method")
done
/usr/bin/time -v build/shapedb --db "$DB" eval --cla "$CLA" --mode maintained "${ARGS[@]}" --plot "$PLOT" \
  --json > "$OUT/eval.json" 2> "$OUT/eval.time" || { tail -n 5 "$OUT/eval.time" >&2; exit 1; }
grep -E "Elapsed|Maximum resident" "$OUT/eval.time"
/usr/bin/python3 - "$OUT" "${ROWS[@]}" <<'PY'
import json, sys
out, rows = sys.argv[1], sys.argv[2:]
got = {s["method"]: s for s in json.load(open(f"{out}/eval.json"))}
print("%-58s %5s %5s %5s %5s %5s %6s %8s" % ("row (method)", "NN", "1-T", "2-T", "E", "DCG", "macro", "s/query"))
for row in rows:
    name, method = row.lstrip("*").split("|")
    s = got[method]
    print("%-58s %5.1f %5.1f %5.1f %5.1f %5.1f %6.1f %8.4f" % (f"{name} ({method})"[:58], 100 * s["nn"],
          100 * s["first_tier"], 100 * s["second_tier"], 100 * s["e_measure"], 100 * s["dcg"], 100 * s["macro_dcg"],
          s["seconds"] / max(1, s["queries"])))
PY
