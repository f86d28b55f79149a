"""Stage 3: isosurfaces at the 10/30/50/70/90 % quantiles, metacell-query (cold, mpirun) vs VTK 9.1
(read VTU + vtkContour3DLinearGrid with merged points + binary PLY), plus the scaling configurations."""
import os

import data
from util import load_json, mpi, runnable_elsewhere, summary, vtk


def query(ctx, name, isos, np_, tag, schedule="dynamic", io="independent"):
    """One cold metacell-query run: (wall, worker peak RSS MB, host RSS MB, stats)."""
    out_dir = ctx.path("iso", tag, "x")[:-2]
    stats = os.path.join(out_dir, "stats.json")
    args = [data.container(ctx, name), "--field", data.field(name), "--iso", ",".join(repr(v) for v in isos),
            "-o", os.path.join(out_dir, "surf.ply"), "--stats", stats, "--force",
            "--schedule", schedule, "--io", io, "--scratch", out_dir]
    load = runnable_elsewhere()  # other users' runnable threads: an input of the scaling model
    wall, ranks, _ = mpi(ctx, np_, ctx.tool("metacell-query"), args, tag)
    workers = [v for r, v in ranks.items() if r != 0 or np_ == 1]
    st = load_json(stats)
    st["_rank_cpu_seconds"] = ctx.last_cpu  # the host's CPU share enters the local scaling model
    st["_wall"] = wall
    st["_stats_file"] = stats
    st["_external_load"] = load
    # The drivers' own peak RSS per worker, when this build records it (else /usr/bin/time's per rank).
    own = [w["peak_rss_bytes"] / 2**20 for w in st.get("per_worker", []) if w.get("peak_rss_bytes")]
    st["_worker_rss_stats_mb"] = max(own) if own else None
    return wall, max(workers), ranks.get(0), st


def warm(st):
    """metacell's warm time: the in-program total of a run whose data are in the page cache (every run
    after the stage's first touches only cached pages), i.e. without process and MPI start-up."""
    return st["seconds"]["total"]


def runs(ctx, fn, repeats, first=None):
    """repeats runs of fn(k); `first` is an already measured run k = 0."""
    return ([first] if first else []) + [fn(k) for k in range(1 if first else 0, repeats)]


def scaling_runs(ctx, repeats):
    """Runs per scaling configuration: all of ctx.scaling_repeats unless the budget cut the repeats."""
    return ctx.scaling_repeats if repeats >= ctx.repeats else min(repeats, ctx.scaling_repeats)


def plan_repeats(ctx, name, isos, scaling):
    """Probe one all-isovalue run of each tool, then take the most repeats (3, 2, 1) whose predicted
    cost (per-isovalue runs ~ 0.6 of an all-five run, plus the scaling configurations) fits the stage."""
    m = query(ctx, name, isos, 2, "%s_all_r0" % name)
    v = vtk(ctx, ["contour", data.vtu(ctx, name), "--field", data.field(name), "--iso",
                  ",".join(repr(x) for x in isos), "-o", ctx.path("iso", "vtk_%s_all" % name)],
            "vtkiso_%s_all_0" % name)
    tm, tv = m[0], v[0]
    left = ctx.stage_left() - ctx.iso_reserve
    for r in (ctx.repeats, 2, 1):
        rs = scaling_runs(ctx, r)
        cost = r * (5 * 0.6 * tm + tm + 5 * 0.8 * tv + tv) + tv + (rs * len(SCALING) * tm if scaling else 0)
        if cost <= left or r == 1:
            break
    if r < ctx.repeats:
        ctx.note("isosurfaces on %s: %d run(s) per figure instead of %d (predicted %.0f s, %.0f s of the "
                 "stage left)" % (name, r, ctx.repeats, cost, left))
    return r, m, v


