"""Stage 1+2: ingest B0/B1/B2 (time, peak RSS) beside VTK 9.1 reading the same mesh from VTU."""
import json
import os

import data
from util import StepError, run, summary, timed, vtk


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
    level = data.LEVELS[name]
    out = data.container(ctx, name)
    cmd = [ctx.tool("metacell"), "ingest"] + data.plot3d_inputs(ctx) + [
        "--field", "Density", "--refine", str(level), "-o", out, "--force", "--json"] + opts
    wall, rss, text = timed(cmd, ctx, "ingest_%s_%d" % (name, k))
    report = json.loads(text)
    return wall, rss, report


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
        res["report"] = {key: report.get(key) for key in (
            "tets_final", "distinct_points", "stored_points", "duplication_ratio", "metacells", "seconds",
            "peak_rss_mb", "memory_mb")}
    res["wall"] = summary(walls)
    res["rss_mb"] = summary(rsss)
    res["options"] = opts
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
    vwalls, vreads, vrss = [], [], []
    for k in range(max(1, len(walls))):
        wall, rss, out = vtk(ctx, ["read", data.vtu(ctx, name)], "vtkread_%s_%d" % (name, k))
        vwalls.append(wall)
        vreads.append(out["read_seconds"])
        vrss.append(rss)
    res["vtk_read_wall"] = summary(vwalls)
    res["vtk_read_seconds"] = summary(vreads)
    res["vtk_rss_mb"] = summary(vrss)
    ctx.log("VTK read %s.vtu: %.2f s (process %.2f s), %.0f MB"
            % (name, res["vtk_read_seconds"]["median"], res["vtk_read_wall"]["median"], res["vtk_rss_mb"]["median"]))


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
