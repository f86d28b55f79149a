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
            ws = [ratio(b.get("warm"), a.get("warm")) for a, b in zip(s["metacell_per_iso"], s["vtk_per_iso"])]
            if all(w is not None for w in ws):
                rows.append(["%s isosurface per isovalue, warm (definition under the table)" % name,
                             "%.2f×–%.2f× (VTK / metacell)" % (min(ws), max(ws))])
        if s.get("metacell_all") and s.get("vtk_all"):
            rows.append(["%s all five isovalues in one run ≥ 10× VTK (issue 5)" % name,
                         "%.2f× cold, %s warm" % (ratio(s["vtk_all"]["wall"], s["metacell_all"]["wall"]),
                                                 rx(s["vtk_all"].get("warm"), s["metacell_all"].get("warm")))])
            rows.append(["%s worker peak RSS ≤ 64 MB + one meta-cell (issue 5)" % name,
                         "%.0f MB (VTK contour process: %.0f MB)" % (med(s["metacell_all"]["worker_rss_mb"]),
                                                                     med(s["vtk_all"]["rss_mb"]))])
    b0 = r.get("render", {}).get("B0", {})
    z = b0.get("vtk", {}).get("zsweep")
    if b0.get("metacell") and z:
        zf = z["frames"]["steady"]["median"] if z["frames"].get("steady") else z["frames"]["first"]
        rows.append(["B0 render ≥ 50× faster than VTK's ZSweep (issue 6)",
                     "%.2f× (VTK ZSweep frame / metacell cold per frame)" % (zf / b0["metacell"]["per_frame"]["median"])])
    if b0.get("metacell") and b0["metacell"].get("error"):
        rows.append(["B0 render RMSE vs --reference ≤ 0.5/255, max ≤ 4/255 (issue 6)",
                     "%s / %s" % (fmt(b0["metacell"]["error"]["rmse_255"]["median"]), fmt(b0["metacell"]["error"]["max_abs_255"]))])
    b2 = r.get("render", {}).get("B2", {})
    if b2.get("metacell"):
        best = best_steady(b2)
        rows.append(["B2 render cold ≤ 1/3 of VTK's best steady frame; worker RSS ≤ 256 MB (issue 6)",
                     "cold per frame / best VTK steady frame: %s; worker %.0f MB" % (
                         "%.2f" % (b2["metacell"]["per_frame"]["median"] / best) if best else "– (no VTK frame)",
                         med(b2["metacell"]["worker_rss_mb"]))])
    elif r.get("mode") != "quick":
        rows.append(["B2 render cold ≤ 1/3 of VTK's best steady frame; worker RSS ≤ 256 MB (issue 6)",
                     "not measured in this run (see Notes)"])
    sim = r.get("scaling_sim", {})
    for q in sim.get("checks", []):
        if not q.get("acceptance", True):
            continue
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
        quant = ", ".join("%.4g" % q for q in i.get("quantiles", []))
        if i.get("quantiles_from"):
            quant += " (%s's)" % i["quantiles_from"]
        rows.append([name, i.get("field", ing.get(name, {}).get("field", "Density")), fmt(i.get("cells")),
                     fmt(i.get("points")), fmt(rep.get("duplication_ratio")),
                     fmt(rep.get("metacells")), fmt((ing.get(name, {}).get("container_bytes") or 0) / 1e6),
                     fmt((i.get("vtu_bytes") or 0) / 1e6) if i.get("vtu_bytes") else "no VTU",
                     "%.4g–%.4g" % tuple(i["range"]) if i.get("range") else "–", quant])
    if rows:
        d("## Data", "",
          "B0 = Blunt Fin (../shared/data, field Density), B1/B2/B3 = `metacell ingest --refine 1/2/3`; LOX = LOX "
          "post (../shared/data/postxyz.bin + postq.bin, Plot3D with IBlank), field Pressure (derived from Q: its "
          "Density is constant). NAME.vtu is written by VTK 9.1 (vtkXMLUnstructuredGridWriter, appended, raw, "
          "uncompressed, UInt64 header) from the container read with vtkHDFReader, the meta-cells' duplicated "
          "vertices welded back by GlobalPointId, so VTK sees the same tets and distinct points. B3 (full mode) "
          "has no VTU: it serves the memory plot only.", "")
        d.table(["data", "field", "tets", "points", "vertex duplication", "meta-cells", "container MB", "VTU MB",
                 "field range", "10/30/50/70/90 % quantiles"], rows)
        tfs = [(n, ds[n]["tf"]) for n in sorted(ds) if ds[n].get("tf")]
        for n, t in tfs:
            d("Transfer function of %s: `%s`, the bench preset %s with its scalar control points moved "
              "piecewise linearly (%s: Density → %s at %s), so that it sees %s's distribution as it sees "
              "Blunt Fin's Density; colours and opacities per unit length unchanged. Used by metacell and VTK alike."
              % (n, t["path"], os.path.basename(t["from"]), t.get("mapping", "linear from Density's range"),
                 ds[n].get("field", "?"), ", ".join("%.4g→%.4g" % (a, b) for a, b in t.get("knots", [])),
                 ds[n].get("field", "?")), "")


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
        if i.get("vtk_read_seconds"):
            peer = [fmt(i.get("vtk_read_seconds")), fmt(i.get("vtk_read_wall")), fmt(i.get("vtk_rss_mb")),
                    "%.2f" % ratio(i["wall"], i["vtk_read_seconds"]),
                    "%.2f" % ratio(i["rss_mb"], i["vtk_rss_mb"])]
        else:
            pv = i.get("vtk_predicted", {})
            peer = ["not measured" + (" (B2 × 8: ~%.0f s)" % pv["read_wall"] if pv else ""), "–",
                    "– (B2 × 8: ~%.0f)" % pv["rss_mb"] if pv else "–", "–",
                    "%.2f vs B2 × 8" % (med(i["rss_mb"]) / pv["rss_mb"]) if pv else "–"]
        label = name + (" (cached run of %s)" % i.get("made", "?") if i.get("cached") else "")
        rows.append([label, fmt(i["wall"]), fmt(i["rss_mb"])] + peer + [i.get("verify", "–")])
    d.table(["data", "ingest s", "ingest peak RSS MB", "VTK read s", "VTK process s", "VTK peak RSS MB",
             "ingest / VTK read", "ingest RSS / VTK RSS", "verify"], rows)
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


