// convert.cpp — the converters' front door: pick a reader, then the common pipeline
// (tetrahedralize -> merge coincident points -> orient -> refine -> precision) and the report.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>

#include "pipeline.hpp"
#include "reader_support.hpp"
#include "readers.hpp"
#include "surface_readers.hpp"

namespace metacell {
namespace detail {

std::string lower_extension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

void require_readable(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open the file");
}

namespace {

constexpr std::string_view kSyntheticPrefix = "synthetic:";

bool is_synthetic(const std::vector<std::filesystem::path>& inputs) {
  return inputs.size() == 1 && inputs[0].string().starts_with(kSyntheticPrefix);
}

bool one_of(const std::string& ext, std::initializer_list<std::string_view> list) {
  return std::find(list.begin(), list.end(), ext) != list.end();
}

void require_count(const std::vector<std::filesystem::path>& inputs, std::size_t count, const std::string& format) {
  if (inputs.size() != count)
    throw InputError(inputs[0], "", format + " takes " + std::to_string(count) + " input file(s), got " +
                                        std::to_string(inputs.size()));
}

CellMesh dispatch(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                  ConversionReport& report) {
  if (inputs.empty()) throw InputError("(no input)", "", "no input file given");
  if (is_synthetic(inputs)) return read_synthetic(inputs[0].string(), options, report);
  for (const auto& file : inputs) require_readable(file);
  const std::string ext = lower_extension(inputs[0]);
  if (one_of(ext, {".x", ".bin", ".g", ".q", ".p3d", ".xyz"})) {
    // A single text .xyz is scattered points unless it parses as an ASCII Plot3D grid.
    if (ext == ".xyz" && inputs.size() == 1 && !looks_like_plot3d_grid(inputs[0]))
      return read_scattered(inputs[0], options, report);
    if (inputs.size() > 2) require_count(inputs, 2, "Plot3D (grid, solution)");
    return read_plot3d(inputs, options, report);
  }
  if (one_of(ext, {".node", ".ele"})) return read_tetgen(inputs, options, report);
  require_count(inputs, 1, "a " + ext + " file");
  if (ext == ".vtk") return read_vtk_legacy(inputs[0], options, report);
  if (one_of(ext, {".vtu", ".vts"})) return read_vtk_xml(inputs[0], options, report);
  if (ext == ".msh") return read_gmsh(inputs[0], options, report);
  if (one_of(ext, {".ex2", ".e", ".exo"})) return read_exodus(inputs[0], options, report);
  if (one_of(ext, {".stl", ".obj", ".ply", ".off", ".poly"})) return mesh_surface(inputs[0], options, report);
  if (ext == ".csv") return read_scattered(inputs[0], options, report);
  throw InputError(inputs[0], "",
                   "unknown input format '" + ext +
                       "'; known: Plot3D (.x .xyz .bin .g .p3d [+ .q]), .vtk, .vtu, .vts, .msh, .node/.ele, "
                       ".ex2/.e/.exo, .stl .obj .ply .off .poly, .csv/.xyz points, synthetic:N");
}

void report_progress(const ConvertOptions& options, double fraction) {
  if (options.progress) options.progress(fraction);
}

void fill_report(const TetMesh& mesh, ConversionReport& report) {
  // Called on the returned mesh, so these count after degenerate removal and refinement
  // (tets_out counts the split before either).
  report.points_out = static_cast<std::int64_t>(mesh.points.size());
  report.points_final = static_cast<std::int64_t>(mesh.points.size());
  report.tets_final = static_cast<std::int64_t>(mesh.tets.size());
  report.precision = mesh.points_need_float64 ? "float64" : "float32";
  if (mesh.fields.empty()) return;
  const PointField& field = mesh.fields.front();
  report.field = field.name;
  if (field.values.empty()) return;
  const auto [lo, hi] = std::minmax_element(field.values.begin(), field.values.end());
  report.field_min = *lo;
  report.field_max = *hi;
}

std::string joined(const std::vector<std::string>& names) {
  std::string text;
  for (const auto& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

}  // namespace

// Keeps the requested fields only (all point fields when none is requested); unknown names are
// an InputError that lists what the input offers. Requested cell fields stay as cell fields.
void select_fields(CellMesh& cells, const std::vector<std::string>& wanted, const std::filesystem::path& file) {
  if (wanted.empty()) {
    cells.cell_fields.clear();
    // A mesh that came from a container (e.g. written out again by VTK) carries its id array; it is
    // rebuilt, not a field, and the container reserves the name.
    std::erase_if(cells.point_fields, [](const PointField& f) { return f.name == "GlobalPointId"; });
    return;
  }
  std::vector<std::string> offered;
  for (const auto& f : cells.point_fields) offered.push_back(f.name);
  for (const auto& f : cells.cell_fields) offered.push_back(f.name + " (cell)");
  std::vector<PointField> points;
  std::vector<CellField> cell_fields;
  for (const std::string& name : wanted) {
    auto point = std::find_if(cells.point_fields.begin(), cells.point_fields.end(), [&](const auto& f) { return f.name == name; });
    if (point != cells.point_fields.end()) {
      points.push_back(*point);
      continue;
    }
    auto cell = std::find_if(cells.cell_fields.begin(), cells.cell_fields.end(), [&](const auto& f) { return f.name == name; });
    if (cell == cells.cell_fields.end())
      throw InputError(file, "", "unknown field '" + name + "'; offered: " + (offered.empty() ? "(none)" : joined(offered)));
    cell_fields.push_back(*cell);
  }
  cells.point_fields = std::move(points);
  cells.cell_fields = std::move(cell_fields);
}

// Puts the fields in the order the user asked for them (cell fields were appended last).
void order_fields(TetMesh& mesh, const std::vector<std::string>& wanted) {
  if (wanted.empty()) return;
  std::vector<PointField> ordered;
  for (const std::string& name : wanted)
    for (PointField& field : mesh.fields)
      if (field.name == name) ordered.push_back(std::move(field));
  mesh.fields = std::move(ordered);
}

std::vector<double> average_tet_values_to_points(const TetMesh& mesh, const std::vector<double>& tet_values) {
  std::vector<double> weighted(mesh.points.size(), 0.0), weight(mesh.points.size(), 0.0);
  std::vector<double> plain(mesh.points.size(), 0.0);
  std::vector<std::int64_t> count(mesh.points.size(), 0);
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    const auto& tet = mesh.tets[t];
    const double volume = std::abs(signed_volume6(mesh.points[static_cast<std::size_t>(tet[0])], mesh.points[static_cast<std::size_t>(tet[1])],
                                                  mesh.points[static_cast<std::size_t>(tet[2])], mesh.points[static_cast<std::size_t>(tet[3])]));
    for (std::int64_t v : tet) {
      const auto p = static_cast<std::size_t>(v);
      weighted[p] += volume * tet_values[t];
      weight[p] += volume;
      plain[p] += tet_values[t];
      ++count[p];
    }
  }
  std::vector<double> values(mesh.points.size(), 0.0);
  for (std::size_t p = 0; p < values.size(); ++p) {
    if (weight[p] > 0) values[p] = weighted[p] / weight[p];
    else if (count[p] > 0) values[p] = plain[p] / static_cast<double>(count[p]);
  }
  return values;
}

bool points_need_float64(const TetMesh& mesh) { return metacell::points_need_float64(mesh.points, tets_of(mesh.tets)); }

}  // namespace detail

namespace {

double squared_distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

std::array<double, 3> rounded_to_float(const std::array<double, 3>& p) {
  return {static_cast<double>(static_cast<float>(p[0])), static_cast<double>(static_cast<float>(p[1])),
          static_cast<double>(static_cast<float>(p[2]))};
}

}  // namespace

// float32 is enough unless rounding the points to float would (a) flip or zero the sign of some
// non-degenerate tet's volume, or (b) move some point by more than 1e-3 of the shortest edge
// touching it (a visible distortion of the smallest cells, typical far from the origin).
bool points_need_float64(const std::vector<std::array<double, 3>>& points, const TetSource& tets) {
  const std::size_t n = points.size();
  std::vector<double> shortest2(n, std::numeric_limits<double>::infinity());
  bool sign_lost = false;
  tets([&](TetBatch batch) {
    for (const auto& tet : batch) {
      std::array<std::array<double, 3>, 4> exact{}, rounded{};
      for (std::size_t k = 0; k < 4; ++k) {
        exact[k] = points[static_cast<std::size_t>(tet[k])];
        rounded[k] = rounded_to_float(exact[k]);
      }
      const double volume = signed_volume6(exact[0], exact[1], exact[2], exact[3]);
      const double as_float = signed_volume6(rounded[0], rounded[1], rounded[2], rounded[3]);
      if (volume != 0 && (as_float == 0 || std::signbit(as_float) != std::signbit(volume))) sign_lost = true;
      for (std::size_t u = 0; u < 4; ++u)
        for (std::size_t v = u + 1; v < 4; ++v) {
          const double d2 = squared_distance(exact[u], exact[v]);
          if (d2 == 0) continue;
          auto& su = shortest2[static_cast<std::size_t>(tet[u])];
          auto& sv = shortest2[static_cast<std::size_t>(tet[v])];
          su = std::min(su, d2);
          sv = std::min(sv, d2);
        }
    }
  });
  if (sign_lost) return true;
  for (std::size_t p = 0; p < n; ++p)
    if (squared_distance(rounded_to_float(points[p]), points[p]) > 1e-6 * shortest2[p]) return true;  // (1e-3)^2
  return false;
}


CellMesh read_cells(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options,
                    ConversionReport& report) {
  return detail::dispatch(inputs, options, report);
}

std::vector<FieldDescription> list_fields(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options) {
  // A surface has no stored fields: its scalar is made when it is meshed. Reading it (not meshing
  // it) is enough to say so, and to report a damaged file.
  if (inputs.size() == 1 && detail::one_of(detail::lower_extension(inputs[0]), {".stl", ".obj", ".ply", ".off", ".poly"})) {
    detail::require_readable(inputs[0]);
    (void)detail::read_surface(inputs[0]);
    return {{"distance", "derived", 1}, {"<an expression in x, y, z, e.g. \"x*x+y*y\">", "expression", 1}};
  }
  ConversionReport report;
  const CellMesh cells = read_cells(inputs, options, report);
  const bool plot3d = report.reader == "plot3d";
  std::vector<FieldDescription> fields;
  for (const PointField& f : cells.point_fields)
    fields.push_back({f.name, plot3d && !detail::is_plot3d_stored_field(f.name) ? "derived" : "point", 1});
  for (const CellField& f : cells.cell_fields) fields.push_back({f.name, "cell", 1});
  return fields;
}

TetMesh convert(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options, ConversionReport& report) {
  if (options.refine < 0 || options.refine > 6)
    throw std::invalid_argument("convert: refine passes must be in 0..6 (each multiplies the tets by 8)");
  CellMesh cells = read_cells(inputs, options, report);
  const std::filesystem::path& file = inputs.front();
  detail::report_progress(options, 0.4);
  if (!options.shell_thickness.empty()) cells = detail::extrude_shells(cells, options.shell_thickness, file, report);
  detail::select_fields(cells, options.fields, file);

  std::vector<std::int64_t> source;
  std::vector<bool> keeps_sign;  // which tets come from tangled cells; orientation below fixes them all
  TetMesh mesh = detail::tetrahedralize_cells(cells, report, source, keeps_sign);
  if (mesh.tets.empty())
    throw InputError(file, "", detail::io::no_3d_cells_message(report));
  detail::report_progress(options, 0.6);
  merge_coincident_points(mesh, report);
  // Cell fields become point fields once the points are final, so a merged point averages over
  // every tet around it.
  for (const CellField& field : cells.cell_fields) {
    std::vector<double> per_tet(source.size());
    for (std::size_t t = 0; t < source.size(); ++t) per_tet[t] = field.values.at(static_cast<std::size_t>(source[t]));
    mesh.fields.push_back({field.name, "", detail::average_tet_values_to_points(mesh, per_tet), false});
  }
  detail::order_fields(mesh, options.fields);
  // Every tet leaves positively oriented (the downstream contract): the negative tets of cells that
  // are tangled in the input are re-oriented and reported, not kept signed.
  detail::orient_and_classify(mesh, report, {});
  if (report.nonstarshaped_cells > 0)
    report.notes.push_back(std::to_string(report.nonstarshaped_cells) +
                           " cells are tangled in the input (no point sees all their faces): their re-oriented "
                           "tets overlap, so the mesh volume exceeds the cells' signed volume there");
  detail::report_progress(options, 0.75);
  if (options.refine > 0) mesh = refine(mesh, options.refine);
  mesh.points_need_float64 = detail::points_need_float64(mesh);
  detail::fill_report(mesh, report);
  detail::report_progress(options, 1.0);
  return mesh;
}

}  // namespace metacell
