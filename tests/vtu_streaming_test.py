"""A big tetrahedral .vtu streams (issue 4): VTK 9.1 writes B1 (Blunt Fin refined once, 1.5M tets) as a
raw-appended, a zlib-compressed appended and an inline-binary VTU; each ingests to the same mesh as the
container it came from (same tets as sets of global points, same field range), and the raw one does so
under --memory 32 within 32 MB + 64 MB of resident memory."""
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(__file__))
from support import BIN, SANITIZED, SHARED, Checks, metacell, tempdir  # noqa: E402

BLUNTFIN = [os.path.join(SHARED, "bluntfinxyz.bin"), os.path.join(SHARED, "bluntfinq.bin")]
MIB = 1 << 20

WRITE_VTU = """
import sys, vtk
r = vtk.vtkHDFReader()
r.SetFileName(sys.argv[1])
r.Update()
for path, mode in zip(sys.argv[2::2], sys.argv[3::2]):
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(path)
    w.SetInputData(r.GetOutput())
    if mode == "binary":
        w.SetDataModeToBinary()
    else:
        w.SetDataModeToAppended()
        w.EncodeAppendedDataOff()
    if mode == "zlib":
        w.SetCompressorTypeToZLib()
    else:
        w.SetCompressorTypeToNone()
    w.SetHeaderTypeToUInt64()
    assert w.Write() == 1, path
"""

CELLS = """
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
g = f["VTKHDF/PointData/GlobalPointId"][...] if "GlobalPointId" in f["VTKHDF/PointData"] else None
conn = f["VTKHDF/Connectivity"][...].reshape(-1, 4)
pts = f["VTKHDF/Points"][...]
# A tet as the sorted coordinates of its corners: independent of point numbering.
corners = np.sort(pts[conn].view([("x", pts.dtype), ("y", pts.dtype), ("z", pts.dtype)]).reshape(-1, 4), axis=1)
keys = np.sort(corners.view(np.dtype((np.void, corners.dtype.itemsize * 4))).ravel())
import hashlib
print(len(keys), hashlib.sha256(keys.tobytes()).hexdigest())
"""


def run_json(*args, memory=None):
    cmd = ["/usr/bin/time", "-v", os.path.join(BIN, "metacell"), "ingest", *args, "--json"]
    if memory:
        cmd += ["--memory", str(memory)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise AssertionError(f"ingest {args} failed:\n{proc.stderr}")
    rss_kb = next(int(line.split(":")[1]) for line in proc.stderr.splitlines() if "Maximum resident set size" in line)
    return json.loads(proc.stdout), rss_kb


def tet_set(path):
    proc = subprocess.run(["/usr/bin/python3", "-c", CELLS, path], capture_output=True, text=True, check=True,
                          env=dict(os.environ))
    return proc.stdout.split()


def main():
    c = Checks()
    with tempdir() as tmp:
        b1 = os.path.join(tmp, "b1.hdf")
        base, _ = run_json(*BLUNTFIN, "--refine", "1", "--field", "Density", "-o", b1)
        vtus = {mode: os.path.join(tmp, f"b1_{mode}.vtu") for mode in ("raw", "zlib", "binary")}
        args = [x for mode, path in vtus.items() for x in (path, mode)]
        subprocess.run(["/usr/bin/python3", "-c", WRITE_VTU, b1, *args], check=True,
                       env=dict(os.environ, HDF5_PLUGIN_PATH=os.environ.get("HDF5_PLUGIN_PATH", "")))
        expected = tet_set(b1)
        for mode, vtu in vtus.items():
            out = os.path.join(tmp, f"from_{mode}.hdf")
            report, rss_kb = run_json(vtu, "-o", out, memory=32 if mode == "raw" else None)  # default fields: Density (GlobalPointId is dropped)
            streamed = any("streamed" in n for n in report["notes"])
            print(f"{mode}: {os.path.getsize(vtu) / MIB:.0f} MiB VTU, peak RSS {rss_kb / 1024:.1f} MiB, "
                  f"{report['tets_final']} tets, {report['points_final']} points, merged {report['merged_points']}, streamed {streamed}")
            c.check(streamed == (mode != "binary"), f"{mode}: streamed {streamed} (appended data streams, inline does not)")
            c.check(report["tets_final"] == base["tets_final"], f"{mode}: tets {report['tets_final']} != {base['tets_final']}")
            c.check(report["points_final"] == base["points_final"], f"{mode}: points {report['points_final']} != {base['points_final']}")
            c.check(report["field_range"] == base["field_range"], f"{mode}: range {report['field_range']} != {base['field_range']}")
            c.check(metacell("verify", out).returncode == 0, f"{mode}: verify")
            c.check(tet_set(out) == expected, f"{mode}: the tets (as point sets) differ from the source container's")
            if mode == "raw":
                c.check(SANITIZED or rss_kb * 1024 < (32 + 64) * MIB, f"raw VTU under --memory 32: peak RSS {rss_kb} kB")
    c.finish()


if __name__ == "__main__":
    main()
