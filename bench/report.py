"""RESULTS.md and bench/plots/*.png from the collected results (also usable alone: --report-only)."""
import json
import os
import traceback

from util import fmt, ratio

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(ctx):
    with open(os.path.join(ctx.work, "results.json")) as f:
        return json.load(f)


def med(s):
    return s["median"] if isinstance(s, dict) else s


def yerr(summaries):
    lo = [s["median"] - s["min"] if s else 0 for s in summaries]
    hi = [s["max"] - s["median"] if s else 0 for s in summaries]
    return [lo, hi]


def rx(a, b):
    """'×N' for a ratio a/b (how many times b is faster than a when a is VTK's time)."""
    r = ratio(a, b)
    return "–" if r is None else "%.2f×" % r


class Doc:
    def __init__(self):
        self.lines = []

    def __call__(self, *lines):
        self.lines.extend(lines)

    def table(self, head, rows):
        self.lines.append("| " + " | ".join(head) + " |")
        self.lines.append("|" + "---|" * len(head))
        for r in rows:
            self.lines.append("| " + " | ".join(str(c) for c in r) + " |")
        self.lines.append("")


class Plots:
    def __init__(self, ctx, folder):
        self.folder = folder
        self.made = []
        os.makedirs(folder, exist_ok=True)
        for f in os.listdir(folder):
            if f.endswith(".png"):
                os.remove(os.path.join(folder, f))

    def save(self, fig, name):
        fig.tight_layout()
        fig.savefig(os.path.join(self.folder, name), dpi=90)
        plt.close(fig)
        self.made.append(name)
        return "![%s](plots/%s)" % (name[:-4], name)


def header(d, r):
    m = r.get("machine", {})
    d("# Benchmark results: metacell against VTK 9.1", "",
      "Written by `bench/run%s` (bench/README.md) on %s; %d run(s) per figure, the figure is the median "
      "with min–max in brackets; ratios are VTK's median over metacell's (above 1: metacell faster)."
      % (" --quick" if r.get("mode") == "quick" else "", r.get("started", "?"), r.get("repeats", 0)), "",
      "- Machine: %s, %s CPUs; load average %s at the start, %s at the end. **The machine is shared with other "
      "engineers' builds, so the timings are noisy** (a loaded core makes any single figure slower, and the "
      "1- and 2-worker runs share two cores with the host rank and with everybody else)."
      % (m.get("host"), m.get("cpus"), "/".join(m.get("loadavg_start", [])), "/".join(m.get("loadavg_end", []))),
      "- Build: `%s`, commit %s; %s; VTK %s (vtkSMPTools: %s), Python %s."
      % (r.get("build"), m.get("commit", "?"), m.get("mpi", "?"), m.get("vtk"), m.get("vtk_smp", "?"), m.get("python")),
      "- Run time %.0f s (budget %.0f s). Cold means process start to file written, measured around the whole "
      "`mpirun` or `python3` process; the data are in the page cache in both cases (no cache dropping on a "
      "shared machine)." % (r.get("seconds", 0), r.get("budget", 0)), "")
    for q in r.get("reruns", []):
        d("- Stages `%s` were re-run on their own with `--only` at %s (%.0f s, budget %.0f s); the other stages' "
          "figures are from the run above." % (q["stages"], q["started"], q.get("seconds", 0), q["budget"]))
    if r.get("reruns"):
        d("")
    if r.get("errors"):
        d("## Failed steps", "", "Each failed step is listed; the harness went on with the next one.", "")
        for e in r["errors"]:
            d("- **%s**: `%s`" % (e["step"], e["error"].replace("\n", " ⏎ ")[:600]))
        d("")
    if r.get("notes"):
        d("## Notes", "")
        for n in r["notes"]:
            d("- " + n)
        d("")


