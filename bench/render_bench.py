"""Stage 4: volume rendering, 512x512, the bench camera and transfer function, metacell-render (cold,
mpirun -np 2) vs VTK 9.1's three unstructured-grid mappers under Xvfb; every image is compared with
`metacell-render --reference` through `metacell compare`."""
import json
import os

import data
from util import load_json, mpi, run, summary, timed, vtk



def image_names(prefix, views, ext):
    """metacell-render writes NAME.png for one view and NAME_k.png for several."""
    if views == 1:
        return [prefix + "." + ext]
    return ["%s_%d.%s" % (prefix, k, ext) for k in range(views)]


def compare(ctx, a, b):
    """RMSE (mean over channels) and max abs error, both in 1/255 units, from `metacell compare`."""
    _, out = run([ctx.tool("metacell"), "compare", a, b, "--json"], ctx, timeout=120)
    j = json.loads(out)
    rmse = j["rmse_255"]
    return {"rmse_255": sum(rmse) / len(rmse), "rmse_255_max_channel": max(rmse), "max_abs_255": max(j["max_abs_255"])}


def compare_views(ctx, images, refs):
    errs = [compare(ctx, a, b) for a, b in zip(images, refs)]
    return {"rmse_255": summary([e["rmse_255"] for e in errs]), "max_abs_255": max(e["max_abs_255"] for e in errs),
            "per_view": errs}


def metacell_render(ctx, name, views, tag, np_=2, size=None, extra=()):
    """One cold metacell-render run: (wall, worker RSS MB, stats, png list, pfm list)."""
    size = size or (ctx.render_size, ctx.render_size)
    d = ctx.path("render", tag, "x")[:-2]
    prefix = os.path.join(d, "img")
    args = [data.container(ctx, name), "--field", data.field(name), "--tf", data.tf(ctx, name), "--size", "%dx%d" % size,
            "--views", str(views), "-o", prefix + ".png", "--float", prefix + ".pfm",
            "--stats", os.path.join(d, "stats.json"), "--force"] + list(ctx.render_extra if not extra else extra)
    wall, ranks, _ = mpi(ctx, np_, ctx.tool("metacell-render"), args, tag)
    workers = list(ranks.values())  # the host renders tiles too
    return (wall, max(workers), load_json(os.path.join(d, "stats.json")),
            image_names(prefix, views, "png"), image_names(prefix, views, "pfm"))


def reference(ctx, name, views, size=None):
    """The exact reference images of views 0..views-1, one process per view (`--azimuth 60k`), cached
    per dataset, view and size; returns (pngs, pfms) and records the seconds per view."""
    size = size or (ctx.render_size, ctx.render_size)
    res = ctx.results.setdefault("reference", {})
    pngs, pfms = [], []
    for k in range(views):
        tag = "ref_%s_v%d_%dx%d" % (name, k, size[0], size[1])
        prefix = os.path.join(ctx.path("render", tag, "x")[:-2], "img")
        pngs.append(prefix + ".png")
        pfms.append(prefix + ".pfm")
        if tag in res and os.path.exists(pngs[-1]) and os.path.exists(pfms[-1]):
            continue
        cmd = [ctx.tool("metacell-render"), data.container(ctx, name), "--field", data.field(name), "--tf", data.tf(ctx, name),
               "--size", "%dx%d" % size, "--azimuth", repr(60.0 * k), "-o", pngs[-1], "--float", pfms[-1],
               "--reference", "--force"]
        wall, rss, _ = timed(cmd, ctx, tag)
        res[tag] = {"wall": wall, "rss_mb": rss}
        ctx.log("reference %s view %d: %.1f s at %dx%d" % (name, k, wall, size[0], size[1]))
    walls = [res["ref_%s_v%d_%dx%d" % (name, k, size[0], size[1])]["wall"] for k in range(views)]
    rss = max(res["ref_%s_v%d_%dx%d" % (name, k, size[0], size[1])]["rss_mb"] for k in range(views))
    return pngs, pfms, {"wall": sum(walls), "per_frame": summary(walls), "rss_mb": rss, "views": views}


def vtk_render(ctx, name, mapper, views, tag, size=None, integrator=None, timeout=None):
    size = size or (ctx.render_size, ctx.render_size)
    prefix = ctx.path("render", tag, "img")
    args = ["render", data.vtu(ctx, name), "--mapper", mapper, "--tf", data.tf(ctx, name), "--field", data.field(name),
            "--views", str(views),
            "--width", str(size[0]), "--height", str(size[1]), "-o", prefix]
    if integrator:
        args += ["--integrator", integrator]
    wall, rss, out = vtk(ctx, args, tag, xvfb=True, timeout=timeout)
    return wall, rss, out, ["%s_%d.png" % (prefix, k) for k in range(views)]


