"""Benchmark data: Blunt Fin B0 and its refinements B1, B2 as containers and as VTK-written VTUs.

The containers are made by the timed ingest runs (ingest_bench.py); this module only knows their
names and turns a container into the raw-appended, uncompressed VTU that VTK reads.
"""
import json
import os

from util import vtk

LEVELS = {"B0": 0, "B1": 1, "B2": 2}


def plot3d_inputs(ctx):
    return [os.path.join(ctx.data_dir, "bluntfinxyz.bin"), os.path.join(ctx.data_dir, "bluntfinq.bin")]


def container(ctx, name):
    return ctx.path("data", name + ".hdf")


def vtu(ctx, name):
    return ctx.path("data", name + ".vtu")


def meta(ctx, name):
    """Facts about a dataset recorded when its VTU was made (cells, points, quantiles, range)."""
    return ctx.results.setdefault("datasets", {}).setdefault(name, {})


def make_vtu(ctx, name, cells=None, points=None):
    """Write NAME.vtu with VTK 9.1 from the container (points welded by GlobalPointId).

    An existing VTU of the same tet and distinct-point counts is reused (the mesh is fixed; only the
    meta-cell order could differ, which VTK does not see)."""
    src, dst = container(ctx, name), vtu(ctx, name)
    info = meta(ctx, name)
    cache = dst + ".json"
    if os.path.exists(dst) and os.path.exists(cache):
        with open(cache) as f:
            old = json.load(f)
        if (cells is None or old.get("cells") == cells) and (points is None or old.get("points") == points):
            info.update(old)
            ctx.log("%s.vtu reused (%d cells)" % (name, old["cells"]))
            return info
    tmp = dst + ".tmp.vtu"
    wall, rss, out = vtk(ctx, ["makevtu", src, tmp, "--field", "Density"], "makevtu_" + name)
    os.replace(tmp, dst)
    info.update(out)
    info["vtu_bytes"] = os.path.getsize(dst)
    info["container_bytes"] = os.path.getsize(src)
    info["makevtu_seconds"] = wall
    with open(cache, "w") as f:
        json.dump(info, f)
    ctx.log("%s.vtu: %d cells, %d points, %.1f MB (made in %.1f s)"
            % (name, out["cells"], out["points"], info["vtu_bytes"] / 1e6, wall))
    return info
