#include "ingest_pipeline.hpp"

#include <chrono>
#include <cstdio>
#include <sstream>

namespace metacell::tools {

IngestResult run_ingest(const IngestOptions& options) {
  IngestResult result;
  IngestOptions opt = options;
  opt.write.compression = opt.compression == "none"      ? format::Compression::none
                          : opt.compression == "deflate" ? format::Compression::deflate
                                                         : format::Compression::zstd;
  if (opt.write.compression == format::Compression::deflate) opt.write.level = std::min(opt.write.level, 9);
  if (!opt.write.overwrite && std::filesystem::exists(opt.output))
    throw std::runtime_error(opt.output + ": exists already (use --force to replace it)");
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::filesystem::path> inputs(opt.inputs.begin(), opt.inputs.end());
  TetMesh mesh = convert(inputs, opt.convert, result.conversion);
  result.seconds_convert = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  format::Provenance prov;
  prov.sources = opt.inputs;
  prov.converter = result.conversion.reader;
  std::ostringstream o;
  o << "refine=" << opt.convert.refine << " metacell-size=" << opt.preprocess.metacell_cells
    << " compression=" << opt.compression << " level=" << opt.write.level;
  for (const auto& f : opt.convert.fields) o << " field=" << f;
  prov.options = o.str();
  prov.tool_version = METACELL_VERSION;
  result.partition = preprocess::write_container(mesh, opt.output, opt.preprocess, opt.write, prov);
  return result;
}

nlohmann::json ingest_report_json(const IngestOptions& options, const IngestResult& r) {
  const auto& c = r.conversion;
  const auto& p = r.partition;
  nlohmann::json j;
  j["output"] = options.output;
  j["inputs"] = options.inputs;
  j["reader"] = c.reader;
  j["points_in"] = c.points_in;
  j["cells_in"] = c.cells_in;
  j["cells_in_by_type"] = c.cells_in_by_type;
  j["cells_skipped_by_type"] = c.cells_skipped_by_type;
  j["cells_dropped_blanked"] = c.cells_dropped_blanked;
  j["merged_points"] = c.merged_points;
  j["tets_out"] = c.tets_out;
  j["tets_final"] = c.tets_final;
  j["points_final"] = c.points_final;
  j["nonconvex_cells"] = c.nonconvex_cells;
  j["nonstarshaped_cells"] = c.nonstarshaped_cells;
  j["degenerate_tets"] = c.degenerate_tets;
  j["degenerate_tets_removed"] = c.degenerate_tets_removed;
  j["inverted_tets"] = c.inverted_tets;
  j["points_out"] = c.points_out;
  j["precision"] = c.precision;
  j["field"] = c.field;
  j["field_range"] = {c.field_min, c.field_max};
  j["notes"] = c.notes;
  j["metacells"] = p.metacells;
  j["metacell_cells_min"] = p.min_cells;
  j["metacell_cells_max"] = p.max_cells;
  j["stored_points"] = p.stored_points;
  j["distinct_points"] = p.distinct_points;
  j["duplication_ratio"] = p.duplication_ratio;
  j["seconds"] = {{"convert", r.seconds_convert}, {"partition", p.seconds_partition}, {"write", p.seconds_write}};
  return j;
}

void print_ingest_report(const IngestOptions& options, const IngestResult& r) {
  const auto& c = r.conversion;
  const auto& p = r.partition;
  std::printf("ingest: %s (reader %s)\n", options.inputs.empty() ? "" : options.inputs.front().c_str(), c.reader.c_str());
  std::printf("  in           %lld points, %lld cells\n", static_cast<long long>(c.points_in), static_cast<long long>(c.cells_in));
  for (const auto& [type, n] : c.cells_in_by_type) std::printf("    %-12s %lld\n", type.c_str(), static_cast<long long>(n));
  for (const auto& [type, n] : c.cells_skipped_by_type)
    std::printf("  skipped      %lld %s cells (not volumetric)\n", static_cast<long long>(n), type.c_str());
  if (c.cells_dropped_blanked) std::printf("  blanked      %lld cells dropped (IBlank 0)\n", static_cast<long long>(c.cells_dropped_blanked));
  std::printf("  merged       %lld coincident points\n", static_cast<long long>(c.merged_points));
  std::printf("  tets         %lld (%lld zero-volume kept, %lld collapsed removed, %lld re-oriented)\n",
              static_cast<long long>(c.tets_out), static_cast<long long>(c.degenerate_tets),
              static_cast<long long>(c.degenerate_tets_removed), static_cast<long long>(c.inverted_tets));
  if (c.nonconvex_cells)
    std::printf("  non-convex   %lld cells re-split about an inner point, %lld tangled (overlap kept, re-oriented)\n",
                static_cast<long long>(c.nonconvex_cells - c.nonstarshaped_cells), static_cast<long long>(c.nonstarshaped_cells));
  std::printf("  final        %lld tets, %lld points (after refinement), %s coordinates\n", static_cast<long long>(c.tets_final),
              static_cast<long long>(c.points_final), c.precision.c_str());
  if (!c.field.empty()) std::printf("  field        %s [%.9g, %.9g]\n", c.field.c_str(), c.field_min, c.field_max);
  for (const auto& n : c.notes) std::printf("  note         %s\n", n.c_str());
  std::printf("  meta-cells   %lld (%lld..%lld cells), duplication %.3f\n", static_cast<long long>(p.metacells),
              static_cast<long long>(p.min_cells), static_cast<long long>(p.max_cells), p.duplication_ratio);
  std::printf("  time         convert %.2f s, partition %.2f s, write %.2f s\n", r.seconds_convert, p.seconds_partition,
              p.seconds_write);
  std::printf("  wrote        %s\n", options.output.c_str());
}

}  // namespace metacell::tools
