"""Stage 6: trace-driven simulation of a whole metacell-query run (self-scheduling, static split,
collective static rounds), calibrated on the 1-worker dynamic trace only.

A run is modelled as
  start-up (process + MPI launch: the cold wall minus the in-program total, measured outside)
  + host serial phases before the jobs (open + stab, from the trace)
  + the job phase (simulated below)
  + merge (welding: work proportional to each isovalue's triangles, the isovalues shared out among the
    host's threads, std::thread::hardware_concurrency() of them) + write (proportional to triangles)
  + a fixed remainder (the traced total minus all of the above: worker start, report gathering, stats).

Job phase. Each worker has a reading thread (host request, I/O through the file server, then the
decompression the trace records as the job's read seconds) and a marching thread (the job's extract
seconds). With a driver that overlaps them (its stats have `job_phase_seconds`) the reader reads the next
meta-cell while the current one is marched, one slot ahead (query/src/handoff.hpp); without, a worker
reads, then marches, then asks again. CPU: processor sharing. On this machine every running thread
(workers' reading and marching threads, the host's merge threads) shares the 2 cores with the other
users' runnable threads (/proc/stat procs_running, sampled before each run); the drivers undo Open MPI's
default pin of np <= 2 runs (format::release_default_core_binding), so no thread is bound to a core. The recorded seconds are wall times under that
sharing: one factor, calibrated so that the simulated 1-worker job phase equals the measured one, turns
them into CPU work; the merge's per-triangle cost is calibrated the same way. On the modelled cluster each
worker has its own node. Per-job bytes are the stats' per-job compressed bytes when present, else the
run's compressed bytes shared out by cells. Dynamic requests wait POLL_LATENCY_S for the host (polite
polling). Collective I/O: the static split read in rounds, every worker's k-th read ending together (a
barrier per read; the two-phase MPI-IO cost itself is not modelled).
"""
import numpy as np

# Assumptions of the cluster model (written next to the predictions in RESULTS.md).
CLUSTER = {
    "file_server_MBps": 1000.0,   # aggregate bandwidth of the shared file server (e.g. a 10 GbE NFS server)
    "link_MBps": 117.0,           # per-node link (1 GbE), one worker per node
    "dispatch_latency_s": 100e-6,  # request -> reply round trip between a worker and the host
    "host_service_s": 20e-6,      # host time to serve one request (requests are served one at a time)
    "worker_speed": 1.0,          # a node's core runs a job as fast as this machine's core did
    "node_cores": 2,              # per worker node: room for the reading and the marching thread
    "host_threads": 2,            # the host node's hardware_concurrency for the merge (as this machine)
}


def overlapped(stats):
    """True when the driver overlaps reading the next meta-cell with marching the current one."""
    return any("job_phase_seconds" in w for w in stats.get("per_worker", []))


def trace_jobs(stats):
    """Jobs in the host's queue order (meta-cell id): read (decompress) and extract seconds, bytes."""
    jobs, cells_total = [], 0
    ovl = overlapped(stats)
    for w in stats["per_worker"]:
        js = w.get("jobs", [])
        cpu = sum(j["read_seconds"] + j["extract_seconds"] for j in js)
        # Without overlap the busy time may hold per-job work outside read + extract (bookkeeping).
        extra = max(0.0, (w["busy_seconds"] - cpu) / len(js)) if js and not ovl else 0.0
        for j in js:
            jobs.append({"metacell": j["metacell"], "cells": j["cells"], "read": j["read_seconds"],
                         "extract": j["extract_seconds"] + extra, "triangles": j.get("triangles"),
                         "bytes": j.get("compressed_bytes_read", j.get("compressed_bytes"))})
            cells_total += j["cells"]
    comp = stats.get("compressed_bytes_read", 0)
    per_job_bytes = all(j["bytes"] is not None for j in jobs)
    for j in jobs:
        if not per_job_bytes:  # older stats give bytes per worker only: share them out by cells
            j["bytes"] = comp * j["cells"] / cells_total if cells_total else 0.0
    jobs.sort(key=lambda j: j["metacell"])
    return jobs, per_job_bytes


def measured_job_phase(stats):
    """The busiest worker's job phase: first read to last piece when recorded, else its busy time."""
    return max(w.get("job_phase_seconds", w["busy_seconds"]) for w in stats["per_worker"])


