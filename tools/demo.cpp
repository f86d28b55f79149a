// `metacell demo`: the embedded default end to end — synthetic mesh, container, one isosurface.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>

#include "commands.hpp"
#include "ingest_pipeline.hpp"
#include "metacell/query.hpp"

namespace metacell::tools {
namespace {

struct DemoOptions {
  std::string out = "metacell-demo";
  int size = 48;
  double iso = 0.6;
  bool force = false;
};

void run_demo(const DemoOptions& d) {
  namespace fs = std::filesystem;
  fs::create_directories(d.out);
  const fs::path container = fs::path(d.out) / "demo.hdf";
  const fs::path surface = fs::path(d.out) / "demo_iso.ply";
  if (!d.force)
    for (const auto& p : {container, surface})
      if (fs::exists(p)) throw std::runtime_error(p.string() + ": exists already (use --force to replace it)");

  IngestOptions ingest;
  ingest.inputs = {"synthetic:" + std::to_string(d.size)};
  ingest.output = container.string();
  ingest.write.overwrite = d.force;
  ingest.preprocess.metacell_cells = 8192;
  const auto t0 = std::chrono::steady_clock::now();
  const IngestResult r = run_ingest(ingest);
  std::printf("1. generated synthetic:%d — %lld points, %lld tetrahedra, fields Radius and Wave\n", d.size,
              static_cast<long long>(r.conversion.points_final), static_cast<long long>(r.conversion.tets_final));
  std::printf("2. wrote %s — %lld meta-cells, vertex duplication %.3f (%.2f s)\n", container.c_str(),
              static_cast<long long>(r.partition.metacells), r.partition.duplication_ratio,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());

  const auto t1 = std::chrono::steady_clock::now();
  format::ContainerReader reader(container);
  const std::size_t field = reader.field_index("Radius");
  const auto active = reader.stab(field, d.iso);
  std::vector<query::SurfacePiece> pieces;
  for (auto id : active) pieces.push_back(query::march(reader.read_metacell(id, {field}), 0, d.iso));
  const query::Surface s = query::weld(pieces, reader.info().point_precision);
  if (!d.force && fs::exists(surface)) throw std::runtime_error(surface.string() + ": exists already");
  query::write_ply(surface, s);
  const double area = query::surface_area(s);
  const double exact = 4 * std::numbers::pi * d.iso * d.iso;
  std::printf("3. isosurface Radius = %g: BBIO stab found %zu of %lld meta-cells active (%lld tree blocks read), "
              "%zu triangles, %zu points (%.2f s)\n",
              d.iso, active.size(), static_cast<long long>(reader.info().metacells),
              static_cast<long long>(reader.stats().bbio_blocks_read), s.triangles.size(), s.points.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count());
  std::printf("   area %.6f vs the sphere's 4 pi r^2 = %.6f (relative error %.2e)\n", area, exact,
              std::abs(area - exact) / exact);
  std::printf("4. wrote %s (binary PLY)\n", surface.c_str());
  std::printf("Next: metacell info %s; open %s in ParaView (HDF5_PLUGIN_PATH, see README).\n", container.c_str(),
              container.c_str());
}

}  // namespace

void add_demo(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("demo", "Run the pipeline on the embedded synthetic default");
  auto d = std::make_shared<DemoOptions>();
  cmd->add_option("--out", d->out, "output folder")->capture_default_str();
  cmd->add_option("--size", d->size, "grid points per axis")->check(CLI::Range(3, 1024))->capture_default_str();
  cmd->add_option("--iso", d->iso, "isovalue of the Radius field")->capture_default_str();
  cmd->add_flag("--force", d->force, "replace the outputs of an earlier demo");
  cmd->callback([=, &exit_code] {
    try {
      run_demo(*d);
    } catch (const std::exception& e) {
      std::cerr << "metacell demo: error: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

}  // namespace metacell::tools