def summary_section(d, r):
    """The issues' targets beside this run's figures (medians)."""
    rows = []
    ing = r.get("ingest", {}).get("B2") or r.get("ingest", {}).get("B1")
    if ing and ing.get("vtk_read_seconds"):
        n = "B2" if r.get("ingest", {}).get("B2") else "B1"
        rows.append(["ingest %s ≤ 6× VTK's read of the VTU (issue 4)" % n,
                     "%.1f×" % ratio(ing["wall"], ing["vtk_read_seconds"])])
        rows.append(["ingest %s peak RSS ≤ 256 + 64 MB with --memory 256 (issue 4)" % n,
                     "%.0f MB (%s)" % (med(ing["rss_mb"]), " ".join(r.get("ingest_options") or []) or "no --memory")])
    for name, s in sorted(r.get("iso", {}).items()):
        if s.get("metacell_per_iso") and s.get("vtk_per_iso"):
            rs = [ratio(b["wall"], a["wall"]) for a, b in zip(s["metacell_per_iso"], s["vtk_per_iso"])]
            rows.append(["%s isosurface per isovalue ≥ 10× VTK, cold (issue 5)" % name,
                         "%.2f×–%.2f× (VTK / metacell)" % (min(rs), max(rs))])
        if s.get("metacell_all") and s.get("vtk_all"):
            rows.append(["%s all five isovalues in one run ≥ 10× VTK (issue 5)" % name,
                         "%.2f×" % ratio(s["vtk_all"]["wall"], s["metacell_all"]["wall"])])
            rows.append(["%s worker peak RSS ≤ 64 MB + one meta-cell (issue 5)" % name,
                         "%.0f MB" % med(s["metacell_all"]["worker_rss_mb"])])
    b0 = r.get("render", {}).get("B0", {})
    z = b0.get("vtk", {}).get("zsweep")
    if b0.get("metacell") and z:
        zf = z["frames"]["steady"]["median"] if z["frames"].get("steady") else z["frames"]["first"]
        rows.append(["B0 render ≥ 50× faster than VTK's ZSweep (issue 6)",
                     "%.2f× (VTK ZSweep frame / metacell cold per frame)" % (zf / b0["metacell"]["per_frame"]["median"])])
    if b0.get("metacell"):
        rows.append(["B0 render RMSE vs --reference ≤ 0.5/255, max ≤ 4/255 (issue 6)",
                     "%s / %s" % (fmt(b0["metacell"]["error"]["rmse_255"]["median"]), fmt(b0["metacell"]["error"]["max_abs_255"]))])
    b2 = r.get("render", {}).get("B2", {})
    rows.append(["B2 render cold ≤ 1/3 of VTK's best steady frame; worker RSS ≤ 256 MB (issue 6)",
                 "measured" if b2.get("metacell") else "not measured in this run (see Notes)"])
    sim = r.get("scaling_sim", {})
    for q in sim.get("checks", []):
        rows.append(["simulation reproduces %d worker(s), %s, within 15 %% (issue 7)" % (q["workers"], q["schedule"]),
                     "total %+.0f %%, job phase %s" % (100 * q["error"], "%+.0f %%" % (100 * q["jobs_error"])
                                                      if "jobs_error" in q else "–")])
    if rows:
        d("## Targets against this run", "")
        d.table(["target", "this run"], rows)


def data_section(d, r):
    ds = r.get("datasets", {})
    ing = r.get("ingest", {})
    rows = []
    for name in sorted(ds):
        i = ds[name]
        rep = ing.get(name, {}).get("report", {})
        rows.append([name, fmt(i.get("cells")), fmt(i.get("points")), fmt(rep.get("duplication_ratio")),
                     fmt(rep.get("metacells")), fmt((ing.get(name, {}).get("container_bytes") or 0) / 1e6),
                     fmt((i.get("vtu_bytes") or 0) / 1e6),
                     "%.4g–%.4g" % tuple(i["range"]) if "range" in i else "–",
                     ", ".join("%.4g" % q for q in i.get("quantiles", []))])
    if rows:
        d("## Data", "",
          "B0 = Blunt Fin (../shared/data, field Density), B1/B2 = `metacell ingest --refine 1/2`. NAME.vtu is "
          "written by VTK 9.1 (vtkXMLUnstructuredGridWriter, appended, raw, uncompressed, UInt64 header) from "
          "the container read with vtkHDFReader, the meta-cells' duplicated vertices welded back by "
          "GlobalPointId, so VTK sees the same tets and distinct points.", "")
        d.table(["data", "tets", "points", "vertex duplication", "meta-cells", "container MB", "VTU MB",
                 "Density range", "10/30/50/70/90 % quantiles"], rows)