def per_iso_entry(v, rs):
    st = rs[-1][3]
    return {"iso": v, "wall": summary([r[0] for r in rs]), "warm": summary([warm(r[3]) for r in rs]),
            "startup": summary([r[0] - warm(r[3]) for r in rs]),
            "worker_rss_mb": summary([r[1] for r in rs]),
            "worker_rss_stats_mb": summary([r[3]["_worker_rss_stats_mb"] for r in rs]),
            "triangles": st["triangles"][0], "tets_scanned": st["tets_scanned"],
            "metacells_active": st["metacells_active"][0], "metacells_total": st["metacells_total"],
            "bytes_read": st["bytes_read"], "compressed_bytes_read": st["compressed_bytes_read"],
            "seconds": st["seconds"], "worker_busy": sum(w["busy_seconds"] for w in st["per_worker"])}


def bench_metacell(ctx, name, isos, res, reps, first):
    per_iso = []
    for i, v in enumerate(isos):
        rs = runs(ctx, lambda k: query(ctx, name, [v], 2, "%s_iso%d_r%d" % (name, i, k)), reps)
        per_iso.append(per_iso_entry(v, rs))
        ctx.log("metacell-query %s iso %.4g: %.2f s cold, %.2f s warm, %d triangles"
                % (name, v, per_iso[-1]["wall"]["median"], per_iso[-1]["warm"]["median"], per_iso[-1]["triangles"]))
    res["metacell_per_iso"] = per_iso
    rs = runs(ctx, lambda k: query(ctx, name, isos, 2, "%s_all_r%d" % (name, k)), reps, first)
    st = rs[-1][3]
    # The stage's first run (the probe) may have read the container from disk: warm excludes it when
    # there are later runs.
    warm_runs = rs[1:] if len(rs) > 1 else rs
    res["metacell_all"] = {"wall": summary([r[0] for r in rs]), "warm": summary([warm(r[3]) for r in warm_runs]),
                           "worker_rss_mb": summary([r[1] for r in rs]),
                           "worker_rss_stats_mb": summary([r[3]["_worker_rss_stats_mb"] for r in rs]),
                           "host_rss_mb": summary([r[2] for r in rs]), "stats": st,
                           "triangles": st["triangles"], "tets_scanned": st["tets_scanned"],
                           "bytes_read": st["bytes_read"], "compressed_bytes_read": st["compressed_bytes_read"],
                           "worker_busy": sum(w["busy_seconds"] for w in st["per_worker"]),
                           "worker_extract": sum(w["extract_seconds"] for w in st["per_worker"])}
    ctx.log("metacell-query %s all five: %.2f s cold, %.2f s warm" % (
        name, res["metacell_all"]["wall"]["median"], res["metacell_all"]["warm"]["median"]))


def vtk_warm(p):
    """VTK's warm time for one isovalue: contour + PLY write with the mesh already in memory (timed in
    the process after the read)."""
    return p["contour_seconds"] + p["write_seconds"]


