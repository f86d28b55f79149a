#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets: tiny valid files of every format each reader takes,
plus (when ../shared/data is there) small leading slices of the shared data files, which the readers
must refuse cleanly. Usage: make_seeds.py OUT_DIR [SHARED_DATA_DIR]. Nothing here is committed: the
seeds are generated into the build folder.

Each target's input layout (see tests/fuzz/fuzz_*.cpp): plot3d = option byte + 2-byte grid length +
grid + q; tetgen = 2-byte .node length + .node + .ele; vtk_xml, surface, points = selector byte + file."""
import json
import math
import os
import struct
import sys
from pathlib import Path

# A unit cube: 8 corners, 6 tets around the diagonal 0-6, and its 12 boundary triangles (outward).
CUBE = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
TETS = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
QUADS = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
TRIS = [t for q in QUADS for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]


def value(p):
    return p[0] + 2 * p[1] + 3 * p[2]


def le16(n):
    return struct.pack("<H", min(n, 0xFFFF))


# ---- Plot3D: whole grid 2x2x2 (+ q), binary and Fortran records, single/double, ASCII ----------
def plot3d_grid(dims, fmt, prec):
    n = dims[0] * dims[1] * dims[2]
    pts = [(i, j, k) for k in range(dims[2]) for j in range(dims[1]) for i in range(dims[0])]
    f = "<f" if prec == "single" else "<d"
    coords = b"".join(struct.pack(f, p[a]) for a in range(3) for p in pts)
    head = struct.pack("<3i", *dims)
    if fmt == "ascii":
        return (" ".join(map(str, dims)) + "\n" + "\n".join(" ".join(str(p[a]) for p in pts) for a in range(3)) + "\n").encode()
    if fmt == "fortran":
        rec = lambda b: struct.pack("<i", len(b)) + b + struct.pack("<i", len(b))
        return rec(head) + rec(coords)
    return head + coords


def plot3d_q(dims, fmt, prec):
    n = dims[0] * dims[1] * dims[2]
    f = "<f" if prec == "single" else "<d"
    head = struct.pack("<3i", *dims)
    consts = struct.pack(f[0] + f[1] * 4, 0.5, 10.0, 1000.0, 0.0)
    vals = b"".join(struct.pack(f, v) for v in ([1.0] * n + [0.5] * n + [0.1] * n + [0.0] * n + [2.5] * n))
    if fmt == "fortran":
        rec = lambda b: struct.pack("<i", len(b)) + b + struct.pack("<i", len(b))
        return rec(head) + rec(consts) + rec(vals)
    return head + consts + vals


def plot3d_seeds():
    out = {}
    for fmt, opt in (("binary", 0), ("fortran", 0)):
        for prec in ("single", "double"):
            g = plot3d_grid((2, 2, 3), fmt, prec)
            out[f"{fmt}_{prec}_grid"] = bytes([opt]) + le16(len(g)) + g
            q = plot3d_q((2, 2, 3), fmt, prec)
            out[f"{fmt}_{prec}_q"] = bytes([opt]) + le16(len(g)) + g + q
    g = plot3d_grid((2, 3, 2), "ascii", "double")
    out["ascii_grid"] = bytes([6]) + le16(len(g)) + g
    return out


# ---- VTK legacy ---------------------------------------------------------------------------------
def vtk_unstructured(binary):
    head = "# vtk DataFile Version 3.0\ncube\n" + ("BINARY" if binary else "ASCII") + "\nDATASET UNSTRUCTURED_GRID\n"
    body = b""
    if binary:
        body += f"POINTS {len(CUBE)} float\n".encode() + b"".join(struct.pack(">3f", *p) for p in CUBE) + b"\n"
        body += f"CELLS {len(TETS)} {5 * len(TETS)}\n".encode() + b"".join(struct.pack(">5i", 4, *t) for t in TETS) + b"\n"
        body += f"CELL_TYPES {len(TETS)}\n".encode() + b"".join(struct.pack(">i", 10) for _ in TETS) + b"\n"
        body += f"POINT_DATA {len(CUBE)}\nSCALARS s float 1\nLOOKUP_TABLE default\n".encode()
        body += b"".join(struct.pack(">f", value(p)) for p in CUBE) + b"\n"
        return head.encode() + body
    s = head + f"POINTS {len(CUBE)} float\n" + "\n".join("%g %g %g" % p for p in CUBE) + "\n"
    s += f"CELLS {len(TETS)} {5 * len(TETS)}\n" + "\n".join("4 %d %d %d %d" % t for t in TETS) + "\n"
    s += f"CELL_TYPES {len(TETS)}\n" + "\n".join("10" for _ in TETS) + "\n"
    s += f"POINT_DATA {len(CUBE)}\nSCALARS s float 1\nLOOKUP_TABLE default\n" + " ".join(str(value(p)) for p in CUBE) + "\n"
    s += f"CELL_DATA {len(TETS)}\nSCALARS c double\nLOOKUP_TABLE default\n" + " ".join(str(i) for i in range(len(TETS))) + "\n"
    return s.encode()


def vtk_hexahedron_v5():
    s = "# vtk DataFile Version 5.1\nhex\nASCII\nDATASET UNSTRUCTURED_GRID\n"
    s += f"POINTS {len(CUBE)} double\n" + "\n".join("%g %g %g" % p for p in CUBE) + "\n"
    s += "CELLS 2 8\nOFFSETS vtktypeint64\n0 8\nCONNECTIVITY vtktypeint64\n0 1 2 3 4 5 6 7\nCELL_TYPES 1\n12\n"
    s += "POINT_DATA 8\nVECTORS v float\n" + "\n".join("%g %g %g" % p for p in CUBE) + "\n"
    return s.encode()


def vtk_structured():
    return (b"# vtk DataFile Version 3.0\ngrid\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 2 2 2\nPOINTS 8 float\n"
            + "\n".join("%g %g %g" % (p[0], p[1], p[2]) for p in [(i, j, k) for k in range(2) for j in range(2) for i in range(2)]).encode()
            + b"\nPOINT_DATA 8\nSCALARS s float\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7\n")


def vtk_others():
    sp = b"# vtk DataFile Version 2.0\nimage\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nSPACING 0.5 2 1\nORIGIN 0 0 0\nPOINT_DATA 12\nSCALARS s float\nLOOKUP_TABLE default\n" + " ".join(str(i) for i in range(12)).encode() + b"\n"
    rg = b"# vtk DataFile Version 3.0\nrect\nBINARY\nDATASET RECTILINEAR_GRID\nDIMENSIONS 2 2 2\nX_COORDINATES 2 double\n" + struct.pack(">2d", 0, 1) + b"\nY_COORDINATES 2 double\n" + struct.pack(">2d", 0, 1) + b"\nZ_COORDINATES 2 float\n" + struct.pack(">2f", 0, 1) + b"\nPOINT_DATA 8\nSCALARS s double 1\nLOOKUP_TABLE default\n" + struct.pack(">8d", *range(8)) + b"\n"
    return sp, rg


# ---- VTK XML ------------------------------------------------------------------------------------
def vtu(fmt):
    pts = " ".join("%g %g %g" % p for p in CUBE)
    conn = " ".join(str(i) for t in TETS for i in t)
    offs = " ".join(str(4 * (i + 1)) for i in range(len(TETS)))
    types = " ".join("10" for _ in TETS)
    vals = " ".join(str(value(p)) for p in CUBE)
    if fmt == "ascii":
        arr = lambda t, n, c, v: f'<DataArray type="{t}" Name="{n}" NumberOfComponents="{c}" format="ascii">{v}</DataArray>\n'
        body = ("<PointData>" + arr("Float64", "s", 1, vals) + "</PointData><Points>" + arr("Float32", "Points", 3, pts)
                + "</Points><Cells>" + arr("Int64", "connectivity", 1, conn) + arr("Int64", "offsets", 1, offs)
                + arr("UInt8", "types", 1, types) + "</Cells>")
        appended = ""
    else:
        import base64
        blobs = []
        appended_bytes = b""

        def arr(t, n, c, packed):
            nonlocal appended_bytes
            off = len(appended_bytes)
            appended_bytes += struct.pack("<I", len(packed)) + packed
            return f'<DataArray type="{t}" Name="{n}" NumberOfComponents="{c}" format="appended" offset="{off}"/>\n'

        body = ("<PointData>" + arr("Float64", "s", 1, struct.pack(f"<{len(CUBE)}d", *[value(p) for p in CUBE])) + "</PointData><Points>"
                + arr("Float64", "Points", 3, struct.pack(f"<{3 * len(CUBE)}d", *[c for p in CUBE for c in p])) + "</Points><Cells>"
                + arr("Int32", "connectivity", 1, struct.pack(f"<{4 * len(TETS)}i", *[i for t in TETS for i in t]))
                + arr("Int32", "offsets", 1, struct.pack(f"<{len(TETS)}i", *[4 * (i + 1) for i in range(len(TETS))]))
                + arr("UInt8", "types", 1, bytes([10] * len(TETS))) + "</Cells>")
        appended = '<AppendedData encoding="raw">\n_'
    head = ('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt32">\n'
            f'<UnstructuredGrid><Piece NumberOfPoints="{len(CUBE)}" NumberOfCells="{len(TETS)}">\n')
    tail = "</Piece></UnstructuredGrid>\n"
    if fmt == "ascii":
        return (head + body + tail + "</VTKFile>\n").encode()
    return (head + body + tail).encode() + appended.encode() + appended_bytes + b"\n</AppendedData>\n</VTKFile>\n"


def vts():
    pts = [(i * 0.5, j * 2.0, k * 1.0) for k in range(2) for j in range(2) for i in range(3)]
    return ('<VTKFile type="StructuredGrid" version="1.0" byte_order="LittleEndian">\n'
            '<StructuredGrid WholeExtent="0 2 0 1 0 1"><Piece Extent="0 2 0 1 0 1">\n'
            '<PointData><DataArray type="Float64" Name="s" format="ascii">' + " ".join(str(sum(p)) for p in pts)
            + '</DataArray></PointData>\n<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">'
            + " ".join("%g %g %g" % p for p in pts) + "</DataArray></Points></Piece></StructuredGrid></VTKFile>\n").encode()


# ---- Gmsh ---------------------------------------------------------------------------------------
def gmsh2(binary):
    s = b"$MeshFormat\n2.2 " + (b"1" if binary else b"0") + b" 8\n"
    if binary:
        s += struct.pack("<i", 1) + b"\n"
    s += b"$EndMeshFormat\n$Nodes\n" + str(len(CUBE)).encode() + b"\n"
    for i, p in enumerate(CUBE):
        s += struct.pack("<i3d", i + 1, *p) if binary else ("%d %g %g %g\n" % ((i + 1,) + p)).encode()
    if binary:
        s += b"\n"
    s += b"$EndNodes\n$Elements\n" + str(len(TETS)).encode() + b"\n"
    if binary:
        s += struct.pack("<3i", 4, len(TETS), 2)
        for c, t in enumerate(TETS):
            s += struct.pack("<7i", c + 1, 99, 1, *[i + 1 for i in t])
        s += b"\n"
    else:
        for c, t in enumerate(TETS):
            s += ("%d 4 2 99 1 %d %d %d %d\n" % ((c + 1,) + tuple(i + 1 for i in t))).encode()
    s += b"$EndElements\n$NodeData\n1\n\"s\"\n1\n0.0\n3\n0\n1\n8\n"
    if binary:
        s += b"".join(struct.pack("<id", i + 1, value(p)) for i, p in enumerate(CUBE)) + b"\n"
    else:
        s += "".join("%d %g\n" % (i + 1, value(p)) for i, p in enumerate(CUBE)).encode()
    s += b"$EndNodeData\n"
    return s


def gmsh4():
    s = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 0 1\n1 0 0 0 1 1 1 0 0\n$EndEntities\n"
    s += f"$Nodes\n1 {len(CUBE)} 1 {len(CUBE)}\n3 1 0 {len(CUBE)}\n" + "".join(f"{i + 1}\n" for i in range(len(CUBE)))
    s += "".join("%g %g %g\n" % p for p in CUBE) + "$EndNodes\n"
    s += f"$Elements\n1 {len(TETS)} 1 {len(TETS)}\n3 1 4 {len(TETS)}\n"
    s += "".join("%d %d %d %d %d\n" % ((c + 1,) + tuple(i + 1 for i in t)) for c, t in enumerate(TETS)) + "$EndElements\n"
    return s.encode()


# ---- TetGen -------------------------------------------------------------------------------------
def tetgen():
    node = "# cube\n8 3 1 1\n" + "".join("%d %g %g %g %g 0\n" % ((i + 1,) + p + (value(p),)) for i, p in enumerate(CUBE))
    ele = "6 4 1\n" + "".join("%d %d %d %d %d %d\n" % ((c + 1,) + tuple(i + 1 for i in t) + (c % 2,)) for c, t in enumerate(TETS))
    node0 = "8 3 0 0\n" + "".join("%d %g %g %g\n" % ((i,) + p) for i, p in enumerate(CUBE))
    ele0 = "6 4 0\n" + "".join("%d %d %d %d %d\n" % ((c,) + t) for c, t in enumerate(TETS))
    return {"one_based": le16(len(node)) + node.encode() + ele.encode(), "zero_based": le16(len(node0)) + node0.encode() + ele0.encode()}


# ---- surfaces: selector byte 0 stl, 1 obj, 2 ply, 3 off, 4 poly --------------------------------
def normal(t):
    a, b, c = (CUBE[i] for i in t)
    u = [b[k] - a[k] for k in range(3)]
    v = [c[k] - a[k] for k in range(3)]
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


def surfaces():
    stl_a = "solid cube\n" + "".join(
        "facet normal %g %g %g\nouter loop\n" % normal(t) + "".join("vertex %g %g %g\n" % CUBE[i] for i in t) + "endloop\nendfacet\n"
        for t in TRIS) + "endsolid cube\n"
    stl_b = b"binary cube".ljust(80, b" ") + struct.pack("<I", len(TRIS)) + b"".join(
        struct.pack("<3f", *normal(t)) + b"".join(struct.pack("<3f", *CUBE[i]) for i in t) + b"\0\0" for t in TRIS)
    obj = "# cube\n" + "".join("v %g %g %g\n" % p for p in CUBE) + "".join("f %d %d %d %d\n" % tuple(i + 1 for i in q) for q in QUADS)
    ply_head = lambda fmt: (f"ply\nformat {fmt} 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
                            f"element face {len(TRIS)}\nproperty list uchar int vertex_indices\nend_header\n")
    ply_a = ply_head("ascii") + "".join("%g %g %g\n" % p for p in CUBE) + "".join("3 %d %d %d\n" % t for t in TRIS)
    ply_b = ply_head("binary_big_endian").encode() + b"".join(struct.pack(">3f", *p) for p in CUBE) + b"".join(
        struct.pack(">B3i", 3, *t) for t in TRIS)
    off = "OFF\n8 6 0\n" + "".join("%g %g %g\n" % p for p in CUBE) + "".join("4 %d %d %d %d\n" % q for q in QUADS)
    poly = "8 3 0 0\n" + "".join("%d %g %g %g\n" % ((i + 1,) + p) for i, p in enumerate(CUBE)) + "6 0\n" + "".join(
        "1\n4 %d %d %d %d\n" % tuple(i + 1 for i in q) for q in QUADS) + "0\n"
    return {"stl_ascii": b"\0" + stl_a.encode(), "stl_binary": b"\0" + stl_b, "obj": b"\1" + obj.encode(),
            "ply_ascii": b"\2" + ply_a.encode(), "ply_binary": b"\2" + ply_b, "off": b"\3" + off.encode(), "poly": b"\4" + poly.encode()}


# ---- scattered points: selector byte 0 csv, 1 xyz ----------------------------------------------
def points():
    pts = CUBE + [(0.5, 0.5, 0.5), (0.25, 0.75, 0.5)]
    csv = "x,y,z,temp\n" + "".join("%g,%g,%g,%g\n" % (p + (value(p),)) for p in pts)
    xyz = "# x y z value\n" + "".join("%g %g %g %g\n" % (p + (value(p),)) for p in pts)
    return {"csv": b"\0" + csv.encode(), "xyz": b"\1" + xyz.encode()}


# ---- render JSON --------------------------------------------------------------------------------
def transfer_functions():
    return {
        "rgb": json.dumps([{"Name": "ramp", "ColorSpace": "RGB", "RGBPoints": [0, 0, 0, 1, 0.5, 0, 1, 0, 1, 1, 0, 0],
                             "Points": [0, 0, 0.5, 0, 1, 2, 0.5, 0], "NanColor": [1, 1, 0]}]).encode(),
        "lab_sharp": json.dumps({"Name": "lab", "ColorSpace": "Lab", "RGBPoints": [-1, 0.2, 0.3, 0.7, 3, 0.7, 0.0, 0.1],
                                 "Points": [-1, 0, 0.3, 0.7, 3, 5, 0.5, 0.2]}).encode(),
        "diverging": json.dumps([{"ColorSpace": "Diverging", "RGBPoints": [0, 0.23, 0.299, 0.754, 1, 0.706, 0.016, 0.15]}]).encode(),
        "hsv": json.dumps([{"ColorSpace": "HSV", "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1], "Points": [0, 1, 0.5, 1, 1, 1, 0.5, 0]}]).encode(),
    }


def cameras():
    return {
        "perspective": json.dumps({"position": [0, -3, 1.5], "focal_point": [0, 0, 0], "view_up": [0, 0, 1], "view_angle": 30}).encode(),
        "ortho": json.dumps({"position": [1, 2, 3], "focal_point": [0.5, 0.5, 0.5], "view_up": [0, 1, 0], "orthographic": True,
                             "parallel_scale": 2.5}).encode(),
    }


def shared_slices(data):
    """(target, name, bytes) leading slices of the shared files, with the target's prefix bytes."""
    if not data or not data.is_dir():
        return []
    take = lambda name, n: (data / name).read_bytes()[:n] if (data / name).exists() else None
    out = []
    for name in ("blow.vtk", "tetraMesh.vtk", "uGridEx.vtk"):
        b = take(name, 3000)
        if b:
            out.append(("vtk_legacy", "shared_" + name, b))
    b = take("can.vtu", 3000)
    if b:
        out.append(("vtk_xml", "shared_can.vtu", b"\0" + b))
    for name, prefix in (("Vase.stl", b"\0"), ("cow.obj", b"\1")):
        b = take(name, 2000)
        if b:
            out.append(("surface", "shared_" + name, prefix + b))
    g = take("bluntfinxyz.bin", 1500)
    q = take("bluntfinq.bin", 1500)
    if g and q:
        out.append(("plot3d", "shared_bluntfin", b"\0" + le16(len(g)) + g + q))
    g = take("postxyz.bin", 1500)
    if g:
        out.append(("plot3d", "shared_post", b"\0" + le16(len(g)) + g))
    return out


