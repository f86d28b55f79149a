#include "ingest_pipeline.hpp"

#include <chrono>
#include <cstdio>
#include <sstream>
#include <map>
#include <unistd.h>
#include <cmath>

namespace metacell::tools {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Bytes the points and fields of `mesh` hold in memory, with the partition's per-point arrays.
std::int64_t resident_vertex_bytes(const TetMesh& mesh) {
  const auto points = static_cast<std::int64_t>(mesh.points.size());
  return points * (24 + 8 * static_cast<std::int64_t>(mesh.fields.size()) + 16);
}

format::Provenance provenance_of(const IngestOptions& opt, const ConversionReport& conversion, std::int64_t metacell_cells) {
  format::Provenance prov;
  prov.sources = opt.inputs;
  prov.converter = conversion.reader;
  std::ostringstream o;
  o << "refine=" << opt.convert.refine << " metacell-size=" << metacell_cells
    << " partition=" << (opt.preprocess.partition == preprocess::Partition::morton ? "morton" : "kd")
    << " compression=" << opt.compression << " level=" << opt.write.level;
  for (const auto& f : opt.convert.fields) o << " field=" << f;
  prov.options = o.str();  // the memory budget is left out on purpose: it does not change the result
  prov.tool_version = METACELL_VERSION;
  return prov;
}

constexpr std::int64_t kDefaultMetacellCells = 163840;

std::int64_t default_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return std::int64_t{1} << 30;
  return static_cast<std::int64_t>(pages) * page / 4;
}

// "32768" -> cells; "2MiB", "512KB", "100000B" -> bytes (second = true).
std::pair<std::int64_t, bool> parse_metacell_size(const std::string& text) {
  std::size_t end = 0;
  long long value = 0;
  try {
    value = std::stoll(text, &end);
  } catch (const std::exception&) {
    end = 0;
  }
  const std::string unit = text.substr(end);
  static const std::map<std::string, std::int64_t> units{{"", 0},          {"B", 1},          {"KB", 1000},
                                                          {"KiB", 1 << 10}, {"MB", 1000000},   {"MiB", 1 << 20},
                                                          {"GB", 1000000000}, {"GiB", 1 << 30}};
  const auto it = units.find(unit);
  if (end == 0 || value <= 0 || it == units.end())
    throw std::runtime_error("--metacell-size " + text + ": expected a positive number of cells or bytes with a unit (B, KB, KiB, MB, MiB)");
  if (it->second == 0) return {value, false};
  return {value * it->second, true};
}

// Raw container bytes per cell of this mesh: the cell's own rows plus its share of the point rows
// (at the typical vertex duplication of 1.15).
double raw_bytes_per_cell(const TetMesh& mesh, std::int64_t cells, bool float64_points) {
  const double cell_bytes = 4 * 8 + 8 + 1 + 4 + 1;  // connectivity, offset, type, meta-cell id, boundary flags
  double point_bytes = (float64_points ? 24 : 12) + 8;
  for (const auto& f : mesh.fields) point_bytes += f.was_float64 ? 8 : 4;
  const double points_per_cell = static_cast<double>(mesh.points.size()) / static_cast<double>(std::max<std::int64_t>(cells, 1));
  return cell_bytes + 1.15 * points_per_cell * point_bytes;
}

}  // namespace

