"""Minimal binary little-endian PLY reader (vertices + triangle lists), enough for metacell's and VTK's."""
import numpy as np

TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "<i2", "int16": "<i2",
         "ushort": "<u2", "uint16": "<u2", "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4",
         "float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8"}


def read_ply(path):
    """Return (points Nx3 float64, triangles Mx3 int64)."""
    with open(path, "rb") as f:
        raw = f.read()
    end = raw.index(b"end_header") + len(b"end_header")
    end = raw.index(b"\n", end) + 1
    header = raw[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in header:
        raise ValueError(path + ": only binary_little_endian PLY is read here")
    elements, cur = [], None
    for line in header:
        w = line.split()
        if not w:
            continue
        if w[0] == "element":
            cur = {"name": w[1], "count": int(w[2]), "props": []}
            elements.append(cur)
        elif w[0] == "property" and cur is not None:
            cur["props"].append(w[1:])
    pos = end
    points = tris = None
    for el in elements:
        if el["name"] == "vertex":
            dt = np.dtype([(p[1], TYPES[p[0]]) for p in el["props"]])
            v = np.frombuffer(raw, dtype=dt, count=el["count"], offset=pos)
            pos += dt.itemsize * el["count"]
            points = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
        elif el["name"] == "face":
            p = el["props"][0]
            if len(el["props"]) != 1 or p[0] != "list":
                raise ValueError(path + ": face element must hold one list property")
            ct, it = np.dtype(TYPES[p[1]]), np.dtype(TYPES[p[2]])
            dt = np.dtype([("n", ct), ("v", it, (3,))])
            f = np.frombuffer(raw, dtype=dt, count=el["count"], offset=pos)
            if el["count"] and not (f["n"] == 3).all():
                raise ValueError(path + ": only triangles are read here")
            pos += dt.itemsize * el["count"]
            tris = f["v"].astype(np.int64)
        else:
            raise ValueError(path + ": unexpected element " + el["name"])
    return points, tris


def area(points, tris):
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()


def sphere_errors(path, r):
    """Area, relative area error vs 4 pi r^2, and max | |p| - r | over vertices, edge midpoints and
    centroids (a one-sided Hausdorff estimate: the chord sag peaks inside the triangles)."""
    pts, tris = read_ply(path)
    a = area(pts, tris)
    exact = 4 * np.pi * r * r
    dist = None
    if len(tris):
        p0, p1, p2 = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
        samples = np.concatenate([pts, (p0 + p1) / 2, (p1 + p2) / 2, (p2 + p0) / 2, (p0 + p1 + p2) / 3])
        dist = np.abs(np.linalg.norm(samples, axis=1) - r).max()
    return {"area": float(a), "area_rel_error": float(abs(a - exact) / exact),
            "max_distance": float(dist) if dist is not None else None, "triangles": int(len(tris))}
