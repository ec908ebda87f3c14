#!/usr/bin/env python3
"""The shape of the house: source files and lines per folder, the include graph between
folders (an edge A -> B when a file under A includes a header under B; the public headers of
api/include/shapedb/ are their own node, and database.h, the facade, is named apart), and the
classes with the most member functions.

    python3 scripts/house_report.py [ROOT]      (default: the repository this script is in)

Method counts are a text scan, not a parser: declarations of member functions (a name followed
by '(' at the start of a statement inside a class body, constructors and operators included)
in the class's header, plus out-of-line definitions 'Class::Name(' in any .cc file whose name
is not declared in the header. Good enough to compare the same tree before and after a change.
"""
import os
import re
import sys
from collections import defaultdict

ROOT = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), ".."))
FOLDERS = ["api", "cli", "engine", "index", "storage", "frontend", "server", "mpi", "python", "tests", "bench"]
PUBLIC = "api/include/shapedb"
FACADE = PUBLIC + "/database.h"


def sources():
    for top in FOLDERS:
        for dirpath, _, files in os.walk(os.path.join(ROOT, top)):
            for f in files:
                if f.endswith((".cc", ".h")):
                    path = os.path.join(dirpath, f)
                    yield os.path.relpath(path, ROOT).replace(os.sep, "/")


def node_of(rel):
    if rel == FACADE:
        return "facade (shapedb/database.h)"
    if rel.startswith(PUBLIC + "/"):
        return "public headers"
    return rel.split("/")[0]


def main():
    files = sorted(sources())
    lines = {}
    for rel in files:
        with open(os.path.join(ROOT, rel), encoding="utf-8", errors="replace") as fh:
            lines[rel] = fh.read().splitlines()

    print("## Files and lines per folder")
    per = defaultdict(lambda: [0, 0, 0])
    for rel in files:
        n = node_of(rel) if rel.startswith(PUBLIC) else rel.split("/")[0]
        if n.startswith("facade"):
            n = "public headers"
        per[n][0] += 1
        per[n][1] += len(lines[rel])
        per[n][2] += sum(1 for l in lines[rel] if len(l) > 120)
    print("%-16s %6s %7s %13s" % ("folder", "files", "lines", "lines > 120"))
    for n in sorted(per):
        print("%-16s %6d %7d %13d" % (n, *per[n]))
    print("%-16s %6d %7d %13d" % ("total", sum(v[0] for v in per.values()), sum(v[1] for v in per.values()),
                                  sum(v[2] for v in per.values())))

    print("\n## Include graph between folders (files that include)")
    edges = defaultdict(set)
    inc = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
    for rel in files:
        src = node_of(rel)
        for l in lines[rel]:
            m = inc.match(l)
            if not m:
                continue
            target = m.group(1)
            if target.startswith("shapedb/"):
                target = PUBLIC + "/" + target[len("shapedb/"):]
            dst = node_of(target)
            if dst != src and dst.split(" ")[0] in set(FOLDERS) | {"public", "facade"}:
                edges[(src, dst)].add(rel)
    for (src, dst) in sorted(edges):
        print("%-28s -> %-28s %3d" % (src, dst, len(edges[(src, dst)])))
    bad = [(s, d) for (s, d) in edges if s in ("storage", "index", "engine") and d.startswith("facade")]
    print("edges from storage/, index/ or engine/ to the facade:", len(bad))

    print("\n## Classes with the most member functions")
    counts = []
    cls_re = re.compile(r"^(class|struct)\s+(\w+)\s*(final\s*)?(:[^{]*)?\{\s*$")
    decl_re = re.compile(r"^\s*(?:\[\[nodiscard\]\]\s*)?(?:(?:static|virtual|explicit|inline|constexpr|friend)\s+)*"
                         r"(?:[\w:<>,\s\*&]+?\s+)?[~]?(\w+|operator\S+)\s*\(")
    for rel in files:
        if not rel.endswith(".h"):
            continue
        body = lines[rel]
        i = 0
        while i < len(body):
            m = cls_re.match(body[i])
            if not m:
                i += 1
                continue
            name, depth, names = m.group(2), 0, set()
            j = i
            while j < len(body):
                depth += body[j].count("{") - body[j].count("}")
                if j > i and depth == 1:
                    d = decl_re.match(body[j])
                    if d and not body[j].lstrip().startswith(("return", "//", "if", "for", "while")):
                        names.add(d.group(1))
                if depth <= 0 and j > i:
                    break
                j += 1
            outline = set()
            for other in files:
                if other.endswith(".cc"):
                    for l in lines[other]:
                        for mm in re.finditer(r"\b%s::(~?\w+)\s*\(" % re.escape(name), l):
                            outline.add(mm.group(1))
            total = len(names | outline)
            counts.append((total, name, rel))
            i = j + 1
    for total, name, rel in sorted(counts, reverse=True)[:8]:
        print("%-24s %4d  %s" % (name, total, rel))


if __name__ == "__main__":
    main()
