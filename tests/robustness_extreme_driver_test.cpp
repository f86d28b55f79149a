// Extreme numerical cases (issue 8, acceptance 3), one test each, named after issue 8's list.
// Covered elsewhere and not repeated here:
//  - a camera inside the mesh: the "inside" view of every RenderStiff case (render_stiff_test.cpp)
//    and RenderBluntFin.CameraCloseToAndInsideTheMesh (render_fin_driver_test.cpp);
//  - opacity x1e6 / x1e-6: RenderStiff.ExtremeOpacityScales, RenderBluntFin.OpacityScaledByOneMillionEitherWay;
//  - an isovalue at a few dozen vertex values of a lattice: QueryWeld.WatertightWhenIsovalueEqualsManyVertexValues;
//  - zero-volume tets: RenderStiff.FlatTets*, RenderBluntFin.ZeroVolumeTetsOfTheCollapsedGrid.
// The meshes are rectilinear grids split into 6 Kuhn tets per box (conforming for any spacing),
// written in code, so the expected results are known exactly: a linear field's isosurface is a
// plane section of the box, and the piecewise-linear interpolant reproduces a linear field.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>

#include "metacell/render.hpp"
#include "query_driver_support.hpp"
#include "render_test_support.hpp"
#include "test_files.hpp"

namespace mr = metacell::render;
using metacell::testing::expect_close;
namespace fs = std::filesystem;

namespace {

const fs::path kDir = metacell::testing::scratch_dir("robustness_extreme_driver_test-" + std::to_string(::getpid()));
const fs::path kBin = METACELL_BINARY_DIR;

using Point = std::array<double, 3>;
using FieldFunction = std::function<double(const Point&)>;

std::vector<double> ticks(int n, double lo, double hi) {
  std::vector<double> t;
  for (int i = 0; i <= n; ++i) t.push_back(lo + (hi - lo) * i / n);
  return t;
}

// Boxes between consecutive ticks, each split into the 6 Kuhn tets of its main diagonal.
metacell::TetMesh kuhn_grid(const std::array<std::vector<double>, 3>& axis, const std::vector<std::pair<std::string, FieldFunction>>& fields,
                            Point offset = {0, 0, 0}) {
  metacell::TetMesh mesh;
  const std::size_t nx = axis[0].size(), ny = axis[1].size(), nz = axis[2].size();
  const auto id = [&](std::size_t i, std::size_t j, std::size_t k) { return static_cast<std::int64_t>(i + nx * (j + ny * k)); };
  for (const auto& [name, f] : fields) mesh.fields.push_back({name, "", {}, true});
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t j = 0; j < ny; ++j)
      for (std::size_t i = 0; i < nx; ++i) {
        const Point p{axis[0][i], axis[1][j], axis[2][k]};
        mesh.points.push_back({p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]});
        for (std::size_t f = 0; f < fields.size(); ++f) mesh.fields[f].values.push_back(fields[f].second(p));
      }
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (std::size_t k = 0; k + 1 < nz; ++k)
    for (std::size_t j = 0; j + 1 < ny; ++j)
      for (std::size_t i = 0; i + 1 < nx; ++i)
        for (const auto& perm : perms) {
          std::size_t c[3] = {i, j, k};
          std::array<std::int64_t, 4> tet{id(i, j, k), 0, 0, 0};
          for (int s = 0; s < 3; ++s) {
            ++c[perm[s]];
            tet[static_cast<std::size_t>(s) + 1] = id(c[0], c[1], c[2]);
          }
          const auto& pt = mesh.points;
          if (metacell::signed_volume6(pt[tet[0]], pt[tet[1]], pt[tet[2]], pt[tet[3]]) < 0) std::swap(tet[2], tet[3]);
          mesh.tets.push_back(tet);
        }
  mesh.points_need_float64 = metacell::points_need_float64(mesh.points, metacell::tets_of(mesh.tets));
  return mesh;
}

std::array<std::vector<double>, 3> cube_axes(int n) { return {ticks(n, -1, 1), ticks(n, -1, 1), ticks(n, -1, 1)}; }

double radius(const Point& p) { return std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]); }

