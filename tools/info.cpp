// `metacell info FILE [--json]` and `metacell verify FILE`.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "metacell/format.hpp"

namespace metacell::tools {
namespace {

const char* precision_name(format::Precision p) { return p == format::Precision::float32 ? "float32" : "float64"; }

nlohmann::json info_json(const format::ContainerReader& r) {
  const auto& i = r.info();
  nlohmann::json j;
  j["file"] = r.path().string();
  j["format_version"] = {i.version[0], i.version[1]};
  j["metacells"] = i.metacells;
  j["cells"] = i.cells;
  j["stored_points"] = i.stored_points;
  j["distinct_points"] = i.distinct_points;
  j["duplication_ratio"] = static_cast<double>(i.stored_points) / static_cast<double>(std::max<std::int64_t>(i.distinct_points, 1));
  j["bounds"] = {i.bounds.min[0], i.bounds.max[0], i.bounds.min[1], i.bounds.max[1], i.bounds.min[2], i.bounds.max[2]};
  j["point_precision"] = precision_name(i.point_precision);
  j["compression"] = i.compression;
  for (const auto& f : i.fields)
    j["fields"].push_back({{"name", f.name}, {"units", f.units}, {"precision", precision_name(f.precision)},
                           {"min", f.min}, {"max", f.max}});
  std::int64_t min_cells = INT64_MAX, max_cells = 0;
  for (const auto& rec : r.table()) {
    min_cells = std::min(min_cells, rec.cell_count);
    max_cells = std::max(max_cells, rec.cell_count);
  }
  j["metacell_cells_min"] = min_cells;
  j["metacell_cells_max"] = max_cells;
  const auto& p = i.provenance;
  j["provenance"] = {{"sources", p.sources}, {"converter", p.converter}, {"options", p.options},
                     {"tool_version", p.tool_version}, {"creation_time", p.creation_time}};
  return j;
}

void print_info(const nlohmann::json& j) {
  std::printf("%s: metacell container %d.%d\n", j["file"].get<std::string>().c_str(), j["format_version"][0].get<int>(),
              j["format_version"][1].get<int>());
  std::printf("  meta-cells   %lld (cells per meta-cell %lld..%lld)\n", j["metacells"].get<long long>(),
              j["metacell_cells_min"].get<long long>(), j["metacell_cells_max"].get<long long>());
  std::printf("  cells        %lld tetrahedra\n", j["cells"].get<long long>());
  std::printf("  points       %lld stored, %lld distinct (duplication %.3f)\n", j["stored_points"].get<long long>(),
              j["distinct_points"].get<long long>(), j["duplication_ratio"].get<double>());
  const auto& b = j["bounds"];
  std::printf("  bounds       x [%.9g, %.9g]  y [%.9g, %.9g]  z [%.9g, %.9g]\n", b[0].get<double>(), b[1].get<double>(),
              b[2].get<double>(), b[3].get<double>(), b[4].get<double>(), b[5].get<double>());
  std::printf("  precision    %s points\n", j["point_precision"].get<std::string>().c_str());
  std::printf("  compression  %s\n", j["compression"].get<std::string>().c_str());
  for (const auto& f : j.value("fields", nlohmann::json::array()))
    std::printf("  field        %s [%.9g, %.9g] %s%s%s\n", f["name"].get<std::string>().c_str(), f["min"].get<double>(),
                f["max"].get<double>(), f["precision"].get<std::string>().c_str(),
                f["units"].get<std::string>().empty() ? "" : " units ", f["units"].get<std::string>().c_str());
  const auto& p = j["provenance"];
  std::string sources;
  for (const auto& s : p["sources"]) sources += (sources.empty() ? "" : ", ") + s.get<std::string>();
  std::printf("  source       %s (converter %s)\n", sources.c_str(), p["converter"].get<std::string>().c_str());
  std::printf("  created      %s by metacell %s\n", p["creation_time"].get<std::string>().c_str(),
              p["tool_version"].get<std::string>().c_str());
}

}  // namespace

void add_info(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("info", "Summarise a container (counts, bounds, fields, provenance)");
  auto file = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("FILE", *file, "container (.hdf)")->required();
  cmd->add_flag("--json", *json, "print JSON for scripts");
  cmd->callback([=, &exit_code] {
    try {
      format::ContainerReader reader(*file);
      const auto j = info_json(reader);
      if (*json) std::cout << j.dump(2) << "\n";
      else print_info(j);
    } catch (const format::FormatError& e) {
      std::cerr << "metacell info: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

void add_verify(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("verify", "Check every invariant of spec/container.md; exit 1 naming the first broken one");
  auto file = std::make_shared<std::string>();
  cmd->add_option("FILE", *file, "container (.hdf)")->required();
  cmd->callback([=, &exit_code] {
    const std::string broken = format::verify(*file);
    if (broken.empty()) {
      std::cout << *file << ": OK (all invariants of container format " << format::kVersionMajor << "."
                << format::kVersionMinor << " hold)\n";
    } else {
      std::cerr << *file << ": FAILED " << broken << "\n";
      exit_code = 1;
    }
  });
}

void add_stab(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("stab", "List the meta-cells whose FIELD interval contains VALUE (BBIO tree walk)");
  auto file = std::make_shared<std::string>();
  auto field = std::make_shared<std::string>();
  auto values = std::make_shared<std::vector<double>>();
  cmd->add_option("FILE", *file, "container (.hdf)")->required();
  cmd->add_option("--field", *field, "point field (default: the first)");
  cmd->add_option("--value", *values, "isovalue(s)")->required();
  cmd->callback([=, &exit_code] {
    try {
      format::ContainerReader reader(*file);
      const std::size_t f = field->empty() ? 0 : reader.field_index(*field);
      if (reader.info().fields.empty()) throw format::FormatError(*file + ": the container has no point field");
      nlohmann::json out = nlohmann::json::array();
      for (double v : *values) {
        const auto before = reader.stats();
        const auto ids = reader.stab(f, v);
        out.push_back({{"field", reader.info().fields[f].name}, {"value", v}, {"metacells", ids},
                       {"bbio_blocks_read", reader.stats().bbio_blocks_read - before.bbio_blocks_read},
                       {"bbio_bytes_read", reader.stats().bbio_bytes_read - before.bbio_bytes_read}});
      }
      std::cout << out.dump() << "\n";
    } catch (const format::FormatError& e) {
      std::cerr << "metacell stab: " << e.what() << "\n";
      exit_code = 1;
    }
  });
}

}  // namespace metacell::tools
