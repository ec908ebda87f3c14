#!/usr/bin/env bash
# How every cost grows with the collection (issue 17): procedural collections of 32 classes at
# N = 512, 1024 and 2048 meshes (and 4096 with --long). For each N: import time (describing
# included), exact build time and peak RSS, maintained build time and peak RSS, bytes on disk per
# mesh, query latency by id (median, p90) exhaustive and with candidates (and the candidates'
# recall@10 of the exhaustive top), and maintained insert and remove (median, p90, describing
# excluded). The exact and maintained build times are of distinction alone (the first build,
# which also fits PCA and compresses, is timed apart). Prints the table and each figure's growth
# exponent against N (least squares in log-log), and writes the curves to OUT/growth.svg
# (log-log, each figure relative to its value at the smallest N). Takes about 2 hours on the
# 2-core machine (the builds at N = 2048 about 55 minutes; several hours with --long).
#
#   bash bench/run_growth.sh [--long] [--out DIR] [--sizes "N ..."] [--resume]  (default OUT .data/growth)
#
# --resume keeps the figures of every N already measured in OUT and an N's finished import, so an
# interrupted run goes on where it stopped.
set -euo pipefail
cd "$(dirname "$0")/.."
SIZES="512 1024 2048"
OUT=.data/growth
RESUME=0
while [ $# -gt 0 ]; do
  case "$1" in
    --long) SIZES="512 1024 2048 4096" ;;
    --out) OUT="$2"; shift ;;
    --sizes) SIZES="$2"; shift ;;  # e.g. "64 128", for trying the script out
    --resume) RESUME=1 ;;
    *) echo "usage: bash bench/run_growth.sh [--long] [--out DIR] [--sizes 'N ...'] [--resume]" >&2; exit 2 ;;
  esac
  shift
done
CLASSES=32
[ -x build/bench/bench_generate ] || bash scripts/build.sh
mkdir -p "$OUT"
for N in $SIZES; do
  PER=$((N / CLASSES))
  MODELS="$OUT/models-$N"
  DB="$OUT/db-$N"
  if [ "$RESUME" = 1 ] && [ -s "$OUT/maintenance-$N.txt" ]; then
    echo "== N = $N: measured before (--resume)" >&2
    continue
  fi
  echo "== N = $N ($CLASSES classes x $PER models)" >&2
  if [ "$RESUME" = 1 ] && [ -s "$OUT/import-$N.time" ] && [ -d "$DB" ]; then
    echo "imported before (--resume)" >&2
  else
    rm -rf "$MODELS" "$DB"
    build/bench/bench_generate --out "$MODELS" --classes "$CLASSES" --per-class "$PER" --seed 17 >&2
    build/shapedb --db "$DB" init >&2
    /usr/bin/time -f "%e %M" -o "$OUT/import-$N.time" build/shapedb --db "$DB" import "$MODELS/procedural.cla" "$MODELS" >&2
  fi
  # The first build also fits the PCA bases and compresses every mesh; the builds timed after it
  # compute distinction alone (the bases are kept).
  /usr/bin/time -f "%e %M" -o "$OUT/first-$N.time" build/shapedb --db "$DB" build --mode exact --descriptor hsd --json > "$OUT/first-$N.json"
  /usr/bin/time -f "%e %M" -o "$OUT/exact-$N.time" build/shapedb --db "$DB" build --mode exact --json > "$OUT/exact-$N.json"
  /usr/bin/time -f "%e %M" -o "$OUT/maintained-$N.time" \
    build/shapedb --db "$DB" build --mode maintained --json > "$OUT/maintained-$N.json"
  du -sb "$DB" | cut -f1 > "$OUT/bytes-$N.txt"
  # The builds leave RocksDB compactions that the next process to open the database runs beside
  # its queries (at N = 2048 they doubled the candidates' median): a first pass lets them finish,
  # the second is timed.
  build/bench/bench_query_latency --db "$DB" --sample 50 --files 0 > "$OUT/latency-warmup-$N.txt"
  build/bench/bench_query_latency --db "$DB" --sample 50 --files 0 > "$OUT/latency-$N.txt"
  build/bench/bench_db_maintenance --db "$DB" --held 20 > "$OUT/maintenance-$N.txt"
  rm -rf "$MODELS"
done
python3 - "$OUT" $SIZES <<'PY'
import math, re, sys
out, sizes = sys.argv[1], [int(n) for n in sys.argv[2:]]
def timed(name, n):
    wall, rss = open(f"{out}/{name}-{n}.time").read().split()[-2:]
    return float(wall), float(rss) / 1024.0
def latency(n, mode):
    for line in open(f"{out}/latency-{n}.txt"):
        if line.startswith(mode):
            nums = re.findall(r"[0-9.]+", line[len(mode):])
            return float(nums[0]), float(nums[1]), (float(nums[-1]) if "recall" in line else None)
    raise SystemExit(f"no '{mode}' in latency-{n}.txt")
