// convert_streamed.cpp — convert() for readers whose cells can stay in the file: the points and
// fields are read into memory, the cells are tetrahedralized chunk by chunk (structured blocks
// k-layer by k-layer) and their tets go to the sink, converted as convert() converts them: the
// same tets in the same order, the same report counts. Points are not compacted (unused ones stay).
#include <algorithm>

#include "pipeline.hpp"
#include "reader_support.hpp"
#include "readers.hpp"

namespace metacell {
namespace detail {
namespace {

bool is_plot3d_extension(const std::string& ext) {
  for (const char* known : {".x", ".bin", ".g", ".q", ".p3d", ".xyz"})
    if (ext == known) return true;
  return false;
}

// The streaming reader for these inputs, or nothing (convert() then reads them).
std::optional<StreamedCells> stream_cells(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                                          ConversionReport& report) {
  const std::string ext = lower_extension(inputs[0]);
  if (is_plot3d_extension(ext)) {
    if (inputs.size() > 2 || (ext == ".xyz" && inputs.size() == 1 && !looks_like_plot3d_grid(inputs[0]))) return std::nullopt;
    // Plot3D grids are points only: their cells are the implicit hexahedra of the blocks.
    StreamedCells streamed;
    streamed.vertices = read_plot3d(inputs, options, report);
    streamed.note = "streamed: the structured blocks were split k-layer by k-layer, never held as cells";
    return streamed;
  }
  if (ext == ".node" || ext == ".ele") return stream_tetgen(inputs, options, report);
  if (inputs.size() != 1) return std::nullopt;
  if (ext == ".vtk") return stream_vtk_legacy(inputs[0], options, report);
  if (ext == ".msh") return stream_gmsh(inputs[0], options, report);
  return std::nullopt;
}

// Range of the first field over the points the tets use (convert() reports it after dropping the
// unused points).
void report_field_range(const TetMesh& vertices, const std::vector<bool>& used, ConversionReport& report) {
  if (vertices.fields.empty()) return;
  const PointField& field = vertices.fields.front();
  report.field = field.name;
  bool any = false;
  for (std::size_t p = 0; p < field.values.size(); ++p) {
    if (!used[p]) continue;
    report.field_min = any ? std::min(report.field_min, field.values[p]) : field.values[p];
    report.field_max = any ? std::max(report.field_max, field.values[p]) : field.values[p];
    any = true;
  }
}

// Tets of consecutive cells: welded to their coincident representatives, collapsed ones removed,
// inverted ones re-oriented (convert()'s merge_coincident_points + orient_and_classify, per tet).
class TetForwarder {
 public:
  TetForwarder(TetMesh& vertices, ConversionReport& report, const TetSink& sink)
      : vertices_(vertices), report_(report), sink_(sink), coincident_(vertices.points), used_(vertices.points.size(), false) {}

  void forward(std::vector<std::array<std::int64_t, 4>>& tets) {
    coincident_.extend(vertices_.points);  // Steiner points of the cells just split
    used_.resize(vertices_.points.size(), false);
    const std::vector<std::int64_t>& representative = coincident_.representatives();
    std::size_t kept = 0;
    for (auto tet : tets) {
      for (auto& v : tet) v = representative[static_cast<std::size_t>(v)];
      if (!orient_one(vertices_.points, tet, report_)) continue;
      for (auto v : tet) used_[static_cast<std::size_t>(v)] = true;
      tets[kept++] = tet;
    }
    report_.tets_out += static_cast<std::int64_t>(tets.size());
    report_.tets_final += static_cast<std::int64_t>(kept);
    tets.resize(kept);
    if (!tets.empty()) sink_(tets);
    tets.clear();
  }
  const std::vector<std::int64_t>& representatives() const { return coincident_.representatives(); }
  const std::vector<bool>& used() const { return used_; }