IngestResult run_ingest(const IngestOptions& options) {
  IngestResult result;
  IngestOptions opt = options;
  opt.write.compression = opt.compression == "none"      ? format::Compression::none
                          : opt.compression == "deflate" ? format::Compression::deflate
                                                         : format::Compression::zstd;
  if (opt.write.compression == format::Compression::deflate) opt.write.level = std::min(opt.write.level, 9);
  if (!opt.write.overwrite && std::filesystem::exists(opt.output))
    throw std::runtime_error(opt.output + ": exists already (use --force to replace it)");
  const std::filesystem::path output(opt.output);
  const std::filesystem::path scratch_parent = !opt.preprocess.scratch_dir.empty() ? opt.preprocess.scratch_dir
                                               : output.has_parent_path()            ? output.parent_path()
                                                                                     : std::filesystem::path(".");
  if (!std::filesystem::is_directory(scratch_parent))
    throw std::runtime_error(scratch_parent.string() + ": the scratch folder does not exist");
  result.stale_scratch_removed = preprocess::remove_stale_scratch(scratch_parent);
  if (output.has_parent_path() && output.parent_path() != scratch_parent && std::filesystem::is_directory(output.parent_path()))
    result.stale_scratch_removed += preprocess::remove_stale_scratch(output.parent_path());

  // A streaming reader spills the tets to scratch as it reads; the others convert in memory.
  // Refinement, which makes the big meshes, streams in both cases.
  const auto t0 = Clock::now();
  std::vector<std::filesystem::path> inputs(opt.inputs.begin(), opt.inputs.end());
  ConvertOptions base = opt.convert;
  base.refine = 0;
  preprocess::ScratchDir scratch(scratch_parent);
  auto input_tets = std::make_unique<preprocess::TetFile>(scratch.file("input"));
  TetMesh mesh;
  TetSource tets;
  std::optional<TetMesh> streamed;
  if (!opt.in_core) streamed = convert_streamed(inputs, base, result.conversion, [&](TetBatch batch) { input_tets->append(batch); });
  if (streamed) {
    mesh = std::move(*streamed);
    input_tets->close();
    tets = input_tets->source();
  } else {
    input_tets.reset();
    mesh = convert(inputs, base, result.conversion);
    tets = tets_of(mesh.tets);
  }
  result.seconds_convert = seconds_since(t0);

  const auto t1 = Clock::now();
  auto& c = result.conversion;
  std::unique_ptr<preprocess::TetFile> refined;
  if (opt.convert.refine > 0) {
    refined = preprocess::refine_out_of_core(mesh, tets, opt.convert.refine, scratch);
    std::vector<std::array<std::int64_t, 4>>().swap(mesh.tets);
    input_tets.reset();
    tets = refined->source();
    c.tets_final = refined->size();
  }
  if (refined || input_tets) {
    mesh.points_need_float64 = points_need_float64(mesh.points, tets);
    c.precision = mesh.points_need_float64 ? "float64" : "float32";
  }
  result.seconds_refine = seconds_since(t1);

  preprocess::Options pre = opt.preprocess;
  pre.scratch_dir = scratch.path();
  pre.partition = opt.partition == "morton" ? preprocess::Partition::morton : preprocess::Partition::kd;
  if (opt.metacell_size.empty()) {
    // spec §9: 163840 cells, but at least 32 meta-cells (of >= 4096 cells) so small meshes still
    // give the parallel drivers work to share.
    pre.metacell_cells = std::min<std::int64_t>(kDefaultMetacellCells, std::max<std::int64_t>(4096, (c.tets_final + 31) / 32));
  } else {
    const auto [size, bytes] = parse_metacell_size(opt.metacell_size);
    const std::int64_t cells = c.tets_final;
    pre.metacell_cells = bytes ? std::max<std::int64_t>(1, std::llround(static_cast<double>(size) / raw_bytes_per_cell(mesh, cells, mesh.points_need_float64)))
                               : size;
  }
  result.resident_vertex_bytes = resident_vertex_bytes(mesh);
  // The sort runs get what the budget leaves after the points and fields (at least 8 MiB).
  result.memory_budget_bytes = opt.memory_mb > 0 ? opt.memory_mb << 20 : default_memory_bytes();
  pre.memory_bytes = std::max<std::int64_t>(result.memory_budget_bytes - result.resident_vertex_bytes, std::int64_t{8} << 20);
  result.metacell_cells = pre.metacell_cells;
  result.partition = preprocess::write_container(mesh, tets, opt.output, pre, opt.write, provenance_of(opt, result.conversion, pre.metacell_cells));
  c.points_final = c.points_out = result.partition.distinct_points;
  result.storage = format::storage_summary(opt.output);
  result.peak_rss_bytes = format::peak_rss_bytes();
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
  j["marked_duplicate_cells"] = p.marked_duplicate_cells;
  j["boundary_face_candidates"] = p.boundary_face_candidates;
  j["metacell_cells_mean"] = p.metacells ? static_cast<double>(p.cells) / static_cast<double>(p.metacells) : 0.0;
  j["seconds"] = {{"convert", r.seconds_convert}, {"refine", r.seconds_refine}, {"partition", p.seconds_partition},
                  {"faces", p.seconds_faces}, {"write", p.seconds_write}};
  j["metacell_cells_target"] = r.metacell_cells;
  j["memory"] = {{"budget_bytes", r.memory_budget_bytes},
                 {"resident_vertex_bytes", r.resident_vertex_bytes},
                 {"peak_rss_bytes", r.peak_rss_bytes},
                 {"sort_runs", p.sort_runs}};
  j["bytes"] = {{"raw", r.storage.raw_bytes}, {"stored", r.storage.stored_bytes}, {"file", r.storage.file_bytes}};
  j["stale_scratch_removed"] = r.stale_scratch_removed;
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
  std::printf("  time         convert %.2f s, refine %.2f s, partition %.2f s, faces %.2f s, write %.2f s\n", r.seconds_convert,
              r.seconds_refine, p.seconds_partition, p.seconds_faces, p.seconds_write);
  std::printf("  memory       peak %.1f MB (budget %.0f MB; points and fields %.1f MB; %lld sort runs)\n", r.peak_rss_bytes / 1e6,
              static_cast<double>(r.memory_budget_bytes) / (1 << 20), r.resident_vertex_bytes / 1e6,
              static_cast<long long>(p.sort_runs));
  std::printf("  size         %.1f MB stored, %.1f MB raw (%.2fx)\n", r.storage.stored_bytes / 1e6, r.storage.raw_bytes / 1e6,
              r.storage.stored_bytes > 0 ? static_cast<double>(r.storage.raw_bytes) / static_cast<double>(r.storage.stored_bytes) : 0.0);
  std::printf("  wrote        %s\n", options.output.c_str());
}

}  // namespace metacell::tools
