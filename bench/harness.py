"""bench/run: metacell against VTK 9.1 in one run; writes bench/RESULTS.md and bench/plots/*.png.

Stages (each failure is recorded in RESULTS.md and the next stage still runs):
  ingest   B0, B1, LOX (, B2; B3 once, cached) ingest time + peak RSS beside VTK reading the VTU written by VTK
  iso      quantile isosurfaces (cold and warm), metacell-query -np 2 vs vtkContour3DLinearGrid; 1 vs 2 workers
  render   512x512 views, metacell-render -np 2 vs VTK's three mappers, errors against --reference
  errtime  error against run time (render knobs, synthetic sphere refinement)
  scaling  trace-driven simulation of self-scheduling for 4..1024 workers
"""
import argparse
import os
import platform
import sys
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import errtime_bench  # noqa: E402
import ingest_bench  # noqa: E402
import iso_bench  # noqa: E402
import render_bench  # noqa: E402
import report  # noqa: E402
import scaling_report  # noqa: E402
from util import Context, run  # noqa: E402

STAGES = ["ingest", "iso", "render", "errtime", "scaling"]
# Shares of the budget (cumulative deadlines: what a stage leaves over goes to the next). Measured on this
# machine (Dec 2026): ingest B0-B2 + LOX ~100 s, B3 once ~160 s (cached after); iso ~300-400 s; render with
# six views on four meshes and VTK's mappers the most; errtime ~300 s; the simulation a few seconds.
SHARE = {"ingest": 0.20, "iso": 0.28, "render": 0.32, "errtime": 0.18, "scaling": 0.02}
STEP_PREFIXES = {"ingest": ("ingest", "verify"), "iso": ("isosurface",), "render": ("render", "reference",
                 "metacell-render", "VTK"), "errtime": ("error-vs-time", "sphere"), "scaling": ("scaling",)}


def STAGE_STEPS_OF(only):
    """Error-step prefixes of the stages being re-run (their old errors are dropped)."""
    return [p for s in only.split(",") for p in STEP_PREFIXES.get(s, ())]


def parse():
    p = argparse.ArgumentParser(prog="bench/run", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="B0 and B1 only, fewer views and runs (< 5 min)")
    p.add_argument("--build", default=None, help="build folder with metacell, metacell-query, metacell-render "
                   "and hdf5-plugins (default: <repo>/build)")
    p.add_argument("--work", default="/tmp/metacell-bench", help="data and run files (outside the repo)")
    p.add_argument("--repeats", type=int, default=None, help="runs per figure (default 2 quick, 3 full)")
    p.add_argument("--budget", type=float, default=None,
                   help="seconds; stages skip work predicted not to fit (default 270 quick, 1680 full)")
    p.add_argument("--only", default=None, help="comma-separated stages to run (%s); the other stages' "
                   "results of the last run in --work are kept" % ",".join(STAGES))
    p.add_argument("--results", default=os.path.join(HERE, "RESULTS.md"), help="report file to write")
    p.add_argument("--report-only", action="store_true", help="rewrite RESULTS.md and plots from the work "
                   "folder's results.json without running anything")
    return p.parse_args()


def configure(ctx):
    a = ctx.args
    ctx.repeats = a.repeats or (2 if ctx.quick else 3)
    # The scaling runs are short (~1 s) and their merge phase varies by +-40 % from run to run, so the
    # simulation's check takes the median of more of them than the other figures do.
    ctx.scaling_repeats = 2 if ctx.quick else max(5, ctx.repeats)
    if ctx.quick:
        ctx.datasets = ["B0", "B1", "LOX"]
        ctx.memory_datasets = []  # B3: the full mode only
        ctx.iso_datasets = ["LOX", "B1"]
        ctx.scaling_dataset = "B1"
        ctx.render_datasets = ["B0", "LOX"]
        ctx.render_views = {"B0": 1, "LOX": 1}
        ctx.reference_views = {"B0": 1, "LOX": 1}
        ctx.zsweep_views = {}  # ~20 s a frame: the full mode only
        ctx.render_size = 128
        ctx.render_extra = []  # the renderer's default tiles (about 64 px) cost little since its face cache
        ctx.iso_reserve = 0.0
        ctx.render_reserve = 10.0
        ctx.reserve = 20.0
    else:
        ctx.datasets = ["B0", "B1", "B2", "LOX"]
        ctx.memory_datasets = ["B3"]  # ingest, one all-five query and one view for the memory plot
        ctx.iso_datasets = ["LOX", "B2"]
        ctx.scaling_dataset = "B2"
        ctx.render_datasets = ["B0", "LOX", "B1", "B2"]
        ctx.render_views = {"B0": 6, "LOX": 6, "B1": 6, "B2": 6}
        # The exact reference is slow (~11 s a view on B0, ~linear in the tets): every view on B0, view 0
        # on LOX, B1 and B2 (skipped with a note when B0's rate predicts it does not fit).
        ctx.reference_views = {"B0": 6, "LOX": 1, "B1": 1, "B2": 1}
        ctx.zsweep_views = {"B0": 2, "B1": 1}  # ~15 s a frame on B0: the first and one steady frame
        ctx.render_size = 512
        ctx.render_extra = []
        ctx.iso_reserve = 90.0  # B3's all-five memory run after B2
        ctx.render_reserve = 60.0  # kept for the datasets after the current one (B2, B3's one view)
        ctx.reserve = 120.0


