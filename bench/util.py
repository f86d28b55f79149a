"""Process running, timing and small statistics shared by the benchmark stages."""
import json
import os
import signal
import statistics
import subprocess
import sys
import time

MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1"}


class StepError(RuntimeError):
    """A failed command: the message names the command and ends with its stderr."""


class Context:
    """What every stage needs: paths, mode, the time budget and the results being collected."""

    def __init__(self, args, repo):
        self.args = args
        self.repo = repo
        self.build = os.path.abspath(args.build)
        self.work = os.path.abspath(args.work)
        self.quick = args.quick
        self.data_dir = os.path.join(repo, "..", "shared", "data")
        self.bench_dir = os.path.join(repo, "..", "shared", "bench")
        self.tf = os.path.join(self.bench_dir, "bluntfin_density.json")
        self.start = time.monotonic()
        self.budget = args.budget
        self.results = {"errors": [], "notes": [], "mode": "quick" if args.quick else "full"}
        self.vtk = os.path.join(repo, "bench", "vtk_tasks.py")
        self.env = dict(os.environ)
        self.env.update(MPI_ENV)
        self.env["HDF5_PLUGIN_PATH"] = os.path.join(self.build, "hdf5-plugins")

    def tool(self, name):
        return os.path.join(self.build, name)

    def path(self, *parts):
        p = os.path.join(self.work, *parts)
        os.makedirs(os.path.dirname(p), exist_ok=True)
        return p

    def elapsed(self):
        return time.monotonic() - self.start

    def remaining(self):
        return self.budget - self.elapsed()

    def stage_left(self):
        """Seconds until the running stage's share of the budget is used (shares are cumulative, so
        time a stage leaves over goes to the next ones)."""
        return getattr(self, "stage_deadline", self.budget) - self.elapsed()

    def log(self, msg):
        print("[bench %6.0fs] %s" % (self.elapsed(), msg), flush=True)

    def note(self, msg):
        self.log("note: " + msg)
        self.results["notes"].append("[%s] %s" % (getattr(self, "stage", "setup"), msg))

    def error(self, step, msg):
        self.log("ERROR in %s: %s" % (step, msg))
        self.results["errors"].append({"step": step, "error": msg, "stage": getattr(self, "stage", "setup")})

    def save(self):
        with open(os.path.join(self.work, "results.json"), "w") as f:
            json.dump(self.results, f, indent=1)


def run(cmd, ctx, timeout=None, cwd=None, env=None):
    """Run cmd (a list) in its own process group; return (wall seconds, stdout). Raise StepError."""
    e = dict(ctx.env)
    if env:
        e.update(env)
    if timeout is None:
        timeout = max(30.0, ctx.remaining() + 60)
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=cwd, env=e,
                            text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # our own group only
        proc.communicate()
        raise StepError("timed out after %.0f s: %s" % (timeout, " ".join(cmd)))
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        tail = (err or out or "").strip().splitlines()[-6:]
        raise StepError("exit %d: %s\n    %s" % (proc.returncode, " ".join(cmd), "\n    ".join(tail)))
    return wall, out


TIME_FORMAT = "%e %M %U %S"


def parse_time_v(path):
    """Wall seconds, peak RSS (MB) and CPU seconds from a `/usr/bin/time -f TIME_FORMAT` file."""
    with open(path) as f:
        lines = [l for l in f.read().splitlines() if l.strip()]
    wall, kb, user, system = lines[-1].split()[-4:]
    return float(wall), float(kb) / 1024.0, float(user) + float(system)


def timed(cmd, ctx, tag, timeout=None, cwd=None, env=None):
    """Run under /usr/bin/time: (wall, peak RSS MB of the largest process, stdout)."""
    tfile = ctx.path("time", tag + ".txt")
    wall, out = run(["/usr/bin/time", "-f", TIME_FORMAT, "-o", tfile] + cmd, ctx, timeout, cwd, env)
    _, rss, _ = parse_time_v(tfile)
    return wall, rss, out


def mpi(ctx, np_, prog, args, tag, timeout=None, cwd=None):
    """mpirun -np N with every rank under /usr/bin/time: (wall, {rank: peak RSS MB}, stdout).

    The ranks' CPU seconds go to ctx.last_cpu ({rank: seconds}) for the scaling model."""
    rss_dir = ctx.path("rss", tag)
    os.makedirs(rss_dir, exist_ok=True)
    for f in os.listdir(rss_dir):
        os.remove(os.path.join(rss_dir, f))
    wrapper = ('exec /usr/bin/time -f "' + TIME_FORMAT + '" -o "' + rss_dir + '/rank.$OMPI_COMM_WORLD_RANK" "$@"')
    cmd = ["mpirun", "--oversubscribe", "-np", str(np_), "sh", "-c", wrapper, "sh", prog] + args
    wall, out = run(cmd, ctx, timeout, cwd)
    ranks, cpu = {}, {}
    for f in os.listdir(rss_dir):
        _, ranks[int(f.split(".")[1])], cpu[int(f.split(".")[1])] = parse_time_v(os.path.join(rss_dir, f))
    ctx.last_cpu = cpu
    return wall, ranks, out


def runnable_elsewhere(samples=8, interval=0.025):
    """Other users' runnable threads right now: the mean of /proc/stat's procs_running over a few samples,
    less this sampling thread. Recorded before each scaling run as the machine's external CPU load."""
    vals = []
    for _ in range(samples):
        try:
            with open("/proc/stat") as f:
                for line in f:
                    if line.startswith("procs_running"):
                        vals.append(int(line.split()[1]) - 1)
        except OSError:
            return None
        time.sleep(interval)
    return max(0.0, sum(vals) / len(vals)) if vals else None


def last_json(text):
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line)
    raise StepError("no JSON result in output: " + text[-300:])


def vtk(ctx, args, tag, timeout=None, xvfb=False, cwd=None):
    """Run one bench/vtk_tasks.py task cold: (wall, peak RSS MB, its JSON)."""
    cmd = ["/usr/bin/python3", ctx.vtk] + args
    if xvfb:
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24"] + cmd
    wall, rss, out = timed(cmd, ctx, tag, timeout, cwd)
    return wall, rss, last_json(out)


def summary(values):
    """Median, min, max, count of a list of numbers (None when empty)."""
    vals = [v for v in values if v is not None]
    if not vals:
        return None
    return {"median": statistics.median(vals), "min": min(vals), "max": max(vals), "n": len(vals)}


def load_json(path):
    with open(path) as f:
        return json.load(f)


def fmt(x, digits=3):
    if x is None:
        return "–"
    if isinstance(x, dict):
        return "%s (%s–%s)" % (fmt(x["median"], digits), fmt(x["min"], digits), fmt(x["max"], digits))
    if isinstance(x, int):
        return "{:,}".format(x)
    if x == 0:
        return "0"
    if abs(x) >= 100:
        return "%.0f" % x
    return ("%%.%dg" % digits) % x


def ratio(a, b):
    """a / b from two summaries or numbers (medians); None when either is missing."""
    a = a["median"] if isinstance(a, dict) else a
    b = b["median"] if isinstance(b, dict) else b
    if a is None or b is None or b == 0:
        return None
    return a / b


def eprint(*a):
    print(*a, file=sys.stderr, flush=True)
