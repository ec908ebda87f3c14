#!/usr/bin/python3
"""A labeled reference set serving unlabeled inserts (issue 36, item 2), on the PSB training half.

In every class of train.cla, the models at even positions stay labeled (the reference set) and
the others lose their labels (import-classification --replace of the reference alone, then a
build: distinction and its predictor come from the reference). Each unlabeled mesh is then
queried among the unlabeled ones (--within-ids), by id and by its file, and scored by its
nearest neighbour's true class; the baseline is the all-labeled database queried the same way.
Queries whose class has no other unlabeled member are left out of every row. Each build given
runs the same queries on its own copy of the databases, so that binaries before and after a
change compare on one machine in one run.

  /usr/bin/python3 bench/run_reference_protocol.py --db .data/psb-base.db --models .data/psb \\
      --cla ../shared/data/psb/cla/train.cla --work /tmp/refproto BUILD [BUILD...]

--db is a built, all-labeled database of the training half (bench/psb_setup or `shapedb import`
of train.cla, then `build`); the first BUILD prepares the databases (it needs
import-classification).
"""
import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys


def parse_cla(path):
    """[(class, parent, [models])] in file order."""
    tokens = open(path).read().split("\n")
    lines = [t.strip() for t in tokens]
    i = 2
    classes = []
    while i < len(lines):
        if not lines[i]:
            i += 1
            continue
        name, parent, n = lines[i].split()
        n = int(n)
        classes.append((name, "" if parent == "0" else parent, lines[i + 1:i + 1 + n]))
        i += 1 + n
    return classes


def write_cla(path, classes):
    total = sum(len(m) for _, _, m in classes)
    with open(path, "w") as f:
        f.write("PSB 1\n%d %d\n" % (len(classes), total))
        for name, parent, models in classes:
            f.write("\n%s %s %d\n" % (name, parent or "0", len(models)))
            for m in models:
                f.write(m + "\n")


def run(build, args, **kw):
    env = dict(os.environ, LD_LIBRARY_PATH=build)
    return subprocess.run([os.path.join(build, "shapedb")] + args, env=env, check=True, text=True,
                          capture_output=True, **kw).stdout


