"""Stage 6: trace-driven simulation of metacell-query's self-scheduling (and of its static split).

The trace is the per-job record of a measured run (stats JSON: per worker, per job: meta-cell, cells,
read seconds, extract seconds). A job is replayed as an I/O phase (its compressed bytes through a shared
file server) followed by a compute phase (decompress + march: its recorded read + extract seconds, plus
the worker's per-job overhead measured as busy time not covered by those two). The host hands out one
job per request with a fixed latency and service time; the serial host phases (open, stab, merge,
write, and the start-up around the jobs) are taken from the trace. Model parameters are in MODELS; RESULTS.md prints them.
"""
import numpy as np

# Assumptions of the cluster model (written next to the predictions in RESULTS.md).
CLUSTER = {
    "file_server_MBps": 1000.0,   # aggregate bandwidth of the shared file server (e.g. a 10 GbE NFS server)
    "link_MBps": 117.0,           # per-node link (1 GbE), one worker per node
    "dispatch_latency_s": 100e-6,  # request -> reply round trip between a worker and the host
    "host_service_s": 20e-6,      # host time to serve one request (requests are served one at a time)
    "worker_speed": 1.0,          # a node's core runs a job as fast as this machine's core did
}


def trace_jobs(stats):
    """Jobs in the host's queue order (meta-cell id), with compute seconds and compressed bytes."""
    jobs = []
    cells_total = 0
    for w in stats["per_worker"]:
        js = w.get("jobs", [])
        cpu = sum(j["read_seconds"] + j["extract_seconds"] for j in js)
        overhead = max(0.0, (w["busy_seconds"] - cpu) / len(js)) if js else 0.0
        for j in js:
            jobs.append({"metacell": j["metacell"], "cells": j["cells"],
                         "compute": j["read_seconds"] + j["extract_seconds"] + overhead})
            cells_total += j["cells"]
    comp = stats.get("compressed_bytes_read", 0)
    for j in jobs:  # the stats give bytes per worker only: share them out by cells
        j["bytes"] = comp * j["cells"] / cells_total if cells_total else 0.0
    jobs.sort(key=lambda j: j["metacell"])
    return jobs


def serial_seconds(stats):
    """Everything of the traced run outside the workers' busy time: open, stab, merge, write and the
    start-up and hand-over time around the jobs (total minus the busiest worker's busy time)."""
    return stats["seconds"]["total"] - max(w["busy_seconds"] for w in stats["per_worker"])


def simulate(jobs, workers, model, schedule="dynamic"):
    """Makespan of the job phase. Fluid model: concurrent transfers share the file server equally,
    each capped by its link; compute runs at model['worker_speed'] (1 = as recorded)."""
    fs = model["file_server_MBps"] * 1e6
    link = model["link_MBps"] * 1e6
    lat, svc, speed = model["dispatch_latency_s"], model["host_service_s"], model["worker_speed"]
    n = len(jobs)
    if schedule == "static":  # contiguous equal-count shares, as the driver splits them
        bounds = np.linspace(0, n, workers + 1).round().astype(int)
        queues = [list(range(bounds[w], bounds[w + 1])) for w in range(workers)]
    nxt = 0
    host_free = 0.0
    phase = np.zeros(workers, dtype=int)      # 0 idle, 1 waiting for dispatch, 2 I/O, 3 compute, 4 done
    rem = np.zeros(workers)                   # seconds (phases 1, 3) or bytes (phase 2)
    job_of = np.full(workers, -1)
    t = 0.0

    def assign(w, now):
        nonlocal nxt, host_free
        if schedule == "static":
            if not queues[w]:
                phase[w] = 4
                return
            job = queues[w].pop(0)
            start = now
        else:
            if nxt >= n:
                phase[w] = 4
                return
            job = nxt
            nxt += 1
            begin = max(now, host_free)
            host_free = begin + svc
            start = begin + svc + lat
        job_of[w] = job
        phase[w] = 1
        rem[w] = start - now

    for w in range(workers):
        assign(w, 0.0)
    while True:
        active = phase < 4
        if not active.any():
            return t
        io = phase == 2
        nio = int(io.sum())
        rate = min(link, fs / nio) if nio else 0.0
        dt = np.full(workers, np.inf)
        dt[phase == 1] = rem[phase == 1]
        dt[phase == 3] = rem[phase == 3]
        if nio:
            dt[io] = rem[io] / rate
        step = dt.min()
        t += step
        rem[phase == 1] -= step
        rem[phase == 3] -= step
        if nio:
            rem[io] -= step * rate
        for w in np.nonzero(dt <= step * (1 + 1e-12) + 1e-15)[0]:
            j = jobs[job_of[w]]
            if phase[w] == 1:
                phase[w], rem[w] = (2, j["bytes"]) if j["bytes"] > 0 and np.isfinite(fs) else (3, j["compute"] / speed)
            elif phase[w] == 2:
                phase[w], rem[w] = 3, j["compute"] / speed
            elif phase[w] == 3:
                assign(w, t)


def local_model(workers, cores, host_share):
    """This machine: page-cached reads (no bandwidth limit), W workers + the host on `cores` cores."""
    return {"file_server_MBps": np.inf, "link_MBps": np.inf, "dispatch_latency_s": 0.0, "host_service_s": 0.0,
            "worker_speed": min(1.0, cores / (workers + host_share))}


def predict(stats, workers_list, model, schedule, replicate=1, serial=True):
    """Predicted total (serial host phases + job phase) per worker count; replicate > 1 stands for a
    finer mesh with `replicate` times as many meta-cells of the same size (a B3 from B2: 8); serial=False
    leaves out the host's serial time (the extraction alone, as the paper's speed-ups)."""
    jobs = trace_jobs(stats)
    if replicate > 1:
        jobs = [dict(j, metacell=j["metacell"] * replicate + r) for j in jobs for r in range(replicate)]
    serial = serial_seconds(stats) * replicate if serial else 0.0
    base = serial + simulate(jobs, 1, model, schedule)
    rows = []
    for w in workers_list:
        total = serial + simulate(jobs, w, model, schedule)
        rows.append({"workers": w, "seconds": total, "speedup": base / total, "efficiency": base / total / w})
    return rows
