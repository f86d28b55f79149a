"""Stage 6 driver: check the simulation against the measured 1- and 2-worker runs, then predict."""
import glob
import os

import scaling_sim as sim
from util import load_json, summary

WORKERS = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
CORES = os.cpu_count() or 2


def find(scaling, workers, schedule, io="independent"):
    for s in scaling:
        if s["workers"] == workers and s["schedule"] == schedule and s["io"] == io:
            return s
    return None


def job_phase(stats_file):
    """Busiest worker's busy seconds over every repeat of a configuration (…_rK/stats.json)."""
    run_dir = os.path.dirname(stats_file)
    stem = run_dir[:run_dir.rindex("_r")]
    vals = []
    for f in sorted(glob.glob(stem + "_r*/stats.json")):
        vals.append(max(w["busy_seconds"] for w in load_json(f)["per_worker"]))
    return summary(vals)


def bench(ctx):
    iso = ctx.results.get("iso", {})
    name = next((n for n in reversed(ctx.iso_datasets) if iso.get(n, {}).get("scaling")), None)
    if name is None:
        ctx.error("scaling simulation", "no measured scaling runs to take the trace from")
        return
    scaling = iso[name]["scaling"]
    base = find(scaling, 1, "dynamic")
    if base is None:
        ctx.error("scaling simulation", "the 1-worker dynamic run is missing")
        return
    stats = load_json(base["stats_file"])
    host_share = (base["host_cpu"]["median"] or 0.0) / base["total"]["median"] if base.get("host_cpu") else 0.0
    host_share = min(host_share, 1.0)
    res = {"dataset": name, "trace": base["stats_file"], "cores": CORES, "host_share": host_share,
           "jobs": len(sim.trace_jobs(stats)), "serial_seconds": sim.serial_seconds(stats),
           "cluster_model": sim.CLUSTER, "checks": []}
    for w, sched in ((1, "dynamic"), (2, "dynamic"), (1, "static"), (2, "static")):
        m = find(scaling, w, sched)
        if m is None:
            continue
        model = sim.local_model(w, CORES, host_share)
        jobs = sim.simulate(sim.trace_jobs(stats), w, model, sched)
        pred = sim.serial_seconds(stats) + jobs
        meas = m["total"]["median"]
        check = {"workers": w, "schedule": sched, "predicted": pred, "measured": meas,
                 "measured_min": m["total"]["min"], "measured_max": m["total"]["max"],
                 "error": pred / meas - 1, "worker_speed": model["worker_speed"], "predicted_jobs": jobs}
        if not m.get("job_phase"):
            m["job_phase"] = job_phase(m["stats_file"])
        if m.get("job_phase"):
            check["measured_jobs"] = m["job_phase"]
            check["jobs_error"] = jobs / m["job_phase"]["median"] - 1
        res["checks"].append(check)
        ctx.log("scaling check %d worker(s) %s: predicted %.2f s, measured %.2f s (%+.0f %%)"
                % (w, sched, pred, meas, 100 * (pred / meas - 1)))
    pred = {}
    for label, rep in ((name, 1), (name + "x8 (a level-3 refinement, 8x the meta-cells)", 8)):
        for sched in ("dynamic", "static"):
            pred["%s|%s" % (label, sched)] = sim.predict(stats, WORKERS, sim.CLUSTER, sched, rep)
        unlimited = dict(sim.CLUSTER, file_server_MBps=float("inf"), link_MBps=float("inf"))
        pred["%s|dynamic, unlimited bandwidth" % label] = sim.predict(stats, WORKERS, unlimited, "dynamic", rep)
        pred["%s|dynamic, job phase only (no host serial time)" % label] = sim.predict(
            stats, WORKERS, sim.CLUSTER, "dynamic", rep, serial=False)
    res["predictions"] = pred
    ctx.results["scaling_sim"] = res
