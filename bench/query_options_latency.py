#!/usr/bin/python3
"""Query latency by stored id under several sets of query options, in one process.

    PYTHONPATH=build/python /usr/bin/python3 bench/query_options_latency.py --db .data/psb.db \
        --sample 100 --rounds 2 --config "defaults:" --config "old:gamma_rank=4,missing_cost=0"

Each --config is NAME:FIELD=VALUE,... (QueryOptions fields, numbers or true/false; empty for the
library's defaults). The same sampled meshes are queried under every config in turn, the order
of the configs alternating between rounds, so that a noisy machine weighs on all of them alike.
Prints per config the median, p90 and mean of QueryResult.seconds (the API's own time: the
search, candidate stage included, without opening or describing) and of the wall time of the
Python call, and the mean number of targets searched.
"""
import argparse
import random
import statistics
import time

import shapedb


def parse_config(text):
    name, _, fields = text.partition(":")
    options = {}
    for item in filter(None, fields.split(",")):
        key, _, value = item.partition("=")
        if value in ("true", "false"):
            options[key] = value == "true"
        else:
            options[key] = float(value) if any(c in value for c in ".e") else int(value)
    return name, options


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--db", required=True)
    ap.add_argument("--sample", type=int, default=100)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--config", action="append", required=True)
    args = ap.parse_args()
    configs = [parse_config(c) for c in args.config]
    db = shapedb.Database.open(args.db, read_only=True)
    ids = [m.id for m in db.list()]
    random.Random(args.seed).shuffle(ids)
    ids = ids[: args.sample]
    db.query(ids[0])  # loads the feature index once, outside the timings
    api = {name: [] for name, _ in configs}
    wall = {name: [] for name, _ in configs}
    searched = {name: [] for name, _ in configs}
    for r in range(args.rounds):
        order = configs if r % 2 == 0 else list(reversed(configs))
        for mesh_id in ids:
            for name, options in order:
                start = time.perf_counter()
                result = db.query(mesh_id, **options)
                wall[name].append(time.perf_counter() - start)
                api[name].append(result.seconds)
                searched[name].append(result.searched)
    print("%-12s %10s %10s %10s %10s %10s" % ("config", "median ms", "p90 ms", "mean ms", "wall med", "searched"))
    for name, _ in configs:
        a = sorted(api[name])
        print("%-12s %10.1f %10.1f %10.1f %10.1f %10.1f" % (name, 1e3 * statistics.median(a),
              1e3 * a[int(0.9 * (len(a) - 1))], 1e3 * statistics.mean(a), 1e3 * statistics.median(wall[name]),
              statistics.mean(searched[name])))


if __name__ == "__main__":
    main()
