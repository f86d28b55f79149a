"""Every dataset in ../shared/data through `metacell ingest`: the container passes `metacell verify` and
VTK 9.1 reads the same counts. cow.obj intersects itself: as it is it fails with a clear message naming
the repair, with `--surface-repair wrap` its alpha wrap ingests. blow.vtk holds only 2-D cells (three
open sheets of blow-moulded plastic): as it is it fails with a clear message naming the skipped
cells and the shell option; with `--shell-thickness thickness0` (its own thickness field) it ingests
as a solid. Failures exit 1 and leave no file; bad
copies of the real files (truncated, corrupted) fail the same way. Piped (not a terminal), stderr
carries no progress bar: nothing at all on success, only the error line on failure."""
import glob
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from support import SHARED, Checks, info, metacell, tempdir  # noqa: E402

GOOD = {
    "bluntfin": (["bluntfinxyz.bin", "bluntfinq.bin"], ["--field", "Density"], 187395 - 77),
    "post": (["postxyz.bin", "postq.bin"], ["--field", "Pressure"], 513375),
    "tetraMesh": (["tetraMesh.vtk"], [], 160),
    "uGridEx": (["uGridEx.vtk"], [], None),
    "can": (["can.vtu"], [], None),
    "disk_out_ref": (["disk_out_ref.ex2"], [], None),
    "Vase": (["Vase.stl"], [], None),
    "cow_wrap": (["cow.obj"], ["--surface-repair", "wrap"], None),
    "blow_shell": (["blow.vtk"], ["--shell-thickness", "thickness0", "--field", "thickness9"], None),
}
BAD = {
    "blow": (["blow.vtk"], ["no 3-D cells", "928 triangle", "--shell-thickness"]),
    "cow": (["cow.obj"], ["intersects itself", "--surface-repair wrap"]),
}


def vtk_counts(path, field):
    script = f"""
import vtk
r = vtk.vtkHDFReader()
r.SetFileName({path!r})
r.Update()
g = r.GetOutput()
print(g.GetNumberOfPoints(), g.GetNumberOfCells(), *g.GetPointData().GetArray({field!r}).GetRange())
"""
    proc = subprocess.run(["/usr/bin/python3", "-c", script], capture_output=True, text=True)
    return proc.returncode, proc.stdout.split()


def leftovers(folder):
    return sorted(os.listdir(folder))


