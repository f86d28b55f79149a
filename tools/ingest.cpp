// `metacell ingest INPUT... -o OUT.hdf` and `metacell fields INPUT...`.
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "ingest_pipeline.hpp"
#include "progress.hpp"

namespace metacell::tools {

void add_ingest(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("ingest", "Convert a mesh to tetrahedra, build meta-cells and write a container");
  auto opt = std::make_shared<IngestOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("INPUT", opt->inputs, "mesh file(s): Plot3D grid [+ q], .vtk, .vtu/.vts, .msh, .node/.ele, "
                                        ".ex2/.e, surfaces (.stl .obj .ply .off .poly), points (.csv .xyz), synthetic:N")
      ->required();
  cmd->add_option("-o,--output", opt->output, "output container (.hdf)")->required();
  cmd->add_option("--field", opt->convert.fields, "point field(s) to keep (default: all); for surfaces an expression in x,y,z or 'distance'");
  cmd->add_option("--refine", opt->convert.refine, "regular 1->8 refinement passes")->check(CLI::Range(0, 6));
  cmd->add_option("--metacell-size", opt->metacell_size,
                  "target meta-cell size: cells (e.g. 32768) or raw bytes with a unit (e.g. 2MiB, 512KB); "
                  "default 163840 cells, fewer when that would give under 32 meta-cells (spec §9)");
  cmd->add_option("--compression", opt->compression, "zstd | deflate | none")->check(CLI::IsMember({"zstd", "deflate", "none"}));
  cmd->add_option("--level", opt->write.level, "compression level (zstd 1-22, deflate 1-9)")->check(CLI::Range(1, 22));
  cmd->add_option("--plot3d-format", opt->convert.plot3d_format, "auto | binary | fortran | ascii");
  cmd->add_option("--plot3d-precision", opt->convert.plot3d_precision, "auto | single | double");
  cmd->add_option("--plot3d-byte-order", opt->convert.plot3d_byte_order, "auto | little | big");
  cmd->add_option("--timestep", opt->convert.timestep, "Exodus time step (-1 = last)");
  cmd->add_option("--tetgen-quality", opt->convert.tetgen_quality, "TetGen radius-edge bound (0 = off)");
  cmd->add_option("--tetgen-max-volume", opt->convert.tetgen_max_volume, "TetGen maximum tet volume (0 = off)");
  cmd->add_option("--shell-thickness", opt->convert.shell_thickness,
                  "make a mesh of 2-D cells (a shell) solid: offset it half this thickness to each side, a point field "
                  "(e.g. thickness0) or a length");
  cmd->add_option("--surface-repair", opt->convert.surface_repair,
                  "none | wrap: mesh a CGAL alpha wrap of an open or self-intersecting surface (default none: refuse it)")
      ->check(CLI::IsMember({"none", "wrap"}));
  cmd->add_option("--wrap-alpha", opt->convert.wrap_alpha,
                  "alpha wrap: smallest gap or cavity kept, as a fraction of the bounding-box diagonal")
      ->check(CLI::Range(1e-6, 1.0))->capture_default_str();
  cmd->add_option("--wrap-offset", opt->convert.wrap_offset,
                  "alpha wrap: distance of the wrap from the surface, as a fraction of the bounding-box diagonal")
      ->check(CLI::Range(1e-7, 1.0))->capture_default_str();
  cmd->add_option("--memory", opt->memory_mb,
                  "memory budget in MB for the whole ingest (points and fields, sort runs, buffers); default 1/4 of RAM")
      ->check(CLI::Range(16, 1 << 22));
  cmd->add_option("--scratch", opt->preprocess.scratch_dir, "folder for temporary run files (default: the output's folder)");
  cmd->add_option("--partition", opt->partition, "kd (the paper's k-d split) | morton (Z-order runs)")
      ->check(CLI::IsMember({"kd", "morton"}));
  cmd->add_flag("--in-core", opt->in_core,
                "read the whole input into memory even when its reader streams (same result; for comparing memory use)");
  cmd->add_flag("--force", opt->write.overwrite, "replace an existing output");
  cmd->add_flag("--json", *json, "print the report as JSON");
  cmd->callback([=, &exit_code] {
    try {
      // The bar draws only on a terminal; it is gone before the report or an error is printed.
      auto bar = std::make_shared<Progress>();
      IngestOptions run = *opt;
      run.convert.progress = [bar](double fraction) { bar->update(fraction); };
      auto shown = std::make_shared<std::string>();
      run.preprocess.progress = [bar, shown](const std::string& phase, double fraction) {
        if (phase != *shown) bar->phase(*shown = phase);
        bar->update(fraction);
      };
      bar->phase("convert");
      const auto result = run_ingest(run);
      bar->clear();
      if (*json) std::cout << ingest_report_json(*opt, result).dump(2) << "\n";
      else print_ingest_report(*opt, result);
    } catch (const std::exception& e) {
      std::cerr << "metacell ingest: error: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

void add_fields(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("fields", "List the fields a mesh file offers");
  auto inputs = std::make_shared<std::vector<std::string>>();
  cmd->add_option("INPUT", *inputs, "mesh file(s)")->required();
  cmd->callback([=, &exit_code] {
    try {
      std::vector<std::filesystem::path> paths(inputs->begin(), inputs->end());
      for (const auto& f : list_fields(paths))
        std::cout << f.name << "\t" << f.association << (f.components > 1 ? "\t" + std::to_string(f.components) + " components" : "")
                  << "\n";
    } catch (const std::exception& e) {
      std::cerr << "metacell fields: error: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

}  // namespace metacell::tools