def ingest_section(d, r, p):
    ing = r.get("ingest", {})
    if not ing:
        return
    d("## Ingest", "",
      "`metacell ingest` from the Plot3D files (%s) vs VTK just reading the same mesh from the VTU "
      "(vtkXMLUnstructuredGridReader; the in-reader time and the whole process). Target (issue 4): B2 ingest "
      "≤ 6× VTK's read of B2.vtu, peak RSS ≤ 256 + 64 MB with `--memory 256`."
      % (" ".join(r.get("ingest_options") or []) or "no --memory option in this build"), "")
    rows = []
    for name in sorted(ing):
        i = ing[name]
        if "wall" not in i:
            continue
        rows.append([name, fmt(i["wall"]), fmt(i["rss_mb"]), fmt(i.get("vtk_read_seconds")),
                     fmt(i.get("vtk_read_wall")), fmt(i.get("vtk_rss_mb")),
                     "%.2f" % ratio(i["wall"], i["vtk_read_seconds"]) if i.get("vtk_read_seconds") else "–",
                     i.get("verify", "–")])
    d.table(["data", "ingest s", "ingest peak RSS MB", "VTK read s", "VTK process s", "VTK peak RSS MB",
             "ingest / VTK read", "verify"], rows)
    names = [n for n in sorted(ing) if "wall" in ing[n] and ing[n].get("vtk_read_seconds")]
    if names:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        x = range(len(names))
        a = [ing[n]["wall"] for n in names]
        b = [ing[n]["vtk_read_seconds"] for n in names]
        ax.bar([i - 0.2 for i in x], [s["median"] for s in a], 0.4, yerr=yerr(a), label="metacell ingest")
        ax.bar([i + 0.2 for i in x], [s["median"] for s in b], 0.4, yerr=yerr(b), label="VTK read VTU")
        for i, n in enumerate(names):
            ax.text(i, max(a[i]["max"], b[i]["max"]), "%.1f×" % ratio(a[i], b[i]), ha="center", va="bottom")
        ax.set_xticks(list(x))
        ax.set_xticklabels(names)
        ax.set_yscale("log")
        ax.set_ylabel("seconds (median, min–max)")
        ax.set_title("Ingest vs VTK reading the VTU (label: ingest / read)")
        ax.legend()
        d(p.save(fig, "ingest.png"), "")


def iso_section(d, r, p):
    iso = r.get("iso", {})
    for name in sorted(iso):
        s = iso[name]
        if "metacell_per_iso" not in s and "vtk_per_iso" not in s:
            continue
        d("## Isosurfaces on %s" % name, "",
          "`mpirun -np 2 metacell-query` (1 worker + host), cold, one process per isovalue and one for all five, "
          "vs VTK 9.1 reading %s.vtu, vtkContour3DLinearGrid (MergePoints on, vtkSMPTools threads) and writing "
          "binary PLY, also one process per isovalue and one for all. Target (issue 5): ≥ 10× per isovalue and "
          "for all five; worker peak RSS ≤ 64 MB + one meta-cell. VTK's vtkContour3DLinearGrid keeps the "
          "degenerate triangles metacell drops, so its counts can be a little higher." % name, "")
        mc = {round(e["iso"], 6): e for e in s.get("metacell_per_iso", [])}
        vt = {round(e["iso"], 6): e for e in s.get("vtk_per_iso", [])}
        rows = []
        for v in s.get("isovalues", []):
            a, b = mc.get(round(v, 6)), vt.get(round(v, 6))
            rows.append(["%.4g" % v, fmt(a["wall"]) if a else "–", fmt(b["wall"]) if b else "–",
                         rx(b["wall"], a["wall"]) if a and b else "–",
                         fmt(a["triangles"]) if a else "–", fmt(b["triangles"]) if b else "–",
                         fmt(a["worker_rss_mb"]) if a else "–", fmt(b["rss_mb"]) if b else "–",
                         "%d / %d" % (a["metacells_active"], a["metacells_total"]) if a else "–",
                         fmt(a["compressed_bytes_read"] / 1e6) if a else "–",
                         fmt(b["read_seconds"]) if b else "–", fmt(b["contour_seconds"]) if b else "–"])
        A, B = s.get("metacell_all"), s.get("vtk_all")
        if A or B:
            rows.append(["all five", fmt(A["wall"]) if A else "–", fmt(B["wall"]) if B else "–",
                         rx(B["wall"], A["wall"]) if A and B else "–",
                         fmt(sum(A["triangles"])) if A else "–", fmt(sum(B["triangles"])) if B else "–",
                         fmt(A["worker_rss_mb"]) if A else "–", fmt(B["rss_mb"]) if B else "–", "", "", "",
                         fmt(B["contour_seconds"]) if B else "–"])
        d.table(["iso", "metacell s", "VTK s", "VTK / metacell", "triangles metacell", "triangles VTK",
                 "worker RSS MB", "VTK RSS MB", "active meta-cells", "compressed MB read", "VTK read s",
                 "VTK contour s"], rows)
        if A:
            st = A["stats"]
            rate = A["tets_scanned"] / A["worker_extract"] if A.get("worker_extract") else None
            busy_rate = A["tets_scanned"] / A["worker_busy"] if A.get("worker_busy") else None
            seq = s.get("vtk_sequential", {})
            d("All five in one run, metacell phases (s): " + ", ".join(
                "%s %.3f" % (k, v) for k, v in sorted(st["seconds"].items())) + ".", "",
              "Tets scanned per second per worker: %s while marching (extract phase), %s over the worker's busy "
              "time (read + decompress + march + piece writing); VTK's sequential vtkContour3DLinearGrid: %s "
              "(ratio %s / %s)." % (fmt(rate), fmt(busy_rate), fmt(seq.get("tets_per_second")),
                                   "%.2f" % (rate / seq["tets_per_second"]) if rate and seq.get("tets_per_second") else "–",
                                   "%.2f" % (busy_rate / seq["tets_per_second"]) if busy_rate and seq.get("tets_per_second") else "–"),
              "")
        if mc and vt:
            vals = [v for v in s["isovalues"] if round(v, 6) in mc and round(v, 6) in vt]
            fig, ax = plt.subplots(figsize=(7, 3.5))
            a = [mc[round(v, 6)]["wall"] for v in vals]
            b = [vt[round(v, 6)]["wall"] for v in vals]
            labels = ["%.3g" % v for v in vals]
            if A and B:
                a.append(A["wall"])
                b.append(B["wall"])
                labels.append("all five")
            x = range(len(a))
            ax.bar([i - 0.2 for i in x], [q["median"] for q in a], 0.4, yerr=yerr(a), label="metacell-query -np 2")
            ax.bar([i + 0.2 for i in x], [q["median"] for q in b], 0.4, yerr=yerr(b), label="VTK read+contour+PLY")
            for i in x:
                ax.text(i, max(a[i]["max"], b[i]["max"]), "%.1f×" % ratio(b[i], a[i]), ha="center", va="bottom")
            ax.set_xticks(list(x))
            ax.set_xticklabels(labels)
            ax.set_xlabel("isovalue (Density)")
            ax.set_ylabel("cold seconds")
            ax.set_title("%s isosurfaces, cold (label: VTK / metacell)" % name)
            ax.legend(fontsize=8)
            d(p.save(fig, "iso_%s.png" % name), "")
        if s.get("scaling"):
            d("### Measured scaling on this machine (%s, all five isovalues)" % name, "",
              "Workers = ranks − 1 (the host takes no jobs). Two cores for host + workers: the 2-worker runs are "
              "oversubscribed, so their speed-up is bounded by the cores, not by the scheme. The speed-up is "
              "the 1-worker total over the N-worker total for the same active cells (weighted by active cells "
              "as the paper does: every run does the same work).", "")
            base = next((q for q in s["scaling"] if q["workers"] == 1 and q["schedule"] == "dynamic"), None)
            rows = []
            for q in s["scaling"]:
                rows.append([q["workers"], q["schedule"], q["io"], fmt(q["wall"]), fmt(q["total"]),
                             "%.2f" % ratio(base["total"], q["total"]) if base else "–",
                             " / ".join(str(j) for j in q["jobs_per_worker"]),
                             " / ".join("%.2f" % b for b in q["busy_per_worker"]), fmt(q.get("worker_rss_mb"))])
            d.table(["workers", "schedule", "I/O", "cold s", "in-program total s", "speed-up", "jobs per worker",
                     "busy s per worker", "worker RSS MB"], rows)