fs::path write(const metacell::TetMesh& mesh, const std::string& name, std::int64_t metacell_cells = 300) {
  metacell::format::register_zstd_filter();
  metacell::preprocess::Options pre;
  pre.metacell_cells = metacell_cells;
  metacell::format::WriteOptions options;
  options.overwrite = true;
  metacell::format::Provenance provenance;
  provenance.sources = {"robustness_extreme_driver_test"};
  provenance.creation_time = "2000-01-01T00:00:00Z";  // byte-identical reruns
  const fs::path out = kDir / name;
  metacell::preprocess::write_container(mesh, out, pre, options, provenance);
  return out;
}

// Watertight and consistently oriented inside the box: an edge off the box's faces is used once
// in each direction; an edge on a face of the box (where the surface is cut open) once in all.
struct EdgeReport {
  std::int64_t interior_bad = 0, boundary_bad = 0;
};
EdgeReport check_edges(const query_test::mq::Surface& s, const Point& lo, const Point& hi) {
  std::map<std::pair<std::int64_t, std::int64_t>, std::pair<int, int>> uses;
  for (const auto& t : s.triangles)
    for (int e = 0; e < 3; ++e) {
      const std::int64_t a = t[static_cast<std::size_t>(e)], b = t[static_cast<std::size_t>((e + 1) % 3)];
      auto& u = uses[{std::min(a, b), std::max(a, b)}];
      (a < b ? u.first : u.second) += 1;
    }
  const auto on_face = [&](const Point& p, const Point& q) {
    for (int a = 0; a < 3; ++a)
      for (double plane : {lo[a], hi[a]})
        if (std::abs(p[a] - plane) < 1e-9 && std::abs(q[a] - plane) < 1e-9) return true;
    return false;
  };
  EdgeReport r;
  for (const auto& [edge, u] : uses) {
    if (on_face(s.points[edge.first], s.points[edge.second])) r.boundary_bad += u.first + u.second == 1 ? 0 : 1;
    else r.interior_bad += (u.first == 1 && u.second == 1) ? 0 : 1;
  }
  return r;
}

void expect_watertight(const query_test::mq::Surface& s, const std::string& what, const Point& lo = {-1, -1, -1},
                       const Point& hi = {1, 1, 1}) {
  ASSERT_FALSE(s.triangles.empty()) << what;
  const EdgeReport r = check_edges(s, lo, hi);
  EXPECT_EQ(r.interior_bad, 0) << what << ": interior edges not used once each way";
  EXPECT_EQ(r.boundary_bad, 0) << what << ": edges on the box not used exactly once";
}

std::size_t non_finite(const mr::Image& image) {
  std::size_t bad = 0;
  for (float v : image.rgba) bad += std::isfinite(v) ? 0 : 1;
  return bad;
}

double mean_alpha(const mr::Image& image) {
  double sum = 0;
  for (std::size_t i = 3; i < image.rgba.size(); i += 4) sum += image.rgba[i];
  return sum / static_cast<double>(image.rgba.size() / 4);
}

mr::TransferFunction ramp(double lo, double hi, double tau = 1.5) {
  mr::TransferFunction tf;
  tf.color_x = {lo, hi};
  tf.color = {mr::Vec3{0.1, 0.3, 0.9}, mr::Vec3{0.9, 0.6, 0.1}};
  tf.opacity_x = {lo, 0.5 * (lo + hi), hi};
  tf.opacity = {tau, 0.3 * tau, tau};
  return tf;
}

mr::Image tiles(metacell::format::ContainerReader& reader, const mr::TransferFunction& tf, const mr::View& view) {
  mr::RenderOptions o;
  o.tiles_x = 3;
  o.tiles_y = 2;
  mr::TileStats stats;
  return mr::render_tiles(reader, 0, tf, view, o, stats);
}

// Tiles against the reference, both finite; returns the tile image.
mr::Image expect_matches_reference(metacell::format::ContainerReader& reader, const mr::TransferFunction& tf,
                                   const mr::View& view, const std::string& what) {
  const mr::Image image = tiles(reader, tf, view), ref = mr::render_reference(reader, 0, tf, view);
  EXPECT_EQ(non_finite(image), 0u) << what;
  EXPECT_EQ(non_finite(ref), 0u) << what << ", reference";
  expect_close(image, ref, what);
  return image;
}

mr::View oblique_view(const metacell::format::ContainerReader& reader, int pixels) {
  return mr::View(mr::orbit(mr::default_camera(reader.info().bounds), 25, 15, 1.3), pixels, pixels);
}

