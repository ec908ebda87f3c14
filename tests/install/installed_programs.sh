#!/usr/bin/env bash
# Runs the installed programs from the prefix as a user would, with nothing of the build tree
# on their library path: shapedb (version, the demo's import, build, query, classify and check
# on a small collection, a query of the result, serve with its installed page) and, when
# installed, shapedb-mpi under mpirun.
# Usage: installed_programs.sh PREFIX WORK_DIR [MPIEXEC]
set -euo pipefail
prefix=$1 work=$2 mpiexec=${3:-}
unset LD_LIBRARY_PATH
mkdir -p "$work"
shapedb="$prefix/bin/shapedb"
fail() { echo "installed_programs: $*" >&2; exit 1; }

version=$("$shapedb" --version) || fail "bin/shapedb --version failed"
[[ $version =~ ^[0-9]+\.[0-9]+\.[0-9]+ ]] || fail "unexpected version line: $version"
echo "installed shapedb $version"

"$shapedb" demo --out "$work/demo" --per-class 2 --points 32 > "$work/demo.log" ||
  { cat "$work/demo.log"; fail "bin/shapedb demo failed"; }
grep -q "check: ok" "$work/demo.log" || { cat "$work/demo.log"; fail "the demo's check did not pass"; }
db="$work/demo/db"
"$shapedb" --db "$db" query "$work/demo/query.off" --top 3 --json > "$work/query.json" ||
  fail "bin/shapedb query failed"
grep -q '"name"' "$work/query.json" || fail "the query printed no matches: $(cat "$work/query.json")"

# serve finds the page installed beside it (not the build tree's) and answers for it.
"$shapedb" --db "$db" serve --port 0 > "$work/serve.log" 2>&1 &
server=$!
trap 'kill $server 2> /dev/null || true' EXIT
url=""
for _ in $(seq 1 100); do
  url=$(grep -o 'http://127\.0\.0\.1:[0-9]*/' "$work/serve.log" || true)
  [[ -n $url ]] && break
  kill -0 $server 2> /dev/null || break
  sleep 0.1
done
[[ -n $url ]] || { cat "$work/serve.log"; fail "serve did not start"; }
grep -q "web page: $(cd "$prefix" && pwd -P)/share/shapedb/web" "$work/serve.log" ||
  { cat "$work/serve.log"; fail "serve does not use the installed page"; }
python3 - "$url" <<'PY' || fail "serve did not answer"
import sys, urllib.request
page = urllib.request.urlopen(sys.argv[1], timeout=10).read().decode()
status = urllib.request.urlopen(sys.argv[1] + "api/status", timeout=10).read().decode()
assert "<html" in page.lower(), page[:200]
assert "meshes" in status, status[:200]
PY
kill -INT $server
wait $server || fail "serve did not stop cleanly"
trap - EXIT
grep -q "stopped serving" "$work/serve.log" || { cat "$work/serve.log"; fail "serve printed no stop line"; }

if [[ -x $prefix/bin/shapedb-mpi ]]; then
  [[ -n $mpiexec ]] || fail "shapedb-mpi is installed but no mpiexec was given"
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  mpi() { "$mpiexec" --oversubscribe -np 2 "$prefix/bin/shapedb-mpi" --db "$work/sharded" "$@"; }
  { mpi init --points 32 && mpi import "$work/demo/models/procedural.cla" "$work/demo/models" &&
    mpi build && mpi query "$work/demo/query.off" --top 3 --json; } > "$work/mpi.log" 2>&1 ||
    { cat "$work/mpi.log"; fail "bin/shapedb-mpi failed"; }
  grep -q '"name"' "$work/mpi.log" || { cat "$work/mpi.log"; fail "the sharded query printed no matches"; }
  echo "installed shapedb-mpi ran on 2 ranks"
fi
echo "installed programs ran"