def frame_summary(frames):
    """First frame and the steady frames after it (VTK builds its structures in the first)."""
    return {"first": frames[0], "steady": summary(frames[1:]) if len(frames) > 1 else None, "all": frames}


def errors(ctx, images, refs):
    """Errors of the views that have a reference (refs may cover fewer views than images)."""
    if not refs:
        return None
    e = compare_views(ctx, images, refs)
    e["views"] = min(len(images), len(refs))
    return e


def bench_metacell(ctx, name, views, refs_pfm, res, probe=None, keep=0.0):
    """Cold runs of all views in one process; `probe` is an already measured run. Repeats only while they
    leave `keep` seconds (the VTK peers' estimate) and the reserve for the later datasets."""
    rs = [probe] if probe else [metacell_render(ctx, name, views, "%s_mc_r0" % name)]
    while len(rs) < ctx.repeats and ctx.stage_left() > max(3 * rs[0][0], ctx.render_reserve + keep + rs[0][0]):
        rs.append(metacell_render(ctx, name, views, "%s_mc_r%d" % (name, len(rs))))
    st = rs[-1][2]
    res["metacell"] = {"views": views, "wall": summary([r[0] for r in rs]),
                       "per_frame": summary([r[0] / views for r in rs]),
                       "worker_rss_mb": summary([r[1] for r in rs]),
                       "totals": st.get("totals"), "phases_seconds": st.get("phases_seconds"),
                       "error": errors(ctx, rs[-1][4], refs_pfm)}
    e = res["metacell"]["error"]
    ctx.log("metacell-render %s: %.1f s cold for %d views, RMSE %s/255" % (
        name, res["metacell"]["wall"]["median"], views, "%.3g" % e["rmse_255"]["median"] if e else "-"))


def bench_vtk_mapper(ctx, name, mapper, views, refs_png, res):
    # VTK's ZSweep took from 15 s to 160 s a frame on this loaded machine: it may not outlive the stage.
    timeout = max(60.0, ctx.stage_left() + 30) if mapper == "zsweep" or name != "B0" else None
    wall, rss, out, pngs = vtk_render(ctx, name, mapper, views, "%s_vtk_%s" % (name, mapper), timeout=timeout)
    res.setdefault("vtk", {})[mapper] = {"views": views, "wall": wall, "rss_mb": rss,
                                         "read_seconds": out["read_seconds"], "frames": frame_summary(out["frames"]),
                                         "error": errors(ctx, pngs, refs_png)}
    f = res["vtk"][mapper]["frames"]
    e = res["vtk"][mapper]["error"]
    ctx.log("VTK %s %s: first frame %.2f s, steady %s s, RMSE %s/255" % (
        mapper, name, f["first"], "%.2f" % f["steady"]["median"] if f["steady"] else "-",
        "%.3g" % e["rmse_255"]["median"] if e else "-"))


def guarded(ctx, what, estimate, fn, reserve=0.0):
    """Run fn unless its estimated seconds exceed what is left of the budget less `reserve` (then say so)."""
    left = ctx.stage_left() - reserve
    if left < 0 or (estimate is not None and estimate > left):
        ctx.note("skipped %s: estimated %s s, %.0f s of the stage's budget left%s"
                 % (what, "%.0f" % estimate if estimate is not None else "?", left,
                    " (after %.0f s kept for the later datasets)" % reserve if reserve else ""))
        return False
    try:
        fn()
    except Exception as e:
        ctx.error(what, str(e))
    ctx.save()
    return True


