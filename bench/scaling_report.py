"""Stage 6 driver: calibrate the run model on the 1-worker dynamic trace, check it against the other
measured runs (1 and 2 workers, dynamic and static, collective), then predict 1..1024 workers."""
import os
import statistics

import scaling_sim as sim
from util import load_json

WORKERS = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
CORES = os.cpu_count() or 2
CHECKS = ((1, "dynamic", "independent"), (2, "dynamic", "independent"), (1, "static", "independent"),
          (2, "static", "independent"), (2, "static", "collective"))


def find(scaling, workers, schedule, io="independent"):
    for s in scaling:
        if s["workers"] == workers and s["schedule"] == schedule and s["io"] == io:
            return s
    return None


def median_run(entry):
    """The repeat with the median in-program total (the calibration trace: not the luckiest run)."""
    rs = entry.get("runs") or [{"stats_file": entry["stats_file"], "wall": entry["wall"]["median"],
                                "total": entry["total"]["median"], "rank_cpu": {}}]
    rs = sorted(rs, key=lambda r: r["total"])
    return rs[(len(rs) - 1) // 2]


def load_of(entry):
    """Median of the other users' runnable threads sampled before each repeat of a configuration."""
    vals = [r.get("external_load") for r in entry.get("runs", []) if r.get("external_load") is not None]
    return statistics.median(vals) if vals else None


def check_row(model, m, w, sched, io):
    schedule = "collective" if io == "collective" else sched
    x = load_of(m)
    pred = model.local(w, schedule, x)
    meas = m["total"]["median"]
    jobs_meas = statistics.median([sim.measured_job_phase(load_json(r["stats_file"])) for r in m.get("runs", [])]
                                  or [m["job_phase"]["median"]])
    row = {"workers": w, "schedule": sched, "io": io, "predicted": pred["total"], "measured": meas,
           "measured_min": m["total"]["min"], "measured_max": m["total"]["max"], "error": pred["total"] / meas - 1,
           "predicted_jobs": pred["jobs"], "measured_jobs": jobs_meas, "jobs_error": pred["jobs"] / jobs_meas - 1,
           "acceptance": io == "independent", "external_load": x if x is not None else model.others}
    if pred["cold"] is not None and m.get("wall"):
        row.update({"predicted_cold": pred["cold"], "measured_cold": m["wall"]["median"],
                    "cold_error": pred["cold"] / m["wall"]["median"] - 1})
    return row


def level3_trace(ctx):
    """The B3 all-five memory run's stats, when this run measured it: a real level-3 trace."""
    mr = ctx.results.get("iso", {}).get("B3", {}).get("memory_run") or {}
    f = mr.get("stats_file")
    return f if f and os.path.exists(f) else None


def bench(ctx):
    iso = ctx.results.get("iso", {})
    name = getattr(ctx, "scaling_dataset", None)
    if not iso.get(name, {}).get("scaling"):
        name = next((n for n in iso if iso[n].get("scaling")), None)
    if name is None:
        ctx.error("scaling simulation", "no measured scaling runs to take the trace from")
        return
    scaling = iso[name]["scaling"]
    base = find(scaling, 1, "dynamic")
    if base is None:
        ctx.error("scaling simulation", "the 1-worker dynamic run is missing")
        return
    run = median_run(base)
    stats = load_json(run["stats_file"])
    hw = CORES  # std::thread::hardware_concurrency() of this machine: the merge's threads
    model = sim.RunModel(stats, run["wall"], CORES, hw, run.get("external_load") or 0.0)
    res = {"dataset": name, "trace": run["stats_file"], "cores": CORES,
           "constants": model.constants(), "cluster_model": sim.CLUSTER, "checks": []}
    for w, sched, io in CHECKS:
        m = find(scaling, w, sched, io)
        if m is None:
            continue
        q = check_row(model, m, w, sched, io)
        res["checks"].append(q)
        ctx.log("scaling check %d worker(s) %s %s: predicted %.2f s, measured %.2f s (%+.0f %%); job phase "
                "%.2f vs %.2f s" % (w, sched, io, q["predicted"], q["measured"], 100 * q["error"],
                                     q["predicted_jobs"], q["measured_jobs"]))
    pred = {}
    lines = [(name, model, 1, 1.0)]
    b3 = level3_trace(ctx)
    if b3:
        st3 = load_json(b3)
        m3 = sim.RunModel(st3, None, CORES, hw, scale=model.scale, merge_per_triangle=model.merge_per_triangle)
        lines.append(("B3 (measured level-3 trace, %d jobs)" % len(m3.jobs), m3, 1, 1.0))
        res["level3_trace"] = b3
    else:
        lines.append((name + "x8 (a level-3 refinement: 8x the meta-cells, 4x the triangles)", model, 8, 4.0))
    for label, mdl, rep, growth in lines:
        for sched in ("dynamic", "static"):
            pred["%s|%s" % (label, sched)] = sim.predict(mdl, WORKERS, sim.CLUSTER, sched, rep, growth)
        unlimited = dict(sim.CLUSTER, file_server_MBps=float("inf"), link_MBps=float("inf"))
        pred["%s|dynamic, unlimited bandwidth" % label] = sim.predict(mdl, WORKERS, unlimited, "dynamic", rep, growth)
        pred["%s|dynamic, job phase only (no host serial time)" % label] = sim.predict(
            mdl, WORKERS, sim.CLUSTER, "dynamic", rep, growth, serial=False)
    res["predictions"] = pred
    ctx.results["scaling_sim"] = res
