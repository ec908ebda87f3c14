#!/usr/bin/env bash
# The retrieval effect of simplification (issue 21): priority-driven search's leave-one-out
# scores when every stored mesh is replaced by its simplified version, per method (plain
# quadrics, meshoptimizer, distinction weighting) and budget, against the originals, on the
# PSB training half's mini set (72 models, 12 classes). The weights come from a database of the
# originals; each simplified collection gets a database of its own (default options), built and
# evaluated with `eval --method pds`.
#
#   bash bench/run_simplify.sh [--out DIR] [--budgets 0.02,0.05,0.1] [--retrieval 5,10]
#
# --retrieval names the budgets (in percent) whose collections are rebuilt and evaluated
# (default 5; each costs a database build, about 5 minutes here).
#
# Writes DIR/geometry.md (bench_simplify's table on the same meshes), DIR/retrieval.md and the
# databases. $SHAPEDB_PSB names the benchmark folder (default ../shared/data/psb).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=.data/simplify-bench
BUDGETS=0.02,0.05,0.1
RETRIEVAL=5
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --budgets) BUDGETS=$2; shift 2 ;;
    --retrieval) RETRIEVAL=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
PSB=${SHAPEDB_PSB:-../shared/data/psb}
CLA=$PSB/mini/mini.cla
SHAPEDB=build/shapedb
mkdir -p "$OUT"
start=$(date +%s)

if [ ! -e "$OUT/original.db/CURRENT" ]; then
  rm -rf "$OUT/original.db"
  $SHAPEDB --db "$OUT/original.db" init
  $SHAPEDB --db "$OUT/original.db" import "$CLA" "$PSB/mini" > /dev/null
  $SHAPEDB --db "$OUT/original.db" build > /dev/null
fi
echo "[simplify] originals built: $(( $(date +%s) - start )) s"

rm -rf "$OUT/meshes"
build/bench/bench_simplify --db "$OUT/original.db" --budgets "$BUDGETS" --export "$OUT/meshes" --cla "$CLA" \
  --csv "$OUT/geometry.csv" > "$OUT/geometry.md"
echo "[simplify] simplified and measured: $(( $(date +%s) - start )) s"

score() {  # database -> "NN 1-Tier 2-Tier E DCG s/query"
  $SHAPEDB --db "$1" eval --cla "$CLA" --method pds --json |
    /usr/bin/python3 -c 'import json,sys; r=json.load(sys.stdin)[0]; print("%.1f | %.1f | %.1f | %.1f | %.1f" % tuple(100*r[k] for k in ("nn","first_tier","second_tier","e_measure","dcg")))'
}

{
  echo "| meshes | NN | 1-Tier | 2-Tier | E | DCG |"
  echo "|---|---|---|---|---|---|"
  echo "| originals | $(score "$OUT/original.db") |"
  for dir in "$OUT"/meshes/*/; do
    name=$(basename "$dir")
    case ",$RETRIEVAL," in *",${name##*-},"*) ;; *) continue ;; esac
    db="$OUT/dbs/$name.db"
    rm -rf "$db"
    mkdir -p "$OUT/dbs"
    $SHAPEDB --db "$db" init > /dev/null
    $SHAPEDB --db "$db" import "$dir/$(basename "$CLA")" "$dir" > /dev/null
    $SHAPEDB --db "$db" build > /dev/null
    echo "| $name | $(score "$db") |"
    echo "[simplify] $name: $(( $(date +%s) - start )) s" >&2
  done
} > "$OUT/retrieval.md"
cat "$OUT/geometry.md" "$OUT/retrieval.md"
echo "[simplify] done in $(( $(date +%s) - start )) s"