def bench_dataset(ctx, name, b0, res):
    """Reference, metacell and the VTK mappers on one mesh. b0 holds the seconds per frame per tet of the
    last mesh each renderer ran on (B0 first), used to predict what fits on the next, larger meshes
    (linear in the tets: pessimistic, the reference went from 5 s on B0 to 11 s on B1 here)."""
    cells = data.meta(ctx, name)["cells"]
    reserve = ctx.render_reserve if name != ctx.render_datasets[-1] else 0.0

    def est(kind, v):
        return b0[kind] * cells * v if kind in b0 else None

    # One view first: a probe for the budget and (on B0) the 1-worker point.
    probe = {}

    def run_probe():
        probe["run"] = metacell_render(ctx, name, 1, "%s_mc_probe" % name)
    guarded(ctx, "metacell-render %s view 0" % name, est("metacell", 1), run_probe, reserve)
    if "run" not in probe:
        return
    t_mc = probe["run"][0]
    b0["metacell"] = t_mc / cells
    views = ctx.render_views.get(name, 1)
    if views > 1:
        need = views * t_mc + sum(est("vtk_" + m, views) or 0 for m in ("raycast", "pt"))
        if need > ctx.stage_left() - reserve:
            ctx.note("render %s: %d views predicted to take %.0f s, %.0f s of the stage left: one view"
                     % (name, views, need, ctx.stage_left() - reserve))
            views = 1
    # The exact reference (slow): every view on the small meshes, view 0 only on the large ones.
    ref_views = min(views, ctx.reference_views.get(name, 1))
    refs = {"png": [], "pfm": []}

    def run_refs():
        refs["png"], refs["pfm"], refs["info"] = reference(ctx, name, ref_views)
    if guarded(ctx, "reference %s views 0..%d" % (name, ref_views - 1), est("reference", ref_views), run_refs,
               reserve) and "info" in refs:
        b0["reference"] = refs["info"]["wall"] / ref_views / cells
    if "info" in refs:
        res["reference"] = refs["info"]
    res["size"] = ctx.render_size
    keep = sum(est("vtk_" + m, views) or 0 for m in ("raycast", "pt"))
    guarded(ctx, "metacell-render %s" % name, None,
            lambda: bench_metacell(ctx, name, views, refs["pfm"], res, None if views > 1 else probe["run"], keep))
    for mapper in ("raycast", "pt", "zsweep"):
        v = min(views, ctx.zsweep_views.get(name, 0)) if mapper == "zsweep" else views
        if mapper == "zsweep" and name != "B0" and ctx.zsweep_views.get(name, 0):
            v = ctx.zsweep_views[name]
        if v == 0:
            continue
        if mapper == "zsweep" and name != "B0":
            ctx.deferred_zsweep.append((name, v, refs["png"][:v], res, est("vtk_zsweep", v)))
            continue
        guarded(ctx, "VTK %s on %s" % (mapper, name), est("vtk_" + mapper, v),
                lambda: bench_vtk_mapper(ctx, name, mapper, v, refs["png"][:v], res), reserve)
        if mapper in res.get("vtk", {}):
            b0["vtk_" + mapper] = res["vtk"][mapper]["wall"] / v / cells
    if name == "B0" and not ctx.quick:
        guarded(ctx, "render scaling (2 workers)", 1.5 * t_mc, lambda: bench_scaling(ctx, name, probe["run"]),
                reserve)


def memory_only(ctx, name, b2):
    """One view once on a mesh only the memory plot uses (B3): the worker's peak RSS."""
    res = ctx.results["render"].setdefault(name, {})
    cells = data.meta(ctx, name).get("cells")
    if not cells or not os.path.exists(data.container(ctx, name)):
        ctx.note("render memory run %s: no container (its ingest was skipped or failed)" % name)
        return
    m = b2.get("metacell")
    est = m["per_frame"]["median"] * 8 if m else None

    def go():
        wall, rss, st, _, _ = metacell_render(ctx, name, 1, "%s_mem" % name)
        res["memory_run"] = {"wall": wall, "worker_rss_mb": rss, "views": 1, "totals": st.get("totals")}
        ctx.log("render memory run %s: %.1f s, worker %.0f MB" % (name, wall, rss))
    guarded(ctx, "render memory run %s (one view)" % name, est, go)


def bench(ctx):
    ctx.results["render"] = {}  # a re-run stage starts afresh
    ctx.results["reference"] = {}
    b0 = {}
    ctx.deferred_zsweep = []
    for name in ctx.render_datasets:
        res = ctx.results["render"].setdefault(name, {})
        if not data.meta(ctx, name).get("cells"):
            ctx.error("render " + name, "no mesh (ingest failed)")
            continue
        try:
            bench_dataset(ctx, name, b0, res)
        except Exception as e:
            ctx.error("render " + name, str(e))
        ctx.save()
    # VTK's ZSweep beyond B0 (200-600 s for one B1 frame here) comes last, so that it cannot crowd the
    # larger meshes' metacell runs and VTK peers out of the stage.
    for name, v, pngs, res, estimate in ctx.deferred_zsweep:
        guarded(ctx, "VTK zsweep on %s" % name, estimate,
                lambda name=name, v=v, pngs=pngs, res=res: bench_vtk_mapper(ctx, name, "zsweep", v, pngs, res))
        ctx.save()
    for name in ctx.memory_datasets:
        memory_only(ctx, name, ctx.results["render"].get("B2", {}))
    if ctx.quick:
        ctx.note("render: 2 vs 3 ranks is measured in the full mode only")
def bench_scaling(ctx, name, first):
    """2 ranks (the probe run) vs 3 on B0, one view; every rank renders (the host too)."""
    out = []
    for np_ in (2, 3):
        rs = [first] if np_ == 2 else [metacell_render(ctx, name, 1, "%s_scal_np3" % name, np_=3)]
        out.append({"ranks": np_, "workers": np_, "wall": summary([r[0] for r in rs]),
                    "busy_per_worker": [w.get("busy_seconds") for w in rs[-1][2].get("workers", [])],
                    "tiles_per_worker": [w.get("tiles") for w in rs[-1][2].get("workers", [])]})
        ctx.log("render scaling %s np %d: %.2f s" % (name, np_, out[-1]["wall"]["median"]))
    ctx.results["render"][name]["scaling"] = out