def render_section(d, r, p):
    ren = r.get("render", {})
    if not ren:
        return
    d("## Volume rendering", "",
      "%d×%d%s, the camera and transfer function of ../shared/bench (views 60° apart in azimuth), black "
      "background. metacell: `mpirun -np 2 metacell-render --views K` cold (process start to the last PNG), "
      "per frame = cold / K. VTK 9.1 under Xvfb (Mesa): vtkUnstructuredGridVolumeRayCastMapper (default "
      "integrator), vtkProjectedTetrahedraMapper, vtkUnstructuredGridVolumeZSweepMapper; image sample distance "
      "1; first frame (VTK builds its structures there) and the median steady frame after it. Errors: RMSE "
      "(mean of the channels, in 1/255) and max abs error against `metacell-render --reference` at the same "
      "size, metacell from its float image, VTK from its 8-bit PNG (so VTK carries up to 0.5/255 quantisation). "
      "Targets (issue 6): cold ≤ 1/3 of VTK's best steady frame on B2, ≥ 50× VTK's ZSweep on B0, worker RSS ≤ "
      "256 MB on B2." % ((r.get("render", {}).get("B0", {}).get("size") or 512,) * 2 + (
          " (quick mode: `--tiles 4x4`; the default 16×16 tiles cost about a minute a frame on B0 here)"
          if r.get("mode") == "quick" else "",)), "")
    rows = []
    plot = []
    for name in sorted(ren):
        s = ren[name]
        if "reference" in s:
            ref = s["reference"]
            rows.append([name, "reference (one process per view)", ref.get("views", ""), fmt(ref["wall"]),
                         fmt(ref["per_frame"]), "", "", fmt(ref["rss_mb"]), "0", "0", ""])
        m = s.get("metacell")
        best_vtk = None
        for mapper, v in s.get("vtk", {}).items():
            f = v["frames"]
            steady = f["steady"]["median"] if f.get("steady") else f["first"]
            if best_vtk is None or steady < best_vtk:
                best_vtk = steady
        if m:
            rows.append([name, "metacell-render -np 2", m["views"], fmt(m["wall"]), fmt(m["per_frame"]), "", "",
                         fmt(m["worker_rss_mb"]), fmt(m["error"]["rmse_255"]), fmt(m["error"]["max_abs_255"]),
                         "best VTK steady frame / metacell cold: %s" % ("%.3g" % (best_vtk / m["wall"]["median"])
                                                                         if best_vtk else "–")])
            plot.append((name, "metacell (per frame)", m["per_frame"]))
        for mapper, v in sorted(s.get("vtk", {}).items()):
            f = v["frames"]
            steady = f["steady"]["median"] if f.get("steady") else None
            per = steady if steady is not None else f["first"]
            rows.append([name, "VTK " + mapper, v["views"], fmt(v["wall"]), fmt(v["wall"] / v["views"]), fmt(f["first"]),
                         fmt(f.get("steady")), fmt(v["rss_mb"]), fmt(v["error"]["rmse_255"]),
                         fmt(v["error"]["max_abs_255"]),
                         "VTK frame / metacell frame: %s" % ("%.3g" % (per / m["per_frame"]["median"]) if m else "–")])
            plot.append((name, "VTK " + mapper + (" (steady)" if steady is not None else " (first)"),
                         f.get("steady") or f["first"]))
    d.table(["data", "renderer", "views", "cold s", "cold s / view", "first frame s", "steady frame s",
             "peak RSS MB (worker)", "RMSE /255", "max abs /255", "ratio"], rows)
    if plot:
        fig, ax = plt.subplots(figsize=(8, 4))
        labels = sorted({q[1] for q in plot})
        names = sorted({q[0] for q in plot})
        w = 0.8 / len(labels)
        for j, lab in enumerate(labels):
            xs, ys, es = [], [], []
            for i, n in enumerate(names):
                for q in plot:
                    if q[0] == n and q[1] == lab:
                        s = q[2] if isinstance(q[2], dict) else {"median": q[2], "min": q[2], "max": q[2]}
                        xs.append(i - 0.4 + w * (j + 0.5))
                        ys.append(s["median"])
                        es.append(s)
            ax.bar(xs, ys, w, yerr=yerr(es), label=lab)
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names)
        ax.set_yscale("log")
        ax.set_ylabel("seconds per frame")
        ax.set_title("Volume rendering (metacell: cold / views)")
        ax.legend(fontsize=7)
        d(p.save(fig, "render_times.png"), "")
    for name in sorted(ren):
        if ren[name].get("scaling"):
            sc = ren[name]["scaling"]
            d("Render, 1 vs 2 workers on %s (one view; the renderer has a single, dynamic tile schedule):" % name, "")
            d.table(["workers", "cold s", "speed-up", "tiles per worker", "busy s per worker"],
                    [[q["workers"], fmt(q["wall"]), "%.2f" % ratio(sc[0]["wall"], q["wall"]),
                      " / ".join(str(t) for t in q["tiles_per_worker"]),
                      " / ".join("%.2f" % b for b in q["busy_per_worker"])] for q in sc])


