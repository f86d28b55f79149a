#!/usr/bin/env python3
"""metacell-query's surfaces as VTK 9.1 sees them.

The Blunt Fin is ingested with `metacell ingest`; metacell-query contours it with 3 ranks; VTK's own
vtkContourFilter contours the same tets, read from the container's /VTKHDF view by vtkHDFReader.
Both are marching tetrahedra on the same linear field, so the triangle counts and the areas must
agree (to float round-off); the PLY and VTP files must load in VTK's readers with the counts
the stats report.
"""
import json
import os
import shutil
import subprocess
import sys
import unittest

import vtk

BIN = os.environ.get("METACELL_BIN", "")
DATA = os.environ.get("METACELL_SHARED_DATA", "")
MPI_ENV = {
    "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1", "OMPI_MCA_pml": "ob1",
    "OMPI_MCA_btl": "self,vader", "OMPI_MCA_mtl": "^ofi,psm2", "OMPI_MCA_osc": "^ucx",
}
ISOS = [0.8, 1.5]


def run(args):
    result = subprocess.run(args, env={**os.environ, **MPI_ENV}, capture_output=True, text=True, timeout=120)
    if result.returncode != 0:
        raise AssertionError(f"{' '.join(args)} failed ({result.returncode}):\n{result.stderr}")
    return result


def area(polydata):
    triangles = vtk.vtkTriangleFilter()
    triangles.SetInputData(polydata)
    mass = vtk.vtkMassProperties()
    mass.SetInputConnection(triangles.GetOutputPort())
    mass.Update()
    return mass.GetSurfaceArea()


def non_manifold_edges(polydata):
    edges = vtk.vtkFeatureEdges()
    edges.SetInputData(polydata)
    edges.BoundaryEdgesOff()
    edges.FeatureEdgesOff()
    edges.ManifoldEdgesOff()
    edges.NonManifoldEdgesOn()
    edges.Update()
    return edges.GetOutput().GetNumberOfCells()