 private:
  TetMesh& vertices_;
  ConversionReport& report_;
  const TetSink& sink_;
  CoincidentPoints coincident_;
  std::vector<bool> used_;
};

TetMesh convert_cells_streamed(StreamedCells& streamed, const std::filesystem::path& file, const ConvertOptions& options,
                               ConversionReport& report, const TetSink& sink) {
  TetMesh vertices;
  vertices.points = std::move(streamed.vertices.points);
  vertices.fields = std::move(streamed.vertices.point_fields);
  for (const PointField& field : vertices.fields)
    if (field.values.size() != vertices.points.size())
      throw std::invalid_argument("tetrahedralize: point field " + field.name + " has the wrong length");
  const auto point_count = static_cast<std::int64_t>(vertices.points.size());
  reset_split_counters(point_count, report);
  report.tets_out = report.tets_final = 0;

  TetForwarder forwarder(vertices, report, sink);
  // Progress: cells done of all cells (a structured layer counts its hexahedra, about a fifth of
  // its tets when nothing is blanked).
  std::int64_t total = streamed.cells, done = 0;
  for (const StructuredBlock& block : streamed.vertices.blocks)
    total += std::max<std::int64_t>(block.dims[0] - 1, 1) * std::max<std::int64_t>(block.dims[1] - 1, 1) *
             std::max<std::int64_t>(block.dims[2] - 1, 1);
  auto progress = [&](std::int64_t cells) {
    done += cells;
    if (options.progress) options.progress(std::min(0.99, static_cast<double>(done) / static_cast<double>(std::max<std::int64_t>(total, 1))));
  };
  std::vector<std::array<std::int64_t, 4>> tets;
  if (streamed.chunks)
    streamed.chunks(
        [&](const CellMesh& chunk, std::int64_t first_cell) {
          split_cell_chunk(chunk, point_count, first_cell, vertices, tets, report);
          forwarder.forward(tets);
          progress(static_cast<std::int64_t>(chunk.types.size()));
        },
        report);
  note_nonconvex_cells(report);
  split_blocks_in_layers(streamed.vertices.blocks, point_count, report, [&](auto& layer) {
    const auto hexahedra = static_cast<std::int64_t>(layer.size() / 5);
    forwarder.forward(layer);
    progress(hexahedra);
  });
  if (report.tets_out == 0)
    throw InputError(file, "", detail::io::no_3d_cells_message(report));

  const std::vector<std::int64_t>& representative = forwarder.representatives();
  for (std::size_t p = 0; p < representative.size(); ++p)
    if (representative[p] != static_cast<std::int64_t>(p)) ++report.merged_points;
  merge_field_values(vertices, representative, report);
  order_fields(vertices, options.fields);
  if (report.nonstarshaped_cells > 0)
    report.notes.push_back(std::to_string(report.nonstarshaped_cells) +
                           " cells are tangled in the input (no point sees all their faces): their re-oriented "
                           "tets overlap, so the mesh volume exceeds the cells' signed volume there");
  const auto& used = forwarder.used();
  report.points_out = report.points_final = static_cast<std::int64_t>(std::count(used.begin(), used.end(), true));
  report_field_range(vertices, used, report);
  report.notes.push_back(streamed.note);
  if (options.progress) options.progress(1.0);
  return vertices;
}

// A one-piece all-tetrahedra .vtu: the tets are the cells, read in chunks from the file.
std::optional<TetMesh> convert_vtu_streamed(const std::filesystem::path& file, const ConvertOptions& options,
                                            ConversionReport& report, const TetSink& sink) {
  ConversionReport probe;
  std::optional<StreamedTets> streamed = stream_vtu_tets(file, options, probe);
  if (!streamed) return std::nullopt;
  select_fields(streamed->vertices, options.fields, file);
  if (!streamed->vertices.cell_fields.empty()) return std::nullopt;  // averaging cell fields needs the tets in memory
  report = probe;

  TetMesh vertices;
  vertices.points = std::move(streamed->vertices.points);
  vertices.fields = std::move(streamed->vertices.point_fields);
  const std::vector<std::int64_t> representative = coincident_representatives(vertices.points);
  for (std::size_t p = 0; p < representative.size(); ++p)
    if (representative[p] != static_cast<std::int64_t>(p)) ++report.merged_points;
  if (report.merged_points > 0) merge_field_values(vertices, representative, report);
  order_fields(vertices, options.fields);

  std::vector<std::array<std::int64_t, 4>> kept;
  streamed->source([&](TetBatch batch) {
    kept.clear();
    for (auto tet : batch) {
      for (auto& v : tet) v = representative[static_cast<std::size_t>(v)];
      if (orient_one(vertices.points, tet, report)) kept.push_back(tet);
    }
    report.tets_out += static_cast<std::int64_t>(batch.size());
    report.tets_final += static_cast<std::int64_t>(kept.size());
    sink(kept);
  });
  if (report.tets_final == 0) throw InputError(file, "", "no 3-D cells to convert");
  if (!vertices.fields.empty()) {
    report.field = vertices.fields.front().name;
    const auto [lo, hi] = std::minmax_element(vertices.fields.front().values.begin(), vertices.fields.front().values.end());
    if (lo != vertices.fields.front().values.end()) {
      report.field_min = *lo;
      report.field_max = *hi;
    }
  }
  report.notes.push_back(streamed->from_file ? "streamed: the connectivity was read from the file in chunks, never whole"
                                             : "tets passed on one by one (inline arrays are held in the XML text)");
  return vertices;
}

}  // namespace
}  // namespace detail

std::optional<TetMesh> convert_streamed(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                                        ConversionReport& report, const TetSink& sink) {
  if (inputs.empty() || inputs[0].string().starts_with("synthetic:")) return std::nullopt;
  if (!options.shell_thickness.empty()) return std::nullopt;  // extruding shells needs the faces' neighbours
  for (const auto& file : inputs) detail::require_readable(file);
  if (inputs.size() == 1 && detail::lower_extension(inputs[0]) == ".vtu") return detail::convert_vtu_streamed(inputs[0], options, report, sink);
  ConversionReport probe;
  std::optional<detail::StreamedCells> streamed = detail::stream_cells(inputs, options, probe);
  if (!streamed) return std::nullopt;
  detail::select_fields(streamed->vertices, options.fields, inputs.front());
  if (!streamed->vertices.cell_fields.empty()) return std::nullopt;  // averaging cell fields needs the tets in memory
  report = probe;
  return detail::convert_cells_streamed(*streamed, inputs.front(), options, report, sink);
}

}  // namespace metacell