WARM = ("**Warm** (issue 7's \"cold and warm time per isovalue\"): for VTK, the contour + PLY write time with "
        "the mesh already in memory (vtkContour3DLinearGrid and vtkPLYWriter timed inside the process, after "
        "the read); for metacell, the in-program time (stats `seconds.total`: open, stab, read, extract, "
        "merge, write) of a run whose data are in the page cache, i.e. without process and MPI start-up. "
        "metacell still reads and decompresses its active meta-cells in a warm run (it keeps nothing between "
        "runs), VTK does not read at all: the two warm figures answer \"what does one more isovalue cost once "
        "the tool is up\".")


def iso_section(d, r, p):
    iso = r.get("iso", {})
    for name in sorted(iso):
        s = iso[name]
        if "metacell_per_iso" not in s and "vtk_per_iso" not in s:
            continue
        fld = s.get("field", "Density")
        d("## Isosurfaces on %s (%s)" % (name, fld), "",
          "`mpirun -np 2 metacell-query` (1 worker + host), cold, one process per isovalue and one for all five, "
          "vs VTK 9.1 reading %s.vtu, vtkContour3DLinearGrid (MergePoints on, vtkSMPTools threads) and writing "
          "binary PLY, also one process per isovalue and one for all. Target (issue 5): ≥ 10× per isovalue and "
          "for all five; worker peak RSS ≤ 64 MB + one meta-cell. VTK's vtkContour3DLinearGrid keeps the "
          "degenerate triangles metacell drops, so its counts can be a little higher. Bytes read: metacell's "
          "active meta-cells (compressed as stored / decompressed); VTK reads the whole VTU." % name, "", WARM, "")
        mc = {round(e["iso"], 6): e for e in s.get("metacell_per_iso", [])}
        vt = {round(e["iso"], 6): e for e in s.get("vtk_per_iso", [])}
        vtu_mb = (s.get("vtu_bytes") or 0) / 1e6
        rows = []
        for v in s.get("isovalues", []):
            a, b = mc.get(round(v, 6)), vt.get(round(v, 6))
            rows.append(["%.4g" % v, fmt(a["wall"]) if a else "–", fmt(b["wall"]) if b else "–",
                         rx(b["wall"], a["wall"]) if a and b else "–",
                         fmt(a.get("warm")) if a else "–", fmt(b.get("warm")) if b else "–",
                         rx(b.get("warm"), a.get("warm")) if a and b else "–",
                         fmt(a["triangles"]) if a else "–", fmt(b["triangles"]) if b else "–",
                         fmt(a["worker_rss_mb"]) if a else "–", fmt(b["rss_mb"]) if b else "–",
                         "%d / %d" % (a["metacells_active"], a["metacells_total"]) if a else "–",
                         "%s / %s" % (fmt(a["compressed_bytes_read"] / 1e6), fmt(a["bytes_read"] / 1e6)) if a else "–",
                         fmt(vtu_mb) if b and vtu_mb else "–",
                         fmt(b["read_seconds"]) if b else "–", fmt(b["contour_seconds"]) if b else "–"])
        A, B = s.get("metacell_all"), s.get("vtk_all")
        if A or B:
            rows.append(["all five", fmt(A["wall"]) if A else "–", fmt(B["wall"]) if B else "–",
                         rx(B["wall"], A["wall"]) if A and B else "–",
                         fmt(A.get("warm")) if A else "–", fmt(B.get("warm")) if B else "–",
                         rx(B.get("warm"), A.get("warm")) if A and B else "–",
                         fmt(sum(A["triangles"])) if A else "–", fmt(sum(B["triangles"])) if B else "–",
                         fmt(A["worker_rss_mb"]) if A else "–", fmt(B["rss_mb"]) if B else "–", "",
                         "%s / %s" % (fmt(A["compressed_bytes_read"] / 1e6), fmt(A["bytes_read"] / 1e6))
                         if A and A.get("bytes_read") else "",
                         fmt(vtu_mb) if B and vtu_mb else "–",
                         fmt(B.get("read_seconds")) if B else "–", fmt(B["contour_seconds"]) if B else "–"])
        d.table(["iso", "metacell cold s", "VTK cold s", "VTK / metacell cold", "metacell warm s", "VTK warm s",
                 "VTK / metacell warm", "triangles metacell", "triangles VTK", "worker RSS MB", "VTK RSS MB",
                 "active meta-cells", "metacell MB read (stored / decompressed)", "VTK MB read (VTU)",
                 "VTK read s", "VTK contour s"], rows)
        if A:
            st = A["stats"]
            rate = A["tets_scanned"] / A["worker_extract"] if A.get("worker_extract") else None
            busy_rate = A["tets_scanned"] / A["worker_busy"] if A.get("worker_busy") else None
            seq = s.get("vtk_sequential", {})
            d("All five in one run, metacell phases (s): " + ", ".join(
                "%s %.3f" % (k, v) for k, v in sorted(st["seconds"].items())) + ".", "",
              "Tets scanned per second per worker: %s while marching (extract phase), %s over the worker's busy "
              "time (read + decompress + march + piece writing, summed over jobs); VTK's sequential "
              "vtkContour3DLinearGrid: %s (ratio %s / %s)." % (
                  fmt(rate), fmt(busy_rate), fmt(seq.get("tets_per_second")),
                  "%.2f" % (rate / seq["tets_per_second"]) if rate and seq.get("tets_per_second") else "–",
                  "%.2f" % (busy_rate / seq["tets_per_second"]) if busy_rate and seq.get("tets_per_second") else "–"),
              "")
        if mc and vt:
            vals = [v for v in s["isovalues"] if round(v, 6) in mc and round(v, 6) in vt]
            fig, axs = plt.subplots(1, 2, figsize=(10, 3.5))
            for ax, key, title in ((axs[0], "wall", "cold"), (axs[1], "warm", "warm")):
                a = [mc[round(v, 6)].get(key) for v in vals]
                b = [vt[round(v, 6)].get(key) for v in vals]
                labels = ["%.3g" % v for v in vals]
                if A and B and A.get(key) and B.get(key):
                    a.append(A[key])
                    b.append(B[key])
                    labels.append("all five")
                if not all(a) or not all(b):
                    continue
                x = range(len(a))
                ax.bar([i - 0.2 for i in x], [q["median"] for q in a], 0.4, yerr=yerr(a), label="metacell-query -np 2")
                ax.bar([i + 0.2 for i in x], [q["median"] for q in b], 0.4, yerr=yerr(b), label="VTK")
                for i in x:
                    ax.text(i, max(a[i]["max"], b[i]["max"]), "%.1f×" % ratio(b[i], a[i]), ha="center",
                            va="bottom", fontsize=7)
                ax.set_xticks(list(x))
                ax.set_xticklabels(labels, fontsize=7)
                ax.set_xlabel("isovalue (%s)" % fld)
                ax.set_ylabel("%s seconds" % title)
                ax.set_title("%s isosurfaces, %s (label: VTK / metacell)" % (name, title), fontsize=9)
                ax.legend(fontsize=7)
            d(p.save(fig, "iso_%s.png" % name), "")
        if s.get("scaling"):
            d("### Measured scaling on this machine (%s, all five isovalues)" % name, "",
              "Workers = ranks − 1 (the host takes no jobs). Two cores for host + workers: with the worker "
              "reading the next meta-cell while marching the current one, one worker can already use both cores, "
              "so the 2-worker speed-up is bounded by the cores, not by the scheme. The speed-up is the 1-worker "
              "total over the N-worker total for the same active cells (weighted by active cells as the paper "
              "does: every run does the same work). VTK peer: the all-five VTK process above (vtkSMPTools on "
              "the same 2 cores), cold and warm.", "")
            base = next((q for q in s["scaling"] if q["workers"] == 1 and q["schedule"] == "dynamic"), None)
            rows = []
            for q in s["scaling"]:
                rows.append([q["workers"], q["schedule"], q["io"], fmt(q["wall"]), fmt(q["total"]),
                             "%.2f" % ratio(base["total"], q["total"]) if base else "–",
                             " / ".join(str(j) for j in q["jobs_per_worker"]),
                             " / ".join("%.2f" % b for b in q["busy_per_worker"]), fmt(q.get("worker_rss_mb")),
                             rx(B["wall"], q["wall"]) if B else "–", rx(B.get("warm"), q["total"]) if B else "–"])
            d.table(["workers", "schedule", "I/O", "cold s", "in-program total s", "speed-up", "jobs per worker",
                     "busy s per worker (read + extract)", "worker RSS MB", "VTK all-five cold / this cold",
                     "VTK all-five warm / this in-program"], rows)