struct CommandResult {
  int code = -1;
  std::string err;
};

// A command line (mpirun ... or metacell ...), stderr kept.
CommandResult shell(const std::string& command) {
  const fs::path err = kDir / "stderr.txt";
  const std::string full = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_pml=ob1 OMPI_MCA_btl=self,vader "
                           "OMPI_MCA_mtl=^ofi,psm2 OMPI_MCA_osc=^ucx " + command + " >/dev/null 2>" + err.string();
  const int status = std::system(full.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), query_test::slurp(err)};
}

std::string mpirun(int ranks, const std::string& program) {
  return "mpirun --oversubscribe -np " + std::to_string(ranks) + " " + (kBin / program).string() + " ";
}

class Extreme : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->failed_test_count()) fs::remove_all(kDir);
  }
};

}  // namespace

// Boxes with one layer of thickness 5e-19 at z = 0 (the plane z = 0 is the only place where so
// thin a layer is representable next to coordinates of order 1): its tets have 1e-18 of the volume
// of their neighbours (h = 0.5). The container keeps every one and is written byte-identically
// twice; the plane section through the layer has the exact area and is watertight, so is the
// sphere, whose area equals that of the grid without the layer; the image has no NaN and agrees
// with the reference and with the image of the grid without the layer.
TEST_F(Extreme, SliverVolume1e18) {
  const double thickness = 0.5e-18;
  std::array<std::vector<double>, 3> axes = cube_axes(4), plain = axes;
  axes[2] = {-1, -0.5, 0, thickness, 0.5, 1};
  const auto plane = [](const Point& p) { return p[2] + 0.3 * p[0]; };
  const metacell::TetMesh mesh = kuhn_grid(axes, {{"plane", plane}, {"Radius", radius}});
  const metacell::TetMesh reference_mesh = kuhn_grid(plain, {{"plane", plane}, {"Radius", radius}});
  double smallest = 1e300, largest = 0;
  for (const auto& t : mesh.tets) {
    const double v = metacell::signed_volume6(mesh.points[t[0]], mesh.points[t[1]], mesh.points[t[2]], mesh.points[t[3]]);
    ASSERT_GT(v, 0);
    smallest = std::min(smallest, v);
    largest = std::max(largest, v);
  }
  EXPECT_NEAR(smallest / largest, 1e-18, 1e-20) << "the slivers' volume relative to their neighbours";
  EXPECT_NO_THROW(metacell::check_conformity(mesh));

  const fs::path a = write(mesh, "sliver_a.hdf"), b = write(mesh, "sliver_b.hdf");
  EXPECT_EQ(query_test::slurp(a), query_test::slurp(b)) << "the same mesh must give the same bytes";
  const fs::path plain_container = write(reference_mesh, "sliver_plain.hdf");
  metacell::format::ContainerReader reader(a);
  EXPECT_EQ(reader.info().cells, static_cast<std::int64_t>(mesh.tets.size())) << "no sliver may be dropped";

  // z + 0.3 x = 0 crosses the layer along x = 0; its section of [-1,1]^3 is 2 x 2 sqrt(1.09).
  const auto section = query_test::reference_surface(a, "plane", 0.0);
  expect_watertight(section, "plane through the slivers");
  EXPECT_NEAR(query_test::mq::surface_area(section), 4 * std::sqrt(1.09), 1e-12);
  const auto sphere = query_test::reference_surface(a, "Radius", 0.6);
  expect_watertight(sphere, "sphere through the slivers");
  EXPECT_NEAR(query_test::mq::surface_area(sphere),
              query_test::mq::surface_area(query_test::reference_surface(plain_container, "Radius", 0.6)), 1e-9);

  const mr::View view = oblique_view(reader, 40);
  const mr::TransferFunction tf = ramp(-1.3, 1.3);
  const mr::Image image = expect_matches_reference(reader, tf, view, "slivers");
  EXPECT_GT(mean_alpha(image), 0.1);
  metacell::format::ContainerReader plain_reader(plain_container);
  expect_close(image, tiles(plain_reader, tf, view), "slivers against the grid without them");
}

