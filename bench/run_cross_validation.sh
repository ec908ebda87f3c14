#!/usr/bin/env bash
# Issue 20's tuning harness: class-stratified K-fold cross-validation on the PSB training half,
# each fold's distinction, RTDs and likelihood models computed from the other folds alone
# (`shapedb eval --folds`), for a list of methods; then leave-one-out tables under the
# benchmark's coarser classifications with distinction computed for each. The database is
# only read.
#   bash bench/run_cross_validation.sh [--db DB] [--folds K] [--seed S] [--descriptor hsd|fsd]
#        [--out DIR] [--coarse 0|1] [--min-length S] [--method M ...]
# Defaults: .data/psb.db (bash bench/run_psb_eval.sh builds it), 5 folds, seed 0, hsd,
# out .data/cv-<descriptor>, coarse 1, the selection spacing of BuildOptions (0.3 x RAVG;
# --min-length S selects each fold's target features S x RAVG apart instead), and the methods below.
set -euo pipefail
cd "$(dirname "$0")/.."
PSB=${SHAPEDB_PSB:-../shared/data/psb}  # $SHAPEDB_PSB: the benchmark data folder
DB=.data/psb.db
FOLDS=5
SEED=0
DESCRIPTOR=hsd
OUT=
COARSE=1
MIN_LENGTH=()
METHODS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --db) DB=$2; shift 2 ;;
    --folds) FOLDS=$2; shift 2 ;;
    --seed) SEED=$2; shift 2 ;;
    --descriptor) DESCRIPTOR=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --coarse) COARSE=$2; shift 2 ;;
    --min-length) MIN_LENGTH=(--min-length "$2"); shift 2 ;;
    --method) METHODS+=("$2"); shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
OUT=${OUT:-.data/cv-$DESCRIPTOR}
if [ ${#METHODS[@]} -eq 0 ]; then
  # The defaults, the cost before cross-validation chose gamma 1 and a price (gamma4-miss0), and
  # each tuned default moved on its own (docs/benchmarks.md, "Cost terms ...").
  METHODS=(pds pds-gamma4-miss0 pds-miss0 pds-miss0.5 pds-miss1 pds-maxrank48-miss0.48 pds-maxrank96-miss0.96
           pds-f10 pds-f20 pds-k2 pds-k4 pds-fast64 pds-exhaustive ghsd)
fi
[ -d "$DB" ] || { echo "build the PSB database first: bash bench/run_psb_eval.sh" >&2; exit 1; }
[ -x build/shapedb ] || bash scripts/build.sh
mkdir -p "$OUT"
ARGS=()
for m in "${METHODS[@]}"; do ARGS+=(--method "$m"); done

echo "== $FOLDS-fold cross-validation, $DESCRIPTOR, seed $SEED ($DB)"
/usr/bin/time -v build/shapedb --db "$DB" eval --cla "$PSB/cla/train.cla" --folds "$FOLDS" --seed "$SEED" \
  --descriptor "$DESCRIPTOR" "${MIN_LENGTH[@]}" "${ARGS[@]}" --fold-csv "$OUT/folds.csv" --json > "$OUT/cv.json" 2> "$OUT/cv.time"
grep -E "Elapsed|Maximum resident" "$OUT/cv.time"

if [ "$COARSE" = 1 ]; then
  for c in coarse1Train coarse2Train coarse3Train; do
    echo "== leave-one-out under $c.cla, distinction computed for it"
    build/shapedb --db "$DB" eval --cla "$PSB/cla/$c.cla" --descriptor "$DESCRIPTOR" --method pds --method ghsd \
      --json > "$OUT/$c.json"
  done
fi

/usr/bin/python3 - "$OUT" "$FOLDS" <<'PY'
import csv, glob, json, os, sys
out, folds = sys.argv[1], int(sys.argv[2])
rows = json.load(open(f"{out}/cv.json"))
print(f"{folds}-fold cross-validation (pooled over the held-out queries; DCG per fold and its sd)")
print("%-22s %6s %7s %7s %6s %6s %8s %8s %9s  %s" % ("method", "NN", "1-Tier", "2-Tier", "E", "DCG", "macroDCG",
      "DCG sd", "s/query", "per-fold DCG"))
for r in rows:
    per = " ".join("%5.1f" % (100 * f["dcg"]) for f in r.get("folds", []))
    print("%-22s %6.1f %7.1f %7.1f %6.1f %6.1f %8.1f %8.2f %9.4f  %s" % (r["method"], 100 * r["nn"],
          100 * r["first_tier"], 100 * r["second_tier"], 100 * r["e_measure"], 100 * r["dcg"], 100 * r["macro_dcg"],
          100 * r.get("dcg_fold_sd", 0), r["seconds"] / max(1, r["queries"]), per))
for path in sorted(glob.glob(f"{out}/coarse*.json")):
    print(f"\nleave-one-out, {os.path.basename(path)[:-5]}.cla (distinction computed for it)")
    for r in json.load(open(path)):
        print("%-22s %6.1f %7.1f %7.1f %6.1f %6.1f %8.1f" % (r["method"], 100 * r["nn"], 100 * r["first_tier"],
              100 * r["second_tier"], 100 * r["e_measure"], 100 * r["dcg"], 100 * r["macro_dcg"]))
PY