def model_file(models_dir, model):
    return os.path.join(models_dir, "db", str(int(model) // 100), "m" + model, "m" + model + ".off")


def dcg(ranked_relevance, relevant):
    """The benchmark's DCG of one ranked list (psb/README.md): G_1 + sum_{i>=2} G_i / log2(i), over
    the ideal 1 + sum_{j=2}^{C-1} 1 / log2(j), where `relevant` = C - 1 targets are relevant."""
    if relevant == 0:
        return None
    got = sum(g / (math.log2(i) if i > 1 else 1.0) for i, g in enumerate(ranked_relevance, 1))
    ideal = 1.0 + sum(1.0 / math.log2(j) for j in range(2, relevant + 1))
    return got / ideal


def score(build, db, lines, within, truth, own_id, with_dcg=False):
    """NN accuracy, the median search seconds and (with_dcg: every target ranked) the mean DCG of
    one query list, over the queries with a relevant target."""
    listing = db + ".queries.txt"
    with open(listing, "w") as f:
        f.write("\n".join(q for q, _ in lines) + "\n")
    top = len(within) if with_dcg else 2
    out = run(build, ["--db", db, "query", "--list", listing, "--within-ids", ",".join(map(str, within)),
                      "--top", str(top), "--json"] + (["--exhaustive"] if with_dcg else []))
    name_of = {i: m for m, i in own_id.items()}
    hits, seconds, n, dcgs = 0, [], 0, []
    for (query, model), line in zip(lines, out.splitlines()):
        r = json.loads(line)
        matches = [m for m in r["matches"] if m["id"] != own_id[model]]
        n += 1
        seconds.append(r["seconds"] + r.get("describe_seconds", 0.0))
        # Scored by the true class of the match (an unlabeled match has no stored class).
        if matches and truth[matches[0]["name"][1:]] == truth[model]:
            hits += 1
        if with_dcg:
            relevant = sum(1 for i in within if i != own_id[model] and truth[name_of[i]] == truth[model])
            d = dcg([1 if truth[m["name"][1:]] == truth[model] else 0 for m in matches], relevant)
            # As the benchmark scores: a query's class has more than 2 members.
            if d is not None and sum(1 for t in truth.values() if t == truth[model]) > 2:
                dcgs.append(d)
    return 100.0 * hits / n, statistics.median(seconds), n, (100.0 * statistics.mean(dcgs) if dcgs else None)


def partly_labeled(a, classes, truth):
    """Issue 36 item 3: NN and DCG among all meshes (by id) with a fraction of each class labeled."""
    import random
    models = [m for _, _, ms in classes for m in ms]
    build = a.builds[0]
    base = os.path.join(a.work, "partly.db")
    print("%-9s %-6s %8s %8s %8s %10s" % ("labeled", "seed", "labels", "NN %", "DCG %", "median s"))
    if a.dcg:
        print("(--dcg: every target ranked by an exhaustive search, --top = all meshes: seconds are those of "
              "a full ranking)")
    rows = {}
    for f in a.fractions:
        # No labels (a build is then unsupervised) and every label leave nothing to draw.
        for seed in (range(1, a.seeds + 1) if 0 < f < 1 else [0]):
            rng = random.Random(seed)
            kept = []
            for name, parent, ms in classes:
                n = int(f * len(ms) + 0.5)
                if f * len(ms) >= 0.5:
                    n = max(n, 1)
                kept.append((name, parent, sorted(rng.sample(ms, n), key=ms.index) if n < len(ms) else ms))
            labels = sum(len(k) for _, _, k in kept)
            shutil.rmtree(base, ignore_errors=True)
            shutil.copytree(a.db, base)
            if f < 1:
                cla = os.path.join(a.work, "partly.cla")
                write_cla(cla, kept)
                run(build, ["--db", base, "import-classification", cla, "--replace"])
                try:
                    run(build, ["--db", base, "build"])
                except subprocess.CalledProcessError as e:
                    print("%-9s %-6d %8d %8s %8s %10s  (%s)" % ("%g %%" % (100 * f), seed, labels, "-", "-", "-",
                                                           e.stderr.strip().splitlines()[-1][:60]))
                    continue
            own_id = {m["name"][1:]: m["id"] for m in json.loads(run(build, ["--db", base, "list", "--json"]))}
            lines = [("id:m" + m, m) for m in models]
            nn, med, n, d = score(build, base, lines, sorted(own_id.values()), truth, own_id, with_dcg=a.dcg)
            rows.setdefault(f, []).append((nn, d if d is not None else float("nan")))
            print("%-9s %-6d %8d %8.1f %8.1f %10.4f" % ("%g %%" % (100 * f), seed, labels, nn,
                                                       d if d is not None else float("nan"), med))
            sys.stdout.flush()
    for f, got in rows.items():
        nns, dcgs = [g[0] for g in got], [g[1] for g in got]
        half = lambda v: (max(v) - min(v)) / 2 if len(v) > 1 else 0.0
        dcg_part = ", DCG %.1f +- %.1f" % (statistics.mean(dcgs), half(dcgs)) if a.dcg else ""
        print("labeled %g %%: NN %.1f +- %.1f%s (half the range over %d seeds)" %
              (100 * f, statistics.mean(nns), half(nns), dcg_part, len(nns)))
    shutil.rmtree(base, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--db", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--cla", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--fractions", type=float, nargs="*",
                    help="instead: issue 36 item 3, NN among all meshes with these fractions of each class "
                         "labeled (round(f * size), at least one where f * size >= 0.5, at random), first BUILD only")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--dcg", action="store_true",
                    help="with --fractions, also the benchmark's DCG: every target ranked by an exhaustive search "
                         "(on the all-labeled database 75.0 against eval's leave-one-out 75.3; NN the same 78.7)")
    ap.add_argument("builds", nargs="+")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    classes = parse_cla(a.cla)
    if a.fractions:
        truth = {m: name for name, _, ms in classes for m in ms}
        partly_labeled(a, classes, truth)
        return
    truth, reference, unlabeled = {}, [], []
    for name, parent, models in classes:
        reference.append((name, parent, models[0::2]))
        for m in models:
            truth[m] = name
        unlabeled += models[1::2]
    by_class = {}
    for m in unlabeled:
        by_class.setdefault(truth[m], []).append(m)
    queries = [m for m in unlabeled if len(by_class[truth[m]]) >= 2]
    print("reference %d labeled meshes; %d unlabeled; %d queries (%d left out: no other unlabeled "
          "member of their class)" % (sum(len(m) for _, _, m in reference), len(unlabeled), len(queries),
                                      len(unlabeled) - len(queries)))
    ref_cla = os.path.join(a.work, "reference.cla")
    write_cla(ref_cla, reference)
    labeled_db = os.path.join(a.work, "labeled.db")
    ref_db = os.path.join(a.work, "reference.db")
    for path in (labeled_db, ref_db):
        shutil.rmtree(path, ignore_errors=True)
        shutil.copytree(a.db, path)
    first = a.builds[0]
    run(first, ["--db", ref_db, "import-classification", ref_cla, "--replace"])
    run(first, ["--db", ref_db, "build"])
    own_id = {m["name"][1:]: m["id"] for m in json.loads(run(first, ["--db", ref_db, "list", "--json"]))}
    within = sorted(own_id[m] for m in unlabeled)
    by_id = [("id:m" + m, m) for m in queries]
    by_file = [(model_file(a.models, m), m) for m in queries]
    print("%-40s %-22s %8s %12s" % ("build", "setting", "NN %", "median s"))
    for build in a.builds:
        for label, db, lines in (("all labeled, by id", labeled_db, by_id),
                                 ("reference + unlabeled, by id", ref_db, by_id),
                                 ("reference + unlabeled, by file", ref_db, by_file)):
            copy = db + ".copy"
            shutil.rmtree(copy, ignore_errors=True)
            shutil.copytree(db, copy)
            nn, med, n, _ = score(build, copy, lines, within, truth, own_id)
            print("%-40s %-30s %6.1f %12.4f  (%d queries)" % (build, label, nn, med, n))
            sys.stdout.flush()
            shutil.rmtree(copy, ignore_errors=True)


if __name__ == "__main__":
    main()