def errtime_section(d, r, p):
    et = r.get("errtime", {})
    rr = et.get("render")
    if rr and (rr.get("metacell") or rr.get("vtk")):
        d("## Error against run time: volume rendering (B0, view 0)", "",
          "Each point: cold seconds (median) of one view and the RMSE against `--reference` at the same image "
          "size. metacell knobs (only those `metacell-render --help` offers): image size, `--tiles`, "
          "`--opacity-cutoff` (early termination), `--tet-clip`; the integration kernel has no switch in this "
          "build (it is always the exact one), so no kernel curve. Other knobs are varied around %d², "
          "4×4 tiles, cutoff 0.999 (every tile projects all tets of the meta-cells it overlaps, so the tile "
          "count sets the cost); the renderer's defaults are 512×512, 16×16 tiles, cutoff 0.999 (the star). VTK points: its mappers "
          "and the ray caster's integrators at %d² (cold process time incl. reading the VTU)."
          % ((rr.get("base", {}).get("size", 256),) * 2), "")
        if rr.get("metacell") and all(q["rmse_255"] == 0 for q in rr["metacell"]):
            d("Every metacell point matches the reference exactly (RMSE 0 in the float images): none of the "
              "knobs this build exposes is an approximation, so they trade nothing but time here; the plot "
              "draws RMSE 0 at 1e-4.", "")
        rows = []
        for q in rr.get("metacell", []):
            o = q["options"]
            rows.append(["metacell", q["knob"], "%d², tiles %s, cutoff %g%s" % (o["size"], o["tiles"], o["cutoff"],
                                                                                  ", tet-clip" if o.get("tet_clip") else ""),
                         fmt(q["wall"]), fmt(q.get("render_seconds")), fmt(q["rmse_255"]), fmt(q["max_abs_255"])])
        for q in rr.get("vtk", []):
            rows.append(["VTK", q["mapper"], "%d², integrator %s" % (q["size"], q["integrator"] or "default"),
                         fmt(q["wall"]), fmt(q["frame"]), fmt(q["rmse_255"]), fmt(q["max_abs_255"])])
        d.table(["tool", "knob", "setting", "cold s", "render s (in-program / frame)", "RMSE /255", "max abs /255"], rows)
        fig, ax = plt.subplots(figsize=(7, 4.5))
        knobs = sorted({q["knob"] for q in rr.get("metacell", [])})
        for k in knobs:
            pts = [q for q in rr["metacell"] if q["knob"] == k]
            pts.sort(key=lambda q: q["wall"]["median"])
            ax.errorbar([q["wall"]["median"] for q in pts], [max(q["rmse_255"], 1e-4) for q in pts],
                        xerr=yerr([q["wall"] for q in pts]), marker="o", label="metacell: " + k)
            for q in pts:
                o = q["options"]
                lab = {"size": "%d²" % o["size"], "tiles": o["tiles"], "opacity cutoff": "%g" % o["cutoff"],
                       "tet clip": "clip", "renderer defaults": "512², 16x16"}[k]
                ax.annotate(lab, (q["wall"]["median"], max(q["rmse_255"], 1e-4)), fontsize=7)
        dflt = [q for q in rr.get("metacell", []) if q["options"]["tiles"] == "16x16" and q["options"]["cutoff"] == 0.999
                and not q["options"].get("tet_clip") and q["options"]["size"] == 512]
        for q in dflt:
            ax.plot(q["wall"]["median"], max(q["rmse_255"], 1e-4), "k*", ms=14, mfc="none")
        if dflt:
            ax.plot([], [], "k*", ms=10, mfc="none", label="renderer defaults (512², 16x16, 0.999)")
        for q in rr.get("vtk", []):
            ax.plot(q["wall"], q["rmse_255"], "s", ms=8, label="VTK %s%s" % (q["mapper"], " " + q["integrator"] if q["integrator"] else ""))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("cold seconds (one view)")
        ax.set_ylabel("RMSE vs --reference (1/255)")
        ax.set_title("Rendering: error against run time (B0)")
        ax.legend(fontsize=6)
        d(p.save(fig, "errtime_render.png"), "")
    sp = et.get("sphere")
    if sp:
        d("## Error against run time: isosurface of a known surface", "",
          "`metacell ingest synthetic:N --field Radius` (the embedded default: N³ grid points over [−1,1]³, 5 tets "
          "per cube, Radius = |x|), isosurface 0.6 with `mpirun -np 2 metacell-query` (cold) and with VTK "
          "(VTU written as above, vtkContour3DLinearGrid, cold). Errors: |area − 4π·0.6²| / 4π·0.6² and the max "
          "of | |p| − 0.6 | over vertices, edge midpoints and centroids (a one-sided Hausdorff estimate).", "")
        rows = [[q["n"], fmt(q["cells"]), fmt(q["wall"]), fmt(q["vtk_wall"]), rx(q["vtk_wall"], q["wall"]),
                 fmt(q["metacell"]["triangles"]), fmt(q["vtk"]["triangles"]),
                 "%.3e" % q["metacell"]["area_rel_error"], "%.3e" % q["vtk"]["area_rel_error"],
                 "%.3e" % q["metacell"]["max_distance"], "%.3e" % q["vtk"]["max_distance"]] for q in sp]
        d.table(["N", "tets", "metacell s", "VTK s", "VTK / metacell", "triangles metacell", "triangles VTK",
                 "area error metacell", "area error VTK", "max distance metacell", "max distance VTK"], rows)
        fig, axs = plt.subplots(1, 2, figsize=(9, 3.8))
        for ax, key, lab in ((axs[0], "area_rel_error", "relative area error"), (axs[1], "max_distance", "max | |p| − r |")):
            ax.errorbar([q["wall"]["median"] for q in sp], [q["metacell"][key] for q in sp],
                        xerr=yerr([q["wall"] for q in sp]), marker="o", label="metacell-query -np 2")
            ax.errorbar([q["vtk_wall"]["median"] for q in sp], [q["vtk"][key] for q in sp],
                        xerr=yerr([q["vtk_wall"] for q in sp]), marker="s", label="VTK")
            for q in sp:
                ax.annotate("N=%d" % q["n"], (q["wall"]["median"], q["metacell"][key]), fontsize=7)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("cold seconds")
            ax.set_ylabel(lab)
            ax.legend(fontsize=7)
        fig.suptitle("Sphere r = 0.6 on synthetic:N: error against run time")
        d(p.save(fig, "errtime_sphere.png"), "")