class QueryVtk(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = os.path.join(BIN, "test-scratch", f"query-vtk-{os.getpid()}")
        shutil.rmtree(cls.dir, ignore_errors=True)
        os.makedirs(cls.dir)
        cls.container = os.path.join(cls.dir, "bluntfin.hdf")
        run([os.path.join(BIN, "metacell"), "ingest", os.path.join(DATA, "bluntfinxyz.bin"),
             os.path.join(DATA, "bluntfinq.bin"), "-o", cls.container, "--metacell-size", "3000"])
        cls.stats_path = os.path.join(cls.dir, "s.json")
        run(["mpirun", "--oversubscribe", "-np", "3", os.path.join(BIN, "metacell-query"), cls.container,
             "--iso", ",".join(map(str, ISOS)), "--field", "Density", "-o", os.path.join(cls.dir, "s.ply"),
             "--normals", "--stats", cls.stats_path])
        run(["mpirun", "--oversubscribe", "-np", "2", os.path.join(BIN, "metacell-query"), cls.container,
             "--iso", ",".join(map(str, ISOS)), "--field", "Density", "-o", os.path.join(cls.dir, "s.vtp"),
             "--normals"])
        with open(cls.stats_path) as f:
            cls.stats = json.load(f)
        reader = vtk.vtkHDFReader()
        reader.SetFileName(cls.container)
        reader.Update()
        cls.grid = reader.GetOutput()

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def vtk_contour(self, iso):
        contour = vtk.vtkContourFilter()
        contour.SetInputData(self.grid)
        contour.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS, "Density")
        contour.SetValue(0, iso)
        contour.Update()
        return contour.GetOutput()

    def read_ply(self, k):
        reader = vtk.vtkPLYReader()
        reader.SetFileName(os.path.join(self.dir, f"s_{k}.ply"))
        reader.Update()
        return reader.GetOutput()

    def read_vtp(self, k):
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(os.path.join(self.dir, f"s_{k}.vtp"))
        reader.Update()
        return reader.GetOutput()

    def test_same_triangles_and_area_as_vtk(self):
        for k, iso in enumerate(ISOS):
            ours, theirs = self.read_ply(k), self.vtk_contour(iso)
            self.assertGreater(ours.GetNumberOfCells(), 1000)
            self.assertEqual(ours.GetNumberOfCells(), theirs.GetNumberOfCells(), f"iso {iso}")
            self.assertAlmostEqual(area(ours) / area(theirs), 1.0, delta=1e-6, msg=f"iso {iso}")

    def test_ten_isovalues_on_every_pure_tet_input(self):
        """Issue acceptance: tetraMesh.vtk, the Blunt Fin and B1 (refined once), 10 isovalues spread over
        the range, the same triangle count as vtkContourFilter and the same area to 1e-6."""
        cases = [
            ("tetraMesh", [os.path.join(DATA, "tetraMesh.vtk")], "scalars", []),
            ("bluntfin", [os.path.join(DATA, "bluntfinxyz.bin"), os.path.join(DATA, "bluntfinq.bin")], "Density", []),
            ("b1", [os.path.join(DATA, "bluntfinxyz.bin"), os.path.join(DATA, "bluntfinq.bin")], "Density",
             ["--refine", "1"]),
        ]
        for name, inputs, field, extra in cases:
            container = os.path.join(self.dir, "ten_" + name + ".hdf")
            run([os.path.join(BIN, "metacell"), "ingest", *inputs, "--field", field, "-o", container, *extra])
            reader = vtk.vtkHDFReader()
            reader.SetFileName(container)
            reader.Update()
            grid = reader.GetOutput()
            lo, hi = grid.GetPointData().GetArray(field).GetRange()
            isos = [lo + (hi - lo) * (k + 0.5) / 10 for k in range(10)]
            out = os.path.join(self.dir, "ten_" + name + ".ply")
            run(["mpirun", "--oversubscribe", "-np", "2", os.path.join(BIN, "metacell-query"), container,
                 "--iso", ",".join(repr(v) for v in isos), "--field", field, "-o", out])
            for k, iso in enumerate(isos):
                contour = vtk.vtkContourFilter()
                contour.SetInputData(grid)
                contour.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS, field)
                contour.SetValue(0, iso)
                contour.Update()
                theirs = contour.GetOutput()
                ply = vtk.vtkPLYReader()
                ply.SetFileName(os.path.join(self.dir, f"ten_{name}_{k}.ply"))
                ply.Update()
                ours = ply.GetOutput()
                self.assertEqual(ours.GetNumberOfCells(), theirs.GetNumberOfCells(), f"{name} iso {iso}")
                if theirs.GetNumberOfCells():
                    self.assertAlmostEqual(area(ours) / area(theirs), 1.0, delta=1e-6, msg=f"{name} iso {iso}")

    def test_ply_counts_match_the_stats_and_the_surface_is_manifold(self):
        for k in range(len(ISOS)):
            ours = self.read_ply(k)
            self.assertEqual(ours.GetNumberOfPoints(), self.stats["points"][k])
            self.assertEqual(ours.GetNumberOfCells(), self.stats["triangles"][k])
            self.assertEqual(non_manifold_edges(ours), 0)
            normals = ours.GetPointData().GetNormals()
            self.assertIsNotNone(normals, "the PLY normals must reach VTK")
            self.assertEqual(normals.GetNumberOfTuples(), ours.GetNumberOfPoints())

    def test_vtp_holds_the_same_surface_as_the_ply(self):
        for k, iso in enumerate(ISOS):
            ply, vtp = self.read_ply(k), self.read_vtp(k)
            self.assertEqual(vtp.GetNumberOfPoints(), ply.GetNumberOfPoints())
            self.assertEqual(vtp.GetNumberOfCells(), ply.GetNumberOfCells())
            for i in range(0, vtp.GetNumberOfPoints(), 97):  # vtkPLYReader keeps only float precision
                for a, b in zip(vtp.GetPoint(i), ply.GetPoint(i)):
                    self.assertAlmostEqual(a, b, delta=1e-6 * max(1.0, abs(a)))
            scalars = vtp.GetPointData().GetArray("scalar")
            self.assertIsNotNone(scalars)
            self.assertEqual(scalars.GetRange(), (iso, iso))
            self.assertIsNotNone(vtp.GetPointData().GetNormals())


if __name__ == "__main__":
    if not BIN or not DATA:
        sys.exit("METACELL_BIN and METACELL_SHARED_DATA must be set (ctest sets them)")
    unittest.main()
