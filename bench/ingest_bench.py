"""Stage 1+2: ingest B0/B1/B2/LOX (time, peak RSS) beside VTK 9.1 reading the same mesh from VTU; B3
(level 3, ~96M tets, full mode) once for the memory plot, cached between runs."""
import json
import os
import time

import data
from util import StepError, load_json, run, summary, timed, vtk


def ingest_options(ctx):
    """--memory/--scratch only when this build's ingest has them (out-of-core ingest in progress)."""
    _, out = run([ctx.tool("metacell"), "ingest", "--help"], ctx, timeout=30)
    opts = []
    if "--memory" in out:
        opts += ["--memory", "256"]
        if "--scratch" in out:
            opts += ["--scratch", ctx.path("scratch", "x")[:-2]]
    return opts


def ingest_once(ctx, name, opts, k):
    out = data.container(ctx, name)
    cmd = [ctx.tool("metacell"), "ingest"] + data.plot3d_inputs(ctx, name) + [
        "--field", data.field(name), "--refine", str(data.LEVELS[name]), "-o", out, "--force", "--json"] + opts
    wall, rss, text = timed(cmd, ctx, "ingest_%s_%d" % (name, k))
    report = json.loads(text)
    return wall, rss, report


REPORT_KEYS = ("tets_final", "distinct_points", "stored_points", "duplication_ratio", "metacells", "seconds",
               "peak_rss_mb", "memory_mb")


def bench_dataset(ctx, name, repeats, opts):
    res = ctx.results.setdefault("ingest", {}).setdefault(name, {})
    walls, rsss = [], []
    for k in range(repeats):
        if k > 0 and ctx.stage_left() < 2.5 * walls[0] + 30:
            ctx.note("ingest %s: %d run(s) instead of %d (the stage's budget)" % (name, k, repeats))
            break
        wall, rss, report = ingest_once(ctx, name, opts, k)
        walls.append(wall)
        rsss.append(rss)
        ctx.log("ingest %s run %d: %.2f s, %.0f MB" % (name, k, wall, rss))
        res["report"] = {key: report.get(key) for key in REPORT_KEYS}
    res["wall"] = summary(walls)
    res["rss_mb"] = summary(rsss)
    res["options"] = opts
    res["field"] = data.field(name)
    res["container_bytes"] = os.path.getsize(data.container(ctx, name))
    try:
        run([ctx.tool("metacell"), "verify", data.container(ctx, name)], ctx)
        res["verify"] = "ok"
    except StepError as e:
        res["verify"] = str(e)
        ctx.error("verify " + name, str(e))
    rep = res["report"]
    info = data.make_vtu(ctx, name, rep.get("tets_final"), rep.get("distinct_points"))
    res["vtu_bytes"] = info.get("vtu_bytes")
    vtk_read(ctx, name, res, max(1, len(walls)))


def vtk_read(ctx, name, res, repeats):
    vwalls, vreads, vrss = [], [], []
    for k in range(repeats):
        wall, rss, out = vtk(ctx, ["read", data.vtu(ctx, name)], "vtkread_%s_%d" % (name, k))
        vwalls.append(wall)
        vreads.append(out["read_seconds"])
        vrss.append(rss)
    res["vtk_read_wall"] = summary(vwalls)
    res["vtk_read_seconds"] = summary(vreads)
    res["vtk_rss_mb"] = summary(vrss)
    ctx.log("VTK read %s.vtu: %.2f s (process %.2f s), %.0f MB"
            % (name, res["vtk_read_seconds"]["median"], res["vtk_read_wall"]["median"], res["vtk_rss_mb"]["median"]))


def source_mtimes(ctx, name):
    return {os.path.basename(p): os.path.getmtime(p) for p in data.plot3d_inputs(ctx, name)}


# B3 ingest against B2's: 8x the tets, the external sort and ~3 GB of scratch writes on top (measured on
# this machine: 160 s against B2's 17-21 s, 942 MB peak RSS; 545 s while two compilers ran beside it).
B3_FACTOR = 10.0


def b3_estimate(ctx):
    b2 = ctx.results.get("ingest", {}).get("B2", {})
    return B3_FACTOR * b2["wall"]["median"] if b2.get("wall") else None