def best_steady(s):
    best = None
    for v in s.get("vtk", {}).values():
        f = v["frames"]
        steady = f["steady"]["median"] if f.get("steady") else f["first"]
        if best is None or steady < best:
            best = steady
    return best


def err_cells(e):
    if not e:
        return ["no reference", "–"]
    views = " (view%s %s)" % ("s" if e.get("views", 1) > 1 else "", "0" if e.get("views", 1) == 1 else
                               "0–%d" % (e["views"] - 1)) if e.get("views") else ""
    return [fmt(e["rmse_255"]) + views, fmt(e["max_abs_255"])]


def render_section(d, r, p):
    ren = r.get("render", {})
    if not ren:
        return
    d("## Volume rendering", "",
      "%d×%d, the camera of ../shared/bench (views 60° apart in azimuth) and its transfer function (LOX: "
      "rescaled to Pressure, see Data), black background. metacell: `mpirun -np 2 metacell-render --views K` "
      "cold (process start to the last PNG), per frame = cold / K. VTK 9.1 under Xvfb (Mesa): "
      "vtkUnstructuredGridVolumeRayCastMapper (default integrator), vtkProjectedTetrahedraMapper, "
      "vtkUnstructuredGridVolumeZSweepMapper; image sample distance 1; first frame (VTK builds its structures "
      "there) and the median steady frame after it. Errors: RMSE (mean of the channels, in 1/255) and max abs "
      "error against `metacell-render --reference` at the same size, metacell from its float image, VTK from "
      "its 8-bit PNG (so VTK carries up to 0.5/255 quantisation); on LOX, B1 and B2 the reference (slow: every "
      "tet each ray crosses) covers view 0 only (the RMSE column says which views). The reference row is the yardstick, not a peer. Targets (issue 6): "
      "cold ≤ 1/3 of VTK's best steady frame on B2, ≥ 50× VTK's ZSweep on B0, worker RSS ≤ 256 MB on B2."
      % ((r.get("render", {}).get("B0", {}).get("size") or 512,) * 2), "")
    rows = []
    plot = []
    for name in sorted(ren):
        s = ren[name]
        if "reference" in s:
            ref = s["reference"]
            rows.append([name, "reference (one process per view)", ref.get("views", ""), fmt(ref["wall"]),
                         fmt(ref["per_frame"]), "", "", fmt(ref["rss_mb"]), "0", "0", "yardstick"])
        m = s.get("metacell")
        best_vtk = best_steady(s)
        if m:
            rows.append([name, "metacell-render -np 2", m["views"], fmt(m["wall"]), fmt(m["per_frame"]), "", "",
                         fmt(m["worker_rss_mb"])] + err_cells(m.get("error")) +
                        ["best VTK steady frame / metacell cold per frame: %s" % (
                            "%.3g" % (best_vtk / m["per_frame"]["median"]) if best_vtk else "–")])
            plot.append((name, "metacell (per frame)", m["per_frame"]))
        for mapper, v in sorted(s.get("vtk", {}).items()):
            f = v["frames"]
            steady = f["steady"]["median"] if f.get("steady") else None
            per = steady if steady is not None else f["first"]
            rows.append([name, "VTK " + mapper, v["views"], fmt(v["wall"]), fmt(v["wall"] / v["views"]), fmt(f["first"]),
                         fmt(f.get("steady")), fmt(v["rss_mb"])] + err_cells(v.get("error")) +
                        ["VTK frame / metacell frame: %s; VTK cold / view ÷ metacell's: %s" % (
                            "%.3g" % (per / m["per_frame"]["median"]) if m else "–",
                            "%.3g" % (v["wall"] / v["views"] / m["per_frame"]["median"]) if m else "–")])
            plot.append((name, "VTK " + mapper + (" (steady)" if steady is not None else " (first)"),
                         f.get("steady") or f["first"]))
        if s.get("memory_run"):
            q = s["memory_run"]
            rows.append([name, "metacell-render -np 2 (memory run)", 1, fmt(q["wall"]), fmt(q["wall"]), "", "",
                         fmt(q["worker_rss_mb"]), "no reference", "–", "VTK not run on %s (no VTU)" % name])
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
            best = best_steady(ren[name])
            d("Render, 2 vs 3 ranks on %s (one view). Every rank renders tiles (the host on a second thread), so "
              "ranks = renderers; on this two-core machine the third only shares the cores. VTK peer: its best "
              "steady frame on %s above (%s s)." % (name, name, fmt(best)), "")
            d.table(["ranks (renderers)", "cold s", "speed-up", "tiles per renderer", "busy s per renderer",
                     "VTK best steady frame / this cold"],
                    [[q.get("ranks", q["workers"]), fmt(q["wall"]), "%.2f" % ratio(sc[0]["wall"], q["wall"]),
                      " / ".join(str(t) for t in q["tiles_per_worker"]),
                      " / ".join("%.2f" % b for b in q["busy_per_worker"]),
                      "%.3g" % (best / q["wall"]["median"]) if best else "–"] for q in sc])