def scaling_section(d, r, p):
    s = r.get("scaling_sim")
    if not s:
        return
    c = s["cluster_model"]
    d("## Scaling simulation (%s, all five isovalues)" % s["dataset"], "",
      "A trace-driven simulation (bench/scaling_sim.py) replays the per-job records of the measured 1-worker "
      "dynamic run (%d jobs; `%s`): a job is an I/O phase (its compressed bytes) then a compute phase (its "
      "recorded read + extract seconds plus the worker's per-job overhead: busy time not in those two). The "
      "host's serial time (open, stab, merge, write and the start-up around the jobs: the traced total minus "
      "the worker's busy time, %.2f s) is added unchanged." % (s["jobs"], s["trace"],
                                                                                      s["serial_seconds"]), "",
      "**Assumptions.** On this machine (the check): reads come from the page cache (no bandwidth limit); "
      "W workers and the host share %d cores, a worker running at min(1, cores / (W + h)) of the trace's speed, "
      "h = %.2f the host's measured CPU share (its CPU seconds over the run's total) in the traced run; the "
      "host's serial time is the traced total minus the worker's busy time, so the 1-worker dynamic check "
      "reproduces its own trace (a consistency check) and the other rows are predictions. On the modelled cluster: one worker per node at this "
      "machine's core speed; a shared file server of %.0f MB/s aggregate, shared equally by the transfers in "
      "flight, each capped by its node's %.0f MB/s link; the host answers one request at a time taking "
      "%.0f µs each, plus a %.0f µs round trip; per-job bytes are the run's compressed bytes shared out by "
      "cells (the stats give bytes per worker, not per job); the static split gives each worker a contiguous "
      "equal-count share of the active list, as the driver does; the level-3 line replays every B2 job 8 "
      "times (8× the meta-cells of the same size, serial phases 8× too). Not modelled: contention inside the "
      "file server beyond its aggregate bandwidth, the merge growing with the number of pieces, stragglers."
      % (s["cores"], s["host_share"], c["file_server_MBps"], c["link_MBps"], c["host_service_s"] * 1e6,
         c["dispatch_latency_s"] * 1e6), "")
    if s.get("checks"):
        d("Check against the runs measured in this run (in-program totals, median and min–max; acceptance: "
          "within 15 %):", "")
        d.table(["workers", "schedule", "predicted total s", "measured total s", "error", "within 15 %",
                 "predicted job phase s", "measured job phase s (busiest worker)", "error"],
                [[q["workers"], q["schedule"], "%.3f" % q["predicted"],
                  "%.3f (%.3f–%.3f)" % (q["measured"], q["measured_min"], q["measured_max"]),
                  "%+.1f %%" % (100 * q["error"]), "yes" if abs(q["error"]) <= 0.15 else "**no**",
                  "%.3f" % q["predicted_jobs"] if "predicted_jobs" in q else "–",
                  fmt(q.get("measured_jobs")), "%+.1f %%" % (100 * q["jobs_error"]) if "jobs_error" in q else "–"]
                 for q in s["checks"]])
        d("The job phase (the part the scheduling decides) is checked on its own too: the host's serial "
          "time varies from run to run on a loaded machine (the stats' merge phase of identical runs is listed "
          "in results.json) and it enters the totals unchanged.", "")
    pred = s.get("predictions", {})
    if pred:
        keys = list(pred)
        d("Predictions on the modelled cluster: total seconds, speed-up and efficiency relative to one "
          "simulated worker on the same cluster.", "")
        for label in dict.fromkeys(k.split("|")[0] for k in keys):
            ks = [k for k in keys if k.startswith(label + "|")]
            d("**%s**" % label, "")
            rows = []
            for i, w in enumerate(pred[ks[0]]):
                rows.append([w["workers"]] + ["%.3g s, ×%.1f, %.0f %%" % (pred[k][i]["seconds"], pred[k][i]["speedup"],
                                                                         100 * pred[k][i]["efficiency"]) for k in ks])
            d.table(["workers"] + [k.split("|")[1] for k in ks], rows)
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for k in keys:
            ax.plot([q["workers"] for q in pred[k]], [q["speedup"] for q in pred[k]], marker=".", label=k.replace("|", ", "))
        ws = [q["workers"] for q in pred[keys[0]]]
        ax.plot(ws, ws, "k:", label="ideal")
        ax.axvline(16, color="grey", lw=0.5)
        ax.text(16, 1.2, " paper: near-perfect to 16 nodes", fontsize=7, color="grey")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log", base=2)
        ax.set_xlabel("workers")
        ax.set_ylabel("predicted speed-up")
        ax.set_title("Self-scheduling vs static split, simulated from the trace")
        ax.legend(fontsize=6)
        d(p.save(fig, "scaling.png"), "")
        d("The paper (Chiang et al., Table 2 / Figure 1) reports near-perfect speed-up up to 16 nodes for the "
          "extraction. Compare its shape with the 'job phase only' lines; the whole-run lines are bounded by "
          "the host's serial time (Amdahl: merge and write run on the host alone, %.0f %% of the traced "
          "1-worker total). The job phase flattens where the jobs per worker get few (the largest meta-cell "
          "bounds the run) and where the file server's bandwidth divided among the workers falls below what "
          "they could consume." % (100 * s["serial_seconds"] / s["checks"][0]["measured"] if s.get("checks") else 0), "")