def bench_vtk(ctx, name, isos, res, reps, first):
    src = data.vtu(ctx, name)
    fld = ["--field", data.field(name)]
    per_iso = []
    for i, v in enumerate(isos):
        rs = runs(ctx, lambda k: vtk(ctx, ["contour", src, "--iso", repr(v), "-o",
                                            ctx.path("iso", "vtk_%s_%d" % (name, i))] + fld,
                                      "vtkiso_%s_%d_%d" % (name, i, k)), reps)
        per_iso.append({"iso": v, "wall": summary([r[0] for r in rs]), "rss_mb": summary([r[1] for r in rs]),
                        "read_seconds": summary([r[2]["read_seconds"] for r in rs]),
                        "contour_seconds": summary([r[2]["per_iso"][0]["contour_seconds"] for r in rs]),
                        "warm": summary([vtk_warm(r[2]["per_iso"][0]) for r in rs]),
                        "triangles": rs[-1][2]["per_iso"][0]["triangles"]})
        ctx.log("VTK contour %s iso %.4g: %.2f s cold, %.2f s warm, %d triangles" % (
            name, v, per_iso[-1]["wall"]["median"], per_iso[-1]["warm"]["median"], per_iso[-1]["triangles"]))
    res["vtk_per_iso"] = per_iso
    res["vtu_bytes"] = os.path.getsize(src)
    allv = ",".join(repr(v) for v in isos)
    rs = runs(ctx, lambda k: vtk(ctx, ["contour", src, "--iso", allv, "-o", ctx.path("iso", "vtk_%s_all" % name)] + fld,
                                 "vtkiso_%s_all_%d" % (name, k)), reps, first)
    res["vtk_all"] = {"wall": summary([r[0] for r in rs]), "rss_mb": summary([r[1] for r in rs]),
                      "triangles": [p["triangles"] for p in rs[-1][2]["per_iso"]],
                      "read_seconds": summary([r[2]["read_seconds"] for r in rs]),
                      "warm": summary([sum(vtk_warm(p) for p in r[2]["per_iso"]) for r in rs]),
                      "contour_seconds": summary([sum(p["contour_seconds"] for p in r[2]["per_iso"]) for r in rs])}
    # VTK's sequential rate (vtkSMPTools would otherwise use both cores): tets per second of contouring.
    _, _, out = vtk(ctx, ["contour", src, "--iso", allv, "--sequential", "-o", ctx.path("iso", "vtk_seq")] + fld,
                    "vtkiso_%s_seq" % name)
    cs = sum(p["contour_seconds"] for p in out["per_iso"])
    res["vtk_sequential"] = {"contour_seconds": cs, "tets_per_second": out["cells"] * len(isos) / cs}
    ctx.log("VTK contour %s all five: %.2f s; sequential rate %.3g tets/s"
            % (name, res["vtk_all"]["wall"]["median"], res["vtk_sequential"]["tets_per_second"]))


SCALING = [  # (ranks, schedule, io): ranks - 1 workers, the host takes no jobs; the simulation needs the first two
    (2, "dynamic", "independent"), (3, "dynamic", "independent"),
    (3, "static", "independent"), (3, "static", "collective"),
    (2, "static", "independent"),
]


def bench_scaling(ctx, name, isos, res, reps):
    out = []
    for np_, sched, io in SCALING:
        tag = "%s_scal_np%d_%s_%s" % (name, np_, sched, io)
        if len(out) >= 2 and ctx.stage_left() < ctx.iso_reserve:
            ctx.note("isosurface scaling: %s skipped (budget)" % tag)
            continue
        try:
            rs = runs(ctx, lambda k: query(ctx, name, isos, np_, tag + "_r%d" % k, sched, io), reps)
        except Exception as e:
            ctx.error("isosurface scaling " + tag, str(e))
            continue
        st = rs[-1][3]
        out.append({"ranks": np_, "workers": np_ - 1, "schedule": sched, "io": io,
                    "wall": summary([r[0] for r in rs]),
                    "total": summary([r[3]["seconds"]["total"] for r in rs]),
                    "host_cpu": summary([r[3]["_rank_cpu_seconds"].get(0) for r in rs]),
                    "job_phase": summary([max(w["busy_seconds"] for w in r[3]["per_worker"]) for r in rs]),
                    "merge": [r[3]["seconds"].get("merge") for r in rs],
                    "worker_rss_mb": summary([r[1] for r in rs]),
                    "stats_file": rs[-1][3]["_stats_file"],
                    "runs": [{"stats_file": r[3]["_stats_file"], "wall": r[0], "total": r[3]["seconds"]["total"],
                              "rank_cpu": r[3]["_rank_cpu_seconds"], "external_load": r[3]["_external_load"]}
                             for r in rs],
                    "jobs_per_worker": [w.get("jobs_taken") for w in st["per_worker"]],
                    "busy_per_worker": [w.get("busy_seconds") for w in st["per_worker"]]})
        ctx.log("scaling %s: %.2f s" % (tag, out[-1]["wall"]["median"]))
    res["scaling"] = out


