"""Stage 5: error against run time.

Rendering (B0, view 0): RMSE against `--reference` at the same size vs cold seconds, varying the knobs
metacell-render exposes (image size, tile size, --opacity-cutoff, --tet-clip, --kernel exact / midpoint /
preintegrated with --preint-size); VTK's mappers (and the
ray caster's integrators) as points. Isosurfacing: the synthetic sphere Radius = 0.6 on synthetic:N,
area against 4 pi r^2 and max | |p| - r | against seconds as N grows, VTK on the same tets beside it.
"""
import os

import plyio
import render_bench as rb
from util import mpi, run, summary, vtk

def base(ctx):
    """The setting the other knobs are varied around. Every tile projects all the tets of the meta-cells
    it overlaps, so the tile count, not the pixel count, sets the cost: 4x4 tiles keep the sweep cheap."""
    return {"size": 128 if ctx.quick else 256, "tiles": "4x4", "cutoff": 0.999, "kernel": "exact"}


def kernel_variants(ctx):
    """The integration kernel: exact (the default), midpoint, and pre-integration tables of a few sizes."""
    tables = [32, 256] if ctx.quick else [16, 64, 256, 1024]
    v = [("kernel", {"kernel": "exact"}), ("kernel", {"kernel": "midpoint"})]
    return v + [("kernel", {"kernel": "preintegrated", "preint_size": n}) for n in tables]


def kernel_label(o):
    k = o.get("kernel", "exact")
    return "preint %d" % o["preint_size"] if k == "preintegrated" else k


def render_variants(ctx):
    sizes = [64, 128] if ctx.quick else [128, 256, 512]
    v = [("size", {"size": s}) for s in sizes]
    v += [("tiles", {"tiles": t}) for t in (["1x1", "8x8"] if ctx.quick else ["1x1", "2x2", "8x8", "16x16"])]
    v += [("opacity cutoff", {"cutoff": c}) for c in ([0.9] if ctx.quick else [0.9, 0.99, 1.0])]
    v += [("tet clip", {"tet_clip": True})]
    v += kernel_variants(ctx)
    if not ctx.quick:
        v.append(("renderer defaults", {"size": 512, "tiles": "8x8"}))  # = --tiles auto at 512x512
    return v


def render_point(ctx, knob, opts, refs):
    o = base(ctx)
    o.update(opts)
    size = (o["size"], o["size"])
    extra = ["--tiles", o["tiles"], "--opacity-cutoff", repr(o["cutoff"])]
    if o.get("tet_clip"):
        extra.append("--tet-clip")
    extra += ["--kernel", o["kernel"]]
    if o["kernel"] == "preintegrated":
        extra += ["--preint-size", str(o["preint_size"])]
    tag = "et_%s_%d_%s_%g%s_%s" % ("B0", o["size"], o["tiles"], o["cutoff"], "_clip" if o.get("tet_clip") else "",
                                   kernel_label(o).replace(" ", ""))
    walls = []
    reps = 1 if o["size"] == 512 or o["tiles"] == "16x16" else min(2, ctx.repeats)  # the expensive points are run once
    for k in range(reps):
        wall, _, st, _, pfms = rb.metacell_render(ctx, "B0", 1, tag + "_r%d" % k, size=size, extra=extra)
        walls.append(wall)
    err = rb.compare(ctx, pfms[0], refs[o["size"]]["pfm"])
    return {"knob": knob, "options": o, "wall": summary(walls), "render_seconds": st["phases_seconds"].get("render"),
            "kernel": st.get("kernel"), "rmse_255": err["rmse_255"], "max_abs_255": err["max_abs_255"]}


