"""The container read by the real clients: h5dump (-H and -d with the zstd plugin), h5py (every dataset),
and VTK 9.1's vtkHDFReader (same counts and scalar range as `metacell info`). ParaView's own Python
(python3-paraview) conflicts with python3-vtk9 in Debian 12, so pvbatch is not part of the suite."""
import os
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from support import Checks, info, make_container, tempdir  # noqa: E402


def h5dump(*args, plugin=True):
    env = dict(os.environ)
    if not plugin:
        env["HDF5_PLUGIN_PATH"] = "/nonexistent"
    return subprocess.run(["h5dump", *args], capture_output=True, text=True, env=env)


def check_h5dump(c, path):
    header = h5dump("-H", path)
    c.check(header.returncode == 0, "h5dump -H exits 0")
    out = header.stdout
    c.check('GROUP "VTKHDF"' in out and 'GROUP "MetaCell"' in out, "h5dump -H shows /VTKHDF and /MetaCell")
    vtk = out[out.find('GROUP "VTKHDF"'):]
    c.check('ATTRIBUTE "Type"' in vtk and "STRSIZE 16;" in vtk and 'ATTRIBUTE "Version"' in vtk,
            "h5dump -H shows /VTKHDF's Type (16-byte string) and Version")
    type_attr = h5dump("-a", "/VTKHDF/Type", path).stdout
    c.check('(0): "UnstructuredGrid"' in type_attr and "H5T_STR_NULLPAD" in type_attr, "Type is UnstructuredGrid")
    version = h5dump("-a", "/VTKHDF/Version", path).stdout
    c.check("(0): 1, 0" in version, "Version is 1 0")
    props = h5dump("-H", "-p", "-d", "/VTKHDF/Points", path).stdout
    c.check("FILTER_ID 32015" in props and "SHUFFLE" in props, "Points chunks use shuffle + zstd (32015)")
    points = h5dump("-d", "/VTKHDF/Points", "-c", "4,3", path)
    c.check(points.returncode == 0 and "(0,0):" in points.stdout, "h5dump -d /VTKHDF/Points prints coordinates")
    first = h5py.File(path, "r")["VTKHDF/Points"][0]
    c.check(f"{first[0]:g}".rstrip("0") in points.stdout, "h5dump prints the same first coordinate as h5py")
    bare = h5dump("-d", "/VTKHDF/Points", "-c", "4,3", path, plugin=False)
    c.check(bare.returncode != 0 or "(0,0)" not in bare.stdout, "without the plugin the chunks do not decode")


def check_h5py(c, path):
    with h5py.File(path, "r") as f:
        names = []
        f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
        for name in names:
            data = f[name][...]
            c.check(data.size == np.prod(f[name].shape), f"h5py reads {name}")
        np_ = int(f["VTKHDF/NumberOfPoints"][0])
        c.check(f["VTKHDF/Points"].shape == (np_, 3), "Points shape")
        c.check("32015" in f["VTKHDF/Points"]._filters, "h5py sees filter 32015 on Points")
        po = f["MetaCell/Table/PointOffset"][...]
        pc = f["MetaCell/Table/PointCount"][...]
        co = f["MetaCell/Table/CellOffset"][...]
        cc = f["MetaCell/Table/CellCount"][...]
        conn = f["VTKHDF/Connectivity"][...].reshape(-1, 4)
        ok = all(((conn[co[i]:co[i] + cc[i]] >= po[i]) & (conn[co[i]:co[i] + cc[i]] < po[i] + pc[i])).all()
                 for i in range(len(po)))
        c.check(ok, "every meta-cell's cells index its own point slice (read by h5py)")


def check_vtk(c, path, expected):
    script = f"""
import vtk
r = vtk.vtkHDFReader()
r.SetFileName({path!r})
r.Update()
g = r.GetOutput()
a = g.GetPointData().GetArray('Radius')
lo, hi = a.GetRange()
print(g.GetNumberOfPoints(), g.GetNumberOfCells(), repr(lo), repr(hi), g.GetCellType(0))
"""
    proc = subprocess.run(["/usr/bin/python3", "-c", script], capture_output=True, text=True)
    c.check(proc.returncode == 0, f"VTK reads the container: {proc.stderr[-500:]}")
    if proc.returncode != 0:
        return
    npts, ncells, lo, hi, ctype = proc.stdout.split()
    field = next(f for f in expected["fields"] if f["name"] == "Radius")
    c.check(int(npts) == expected["stored_points"], f"VTK points {npts} == metacell info {expected['stored_points']}")
    c.check(int(ncells) == expected["cells"], f"VTK cells {ncells} == metacell info {expected['cells']}")
    c.check(float(lo) == field["min"] and float(hi) == field["max"],
            f"VTK range [{lo}, {hi}] == metacell info [{field['min']}, {field['max']}]")
    c.check(int(ctype) == 10, "VTK sees tetrahedra")


def main():
    c = Checks()
    with tempdir() as tmp:
        path = make_container(tmp, "synthetic:16")
        expected = info(path)
        c.check(expected["cells"] == 5 * 15 ** 3, f"synthetic:16 has 5 x 15^3 tets ({expected['cells']})")
        check_h5dump(c, path)
        check_h5py(c, path)
        check_vtk(c, path, expected)
    c.finish()


if __name__ == "__main__":
    main()