def memory_section(d, r, p):
    ds = r.get("datasets", {})
    series = {"ingest (peak RSS)": {}, "metacell-query worker": {}, "metacell-render worker": {},
              "VTK read VTU": {}, "VTK contour": {}, "VTK ray cast": {}}
    for n, i in ds.items():
        cells = i.get("cells")
        if not cells:
            continue
        ing = r.get("ingest", {}).get(n, {})
        if ing.get("rss_mb"):
            series["ingest (peak RSS)"][cells] = med(ing["rss_mb"])
        if ing.get("vtk_rss_mb"):
            series["VTK read VTU"][cells] = med(ing["vtk_rss_mb"])
        iso = r.get("iso", {}).get(n, {})
        if iso.get("metacell_all"):
            series["metacell-query worker"][cells] = med(iso["metacell_all"]["worker_rss_mb"])
        elif iso.get("memory_run"):
            series["metacell-query worker"][cells] = iso["memory_run"]["worker_rss_mb"]
        if iso.get("vtk_all"):
            series["VTK contour"][cells] = med(iso["vtk_all"]["rss_mb"])
        ren = r.get("render", {}).get(n, {})
        if ren.get("metacell"):
            series["metacell-render worker"][cells] = med(ren["metacell"]["worker_rss_mb"])
        if ren.get("vtk", {}).get("raycast"):
            series["VTK ray cast"][cells] = ren["vtk"]["raycast"]["rss_mb"]
    if not any(series.values()):
        return
    d("## Memory against mesh size", "",
      "Peak resident memory (/usr/bin/time, per process; for the MPI drivers the worker rank) against the "
      "number of tets: the out-of-core claim is a flat metacell line while VTK's grows with the mesh.", "")
    rows = []
    for lab, pts in series.items():
        for c in sorted(pts):
            rows.append([lab, fmt(c), fmt(pts[c])])
    d.table(["process", "tets", "peak RSS MB"], rows)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for lab, pts in series.items():
        if pts:
            xs = sorted(pts)
            ax.plot(xs, [pts[x] for x in xs], marker="o" if not lab.startswith("VTK") else "s",
                    ls="-" if not lab.startswith("VTK") else "--", label=lab)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("tets")
    ax.set_ylabel("peak RSS MB")
    ax.set_title("Memory against mesh size")
    ax.legend(fontsize=7)
    d(p.save(fig, "memory.png"), "")