def balanced_load(bound, others):
    """Runnable threads per core when `bound[k]` threads are pinned to core k and `others` free threads
    (other users', unbound ones) go where the load is least (Linux balances runqueues): water-filling."""
    bound = [float(b) for b in bound]
    if others <= 0:
        return bound
    lo, hi = 0.0, max(bound) + others
    for _ in range(60):
        level = 0.5 * (lo + hi)
        if sum(max(0.0, level - b) for b in bound) > others:
            hi = level
        else:
            lo = level
    return [max(b, lo) for b in bound]


def thread_rates(cpu, running):
    """Speed of each worker's running threads (1 = a whole core) under processor sharing.
    cpu = ("nodes", cores): each worker on its own node; ("bound", cores, X): rank r pinned to core r (the
    host, idle meanwhile, on core 0), X other runnable threads balanced onto the cores; ("shared", cores,
    X): all threads of all ranks and the X others share the cores."""
    if cpu[0] == "nodes":
        return np.minimum(1.0, cpu[1] / np.maximum(1, running))
    if cpu[0] == "bound":
        load = balanced_load([0] + list(running), cpu[2])
        return np.array([1.0 / max(1.0, load[w + 1]) for w in range(len(running))])
    return np.full(len(running), min(1.0, cpu[1] / max(1e-12, running.sum() + cpu[2])))


