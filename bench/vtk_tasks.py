"""VTK 9.1 side of the benchmark: one task per process, so every figure is a cold run.

Each task prints one JSON object on the last line of stdout; the harness parses it.
Tasks: makevtu, read, contour, render.
"""
import argparse
import json
import math
import sys
import time

T0 = time.perf_counter()  # as close to process start as Python allows


def now():
    return time.perf_counter() - T0


def emit(result):
    result["process_seconds"] = now()
    print(json.dumps(result))
    sys.stdout.flush()


def read_vtu(path):
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def task_makevtu(args):
    """Container -> raw-appended, uncompressed VTU of distinct points (welded by GlobalPointId)."""
    import numpy as np
    from vtkmodules.vtkIOHDF import vtkHDFReader
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid, vtkCellArray, VTK_TETRA
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.util import numpy_support as ns

    reader = vtkHDFReader()
    reader.SetFileName(args.input)
    reader.Update()
    grid = reader.GetOutput()
    pd = grid.GetPointData()
    gid = ns.vtk_to_numpy(pd.GetArray("GlobalPointId")).astype(np.int64)
    field = ns.vtk_to_numpy(pd.GetArray(args.field))
    pts = ns.vtk_to_numpy(grid.GetPoints().GetData())
    n = int(gid.max()) + 1
    # A meta-cell stores copies of its foreign vertices: keep one copy per global id.
    upts = np.zeros((n, 3), dtype=pts.dtype)
    ufield = np.zeros(n, dtype=field.dtype)
    upts[gid] = pts
    ufield[gid] = field
    conn = ns.vtk_to_numpy(grid.GetCells().GetConnectivityArray()).astype(np.int64)
    offs = ns.vtk_to_numpy(grid.GetCells().GetOffsetsArray()).astype(np.int64)
    types = ns.vtk_to_numpy(grid.GetCellTypesArray())
    if not (types == VTK_TETRA).all():
        raise SystemExit("makevtu: expected tetrahedra only")
    conn = gid[conn]
    del grid, reader

    out = vtkUnstructuredGrid()
    points = vtkPoints()
    points.SetData(ns.numpy_to_vtk(upts, deep=1))
    out.SetPoints(points)
    cells = vtkCellArray()
    cells.SetData(ns.numpy_to_vtkIdTypeArray(offs, deep=1), ns.numpy_to_vtkIdTypeArray(conn, deep=1))
    out.SetCells(VTK_TETRA, cells)
    arr = ns.numpy_to_vtk(ufield, deep=1)
    arr.SetName(args.field)
    out.GetPointData().SetScalars(arr)

    writer = vtkXMLUnstructuredGridWriter()
    writer.SetFileName(args.output)
    writer.SetInputData(out)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()
    writer.SetCompressorTypeToNone()
    writer.SetHeaderTypeToUInt64()
    if not writer.Write():
        raise SystemExit("makevtu: writing %s failed" % args.output)
    q = [float(v) for v in np.quantile(ufield.astype(np.float64), [0.1, 0.3, 0.5, 0.7, 0.9])]
    emit({"cells": int(len(types)), "points": n, "quantiles": q,
          "range": [float(ufield.min()), float(ufield.max())]})


def task_read(args):
    t = now()
    grid = read_vtu(args.input)
    emit({"read_seconds": now() - t, "cells": grid.GetNumberOfCells(), "points": grid.GetNumberOfPoints()})


def task_contour(args):
    """Read the VTU once, then per isovalue vtkContour3DLinearGrid (merged points) and a binary PLY."""
    from vtkmodules.vtkFiltersCore import vtkContour3DLinearGrid
    from vtkmodules.vtkIOPLY import vtkPLYWriter
    t = now()
    grid = read_vtu(args.input)
    grid.GetPointData().SetActiveScalars(args.field)
    read_s = now() - t
    per_iso = []
    for k, v in enumerate(float(x) for x in args.iso.split(",")):
        t = now()
        f = vtkContour3DLinearGrid()
        f.SetInputData(grid)
        f.SetValue(0, v)
        f.MergePointsOn()
        f.ComputeScalarsOn()
        if args.sequential:
            f.SequentialProcessingOn()
        f.Update()
        surf = f.GetOutput()
        contour_s = now() - t
        t = now()
        w = vtkPLYWriter()
        w.SetFileName("%s_%d.ply" % (args.output, k))
        w.SetInputData(surf)
        w.SetFileTypeToBinary()
        w.Write()
        per_iso.append({"iso": v, "contour_seconds": contour_s, "write_seconds": now() - t,
                        "triangles": surf.GetNumberOfCells(), "points": surf.GetNumberOfPoints()})
    emit({"read_seconds": read_s, "cells": grid.GetNumberOfCells(), "per_iso": per_iso})


def load_preset(path):
    with open(path) as f:
        preset = json.load(f)
    return preset[0] if isinstance(preset, list) else preset