GAPS = """## What the drivers do not offer (yet) and the harness therefore does not measure

- `metacell-render` has no switch for the integration kernel (midpoint / pre-integration table vs the exact
  one) and no schedule option (static vs dynamic tiles), so neither appears as a curve or a row.
- `metacell-query`'s stats record bytes per worker, not per job: the simulation shares them out by cells.
- Peak RSS per rank is measured by wrapping each rank in /usr/bin/time; the drivers' stats do not record it.
- Not measured by this harness yet: LOX post and a level-3 refinement (B3) as datasets, warm (second
  query in the same process) times per isovalue (the all-five run is the amortised figure), and
  cache-cold disk reads.
"""


def write(ctx):
    r = ctx.results
    d = Doc()
    p = Plots(ctx, os.path.join(os.path.dirname(os.path.abspath(ctx.args.results)), "plots"))  # beside the report
    header(d, r)
    try:
        summary_section(d, r)
    except Exception:
        d("**summary_section could not be written:** `%s`" % traceback.format_exc(limit=3).replace("\n", " ⏎ "), "")
    for section in (data_section, ingest_section, iso_section, render_section, errtime_section, scaling_section,
                    memory_section):
        try:
            section(d, r, p) if section is not data_section else section(d, r)
        except Exception:  # a broken section must not lose the others
            d("**%s could not be written:** `%s`" % (section.__name__, traceback.format_exc(limit=3).replace("\n", " ⏎ ")), "")
    d(GAPS)
    out = ctx.args.results
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(d.lines) + "\n")
    os.replace(out + ".tmp", out)
    return p.made