def errtime_section(d, r, p):
    et = r.get("errtime", {})
    rr = et.get("render")
    if rr and (rr.get("metacell") or rr.get("vtk")):
        d("## Error against run time: volume rendering (B0, view 0)", "",
          "Each point: cold seconds (median) of one view and the RMSE against `--reference` at the same image "
          "size. metacell knobs (only those `metacell-render --help` offers): image size, `--tiles`, "
          "`--opacity-cutoff` (early termination), `--tet-clip`, and the integration kernel (`--kernel exact`, the "
          "default; `midpoint`, the segment taken as homogeneous at its midpoint scalar; `preintegrated` with "
          "`--preint-size N`, an N×N table of the mean attenuation and attenuation-weighted colour: the curve "
          "labelled kernel). Other knobs are varied around %d², "
          "4×4 tiles, cutoff 0.999 (every tile projects all tets of the meta-cells it overlaps, so the tile "
          "count sets the cost); the renderer's defaults are 512×512, %s tiles, cutoff 0.999 (the star). VTK points: its mappers "
          "and the ray caster's integrators at %d² (cold process time incl. reading the VTU)."
          % (rr.get("base", {}).get("size", 256),
             next((q["options"]["tiles"] for q in rr.get("metacell", []) if q["knob"] == "renderer defaults"), "8x8"),
             rr.get("base", {}).get("size", 256)), "")
        if rr.get("metacell") and all(q["rmse_255"] == 0 for q in rr["metacell"]):
            d("Every metacell point matches the reference exactly (RMSE 0 in the float images): none of the "
              "knobs this build exposes is an approximation, so they trade nothing but time here; the plot "
              "draws RMSE 0 at 1e-4.", "")
        rows = []
        for q in rr.get("metacell", []):
            o = q["options"]
            kernel = o.get("kernel", "exact")
            kernel = "%s %d" % (kernel, o["preint_size"]) if kernel == "preintegrated" else kernel
            rows.append(["metacell", q["knob"], "%d², tiles %s, cutoff %g%s, kernel %s" % (
                o["size"], o["tiles"], o["cutoff"], ", tet-clip" if o.get("tet_clip") else "", kernel),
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
                       "tet clip": "clip", "renderer defaults": "512², " + o["tiles"],
                       "kernel": ("preint %d" % o.get("preint_size", 0)) if o.get("kernel") == "preintegrated"
                       else o.get("kernel", "exact")}[k]
                ax.annotate(lab, (q["wall"]["median"], max(q["rmse_255"], 1e-4)), fontsize=7)
        dflt = [q for q in rr.get("metacell", []) if q["knob"] == "renderer defaults"
                and not q["options"].get("tet_clip") and q["options"]["size"] == 512
                and q["options"].get("kernel", "exact") == "exact"]
        for q in dflt:
            ax.plot(q["wall"]["median"], max(q["rmse_255"], 1e-4), "k*", ms=14, mfc="none")
        if dflt:
            ax.plot([], [], "k*", ms=10, mfc="none", label="renderer defaults (512², %s tiles, 0.999)" % dflt[0]["options"]["tiles"])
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
    k = s.get("constants", {})
    tr = k.get("traced", {})
    d("## Scaling simulation (%s, all five isovalues)" % s["dataset"], "",
      "A trace-driven model of the whole run (bench/scaling_sim.py), calibrated on the measured 1-worker dynamic "
      "run only (the repeat with the median total: `%s`, %d jobs), then used to predict the other measured "
      "runs and the cluster. The run = start-up (cold − in-program, measured outside: %s s) + the host's open + "
      "stab (%.3f s) + the job phase (simulated) + merge + write + a fixed remainder (worker start, report "
      "gathering, stats: the traced total minus the rest, %.3f s). The traced run: total %.3f s, job phase "
      "%.3f s (busiest worker's first read to last piece), merge %.3f s, write %.3f s."
      % (s["trace"], k.get("jobs", 0), fmt(k.get("startup_seconds")), k.get("pre_seconds", 0),
         k.get("rest_seconds", 0), tr.get("total", 0), tr.get("job_phase", 0), tr.get("merge", 0),
         tr.get("write", 0)), "",
      "**Assumptions.** Jobs: each job's recorded read (HDF5 + zstd) and extract (march + piece writing) seconds, "
      "times one factor k = %.3f calibrated on the trace, are its CPU work (%.2f s in all): the recorded seconds "
      "are wall times of threads that shared a core with each other and with other users, and k is the factor "
      "for which the simulated 1-worker job phase equals the measured one; %s. Per-job bytes: %s. Dynamic "
      "requests wait %.0f µs each for the host (its polite polling sleeps up to 500 µs). CPU on this machine "
      "(%d cores): processor sharing among every running thread — each worker's reading and marching thread, "
      "the host's merge threads and the other users' runnable threads (/proc/stat procs_running, sampled "
      "before each run: %s in the traced run). No thread is bound to a core: Open MPI pins each rank to one "
      "core when the ranks fit the cores, and the drivers undo that default pin. Merge: work proportional to each isovalue's welded triangles (%.3g s per triangle, calibrated on "
      "the trace), the isovalues taken in order by the host's %d threads (std::thread::hardware_concurrency(); "
      "the workers sleep meanwhile), on all cores; the scratch "
      "read-back inside the stats' merge is folded into the same per-triangle cost. Write: %.3g s per "
      "triangle. Static: contiguous equal-count shares of the active list (static_share); collective: the "
      "static shares read in rounds, every worker's k-th read ending together (the two-phase MPI-IO cost "
      "itself is not modelled, so the collective row is expected to be under-predicted). Start-up: the "
      "1-worker trace's, for every configuration."
      % (k.get("work_scale", 1), k.get("cpu_work_seconds", 0),
         "the worker reads the next meta-cell while marching the current one (one slot ahead, as "
         "query/src/handoff.hpp)" if k.get("overlap") else "the worker reads, then marches (no overlap in this "
         "build's stats)",
         "the stats' per-job compressed bytes" if k.get("per_job_bytes") else
         "the run's compressed bytes shared out by cells (this build's stats give no per-job bytes)",
         1e6 * k.get("dispatch_latency_s", 0), s["cores"], fmt(k.get("external_load")),
         k.get("merge_seconds_per_triangle_thread", 0), k.get("hw_threads", 0), k.get("write_seconds_per_triangle", 0)),
      "",
      "On the modelled cluster: one worker per node (%d cores: the reading and the marching thread each have "
      "one) at this machine's core speed; a shared file server of %.0f MB/s aggregate, shared equally by the "
      "transfers in flight, each capped by its node's %.0f MB/s link, a job's transfer before its decompression; "
      "the host answers one request at a time taking %.0f µs each, plus a %.0f µs round trip; the host node "
      "merges on %d threads as here. The level-3 line: %s. Not modelled: contention inside the file server "
      "beyond its aggregate bandwidth, the merge growing with the number of pieces, stragglers, and this "
      "machine's other users beyond the one sample taken before each run (their load changes during a run)."
      % (c.get("node_cores", 2), c["file_server_MBps"], c["link_MBps"], c["host_service_s"] * 1e6,
         c["dispatch_latency_s"] * 1e6, c.get("host_threads", 2),
         "the B3 all-five memory run's own trace (`%s`)" % s["level3_trace"] if s.get("level3_trace") else
         "every B2 job replayed 8 times (8× the meta-cells of the same size) with 4× the triangles to merge "
         "and write (a surface refines in two dimensions), open + stab unchanged"), "")
    if s.get("checks"):
        d("Check against the runs measured in this run (in-program totals, median and min–max; acceptance: the "
          "independent-I/O rows within 15 %; the 1-worker dynamic row is the calibration, so it reproduces "
          "itself by construction):", "")
        d.table(["workers", "schedule", "I/O", "other runnable threads", "predicted total s", "measured total s",
                 "error", "within 15 %",
                 "predicted job phase s", "measured job phase s (busiest worker)", "error",
                 "predicted cold s", "measured cold s", "error"],
                [[q["workers"], q["schedule"], q.get("io", "independent"), fmt(q.get("external_load")),
                  "%.3f" % q["predicted"],
                  "%.3f (%.3f–%.3f)" % (q["measured"], q["measured_min"], q["measured_max"]),
                  "%+.1f %%" % (100 * q["error"]),
                  ("yes" if abs(q["error"]) <= 0.15 else "**no**") if q.get("acceptance", True) else
                  ("yes" if abs(q["error"]) <= 0.15 else "no") + " (not in the acceptance)",
                  "%.3f" % q["predicted_jobs"], fmt(q.get("measured_jobs")),
                  "%+.1f %%" % (100 * q["jobs_error"]) if "jobs_error" in q else "–",
                  fmt(q.get("predicted_cold")), fmt(q.get("measured_cold")),
                  "%+.1f %%" % (100 * q["cold_error"]) if "cold_error" in q else "–"]
                 for q in s["checks"]])
    pred = s.get("predictions", {})
    if pred:
        keys = list(pred)
        d("Predictions on the modelled cluster: total in-program seconds, speed-up and efficiency relative to "
          "one simulated worker on the same cluster.", "")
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
        serial = tr.get("total", 0) - tr.get("job_phase", 0)
        d("The paper (Chiang et al., Table 2 / Figure 1) reports near-perfect speed-up up to 16 nodes for the "
          "extraction. Compare its shape with the 'job phase only' lines; the whole-run lines are bounded by "
          "the host's serial time (Amdahl: open, stab, merge, write and the remainder run on the host alone, "
          "%.0f %% of the traced 1-worker total). The job phase flattens where the jobs per worker get few (the "
          "largest meta-cell bounds the run) and where the file server's bandwidth divided among the workers "
          "falls below what they could consume." % (100 * serial / tr["total"] if tr.get("total") else 0), "")


def memory_section(d, r, p):
    """Peak RSS per stage against the tets, each metacell process beside its VTK peer (same dataset)."""
    ds = r.get("datasets", {})
    pairs = [("ingest", "VTK read VTU"), ("metacell-query worker", "VTK contour (all five)"),
             ("metacell-render worker", "VTK ray cast")]
    series = {k: {} for pair in pairs for k in pair}
    names = {}
    for n, i in ds.items():
        cells = i.get("cells")
        if not cells:
            continue
        names[cells] = n
        ing = r.get("ingest", {}).get(n, {})
        if ing.get("rss_mb"):
            series["ingest"][cells] = med(ing["rss_mb"])
        if ing.get("vtk_rss_mb"):
            series["VTK read VTU"][cells] = med(ing["vtk_rss_mb"])
        iso = r.get("iso", {}).get(n, {})
        if iso.get("metacell_all"):
            series["metacell-query worker"][cells] = med(iso["metacell_all"]["worker_rss_mb"])
        elif iso.get("memory_run"):
            series["metacell-query worker"][cells] = iso["memory_run"]["worker_rss_mb"]
        if iso.get("vtk_all"):
            series["VTK contour (all five)"][cells] = med(iso["vtk_all"]["rss_mb"])
        elif iso.get("vtk_memory_run"):
            series["VTK contour (all five)"][cells] = iso["vtk_memory_run"]["rss_mb"]
        ren = r.get("render", {}).get(n, {})
        if ren.get("metacell"):
            series["metacell-render worker"][cells] = med(ren["metacell"]["worker_rss_mb"])
        elif ren.get("memory_run"):
            series["metacell-render worker"][cells] = ren["memory_run"]["worker_rss_mb"]
        if ren.get("vtk", {}).get("raycast"):
            series["VTK ray cast"][cells] = ren["vtk"]["raycast"]["rss_mb"]
    if not any(series.values()):
        return
    d("## Memory against mesh size", "",
      "Peak resident memory (/usr/bin/time, per process; for the MPI drivers the worker rank) against the "
      "number of tets, each metacell stage beside its VTK peer on the same mesh: the out-of-core claim is a "
      "flat metacell line while VTK's grows with the mesh. B3 (level 3) has no VTK figure (no VTU: see Notes).", "")
    rows = []
    for mine, peer in pairs:
        for c in sorted(set(series[mine]) | set(series[peer])):
            a, b = series[mine].get(c), series[peer].get(c)
            cached = " (cached ingest)" if mine == "ingest" and r.get("ingest", {}).get(names[c], {}).get("cached") else ""
            rows.append([mine, names[c] + cached, fmt(c), fmt(a), peer, fmt(b),
                         "%.2f" % (b / a) if a and b else "–"])
    d.table(["metacell process", "data", "tets", "peak RSS MB", "VTK peer", "VTK peak RSS MB", "VTK / metacell"], rows)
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

- Peak RSS per rank is measured by wrapping each rank in /usr/bin/time (metacell-query's stats' own
  `peak_rss_bytes` is kept in results.json beside it).
- VTK on B3: its VTU would be ~4.4 GB and reading it several GB of memory and minutes; the memory table
  gives metacell's B3 figures alone (the B2 × 8 prediction of VTK's is in the ingest table).
- Not measured: cache-cold disk reads (a shared machine: no cache dropping; "cold" is a cold process).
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


