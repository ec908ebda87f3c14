#!/usr/bin/python3
"""Search with no labels (issue 36, item 1), on the PSB training half.

Every mesh is a leave-one-out query against the others with every label hidden from distinction
(`shapedb eval --hide-labels`: distinction is measured against pseudo-classes of global shape,
as a database without classified meshes builds it); the classification only scores. The
methods compared are the default search (pds: the pseudo-class distinction's selection) and
selections that use no distinction at all, of as many features spaced the same: pds-random,
pds-unlikely (least likely first), pds-midlikely (nearest the mesh's median likelihood), and
pds-nodistinct (every feature). The labeled default (`shapedb eval --method pds`, the stored
distinction) is measured in the same run for the gap and for the seconds per query.

LOO has no folds, so the spread is a paired bootstrap over the queries: for each method its DCG
and, against pds-random, the mean difference with its 95 % interval (2000 resamples).

  /usr/bin/python3 bench/run_no_label_table.py --db .data/psb-base.db \\
      --cla ../shared/data/psb/cla/train.cla --work /tmp/nolabel build
"""
import argparse
import json
import math
import os
import random
import subprocess
import sys

from array import array

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_reference_protocol import parse_cla  # noqa: E402

METHODS = ["pds", "pds-random", "pds-unlikely", "pds-midlikely", "pds-nodistinct"]


def run(build, args):
    env = dict(os.environ, LD_LIBRARY_PATH=build)
    return subprocess.run([os.path.join(build, "shapedb")] + args, env=env, check=True, text=True,
                          capture_output=True).stdout


def per_query(matrix_path, n, cls):
    """Per query (in the .cla's model order) its DCG and nearest-neighbour hit."""
    m = array("f")
    with open(matrix_path, "rb") as f:
        m.frombytes(f.read())
    assert len(m) == n * n, matrix_path
    size = {}
    for c in cls:
        size[c] = size.get(c, 0) + 1
    out = []
    for q in range(n):
        row = m[q * n:(q + 1) * n]
        order = sorted((t for t in range(n) if t != q), key=lambda t: row[t])
        relevant = size[cls[q]] - 1
        ideal = 1 + sum(1 / math.log2(j) for j in range(2, relevant + 1))
        dcg = 0.0
        for i, t in enumerate(order, 1):
            if cls[t] == cls[q]:
                dcg += 1 if i == 1 else 1 / math.log2(i)
        out.append((dcg / ideal if relevant > 0 else 0.0, 1.0 if cls[order[0]] == cls[q] else 0.0))
    return out


def bootstrap(diffs, rounds=2000, seed=1):
    rng = random.Random(seed)
    n = len(diffs)
    means = sorted(sum(diffs[rng.randrange(n)] for _ in range(n)) / n for _ in range(rounds))
    return means[int(0.025 * rounds)], means[int(0.975 * rounds)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--db", required=True)
    ap.add_argument("--cla", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("build")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    models, cls = [], []
    for name, _, ms in parse_cla(a.cla):
        for m in ms:
            models.append(m)
            cls.append(name)
    n = len(models)
    rows = {}
    hidden = json.loads(run(a.build, ["--db", a.db, "eval", "--cla", a.cla, "--hide-labels", "--json",
                                      "--matrix", os.path.join(a.work, "hidden.matrix")] +
                            sum((["--method", m] for m in METHODS), [])))
    for r in hidden:
        rows[r["method"]] = r
    labeled = json.loads(run(a.build, ["--db", a.db, "eval", "--cla", a.cla, "--json", "--method", "pds",
                                       "--matrix", os.path.join(a.work, "labeled.matrix")]))[0]
    scores = {m: per_query(os.path.join(a.work, "hidden-%s.matrix" % m), n, cls) for m in METHODS}
    base = [d for d, _ in scores["pds-random"]]
    print("%d models, leave-one-out, every label hidden from distinction (micro %%; bootstrap 95 %% intervals)"
          % n)
    print("%-26s %6s %6s %22s %10s %8s" % ("method", "NN", "DCG", "DCG - pds-random", "s/query", "x labeled"))
    for m in METHODS:
        d = [x for x, _ in scores[m]]
        diff = [x - y for x, y in zip(d, base)]
        lo, hi = bootstrap(diff)
        s = rows[m]["seconds"] / n
        print("%-26s %6.1f %6.1f %+7.2f [%+6.2f, %+6.2f] %10.4f %8.2f" % (
            m + " (labels hidden)", 100 * rows[m]["nn"], 100 * rows[m]["dcg"], 100 * sum(diff) / n, 100 * lo,
            100 * hi, s, rows[m]["seconds"] / labeled["seconds"]))
    print("%-26s %6.1f %6.1f %22s %10.4f %8.2f" % ("pds (labeled, stored)", 100 * labeled["nn"],
                                                   100 * labeled["dcg"], "", labeled["seconds"] / n, 1.0))


if __name__ == "__main__":
    main()
