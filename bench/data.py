"""Benchmark data: Blunt Fin B0, its refinements B1, B2 (, B3) and LOX post, as containers and as
VTK-written VTUs.

The containers are made by the timed ingest runs (ingest_bench.py); this module only knows their
sources, fields and transfer functions and turns a container into the raw-appended, uncompressed VTU
that VTK reads.
"""
import json
import os

import numpy as np

from util import vtk

BLUNT_FIN = ("bluntfinxyz.bin", "bluntfinq.bin")
# name -> Plot3D inputs (../shared/data), the field every stage uses, refinement passes.
DATASETS = {
    "B0": {"inputs": BLUNT_FIN, "field": "Density", "refine": 0},
    "B1": {"inputs": BLUNT_FIN, "field": "Density", "refine": 1},
    "B2": {"inputs": BLUNT_FIN, "field": "Density", "refine": 2},
    "B3": {"inputs": BLUNT_FIN, "field": "Density", "refine": 3},
    # LOX post (IBlank grid): its Density is constant, so the benchmark uses the derived Pressure.
    "LOX": {"inputs": ("postxyz.bin", "postq.bin"), "field": "Pressure", "refine": 0},
}
LEVELS = {n: d["refine"] for n, d in DATASETS.items()}


def field(name):
    return DATASETS[name]["field"]


def plot3d_inputs(ctx, name="B0"):
    return [os.path.join(ctx.data_dir, f) for f in DATASETS[name]["inputs"]]


def container(ctx, name):
    return ctx.path("data", name + ".hdf")


def vtu(ctx, name):
    return ctx.path("data", name + ".vtu")


def meta(ctx, name):
    """Facts about a dataset recorded when its VTU was made (cells, points, quantiles, range)."""
    return ctx.results.setdefault("datasets", {}).setdefault(name, {})


def tf(ctx, name):
    """The transfer function of a dataset: ../shared/bench's preset for the Blunt Fin family; for any
    other field the same preset with its scalar control points moved so that it sees the field's
    distribution as it sees Blunt Fin's Density: piecewise linear through the (min, 10/30/50/70/90 %
    quantiles, max) of B0's Density onto the field's (linear over the range when B0's quantiles are
    missing). Colours and opacities (per unit length) are unchanged. Written to WORK/data."""
    if field(name) == "Density" and DATASETS[name]["inputs"] == BLUNT_FIN:
        return ctx.tf
    info = meta(ctx, name)
    if not info.get("range"):
        raise RuntimeError("no %s range for %s's transfer function (its VTU was not made)" % (field(name), name))
    out = ctx.path("data", "%s_%s_tf.json" % (name, field(name)))
    with open(ctx.tf) as f:
        preset = json.load(f)
    p = preset[0] if isinstance(preset, list) else preset
    lo, hi = p["RGBPoints"][0], p["RGBPoints"][-4]
    b0 = meta(ctx, "B0")
    if b0.get("quantiles") and info.get("quantiles"):
        src = [lo] + list(b0["quantiles"]) + [hi]
        dst = [info["range"][0]] + list(info["quantiles"]) + [info["range"][1]]
        mapping = "quantile-matched to B0's Density"
    else:
        src, dst = [lo, hi], list(info["range"])
        mapping = "linear from Density's range"

    def move(v):
        return float(np.interp(v, src, dst))

    for key in ("RGBPoints", "Points"):
        p[key] = [move(v) if i % 4 == 0 else v for i, v in enumerate(p[key])]
    p["Name"] = "%s, %s onto %s" % (p.get("Name", "bench preset"), mapping, field(name))
    with open(out, "w") as f:
        json.dump([p], f, indent=1)
    info["tf"] = {"path": out, "from": ctx.tf, "range": info["range"], "mapping": mapping,
                  "knots": [[a, b] for a, b in zip(src, dst)]}
    return out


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
        if (cells is None or old.get("cells") == cells) and (points is None or old.get("points") == points) \
                and old.get("field", "Density") == field(name):
            info.update(old)
            ctx.log("%s.vtu reused (%d cells)" % (name, old["cells"]))
            return info
    tmp = dst + ".tmp.vtu"
    wall, rss, out = vtk(ctx, ["makevtu", src, tmp, "--field", field(name)], "makevtu_" + name)
    os.replace(tmp, dst)
    info.update(out)
    info["field"] = field(name)
    info["vtu_bytes"] = os.path.getsize(dst)
    info["container_bytes"] = os.path.getsize(src)
    info["makevtu_seconds"] = wall
    with open(cache, "w") as f:
        json.dump(info, f)
    ctx.log("%s.vtu: %d cells, %d points, %.1f MB (made in %.1f s)"
            % (name, out["cells"], out["points"], info["vtu_bytes"] / 1e6, wall))
    return info