// The same grid shifted by 1e8 along every axis: float32 would round the coordinates to 8, so
// float64 is chosen; the surface has the area of the unshifted one, and the image (default camera,
// which follows the bounds) equals the unshifted image within the acceptance bounds.
TEST_F(Extreme, CoordinatesOffset1e8) {
  const Point offset{1e8, 1e8, 1e8};
  const metacell::TetMesh near = kuhn_grid(cube_axes(6), {{"Radius", radius}});
  const metacell::TetMesh far = kuhn_grid(cube_axes(6), {{"Radius", radius}}, offset);
  EXPECT_FALSE(near.points_need_float64);
  EXPECT_TRUE(far.points_need_float64) << "1e8 + 1/3 is not representable in float32";
  const fs::path near_file = write(near, "offset_near.hdf"), far_file = write(far, "offset_far.hdf");
  metacell::format::ContainerReader near_reader(near_file), far_reader(far_file);
  EXPECT_EQ(far_reader.info().point_precision, metacell::format::Precision::float64);

  const auto s_near = query_test::reference_surface(near_file, "Radius", 0.6);
  const auto s_far = query_test::reference_surface(far_file, "Radius", 0.6);
  ASSERT_EQ(s_far.triangles.size(), s_near.triangles.size());
  expect_watertight(s_far, "sphere offset by 1e8", {1e8 - 1, 1e8 - 1, 1e8 - 1}, {1e8 + 1, 1e8 + 1, 1e8 + 1});
  const double area = query_test::mq::surface_area(s_near);
  EXPECT_NEAR(query_test::mq::surface_area(s_far), area, 1e-6 * area);
  double worst = 0;
  for (std::size_t i = 0; i < s_far.points.size(); ++i)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(s_far.points[i][c] - 1e8 - s_near.points[i][c]));
  EXPECT_LT(worst, 1e-7) << "points of the offset surface, shifted back";

  const mr::TransferFunction tf = metacell::testing::radius_test_tf();
  const mr::Image shifted = expect_matches_reference(far_reader, tf, oblique_view(far_reader, 40), "offset 1e8");
  expect_close(shifted, tiles(near_reader, tf, oblique_view(near_reader, 40)), "offset 1e8 against unshifted");
  EXPECT_GT(mean_alpha(shifted), 0.1);
}

// The field scaled by 1e-30 and by 1e30: isosurfaces at the scaled isovalues are the unscaled
// ones (same triangles, same points), and a transfer function scaled along gives the same image.
TEST_F(Extreme, ScalarRanges1e30And1eMinus30) {
  const metacell::TetMesh unit = kuhn_grid(cube_axes(6), {{"Radius", radius}});
  const fs::path unit_file = write(unit, "scale_1.hdf");
  const auto s_unit = query_test::reference_surface(unit_file, "Radius", 0.6);
  metacell::format::ContainerReader unit_reader(unit_file);
  const mr::View view = oblique_view(unit_reader, 32);
  const mr::TransferFunction unit_tf = metacell::testing::radius_test_tf();
  const mr::Image unit_image = tiles(unit_reader, unit_tf, view);
  for (double scale : {1e-30, 1e30}) {
    const std::string what = "scale " + std::to_string(std::log10(scale));
    const metacell::TetMesh scaled = kuhn_grid(cube_axes(6), {{"Radius", [scale](const Point& p) { return scale * radius(p); }}});
    const fs::path file = write(scaled, "scale_" + std::to_string(static_cast<int>(std::log10(scale))) + ".hdf");
    metacell::format::ContainerReader reader(file);
    EXPECT_EQ(reader.stab(0, 0.6 * scale), unit_reader.stab(0, 0.6)) << what << ": active meta-cells";
    const auto s = query_test::reference_surface(file, "Radius", 0.6 * scale);
    ASSERT_EQ(s.triangles, s_unit.triangles) << what;
    double worst = 0;
    for (std::size_t i = 0; i < s.points.size(); ++i)
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(s.points[i][c] - s_unit.points[i][c]));
    EXPECT_LT(worst, 1e-12) << what;
    mr::TransferFunction tf = unit_tf;
    for (double& x : tf.color_x) x *= scale;
    for (double& x : tf.opacity_x) x *= scale;
    const mr::Image image = expect_matches_reference(reader, tf, view, what);
    expect_close(image, unit_image, what + " against unscaled");
  }
}

