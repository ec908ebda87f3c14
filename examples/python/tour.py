#!/usr/bin/env python3
"""A tour of shapedb's Python bindings.

It opens a database in a folder, imports a classified collection of meshes (a procedural one
it generates when none is given) and a plain folder of a few unclassified meshes, builds the
distinction, queries with a mesh file, classifies it, exports a distinction heat map, and
saves a PNG grid of the query and its best matches rendered with matplotlib.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/tour.py --out /tmp/tour
    PYTHONPATH=build/python /usr/bin/python3 examples/python/tour.py --out /tmp/psb \\
        --cla psb/classification/v1/base/train.cla --models psb/benchmark

Writes into the output folder: db/ (the database), set/ (the generated collection), plain/
(the plain folder), query.off, heatmap.ply and query_results.png.
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np

import shapedb


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", help="folder for the database and the outputs (default: a new temporary folder)")
    p.add_argument("--cla", help="classification (.cla) of a collection to import (default: a generated one)")
    p.add_argument("--models", help="the collection's model folder (with --cla)")
    p.add_argument("--query", help="mesh file to query with (default: a new procedural shape)")
    p.add_argument("--models-per-class", type=int, default=3, help="size of the generated collection (default 3)")
    # Small descriptors keep the tour quick; the library's defaults are 128 points at the scales
    # 0.25 0.5 1 2, and PCA bases of FSDs fitted on up to 8192 rows.
    p.add_argument("--points", type=int, default=32, help="sample points per mesh of a new database (default 32)")
    p.add_argument("--scales", type=float, nargs="+", default=[1.0, 2.0],
                   help="region radii of a new database, as multiples of the mesh radius (default 1 2)")
    p.add_argument("--fsd-fit-rows", type=int, default=128,
                   help="descriptors the FSD bases are fitted on (default 128)")
    p.add_argument("--top", type=int, default=5, help="matches to show (default 5)")
    args = p.parse_args()
    if (args.cla is None) != (args.models is None):
        p.error("--cla and --models go together")
    return args


def progress_printer(label):
    """A progress callback: prints done/total now and then; returning True carries on."""
    last = [0.0]

    def progress(done, total):
        now = time.monotonic()
        if done == total or now - last[0] > 0.5:
            last[0] = now
            print("  %s %d/%d" % (label, done, total), flush=True)
        return True

    return progress


class Lap:
    """Seconds since the previous call (or since it was made)."""

    def __init__(self):
        self.last = time.perf_counter()

    def __call__(self):
        now = time.perf_counter()
        seconds, self.last = now - self.last, now
        return seconds


def render_grid(cells, path, caption, columns=3):
    """Saves a grid of meshes: cells is a list of (V, F, title, vertex_scores or None)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    rows = (len(cells) + columns - 1) // columns
    fig = plt.figure(figsize=(3.2 * columns, 3.4 * rows))
    cmap = matplotlib.colormaps["coolwarm"]
    for i, (V, F, title, scores) in enumerate(cells):
        ax = fig.add_subplot(rows, columns, i + 1, projection="3d")
        # Centre and scale each mesh so every cell shows its whole shape.
        center = (V.max(axis=0) + V.min(axis=0)) / 2
        radius = np.max(np.linalg.norm(V - center, axis=1)) or 1.0
        W = (V - center) / radius
        if scores is not None and np.all(np.isfinite(scores)):
            # Distinction is a retrieval score in [0, 1]: red distinctive, blue not.
            colors = cmap(np.clip(scores[F].mean(axis=1), 0, 1))
        else:
            colors = np.tile([0.8, 0.8, 0.84, 1.0], (len(F), 1))
        # Shade each triangle by how much it faces a light (two-sided: soups have no inside).
        n = np.cross(W[F[:, 1]] - W[F[:, 0]], W[F[:, 2]] - W[F[:, 0]])
        n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
        shade = 0.45 + 0.55 * np.abs(n @ np.array([0.4, -0.5, 0.77]))
        colors[:, :3] *= shade[:, None]
        ax.add_collection3d(Poly3DCollection(W[F], facecolors=colors, edgecolors="none"))
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(-0.8, 0.8)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=20, azim=-60)
        ax.set_axis_off()
        ax.set_title(title, fontsize=9)
    fig.suptitle(caption, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main():
    args = parse_args()
    out = args.out or tempfile.mkdtemp(prefix="shapedb-tour-")
    os.makedirs(out, exist_ok=True)
    t0 = time.perf_counter()
    lap = Lap()
    print("shapedb", shapedb.__version__, "- writing into", out)

    # 1. A classified collection: the one given, or a procedural one in the benchmark layout.
    if args.cla:
        cla, models = args.cla, args.models
    else:
        s = shapedb.generate_procedural_set(os.path.join(out, "set"), models_per_class=args.models_per_class, seed=3)
        cla, models = s.cla, s.folder
        print("generated %d procedural models of %d classes in %s (%.1f s)" % (
            s.model_count, sum(1 for c in s.classification if c.models), s.folder, lap()))

    # 2. A plain folder of a few meshes, no classification: written with write_mesh.
    plain = os.path.join(out, "plain")
    os.makedirs(plain, exist_ok=True)
    for k, (cls, ext) in enumerate([("chair", ".ply"), ("mug", ".obj"), ("tree", ".off")]):
        V, F = shapedb.generate_shape(cls, seed=1000 + k)
        shapedb.write_mesh(os.path.join(plain, "unlabelled-%s%s" % (cls, ext)), V, F)

    # The query: a file given, or a new shape that is in neither folder.
    query = args.query
    if query is None:
        query = os.path.join(out, "query.off")
        shapedb.write_mesh(query, *shapedb.generate_shape("airplane", seed=4242))

    with shapedb.Database.open(os.path.join(out, "db"), points=args.points, scales=args.scales) as db:
        report = db.import_collection(cla, models, progress=progress_printer("importing"))
        print("imported %d meshes (%d already there, %d failed) in %.1f s" % (
            report.inserted, report.skipped_existing, len(report.failures), lap()))
        folder_report = db.import_folder(plain)
        print("imported %d unclassified meshes from %s (%d already there): %s" % (
            folder_report.inserted, plain, folder_report.skipped_existing,
            ", ".join(m.name for m in db.list() if m.class_ is None)))

        lap()
        build = db.build(progress=progress_printer("building"), max_fsd_fit_rows=args.fsd_fit_rows)
        print("built in %.1f s (PCA fit %.1f s, compression %.1f s): PCA generation %d, distinction "
              "generation %d over %d classified meshes (%s)" % (
                  lap(), build.fit_seconds, build.compress_seconds, build.pca_generation,
                  build.distinction_generation, build.classified_meshes,
                  "maintained" if build.maintained else "exact"))

        # 3. Query with the file, then classify it.
        result = db.query(query, top=args.top)
        print("query %s: %d targets, %d searched in %.3f s" % (
            os.path.basename(query), result.targets, result.searched, result.seconds))
        for m in result:
            print("  %d. %-20s %-12s score %8.4f  cost %8.4f  matched %d" % (
                m.rank, m.name, m.class_ or "-", m.score, m.cost, m.matched))
        guess = db.classify(query, top=args.top)
        print("classified as %s (score %.2f); votes: %s" % (
            guess.class_, guess.score, ", ".join("%s %.2f" % (v.class_, v.score) for v in guess.classes)))

        # Filters: the best matches within the predicted class (and the classes below it).
        within = db.query(query, top=3, within_class=guess.class_)
        print("best within %s (%s): %s" % (guess.class_, ", ".join(db.class_subtree(guess.class_)),
                                           ", ".join("%s %.3g" % (m.name, m.cost) for m in within)))

        # 4. The heat map of the best match: red where it is distinctive.
        heatmap = os.path.join(out, "heatmap.ply")
        scale = 1.0 if 1.0 in args.scales else args.scales[0]
        if result:
            db.export_heatmap(result[0].id, heatmap, scale=scale)
            print("wrote the distinction heat map of %s to %s" % (result[0].name, heatmap))

        # 5. A grid: the query coloured by its predicted distinction, then the matches by theirs.
        V, F = shapedb.read_mesh(query)
        cells = [(V, F, "query %s\nclassified %s (%.2f)" % (os.path.basename(query), guess.class_, guess.score),
                  db.surface_distinction((V, F), scale=scale).vertex_scores)]
        for rank, m in enumerate(result, 1):
            MV, MF = db.get_geometry(m.id)
            scores = db.surface_distinction(m.id, scale=scale).vertex_scores
            cells.append((MV, MF, "#%d %s\n%s, cost %.3g" % (rank, m.name, m.class_ or "unclassified", m.cost), scores))
        png = os.path.join(out, "query_results.png")
        lap()
        render_grid(cells, png, "colour: distinction at scale %g (red distinctive, blue not; the query's "
                    "predicted)" % scale)
        print("wrote %s (%.1f s)" % (png, lap()))
        print("database check:", db.check())
        backup = os.path.join(out, "backup-%d" % int(time.time()))
        db.backup(backup)
        print("backed up into", backup)
    print("done in %.1f s" % (time.perf_counter() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
