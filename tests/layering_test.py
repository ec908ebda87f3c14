#!/usr/bin/env python3
"""The layering of the source tree (docs/design.md, "Code architecture"), checked: which folder
may include which. engine/ computes (nothing below it); storage/ and index/ build on engine/;
api/ on all three; the front ends (cli/, server/, frontend/, python/) see only the public
headers (shapedb/...); mpi/ sees those and the shard seam (api/shards.h, api/wire.h). tests/ and
bench/ may include anything. Exits 1 naming every include that breaks a rule."""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
# Folder -> the repository folders its files may include (public headers, "shapedb/...", and
# the folder's own files always may).
ALLOWED = {
    "engine": {"engine"},
    "storage": {"storage", "engine"},
    "index": {"index", "engine"},
    "api": {"api", "engine", "storage", "index"},
    "frontend": {"frontend"},
    "cli": {"cli", "frontend", "server"},
    "server": {"server", "frontend"},
    "python": {"python", "frontend"},
    "mpi": {"mpi", "cli"},
}
SEAM = {"api/shards.h", "api/wire.h"}
TOP = {"api", "engine", "storage", "index", "frontend", "cli", "server", "python", "mpi", "tests", "bench"}

problems = []
for folder, allowed in ALLOWED.items():
    for path in sorted((ROOT / folder).rglob("*")):
        if path.suffix not in (".h", ".cc", ".cpp"):
            continue
        for target in INCLUDE.findall(path.read_text(errors="replace")):
            top = target.split("/")[0]
            if top not in TOP or top in allowed:
                continue  # a public header (shapedb/...), a generated or system one, or allowed
            if folder == "mpi" and target in SEAM:
                continue
            problems.append(f"{path.relative_to(ROOT)} includes {target}")
for p in problems:
    print("layering:", p)
print(f"layering: {len(problems)} include(s) against the rules")
sys.exit(1 if problems else 0)