// The plane z = 0 of a 48 x 48 x 4 grid holds 2401 vertices, every one at the isovalue 0 of the
// field z: the surface is the square of area 4, watertight, and metacell-query (a host and two
// workers, meta-cells split along the plane) gives the same triangles as welding in process.
TEST_F(Extreme, IsovalueEqualToThousandsOfVertexValues) {
  const std::array<std::vector<double>, 3> axes{ticks(48, -1, 1), ticks(48, -1, 1), ticks(4, -1, 1)};
  const metacell::TetMesh mesh = kuhn_grid(axes, {{"z", [](const Point& p) { return p[2]; }}});
  std::int64_t on_iso = 0;
  for (double v : mesh.fields[0].values) on_iso += v == 0.0 ? 1 : 0;
  ASSERT_EQ(on_iso, 49 * 49);
  const fs::path file = write(mesh, "ties.hdf", 500);
  const auto s = query_test::reference_surface(file, "z", 0.0);
  expect_watertight(s, "plane of ties");
  EXPECT_NEAR(query_test::mq::surface_area(s), 4.0, 1e-12);
  const fs::path ply = kDir / "ties.ply";
  const CommandResult r = shell(mpirun(3, "metacell-query") + file.string() + " --iso 0 -o " + ply.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto from_driver = query_test::mq::read_ply(ply);
  EXPECT_EQ(from_driver.triangles.size(), s.triangles.size());
  EXPECT_NEAR(query_test::mq::surface_area(from_driver), 4.0, 1e-12);
  expect_watertight(from_driver, "plane of ties, metacell-query");
}

// Attenuation x1e9: every ray is opaque within ~1e-9 of where it enters, so a pixel is the colour
// at the entry point (orthographic view down -z: the face z = 1, where the linear field is known).
// x1e-9: near the background. Both finite and as the reference. The view is shifted off the grid's
// symmetry so that no ray lies inside a tet face (x = y is one here), where the renderers still
// disagree (RenderStiff.RaysThroughEdgesAndVertices says why such rays are not covered).
TEST_F(Extreme, OpacityPerUnitLength1e9And1eMinus9) {
  const auto linear = [](const Point& p) { return p[0] + 2 * p[1] + 3 * p[2]; };
  const metacell::TetMesh mesh = kuhn_grid(cube_axes(6), {{"linear", linear}});
  metacell::format::ContainerReader reader(write(mesh, "opacity.hdf"));
  mr::Camera camera;
  camera.position = {0.0137, -0.0071, 5};
  camera.focal_point = {0.0137, -0.0071, 0};
  camera.view_up = {0, 1, 0};
  camera.orthographic = true;
  camera.parallel_scale = 1.25;
  const int pixels = 24;
  const mr::View view(camera, pixels, pixels);
  mr::TransferFunction dense = ramp(-6, 6), thin = ramp(-6, 6);
  dense.scale_opacity(1e9);
  thin.scale_opacity(1e-9);
  const mr::Image front = expect_matches_reference(reader, dense, view, "opacity x1e9");
  int covered = 0;
  for (int y = 0; y < pixels; ++y)
    for (int x = 0; x < pixels; ++x) {
      mr::Vec3 origin{}, direction{};
      view.ray(x, y, origin, direction);
      if (std::abs(origin[0]) >= 1 || std::abs(origin[1]) >= 1) continue;
      ++covered;
      const mr::Vec3 expected = ramp(-6, 6).color_at(linear({origin[0], origin[1], 1.0}));
      const float* px = &front.rgba[4 * (static_cast<std::size_t>(y) * pixels + static_cast<std::size_t>(x))];
      EXPECT_NEAR(px[3], 1.0, 1e-6) << x << "," << y;
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(px[c], expected[static_cast<std::size_t>(c)], 1e-5) << x << "," << y;
    }
  EXPECT_GT(covered, pixels * pixels / 2);
  mr::Image faint = expect_matches_reference(reader, thin, view, "opacity x1e-9");
  mr::Image faint_ref = mr::render_reference(reader, 0, thin, view);
  float peak = 0;
  for (std::size_t i = 3; i < faint.rgba.size(); i += 4) peak = std::max(peak, faint.rgba[i]);
  EXPECT_LT(peak, 1e-7) << "x1e-9 is near transparent";
  for (mr::Image* im : {&faint, &faint_ref})
    for (float& v : im->rgba) v *= 1e9f;
  expect_close(faint, faint_ref, "opacity x1e-9, scaled by 1e9");
}

// One tetrahedron, from a VTK file through `metacell ingest`, metacell-query and metacell-render.
// f = x + 2y + 3z on the unit corner tet: iso 0.5 cuts the triangle with intercepts 1/2, 1/4, 1/6.
TEST_F(Extreme, SingleTetMesh) {
  const fs::path vtk = kDir / "one_tet.vtk", container = kDir / "one_tet.hdf", ply = kDir / "one_tet.ply";
  metacell::testing::write_file(vtk,
                                "# vtk DataFile Version 3.0\none tet\nASCII\nDATASET UNSTRUCTURED_GRID\n"
                                "POINTS 4 double\n0 0 0\n1 0 0\n0 1 0\n0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n"
                                "POINT_DATA 4\nSCALARS f double 1\nLOOKUP_TABLE default\n0 1 2 3\n");
  CommandResult r = shell((kBin / "metacell").string() + " ingest " + vtk.string() + " -o " + container.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(shell((kBin / "metacell").string() + " verify " + container.string()).code, 0);
  metacell::format::ContainerReader reader(container);
  EXPECT_EQ(reader.info().cells, 1);
  EXPECT_EQ(reader.info().metacells, 1);
  for (int ranks : {1, 2}) {
    r = shell(mpirun(ranks, "metacell-query") + container.string() + " --iso 0.5 -o " + ply.string() + " --force");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto s = query_test::mq::read_ply(ply);
    ASSERT_EQ(s.triangles.size(), 1u);
    const double p = 0.5, q = 0.25, t = 1.0 / 6;
    EXPECT_NEAR(query_test::mq::surface_area(s), 0.5 * std::sqrt(p * p * q * q + q * q * t * t + t * t * p * p), 1e-12);
  }
  const fs::path tiled = kDir / "one_tet.pfm", reference = kDir / "one_tet_ref.pfm", png = kDir / "one_tet.png";
  r = shell(mpirun(2, "metacell-render") + container.string() + " --size 24x24 --tiles 2x2 --float " + tiled.string() +
            " -o " + png.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  r = shell(mpirun(1, "metacell-render") + container.string() + " --size 24x24 --reference --float " + reference.string() +
            " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const mr::Image image = mr::read_image(tiled);
  EXPECT_EQ(non_finite(image), 0u);
  expect_close(image, mr::read_image(reference), "single tet");
  double brightest = 0;
  for (std::size_t i = 0; i < image.rgba.size(); i += 4) brightest = std::max<double>(brightest, image.rgba[i]);
  EXPECT_GT(brightest, 0.05) << "the tet is visible";
  EXPECT_TRUE(fs::exists(png));
}

// An isovalue above the whole range: exit 0, a valid empty PLY and VTP, stats with 0 active
// meta-cells. A transfer function invisible everywhere: the background, and not one meta-cell read.
TEST_F(Extreme, AllMetaCellsInactive) {
  const metacell::TetMesh mesh = kuhn_grid(cube_axes(6), {{"Radius", radius}});
  const fs::path container = write(mesh, "inactive.hdf", 200);
  metacell::format::ContainerReader reader(container);
  ASSERT_GT(reader.info().metacells, 3);
  const fs::path ply = kDir / "none.ply", vtp = kDir / "none.vtp", stats = kDir / "none.json";
  CommandResult r = shell(mpirun(2, "metacell-query") + container.string() + " --iso 5 -o " + ply.string() + " --stats " +
                stats.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto empty = query_test::mq::read_ply(ply);
  EXPECT_TRUE(empty.points.empty());
  EXPECT_TRUE(empty.triangles.empty());
  const auto j = nlohmann::json::parse(query_test::slurp(stats));
  EXPECT_EQ(j["metacells_active"], nlohmann::json::array({0}));
  EXPECT_EQ(j["jobs"], 0);
  r = shell(mpirun(1, "metacell-query") + container.string() + " --iso -5 -o " + vtp.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string xml = query_test::slurp(vtp);
  EXPECT_NE(xml.find("NumberOfPoints=\"0\""), std::string::npos) << xml.substr(0, 400);
  EXPECT_NE(xml.find("NumberOfPolys=\"0\""), std::string::npos);
  EXPECT_NE(xml.find("</VTKFile>"), std::string::npos);

  const fs::path tf = kDir / "invisible.json", png = kDir / "invisible.png", render_stats = kDir / "invisible_stats.json";
  metacell::testing::write_file(tf, R"([{"Name": "invisible", "ColorSpace": "RGB", "RGBPoints": [0, 1, 1, 1, 2, 1, 0, 0],
                                         "Points": [0, 0, 0.5, 0, 2, 0, 0.5, 0]}])");
  r = shell(mpirun(2, "metacell-render") + container.string() + " --tf " + tf.string() +
            " --size 20x20 --tiles 2x2 --background 0.2,0.4,0.6 -o " + png.string() + " --stats " + render_stats.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const mr::Image image = mr::read_image(png);
  for (std::size_t i = 0; i < image.rgba.size(); i += 4) {
    ASSERT_NEAR(image.rgba[i], 0.2, 0.5 / 255) << i / 4;
    ASSERT_NEAR(image.rgba[i + 1], 0.4, 0.5 / 255) << i / 4;
    ASSERT_NEAR(image.rgba[i + 2], 0.6, 0.5 / 255) << i / 4;
  }
  const auto rs = nlohmann::json::parse(query_test::slurp(render_stats));
  EXPECT_EQ(rs["totals"]["metacells_read"], 0);
  EXPECT_GT(rs["totals"]["metacells_invisible"].get<long long>(), 0);
}

// A 1x1 image: its one ray through the middle of the mesh, as the reference, not empty. (The ray
// misses the centre: there it would run along the edge all Kuhn tets of the box share.)
TEST_F(Extreme, ImageOf1x1) {
  const metacell::TetMesh mesh = kuhn_grid(cube_axes(5), {{"Radius", radius}});
  metacell::format::ContainerReader reader(write(mesh, "one_pixel.hdf"));
  mr::Camera camera = mr::default_camera(reader.info().bounds);
  for (double& c : camera.focal_point) c += 0.0231;
  for (double& c : camera.position) c += 0.0231;
  const mr::View view(camera, 1, 1);
  const mr::Image image = expect_matches_reference(reader, metacell::testing::radius_test_tf(), view, "1x1");
  ASSERT_EQ(image.rgba.size(), 4u);
  EXPECT_GT(image.rgba[3], 0.1);
  const fs::path png = kDir / "one_pixel.png";
  const CommandResult r = shell(mpirun(2, "metacell-render") + (kDir / "one_pixel.hdf").string() + " --size 1x1 -o " + png.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(mr::read_image(png).width, 1);
}

// An 8192x8192 image: each worker renders into tile-sized buffers, so its peak memory stays far
// below the 1 GiB the float image takes (the host alone assembles it, and renders tiles beside). The bound asserted, 256 MiB,
// is the renderer's worker target; a worker holding the whole image would exceed it fourfold.
TEST_F(Extreme, ImageOf8192x8192WorkerMemoryBoundedByTiles) {
  const metacell::TetMesh mesh = kuhn_grid(cube_axes(4), {{"Radius", radius}});
  const fs::path container = write(mesh, "huge_image.hdf");
  const fs::path png = kDir / "huge.png", stats = kDir / "huge_stats.json";
  const CommandResult r = shell(mpirun(2, "metacell-render") + container.string() + " --size 8192x8192 --tiles 64x64 -o " +
                                png.string() + " --stats " + stats.string() + " --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(query_test::slurp(stats));
  ASSERT_EQ(j["workers"].size(), 2u) << j.dump();  // the host renders tiles too, but it holds the image
  ASSERT_EQ(j["workers"][1]["rank"].get<int>(), 1) << j.dump();
  EXPECT_GT(j["workers"][1]["tiles"].get<int>(), 0) << j.dump();
  const auto worker_rss = j["workers"][1]["peak_rss_bytes"].get<std::int64_t>();
  EXPECT_GT(worker_rss, 0);
#if !defined(__SANITIZE_ADDRESS__)  // ASan's shadow memory inflates resident size
  EXPECT_LT(worker_rss, std::int64_t{256} << 20) << "the worker must not hold the whole image";
#endif
  const mr::Image image = mr::read_image(png);
  ASSERT_EQ(image.width, 8192);
  ASSERT_EQ(image.height, 8192);
  const std::size_t centre = 4 * (std::size_t{4096} * 8192 + 4096);
  EXPECT_GT(image.rgba[centre] + image.rgba[centre + 1] + image.rgba[centre + 2], 0.05f) << "the mesh fills the middle of the view";
}