def machine(ctx):
    info = {"host": platform.node(), "cpus": os.cpu_count(), "python": platform.python_version()}
    try:
        with open("/proc/loadavg") as f:
            info["loadavg_start"] = f.read().split()[:3]
    except OSError:
        pass
    try:
        import vtkmodules.vtkCommonCore as cc
        info["vtk"] = cc.vtkVersion.GetVTKVersion()
        info["vtk_smp"] = "%s, %d threads" % (cc.vtkSMPTools.GetBackend(), cc.vtkSMPTools.GetEstimatedNumberOfThreads())
    except Exception as e:  # VTK missing: every VTK step will say so too
        info["vtk"] = "unavailable: %s" % e
    try:
        _, out = run(["git", "-C", ctx.repo, "log", "-1", "--format=%h %cI"], ctx, timeout=10)
        info["commit"] = out.strip()
    except Exception:
        pass
    try:
        _, out = run(["mpirun", "--version"], ctx, timeout=10)
        info["mpi"] = out.strip().splitlines()[0]
    except Exception:
        pass
    return info


def check_tools(ctx):
    missing = [t for t in ("metacell", "metacell-query", "metacell-render") if not os.path.exists(ctx.tool(t))]
    for t in missing:
        ctx.error("setup", "%s not found in %s (build it first, or pass --build DIR)" % (t, ctx.build))
    return not missing


def stages_run(ctx, stages):
    if not check_tools(ctx):
        return
    table = {"ingest": ingest_bench.bench, "iso": iso_bench.bench, "render": render_bench.bench,
             "errtime": errtime_bench.bench, "scaling": scaling_report.bench}
    done = 0.0
    for s in stages:
        done += SHARE[s] / sum(SHARE[x] for x in stages)
        ctx.stage = s
        ctx.stage_deadline = done * ctx.budget
        ctx.stage_start = ctx.elapsed()
        ctx.log("stage %s (until %.0f s)" % (s, ctx.stage_deadline))
        try:
            table[s](ctx)
        except Exception as e:
            ctx.error("stage " + s, "%s\n%s" % (e, traceback.format_exc(limit=4)))
        ctx.save()


def main():
    args = parse()
    repo = os.path.dirname(HERE)
    if args.build is None:
        args.build = os.path.join(repo, "build")
    if args.budget is None:
        args.budget = 270.0 if args.quick else 1680.0
    ctx = Context(args, repo)
    os.makedirs(ctx.work, exist_ok=True)
    if args.report_only:
        ctx.results = report.load(ctx)
        report.write(ctx)
        return 0
    configure(ctx)
    partial = bool(args.only and os.path.exists(os.path.join(ctx.work, "results.json")))
    if partial:
        # Re-run some stages: keep the other stages' results, errors and notes from the last run.
        stages = args.only.split(",")
        ctx.results = report.load(ctx)
        ctx.results["errors"] = [e for e in ctx.results.get("errors", [])
                                 if e.get("stage") not in stages
                                 and not any(e["step"].startswith(p) for p in STAGE_STEPS_OF(args.only))]
        ctx.results["notes"] = [n for n in ctx.results.get("notes", [])
                                if not any(n.startswith("[%s]" % s) for s in stages)
                                and not any(n.startswith(p) for p in STAGE_STEPS_OF(args.only))]
        rerun = {"stages": args.only, "started": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                 "budget": ctx.budget}
        ctx.results.setdefault("reruns", []).append(rerun)
        configure(ctx)
        ctx.results["repeats"] = ctx.repeats
        stages_run(ctx, stages)
        rerun["seconds"] = ctx.elapsed()
        ctx.save()
        report.write(ctx)
        ctx.log("done in %.0f s: %s" % (ctx.elapsed(), args.results))
        return 0
    ctx.results["machine"] = machine(ctx)
    ctx.results["started"] = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    ctx.results["build"] = ctx.build
    ctx.results["repeats"] = ctx.repeats
    ctx.results["budget"] = ctx.budget
    stages_run(ctx, args.only.split(",") if args.only else STAGES)
    ctx.results["seconds"] = ctx.elapsed()
    try:
        with open("/proc/loadavg") as f:
            ctx.results["machine"]["loadavg_end"] = f.read().split()[:3]
    except OSError:
        pass
    ctx.save()
    report.write(ctx)
    ctx.log("done in %.0f s: %s" % (ctx.elapsed(), args.results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