def maintenance(n, what):
    for line in open(f"{out}/maintenance-{n}.txt"):
        if line.startswith(what + ":"):
            m = re.search(r"median ([0-9.]+) s, p90 ([0-9.]+) s", line)
            return float(m.group(1)), float(m.group(2))
    raise SystemExit(f"no '{what}' in maintenance-{n}.txt")
figures = {}  # name -> (unit, values per N)
def add(name, unit, value):
    figures.setdefault(name, (unit, []))[1].append(value)
recalls = []
for n in sizes:
    add("import", "s", timed("import", n)[0])
    add("first build (PCA, compression)", "s", timed("first", n)[0])
    w, r = timed("exact", n); add("exact build", "s", w); add("exact build peak RSS", "MB", r)
    w, r = timed("maintained", n); add("maintained build", "s", w); add("maintained build peak RSS", "MB", r)
    add("bytes on disk per mesh", "KB", int(open(f"{out}/bytes-{n}.txt").read()) / n / 1024.0)
    med, p90, _ = latency(n, "pds, exhaustive"); add("query exhaustive median", "ms", med); add("query exhaustive p90", "ms", p90)
    med, p90, rec = latency(n, "pds (candidates)"); add("query candidates median", "ms", med); add("query candidates p90", "ms", p90)
    recalls.append(rec)
    med, p90 = maintenance(n, "insert"); add("maintained insert median", "s", med); add("maintained insert p90", "s", p90)
    med, p90 = maintenance(n, "remove"); add("maintained remove median", "s", med); add("maintained remove p90", "s", p90)
def exponent(values):
    xs = [math.log(n) for n in sizes]; ys = [math.log(v) for v in values]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
print("%-32s %4s " % ("figure", "unit") + " ".join("%10s" % f"N={n}" for n in sizes) + " %9s" % "exponent")
for name, (unit, values) in figures.items():
    print("%-32s %4s " % (name, unit) + " ".join("%10.2f" % v for v in values) + " %9.2f" % exponent(values))
print("%-32s %4s " % ("candidates recall@10", "") + " ".join("%10.4f" % r for r in recalls))
# The plot: each figure relative to its value at the smallest N, log-log, with slopes 1 and 2.
W, H, L, R, T, B = 760, 520, 70, 250, 30, 50
lo_y = min(min(v) / v[0] for _, v in figures.values()); hi_y = max(max(v) / v[0] for _, v in figures.values())
lo_y, hi_y = min(lo_y, 1.0) / 1.2, max(hi_y, (sizes[-1] / sizes[0]) ** 2) * 1.2
def px(n): return L + (math.log(n) - math.log(sizes[0])) / (math.log(sizes[-1]) - math.log(sizes[0])) * (W - L - R)
def py(v): return T + (math.log(hi_y) - math.log(v)) / (math.log(hi_y) - math.log(lo_y)) * (H - T - B)
colors = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
          "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173"]
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{L}" y="18" font-size="13">Growth with N (relative to N = {sizes[0]}; log-log)</text>']
for n in sizes:
    svg.append(f'<line x1="{px(n):.1f}" y1="{T}" x2="{px(n):.1f}" y2="{H - B}" stroke="#ddd"/>')
    svg.append(f'<text x="{px(n):.1f}" y="{H - B + 16}" text-anchor="middle">{n}</text>')
v = 1.0
while v <= hi_y:
    if v >= lo_y:
        svg.append(f'<line x1="{L}" y1="{py(v):.1f}" x2="{W - R}" y2="{py(v):.1f}" stroke="#eee"/>')
        svg.append(f'<text x="{L - 6}" y="{py(v) + 4:.1f}" text-anchor="end">{v:g}x</text>')
    v *= 2
for slope, dash in ((1, "4,3"), (2, "8,4")):
    svg.append(f'<line x1="{px(sizes[0]):.1f}" y1="{py(1):.1f}" x2="{px(sizes[-1]):.1f}" '
               f'y2="{py((sizes[-1] / sizes[0]) ** slope):.1f}" stroke="black" stroke-dasharray="{dash}"/>')
    svg.append(f'<text x="{px(sizes[-1]) + 4:.1f}" y="{py((sizes[-1] / sizes[0]) ** slope) + 4:.1f}">N^{slope}</text>')
for i, (name, (unit, values)) in enumerate(figures.items()):
    c = colors[i % len(colors)]
    pts = " ".join(f"{px(n):.1f},{py(val / values[0]):.1f}" for n, val in zip(sizes, values))
    svg.append(f'<polyline fill="none" stroke="{c}" stroke-width="2" points="{pts}"/>')
    y = T + 14 * i
    svg.append(f'<line x1="{W - R + 40}" y1="{y}" x2="{W - R + 60}" y2="{y}" stroke="{c}" stroke-width="2"/>')
    svg.append(f'<text x="{W - R + 64}" y="{y + 4}">{name} ({exponent(values):.2f})</text>')
svg.append(f'<text x="{(L + W - R) / 2:.0f}" y="{H - 12}" text-anchor="middle">meshes N</text></svg>')
open(f"{out}/growth.svg", "w").write("\n".join(svg) + "\n")
print(f"plot: {out}/growth.svg")
PY