def bench_render(ctx):
    res = ctx.results.setdefault("errtime", {})["render"] = {"metacell": [], "vtk": [], "base": base(ctx)}
    variants = render_variants(ctx)
    refs = {}
    for s in sorted({dict(base(ctx), **o)["size"] for _, o in variants}):
        try:
            pngs, pfms, _ = rb.reference(ctx, "B0", 1, (s, s))
            refs[s] = {"png": pngs[0], "pfm": pfms[0]}
        except Exception as e:
            ctx.error("error-vs-time reference %d" % s, str(e))
    s = base(ctx)["size"]
    vtk_points = [("raycast", None), ("pt", None), ("raycast", "linear")]
    if not ctx.quick:
        vtk_points += [("raycast", "homogeneous"), ("zsweep", None)]
    for mapper, integ in vtk_points:
        if s not in refs or ctx.stage_left() < 0:
            ctx.note("error-vs-time: VTK points from %s on skipped (budget)" % mapper)
            break
        try:
            tag = "et_vtk_%s_%s_%d" % (mapper, integ or "default", s)
            wall, rss, out, pngs = rb.vtk_render(ctx, "B0", mapper, 1, tag, (s, s), integ,
                                                 timeout=max(60.0, ctx.stage_left() + 30))
            err = rb.compare(ctx, pngs[0], refs[s]["png"])
            res["vtk"].append({"mapper": mapper, "integrator": integ, "size": s, "wall": wall,
                               "frame": out["frames"][0], "rmse_255": err["rmse_255"],
                               "max_abs_255": err["max_abs_255"]})
        except Exception as e:
            ctx.error("error-vs-time VTK %s %s" % (mapper, integ), str(e))
        ctx.save()
    for knob, opts in variants:
        size = dict(base(ctx), **opts)["size"]
        if size not in refs:
            continue
        if ctx.stage_left() < 0:
            ctx.note("error-vs-time: stopped before %s %s (budget)" % (knob, opts))
            break
        try:
            res["metacell"].append(render_point(ctx, knob, opts, refs))
            q = res["metacell"][-1]
            ctx.log("render %s %s: %.2f s, RMSE %.3g/255" % (knob, opts, q["wall"]["median"], q["rmse_255"]))
        except Exception as e:
            ctx.error("error-vs-time render %s %s" % (knob, opts), str(e))
        ctx.save()


def sphere_point(ctx, n):
    src = ctx.path("data", "synthetic%d.hdf" % n)
    run([ctx.tool("metacell"), "ingest", "synthetic:%d" % n, "--field", "Radius", "-o", src, "--force"], ctx)
    d = ctx.path("sphere", "n%d" % n, "x")[:-2]
    out = os.path.join(d, "surf.ply")
    walls = []
    for k in range(ctx.repeats):
        wall, _, _ = mpi(ctx, 2, ctx.tool("metacell-query"),
                         [src, "--field", "Radius", "--iso", "0.6", "-o", out, "--force", "--scratch", d],
                         "sphere_%d_%d" % (n, k))
        walls.append(wall)
    p = {"n": n, "wall": summary(walls), "metacell": plyio.sphere_errors(out, 0.6)}
    vtu = ctx.path("data", "synthetic%d.vtu" % n)
    tmp = vtu + ".tmp.vtu"
    vtk(ctx, ["makevtu", src, tmp, "--field", "Radius"], "makevtu_synth%d" % n)
    os.replace(tmp, vtu)
    vw = []
    for k in range(ctx.repeats):
        wall, _, o = vtk(ctx, ["contour", vtu, "--field", "Radius", "--iso", "0.6", "-o", os.path.join(d, "vtk")],
                         "sphere_vtk_%d_%d" % (n, k))
        vw.append(wall)
    p["vtk_wall"] = summary(vw)
    p["vtk"] = plyio.sphere_errors(os.path.join(d, "vtk_0.ply"), 0.6)
    p["cells"] = o["cells"]
    return p


def bench_sphere(ctx):
    res = ctx.results.setdefault("errtime", {})["sphere"] = []
    for n in ([12, 24] if ctx.quick else [12, 16, 24, 32, 48, 64, 96]):
        if ctx.stage_left() < 0.6 * (ctx.stage_deadline - ctx.stage_start):
            ctx.note("sphere error-vs-time: stopped before N=%d (its share of the budget)" % n)
            break
        try:
            res.append(sphere_point(ctx, n))
            ctx.log("sphere N=%d: %d tets, metacell %.2f s area err %.2e, dist %.2e" % (
                n, res[-1]["cells"], res[-1]["wall"]["median"], res[-1]["metacell"]["area_rel_error"],
                res[-1]["metacell"]["max_distance"]))
        except Exception as e:
            ctx.error("sphere N=%d" % n, str(e))
        ctx.save()


def bench(ctx):
    bench_sphere(ctx)
    bench_render(ctx)
