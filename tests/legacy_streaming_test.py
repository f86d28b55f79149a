"""VTK legacy and Gmsh inputs stream (issue 3): VTK 9.1 writes B1 (Blunt Fin refined once, 1.5M tets)
as a binary legacy .vtk, and the test writes it as a binary Gmsh 2.2 file; each ingests under
--memory 32 to the same tets as the container it came from, within 32 MB + 64 MB of resident memory,
while the in-core path (--in-core, measured and printed alongside) needs clearly more. B0 Plot3D with
--refine 2 under --memory 64 is measured too. A bad cell met while the cells stream fails with the
reader's message naming file and place, and leaves no output behind."""
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from support import SANITIZED, SHARED, Checks, metacell, tempdir  # noqa: E402
from vtu_streaming_test import BLUNTFIN, MIB, run_json, tet_set  # noqa: E402

WRITE_LEGACY = """
import sys, vtk
r = vtk.vtkHDFReader()
r.SetFileName(sys.argv[1])
r.Update()
w = vtk.vtkUnstructuredGridWriter()
w.SetFileName(sys.argv[2])
w.SetInputData(r.GetOutput())
w.SetFileTypeToBinary()
assert w.Write() == 1
"""

WRITE_GMSH = """
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
pts = f["VTKHDF/Points"][...].astype("<f8")
conn = f["VTKHDF/Connectivity"][...].reshape(-1, 4)
density = f["VTKHDF/PointData/Density"][...].astype("<f8")
n, m = len(pts), len(conn)
with open(sys.argv[2], "wb") as out:
    out.write(b"$MeshFormat\\n2.2 1 8\\n" + np.int32(1).tobytes() + b"\\n$EndMeshFormat\\n")
    nodes = np.zeros(n, dtype=[("tag", "<i4"), ("xyz", "<f8", 3)])
    nodes["tag"] = np.arange(1, n + 1)
    nodes["xyz"] = pts
    out.write(b"$Nodes\\n%d\\n" % n + nodes.tobytes() + b"\\n$EndNodes\\n")
    tets = np.zeros(m, dtype=[("tag", "<i4"), ("nodes", "<i4", 4)])
    tets["tag"] = np.arange(1, m + 1)
    tets["nodes"] = conn + 1
    out.write(b"$Elements\\n%d\\n" % m + np.array([4, m, 0], "<i4").tobytes() + tets.tobytes() + b"\\n$EndElements\\n")
    values = np.zeros(n, dtype=[("tag", "<i4"), ("v", "<f8")])
    values["tag"] = nodes["tag"]
    values["v"] = density
    out.write(b'$NodeData\\n1\\n"Density"\\n1\\n0.0\\n3\\n0\\n1\\n%d\\n' % n + values.tobytes() + b"\\n$EndNodeData\\n")
"""

BAD_LEGACY = """# vtk DataFile Version 3.0
two tets, the second one names a point that does not exist
ASCII
DATASET UNSTRUCTURED_GRID
POINTS 5 float
0 0 0
1 0 0
0 1 0
0 0 1
1 1 1
CELLS 2 10
4 0 1 2 3
4 1 2 3 9
CELL_TYPES 2
10
10
"""


def leftovers(folder):
    return [name for name in os.listdir(folder) if name.startswith(".")]