def bench_camera(bounds, view, width, height):
    """The camera of ../shared/bench/README.md, view k rotated 60*k degrees in azimuth."""
    from vtkmodules.vtkRenderingCore import vtkCamera
    centre = [(bounds[2 * i] + bounds[2 * i + 1]) / 2 for i in range(3)]
    half = [(bounds[2 * i + 1] - bounds[2 * i]) / 2 for i in range(3)]
    radius = math.sqrt(sum(h * h for h in half))
    d = [0.0, -1.0, 0.5]
    nd = math.sqrt(sum(x * x for x in d))
    d = [x / nd for x in d]
    dist = radius / math.sin(math.radians(15))
    cam = vtkCamera()
    cam.SetFocalPoint(*centre)
    cam.SetPosition(*[centre[i] + dist * d[i] for i in range(3)])
    cam.SetViewUp(0, 0, 1)
    cam.OrthogonalizeViewUp()
    cam.SetViewAngle(30)
    cam.Azimuth(60.0 * view)
    cam.OrthogonalizeViewUp()
    return cam


def task_render(args):
    """Volume-render the VTU with one VTK mapper; time the first and every later frame."""
    from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkVolume, vtkVolumeProperty,
                                             vtkRenderer, vtkRenderWindow, vtkWindowToImageFilter)
    from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
    from vtkmodules.vtkIOImage import vtkPNGWriter
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (factory overrides)
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
    from vtkmodules.vtkRenderingVolume import (vtkUnstructuredGridVolumeRayCastMapper,
                                               vtkUnstructuredGridVolumeZSweepMapper,
                                               vtkProjectedTetrahedraMapper,
                                               vtkUnstructuredGridLinearRayIntegrator,
                                               vtkUnstructuredGridPartialPreIntegration,
                                               vtkUnstructuredGridPreIntegration,
                                               vtkUnstructuredGridHomogeneousRayIntegrator)
    t = now()
    grid = read_vtu(args.input)
    grid.GetPointData().SetActiveScalars(args.field)
    read_s = now() - t

    preset = load_preset(args.tf)
    ctf = vtkColorTransferFunction()
    rgb = preset["RGBPoints"]
    for i in range(0, len(rgb), 4):
        ctf.AddRGBPoint(rgb[i], rgb[i + 1], rgb[i + 2], rgb[i + 3])
    otf = vtkPiecewiseFunction()
    op = preset["Points"]
    for i in range(0, len(op), 4):
        otf.AddPoint(op[i], op[i + 1], op[i + 2], op[i + 3])
    prop = vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    prop.SetScalarOpacityUnitDistance(1.0)
    prop.ShadeOff()
    prop.SetInterpolationTypeToLinear()

    if args.mapper == "raycast":
        mapper = vtkUnstructuredGridVolumeRayCastMapper()
        integrators = {"linear": vtkUnstructuredGridLinearRayIntegrator,
                       "partial": vtkUnstructuredGridPartialPreIntegration,
                       "preint": vtkUnstructuredGridPreIntegration,
                       "homogeneous": vtkUnstructuredGridHomogeneousRayIntegrator}
        if args.integrator:
            mapper.SetRayIntegrator(integrators[args.integrator]())
        mapper.SetImageSampleDistance(1.0)
        mapper.AutoAdjustSampleDistancesOff()
    elif args.mapper == "zsweep":
        mapper = vtkUnstructuredGridVolumeZSweepMapper()
        mapper.SetImageSampleDistance(1.0)
        mapper.AutoAdjustSampleDistancesOff()
    else:
        mapper = vtkProjectedTetrahedraMapper()
    mapper.SetInputData(grid)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    ren = vtkRenderer()
    ren.SetBackground(0, 0, 0)
    ren.AddVolume(volume)
    win = vtkRenderWindow()
    win.SetSize(args.width, args.height)
    win.AddRenderer(ren)
    win.SetMultiSamples(0)
    if args.offscreen:
        win.OffScreenRenderingOn()
    bounds = grid.GetBounds()
    frames = []
    for v in range(args.views):
        ren.SetActiveCamera(bench_camera(bounds, v, args.width, args.height))
        ren.ResetCameraClippingRange()
        t = now()
        win.Render()
        frames.append(now() - t)
        grab = vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.ReadFrontBufferOff()
        grab.Update()
        w = vtkPNGWriter()
        w.SetFileName("%s_%d.png" % (args.output, v))
        w.SetInputConnection(grab.GetOutputPort())
        w.Write()
    emit({"read_seconds": read_s, "frames": frames, "cells": grid.GetNumberOfCells()})


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="task", required=True)
    m = sub.add_parser("makevtu")
    m.add_argument("input")
    m.add_argument("output")
    m.add_argument("--field", default="Density")
    r = sub.add_parser("read")
    r.add_argument("input")
    c = sub.add_parser("contour")
    c.add_argument("input")
    c.add_argument("--iso", required=True)
    c.add_argument("--field", default="Density")
    c.add_argument("--sequential", action="store_true")
    c.add_argument("-o", "--output", required=True)
    v = sub.add_parser("render")
    v.add_argument("input")
    v.add_argument("--mapper", choices=["raycast", "zsweep", "pt"], required=True)
    v.add_argument("--integrator", choices=["linear", "partial", "preint", "homogeneous"])
    v.add_argument("--tf", required=True)
    v.add_argument("--field", default="Density")
    v.add_argument("--views", type=int, default=1)
    v.add_argument("--width", type=int, default=512)
    v.add_argument("--height", type=int, default=512)
    v.add_argument("--offscreen", action="store_true")
    v.add_argument("-o", "--output", required=True)
    args = p.parse_args()
    {"makevtu": task_makevtu, "read": task_read, "contour": task_contour, "render": task_render}[args.task](args)


if __name__ == "__main__":
    main()