def memory_only(ctx, name, isos):
    """One all-isovalue run on a dataset the figures skip, for the memory-against-size plot."""
    wall, wrss, hrss, st = query(ctx, name, isos, 2, "%s_mem" % name)
    ctx.results.setdefault("iso", {}).setdefault(name, {})["memory_run"] = {
        "wall": wall, "warm": warm(st), "worker_rss_mb": wrss, "host_rss_mb": hrss,
        "worker_rss_stats_mb": st["_worker_rss_stats_mb"], "tets_scanned": st["tets_scanned"],
        "triangles": st["triangles"], "isovalues": isos, "stats_file": st["_stats_file"]}
    ctx.log("memory run %s: %.1f s, worker %.0f MB" % (name, wall, wrss))
    if not data.meta(ctx, name).get("no_vtu") and os.path.exists(data.vtu(ctx, name)):
        # The VTK peer of the memory point: read + contour all five, once.
        vw, vrss, _ = vtk(ctx, ["contour", data.vtu(ctx, name), "--field", data.field(name), "--iso",
                                ",".join(repr(v) for v in isos), "-o", ctx.path("iso", "vtk_%s_mem" % name)],
                          "vtkiso_%s_mem" % name)
        ctx.results["iso"][name]["vtk_memory_run"] = {"wall": vw, "rss_mb": vrss}


def isovalues(info):
    return [float("%.6g" % q) for q in info["quantiles"]]


def bench_dataset(ctx, name, scaling):
    res = ctx.results.setdefault("iso", {}).setdefault(name, {})
    info = data.meta(ctx, name)
    if "quantiles" not in info:
        ctx.error("isosurface " + name, "no VTU/quantiles for %s (its ingest failed)" % name)
        return
    isos = isovalues(info)
    res["isovalues"] = isos
    res["field"] = data.field(name)
    try:
        reps, m, v = plan_repeats(ctx, name, isos, scaling)
    except Exception as e:
        ctx.error("isosurface %s first runs" % name, str(e))
        return
    res["repeats"] = reps
    for part, first in ((bench_metacell, m), (bench_vtk, v)):
        try:
            part(ctx, name, isos, res, reps, first)
        except Exception as e:
            ctx.error("isosurface %s %s" % (name, part.__name__), str(e))
        ctx.save()
    if scaling:
        try:
            bench_scaling(ctx, name, isos, res, scaling_runs(ctx, reps))
        except Exception as e:
            ctx.error("isosurface scaling", str(e))
        ctx.save()


def bench_memory_datasets(ctx):
    """B3 (full mode): one all-five run for the memory plot, when B2's all-five run predicts it fits."""
    b2 = ctx.results.get("iso", {}).get("B2", {}).get("metacell_all")
    for name in ctx.memory_datasets:
        info = data.meta(ctx, name)
        if not info.get("cells") or not os.path.exists(data.container(ctx, name)) or "quantiles" not in info:
            ctx.note("isosurface memory run %s: no container (its ingest was skipped or failed)" % name)
            continue
        est = 8 * b2["wall"]["median"] if b2 else None
        if est is not None and est > ctx.stage_left():
            ctx.note("skipped isosurface memory run %s: estimated %.0f s (8x B2's all-five run), %.0f s of the "
                     "stage left" % (name, est, ctx.stage_left()))
            continue
        try:
            memory_only(ctx, name, isovalues(info))
        except Exception as e:
            ctx.error("isosurface memory run " + name, str(e))
        ctx.save()


def bench(ctx):
    ctx.results["iso"] = {}  # a re-run stage starts afresh
    for name in ctx.datasets:
        info = data.meta(ctx, name)
        if name not in ctx.iso_datasets and "quantiles" in info:
            try:
                memory_only(ctx, name, isovalues(info))
            except Exception as e:
                ctx.error("isosurface memory run " + name, str(e))
    for name in ctx.iso_datasets:
        bench_dataset(ctx, name, name == ctx.scaling_dataset)
    bench_memory_datasets(ctx)