def main():
    out = Path(sys.argv[1])
    data = Path(sys.argv[2]) if len(sys.argv) > 2 else None
    sp, rg = vtk_others()
    corpora = {
        "plot3d": plot3d_seeds(),
        "vtk_legacy": {"unstructured_ascii": vtk_unstructured(False), "unstructured_binary": vtk_unstructured(True),
                       "hexahedron_v5": vtk_hexahedron_v5(), "structured": vtk_structured(), "points": sp, "rectilinear": rg},
        "vtk_xml": {"ascii_vtu": b"\0" + vtu("ascii"), "appended_vtu": b"\0" + vtu("appended"), "vts": b"\1" + vts()},
        "gmsh": {"v2_ascii": gmsh2(False), "v2_binary": gmsh2(True), "v4_ascii": gmsh4()},
        "tetgen": tetgen(),
        "surface": surfaces(),
        "points": points(),
        "transfer_function": transfer_functions(),
        "camera": cameras(),
    }
    for target, name, b in shared_slices(data):
        corpora[target][name] = b
    for target, seeds in corpora.items():
        d = out / target
        d.mkdir(parents=True, exist_ok=True)
        for name, b in seeds.items():
            (d / name).write_bytes(b)
    print("make_seeds: %d seeds for %d targets in %s" % (sum(map(len, corpora.values())), len(corpora), out))


if __name__ == "__main__":
    main()