def main():
    c = Checks()
    with tempdir() as tmp:
        b1 = os.path.join(tmp, "b1.hdf")
        base, _ = run_json(*BLUNTFIN, "--refine", "1", "--field", "Density", "-o", b1)
        expected = tet_set(b1)
        legacy = os.path.join(tmp, "b1.vtk")
        gmsh = os.path.join(tmp, "b1.msh")
        env = dict(os.environ, HDF5_PLUGIN_PATH=os.environ.get("HDF5_PLUGIN_PATH", ""))
        subprocess.run(["/usr/bin/python3", "-c", WRITE_LEGACY, b1, legacy], check=True, env=env)
        subprocess.run(["/usr/bin/python3", "-c", WRITE_GMSH, b1, gmsh], check=True, env=env)
        for name, source in (("legacy binary", legacy), ("gmsh 2.2 binary", gmsh)):
            out = os.path.join(tmp, os.path.basename(source) + ".hdf")
            report, rss_kb = run_json(source, "--field", "Density", "-o", out, memory=32)
            in_core_out = os.path.join(tmp, os.path.basename(source) + ".in-core.hdf")
            in_core, in_core_kb = run_json(source, "--field", "Density", "--in-core", "-o", in_core_out, memory=32)
            streamed = any(n.startswith("streamed:") for n in report["notes"])
            print(f"{name}: {os.path.getsize(source) / MIB:.0f} MiB file, {report['tets_final']} tets, "
                  f"peak RSS streamed {rss_kb / 1024:.1f} MiB, in core {in_core_kb / 1024:.1f} MiB (--memory 32)")
            c.check(streamed, f"{name}: the cells did not stream: {report['notes']}")
            c.check(not any(n.startswith("streamed:") for n in in_core["notes"]), f"{name}: --in-core streamed")
            for key in ("tets_final", "points_final", "field_range"):
                c.check(report[key] == base[key], f"{name}: {key} {report[key]} != {base[key]}")
                c.check(in_core[key] == report[key], f"{name}: in core {key} {in_core[key]} != {report[key]}")
            c.check(metacell("verify", out).returncode == 0, f"{name}: verify")
            c.check(tet_set(out) == expected, f"{name}: the tets (as point sets) differ from the source container's")
            if not SANITIZED:
                c.check(rss_kb * 1024 < (32 + 64) * MIB, f"{name} under --memory 32: peak RSS {rss_kb} kB")
                c.check(rss_kb < 0.75 * in_core_kb, f"{name}: streamed {rss_kb} kB is not clearly below in core {in_core_kb} kB")

        b0 = os.path.join(tmp, "b0.hdf")
        b0_report, _ = run_json(*BLUNTFIN, "--field", "Density", "-o", b0)
        b2 = os.path.join(tmp, "b2.hdf")
        report, rss_kb = run_json(*BLUNTFIN, "--field", "Density", "--refine", "2", "-o", b2, memory=64)
        print(f"B0 Plot3D --refine 2 under --memory 64: {report['tets_final']} tets, peak RSS {rss_kb / 1024:.1f} MiB")
        c.check(report["tets_final"] == 64 * b0_report["tets_final"], f"refine 2: {report['tets_final']} tets")
        c.check(any(n.startswith("streamed:") for n in report["notes"]), "B0 Plot3D did not stream")
        c.check(metacell("verify", b2).returncode == 0, "B2: verify")

        # A bad cell is met while the cells are read again: the error names file and place, no output.
        bad_dir = os.path.join(tmp, "bad")
        os.mkdir(bad_dir)
        bad = os.path.join(bad_dir, "bad.vtk")
        with open(bad, "w") as f:
            f.write(BAD_LEGACY)
        out = os.path.join(bad_dir, "bad.hdf")
        proc = metacell("ingest", bad, "-o", out, check=False)
        c.check(proc.returncode != 0, "bad cell: ingest succeeded")
        c.check("bad.vtk: CELLS, cell 1: point index 9 out of range [0, 5)" in proc.stderr, f"bad cell message: {proc.stderr}")
        c.check(not os.path.exists(out), "bad cell: output left behind")
        c.check(leftovers(bad_dir) == [], f"bad cell: left {leftovers(bad_dir)}")
        truncated = os.path.join(bad_dir, "truncated.msh")
        with open(gmsh, "rb") as f:
            data = f.read()
        with open(truncated, "wb") as f:
            f.write(data[: data.index(b"$EndElements") - 1000])
        proc = metacell("ingest", truncated, "-o", out, check=False)
        c.check(proc.returncode != 0 and "truncated.msh: byte offset" in proc.stderr, f"truncated Gmsh: {proc.stderr}")
        c.check(not os.path.exists(out) and leftovers(bad_dir) == [], "truncated Gmsh: output left behind")
    c.finish()


if __name__ == "__main__":
    main()