def simulate(jobs, workers, model, schedule="dynamic", overlap=True, cpu=("nodes", 2), scale=1.0):
    """Makespan of the job phase (event-driven, processor sharing, fluid file server). A job's CPU work
    is its recorded seconds times `scale` (the calibration's)."""
    fs = model["file_server_MBps"] * 1e6
    link = model["link_MBps"] * 1e6
    lat, svc = model["dispatch_latency_s"], model["host_service_s"]
    speed = model["worker_speed"] / scale
    n = len(jobs)
    collective = schedule == "collective"
    queues = None
    if schedule in ("static", "collective"):  # contiguous shares, as static_share() splits them
        queues = [list(range(n * w // workers, n * (w + 1) // workers)) for w in range(workers)]
        share = [len(q) for q in queues]
    nxt = 0
    host_free = 0.0
    # reader: 0 waiting for a job (rem = seconds), 1 I/O (rem = bytes), 2 reading (rem = CPU seconds),
    # 3 holding a read job for the marcher, 4 at a collective barrier, 5 done, 6 waiting for its own march
    rstate = np.zeros(workers, dtype=int)
    rrem = np.zeros(workers)
    rjob = np.full(workers, -1)
    rround = np.zeros(workers, dtype=int)  # reads done (collective rounds)
    mbusy = np.zeros(workers, dtype=bool)
    mrem = np.zeros(workers)
    finish = np.zeros(workers)
    t = 0.0

    def fetch(w, now):
        nonlocal nxt, host_free
        if queues is not None:
            if not queues[w]:
                rstate[w] = 5
                return
            rjob[w] = queues[w].pop(0)
            rstate[w], rrem[w] = 0, 0.0
            return
        if nxt >= n:
            rstate[w] = 5
            return
        rjob[w] = nxt
        nxt += 1
        begin = max(now, host_free)
        host_free = begin + svc
        rstate[w], rrem[w] = 0, begin + svc + lat - now

    def read_done(w):
        if collective:
            rstate[w] = 4
        else:
            hand_over(w)

    def hand_over(w):
        if mbusy[w]:
            rstate[w] = 3
            return
        mbusy[w], mrem[w] = True, jobs[rjob[w]]["extract"] / speed
        if overlap:
            fetch(w, t)
        else:
            rstate[w] = 6

    for w in range(workers):
        fetch(w, 0.0)
    while True:
        # Collective rounds: release the barrier once every worker with a k-th job has read it.
        if collective:
            for k in set(rround[rstate == 4].tolist()):
                waiting = (rstate == 4) & (rround == k)
                need = sum(1 for w in range(workers) if share[w] > k)
                if waiting.sum() >= need:
                    for w in np.nonzero(waiting)[0]:
                        rround[w] += 1
                        hand_over(w)
        live = (rstate != 5) | mbusy
        if not live.any():
            return float(finish.max())
        reading = rstate == 2
        running = reading.astype(int) + mbusy.astype(int)
        rate = thread_rates(cpu, running)
        io = rstate == 1
        nio = int(io.sum())
        bw = min(link, fs / nio) if nio else 0.0
        dt = np.full(2 * workers, np.inf)
        wait = rstate == 0
        dt[:workers][wait] = rrem[wait]
        dt[:workers][reading] = rrem[reading] / rate[reading]
        if nio:
            dt[:workers][io] = rrem[io] / bw
        dt[workers:][mbusy] = mrem[mbusy] / rate[mbusy]
        step = dt.min()
        if not np.isfinite(step):
            raise RuntimeError("simulation stalled (a barrier nobody can reach)")
        t += step
        rrem[wait] -= step
        rrem[reading] -= step * rate[reading]
        if nio:
            rrem[io] -= step * bw
        mrem[mbusy] -= step * rate[mbusy]
        hit = dt <= step * (1 + 1e-12) + 1e-15
        for w in np.nonzero(hit[workers:])[0]:  # marches first: they free the slot a reader waits for
            mbusy[w] = False
            finish[w] = t
            if rstate[w] == 3:
                hand_over(w)
            elif rstate[w] == 6:
                fetch(w, t)
        for w in np.nonzero(hit[:workers])[0]:
            j = jobs[rjob[w]]
            if rstate[w] == 0:
                if j["bytes"] and np.isfinite(fs):
                    rstate[w], rrem[w] = 1, j["bytes"]
                else:
                    rstate[w], rrem[w] = 2, j["read"] / speed
            elif rstate[w] == 1:
                rstate[w], rrem[w] = 2, j["read"] / speed
            elif rstate[w] == 2:
                read_done(w)


def merge_makespan(triangles, threads, cores, others=0.0, bound=False):
    """Welding time for work proportional to each isovalue's triangles (1 = a thread-second per triangle):
    the isovalues taken in order by the next free thread (weld_all's shared counter); the host's threads
    pinned to one core when `bound` (the other users' `others` threads balanced onto all `cores`), else
    sharing all cores with them (processor sharing)."""
    todo = list(triangles)
    threads = max(1, min(threads, len(todo)))
    left = [todo.pop(0) for _ in range(min(threads, len(todo)))]
    t = 0.0
    while left:
        if bound:
            rate = 1.0 / max(1.0, balanced_load([len(left)] + [0] * (int(cores) - 1), others)[0])
        else:
            rate = min(1.0, cores / (len(left) + others))
        step = min(left) / rate
        t += step
        left = [x - step * rate for x in left]
        done = [x for x in left if x <= 1e-12 * max(1.0, max(triangles))]
        left = [x for x in left if x > 1e-12 * max(1.0, max(triangles))]
        for _ in done:
            if todo:
                left.append(todo.pop(0))
    return t


# metacell-query's ranks wait politely (sleeps doubling from 20 us to 500 us between polls): a request
# meets a host that is, on average, half its longest sleep away from its next poll.
POLL_LATENCY_S = 250e-6


def local_cpu(ranks, cores, others):
    """Every thread of every rank shares the cores: Open MPI would pin each rank to one core when the
    ranks fit the cores, but the drivers undo that default (their threads would share one core)."""
    del ranks
    return ("shared", cores, others)


def calibrate_scale(jobs, overlap, target, latency, cpu, lo=0.02, hi=4.0):
    """Bisection: the factor that turns the trace's recorded seconds (wall time of threads that shared a
    core with each other and with other users) into CPU work, so that the simulated 1-worker job phase
    equals the measured one."""
    def phase(k):
        return simulate(jobs, 1, local_model(latency), "dynamic", overlap, cpu, k)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if phase(mid) > target:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


class RunModel:
    """The whole-run model with its constants calibrated on one trace (the 1-worker dynamic run)."""

    def __init__(self, stats, wall, cores, hw_threads, others=0.0, scale=None, merge_per_triangle=None):
        s = stats["seconds"]
        self.overlap = overlapped(stats)
        self.jobs, self.per_job_bytes = trace_jobs(stats)
        self.cores, self.hw_threads, self.others = cores, hw_threads, others or 0.0
        self.pre = s.get("open", 0.0) + s.get("stab", 0.0)
        self.triangles = list(stats["triangles"])
        self.latency = POLL_LATENCY_S
        job_phase = measured_job_phase(stats)
        cpu = local_cpu(2, cores, self.others)
        self.scale = scale or calibrate_scale(self.jobs, self.overlap, job_phase, self.latency, cpu)
        self.merge_per_triangle = merge_per_triangle or s.get("merge", 0.0) / max(
            1e-12, merge_makespan(self.triangles, hw_threads, *self.host_cpu(2, self.others)))
        self.write_per_triangle = s.get("write", 0.0) / (sum(self.triangles) or 1)
        self.startup = wall - s["total"] if wall else None
        self.rest = s["total"] - (self.pre + job_phase + s.get("merge", 0.0) + s.get("write", 0.0))
        self.traced = {"total": s["total"], "job_phase": job_phase, "merge": s.get("merge", 0.0),
                       "write": s.get("write", 0.0), "pre": self.pre, "rest": self.rest,
                       "read": sum(j["read"] for j in self.jobs), "extract": sum(j["extract"] for j in self.jobs)}

    def host_cpu(self, ranks, others):
        """Cores, other runnable threads and binding of the host's merge threads (never bound: see local_cpu)."""
        del ranks
        return float(self.cores), others, False

    def constants(self):
        return {"overlap": self.overlap, "per_job_bytes": self.per_job_bytes, "pre_seconds": self.pre,
                "merge_seconds_per_triangle_thread": self.merge_per_triangle,
                "write_seconds_per_triangle": self.write_per_triangle, "startup_seconds": self.startup,
                "dispatch_latency_s": self.latency, "rest_seconds": self.rest, "work_scale": self.scale,
                "external_load": self.others, "cores": self.cores, "hw_threads": self.hw_threads,
                "jobs": len(self.jobs), "traced": self.traced,
                "cpu_work_seconds": self.scale * (self.traced["read"] + self.traced["extract"])}

    def host_tail(self, triangles, threads, cores, others=0.0, bound=False):
        return (self.merge_per_triangle * merge_makespan(triangles, threads, cores, others, bound)
                + self.write_per_triangle * sum(triangles))

    def local(self, workers, schedule, others=None):
        """This machine: page-cached reads (no bandwidth limit); binding and the other users' runnable
        threads (measured before the run) as the CPU model says."""
        x = self.others if others is None else others
        ranks = workers + 1
        jobs = simulate(self.jobs, workers, local_model(self.latency), schedule, self.overlap,
                        local_cpu(ranks, self.cores, x), self.scale)
        total = self.pre + jobs + self.host_tail(self.triangles, self.hw_threads, *self.host_cpu(ranks, x)) + self.rest
        return {"total": total, "jobs": jobs, "cold": total + self.startup if self.startup is not None else None}

    def cluster(self, workers, schedule, model, replicate=1, surface_growth=1.0, serial=True):
        """The modelled cluster; replicate > 1 stands for a finer mesh with that many times the meta-cells
        of the same size (B2 -> level 3: 8) whose surfaces have surface_growth times the triangles."""
        key = (workers, schedule, tuple(sorted(model.items())), replicate)
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            jobs = self.jobs
            if replicate > 1:
                jobs = [dict(j, metacell=j["metacell"] * replicate + r) for j in jobs for r in range(replicate)]
            # Workers beyond the job count never get one (dynamic) or get an empty share (static).
            cache[key] = simulate(jobs, min(workers, len(jobs)), model, schedule, self.overlap,
                                  ("nodes", model.get("node_cores", 2)), self.scale)
        t = cache[key]
        if not serial:
            return t
        tri = [x * surface_growth for x in self.triangles]
        host_cores = model.get("host_threads", self.hw_threads)
        return self.pre + t + self.host_tail(tri, host_cores, host_cores) + self.rest


def local_model(latency):
    return {"file_server_MBps": np.inf, "link_MBps": np.inf, "dispatch_latency_s": latency, "host_service_s": 0.0,
            "worker_speed": 1.0}


def predict(run_model, workers_list, model, schedule, replicate=1, surface_growth=1.0, serial=True):
    """Predicted total per worker count on the cluster, speed-up and efficiency against one worker."""
    base = run_model.cluster(1, schedule if schedule != "collective" else "static", model, replicate,
                             surface_growth, serial)
    rows = []
    for w in workers_list:
        total = run_model.cluster(w, schedule, model, replicate, surface_growth, serial)
        rows.append({"workers": w, "seconds": total, "speedup": base / total, "efficiency": base / total / w})
    return rows