def main():
    c = Checks()
    with tempdir() as tmp:
        for name, (files, extra, tets) in GOOD.items():
            out = os.path.join(tmp, name + ".hdf")
            proc = metacell("ingest", *[os.path.join(SHARED, f) for f in files], "-o", out, "--json", *extra,
                            check=False)
            c.check(proc.returncode == 0, f"{name} ingests: {proc.stderr[-400:]}")
            if proc.returncode != 0:
                continue
            c.check(proc.stderr == "", f"{name}: nothing on a piped stderr (no progress bar): {proc.stderr[:200]!r}")
            report = json.loads(proc.stdout)
            if "--surface-repair" in extra:
                c.check(report["reader"] == "surface-obj+alpha-wrap+tetgen", f"{name}: reader {report['reader']}")
                c.check(any(n.startswith("alpha wrap (CGAL)") for n in report["notes"]), f"{name}: the wrap is reported")
            if "--shell-thickness" in extra:
                c.check(any(n.startswith("shells extruded by --shell-thickness thickness0: 1057 faces became 928 wedges and "
                                         "129 hexahedra") for n in report["notes"]), f"{name}: the extrusion is reported")
                c.check(not report.get("cells_skipped_by_type"), f"{name}: no cell skipped: {report.get('cells_skipped_by_type')}")
            verify = metacell("verify", out, check=False)
            c.check(verify.returncode == 0 and "OK" in verify.stdout, f"{name} passes verify: {verify.stderr}")
            summary = info(out)
            if tets is not None:
                c.check(summary["cells"] == tets, f"{name}: {summary['cells']} tets, expected {tets}")
            field = summary["fields"][0]
            rc, words = vtk_counts(out, field["name"])
            c.check(rc == 0 and len(words) == 4, f"{name}: VTK opens the container")
            if len(words) == 4:
                c.check(int(words[0]) == summary["stored_points"] and int(words[1]) == summary["cells"],
                        f"{name}: VTK sees {words[0]} points, {words[1]} cells")
                c.check(float(words[2]) == field["min"] and float(words[3]) == field["max"],
                        f"{name}: VTK range equals metacell info")
            c.check(report["metacells"] == summary["metacells"], f"{name}: report and container agree")

        # A surface offers no stored field: `fields` says what --field takes without meshing it,
        # so even the self-intersecting cow lists them.
        for surface in ("cow.obj", "Vase.stl"):
            proc = metacell("fields", os.path.join(SHARED, surface), check=False)
            c.check(proc.returncode == 0 and proc.stdout.startswith("distance\tderived\n") and "expression" in proc.stdout,
                    f"fields {surface}: {proc.returncode} {proc.stdout!r} {proc.stderr[-300:]}")

        for name, (files, fragments) in BAD.items():
            folder = os.path.join(tmp, "bad-" + name)
            os.makedirs(folder)
            out = os.path.join(folder, name + ".hdf")
            proc = metacell("ingest", *[os.path.join(SHARED, f) for f in files], "-o", out, check=False)
            c.check(proc.returncode == 1, f"{name}: exit 1 (got {proc.returncode})")
            c.check(files[0] in proc.stderr and all(f in proc.stderr for f in fragments),
                    f"{name}: message names file and cause: {proc.stderr}")
            c.check(proc.stderr.count("\n") == 1 and "\r" not in proc.stderr and "\033" not in proc.stderr,
                    f"{name}: only the error line on a piped stderr: {proc.stderr!r}")
            c.check(leftovers(folder) == [], f"{name}: nothing left in the output folder: {leftovers(folder)}")

        # Damaged copies of real files: truncated at several offsets, and a corrupted header.
        for source in ("bluntfinxyz.bin", "tetraMesh.vtk", "can.vtu", "Vase.stl", "disk_out_ref.ex2"):
            data = open(os.path.join(SHARED, source), "rb").read()
            variants = {f"cut{k}": data[: len(data) * k // 4] for k in (1, 2, 3)}
            variants["header"] = b"\x00garbage\xff" * 4 + data[40:]
            for tag, blob in variants.items():
                folder = os.path.join(tmp, f"damaged-{source}-{tag}")
                os.makedirs(folder)
                damaged = os.path.join(folder, source)
                with open(damaged, "wb") as f:
                    f.write(blob)
                inputs = [damaged]
                if source == "bluntfinxyz.bin":
                    inputs.append(os.path.join(SHARED, "bluntfinq.bin"))
                out = os.path.join(folder, "out.hdf")
                proc = metacell("ingest", *inputs, "-o", out, check=False)
                c.check(proc.returncode == 1, f"{source} {tag}: exit 1 (got {proc.returncode}) {proc.stderr[-300:]}")
                c.check(source in proc.stderr, f"{source} {tag}: the message names the file: {proc.stderr[-300:]}")
                c.check(leftovers(folder) == [source], f"{source} {tag}: no output left: {leftovers(folder)}")

        # An existing output is never replaced without --force.
        keep = os.path.join(tmp, "keep.hdf")
        with open(keep, "w") as f:
            f.write("precious")
        proc = metacell("ingest", os.path.join(SHARED, "tetraMesh.vtk"), "-o", keep, check=False)
        c.check(proc.returncode == 1 and "--force" in proc.stderr, "existing output refused, --force suggested")
        c.check(open(keep).read() == "precious", "existing output untouched")
        proc = metacell("ingest", os.path.join(SHARED, "tetraMesh.vtk"), "-o", keep, "--force", check=False)
        c.check(proc.returncode == 0 and metacell("verify", keep, check=False).returncode == 0, "--force replaces it")
        c.check(not glob.glob(os.path.join(tmp, ".*.tmp.*")), "no temporary files left anywhere")
    c.finish()


if __name__ == "__main__":
    main()