def bench_b3(ctx, opts):
    """One ingest of B3 for the memory plot. The container and its figures are cached in WORK/data
    (B3.hdf + B3.hdf.json) and reused when the tet count (B0's x 512) and the sources' mtimes match;
    RESULTS.md then says the figures are from the cached run."""
    b0 = ctx.results.get("ingest", {}).get("B0", {}).get("report", {})
    expected = b0.get("tets_final") * 512 if b0.get("tets_final") else None
    path = data.container(ctx, "B3")
    side = path + ".json"
    res = ctx.results.setdefault("ingest", {}).setdefault("B3", {})
    if os.path.exists(path) and os.path.exists(side):
        old = load_json(side)
        if expected and old.get("report", {}).get("tets_final") == expected \
                and old.get("source_mtimes") == source_mtimes(ctx, "B3") and old.get("options_memory") == opts[:2]:
            res.update(old)
            res["cached"] = True
            ctx.note("B3: the cached container and ingest figures of %s were reused (%s tets, sources unchanged)"
                     % (old.get("made", "?"), "{:,}".format(expected)))
            record_b3_meta(ctx, res)
            return
    est = b3_estimate(ctx)
    if est is None or est > ctx.stage_left():
        ctx.note("skipped B3 ingest: estimated %s s (%gx B2's), %.0f s of the stage left; `bench/run --only ingest "
                 "--budget 900` with the same --work makes the B3 cache that later full runs reuse"
                 % ("%.0f" % est if est else "?", B3_FACTOR, ctx.stage_left()))
        return
    wall, rss, report = ingest_once(ctx, "B3", opts, 0)
    res.update({"wall": summary([wall]), "rss_mb": summary([rss]), "options": opts, "field": data.field("B3"),
                "report": {key: report.get(key) for key in REPORT_KEYS},
                "container_bytes": os.path.getsize(path), "cached": False,
                "made": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                "source_mtimes": source_mtimes(ctx, "B3"), "options_memory": opts[:2],
                "verify": "not run (B3 is for the memory plot only)"})
    with open(side, "w") as f:
        json.dump({k: v for k, v in res.items() if k != "cached"}, f)
    ctx.log("ingest B3: %.1f s, %.0f MB, %d tets" % (wall, rss, report.get("tets_final") or 0))
    record_b3_meta(ctx, res)


def record_b3_meta(ctx, res):
    """B3 has no VTU (VTK would need a ~4.4 GB file and several GB of memory): its counts come from the
    ingest report, its isovalues are B2's quantiles (the same field refined once more)."""
    info = data.meta(ctx, "B3")
    rep = res.get("report", {})
    info.update({"cells": rep.get("tets_final"), "points": rep.get("distinct_points"), "no_vtu": True})
    b2 = data.meta(ctx, "B2")
    if b2.get("quantiles"):
        info["quantiles"], info["range"] = b2["quantiles"], b2.get("range")
        info["quantiles_from"] = "B2"


def vtk_b3_note(ctx):
    """VTK is not run on B3: the note gives B2's figures scaled by the tet ratio (8) instead."""
    b2 = ctx.results.get("ingest", {}).get("B2", {})
    if not b2.get("vtk_read_wall"):
        return
    make = data.meta(ctx, "B2").get("makevtu_seconds")
    pred = {"read_wall": 8 * med(b2["vtk_read_wall"]), "rss_mb": 8 * med(b2["vtk_rss_mb"]),
            "vtu_bytes": 8 * (b2.get("vtu_bytes") or 0), "makevtu_seconds": 8 * make if make else None}
    ctx.results["ingest"]["B3"]["vtk_predicted"] = pred
    ctx.note("VTK on B3 not measured: B3.vtu would be ~%.1f GB, made by VTK from the container read whole "
             "(vtkHDFReader: several times the read's memory) in ~%s s, then read in ~%.0f s at ~%.1f GB peak "
             "RSS (B2 x 8); with VTK's contour and ray cast on top that is more than a 30-minute run can hold "
             "beside everything else on a shared 2-core machine"
             % (pred["vtu_bytes"] / 1e9, "%.0f" % pred["makevtu_seconds"] if make else "?", pred["read_wall"],
                pred["rss_mb"] / 1024))


def med(s):
    return s["median"] if isinstance(s, dict) else s


def bench(ctx):
    ctx.results["ingest"] = {}  # a re-run stage starts afresh
    opts = ingest_options(ctx)
    ctx.results["ingest_options"] = opts
    if not opts:
        ctx.note("this build's `metacell ingest` has no --memory option yet: ingest runs in core")
    for name in ctx.datasets:
        repeats = ctx.repeats if name != "B2" else max(1, ctx.repeats - 1)
        try:
            bench_dataset(ctx, name, repeats, opts)
        except Exception as e:  # a failing dataset is recorded; the later ones still run
            ctx.error("ingest " + name, str(e))
        ctx.save()
    if ctx.memory_datasets:
        try:
            bench_b3(ctx, opts)
            if ctx.results["ingest"].get("B3", {}).get("wall"):
                vtk_b3_note(ctx)
        except Exception as e:
            ctx.error("ingest B3", str(e))
        ctx.save()
