// plot3d.cpp — NASA Plot3D grids (.x/.xyz/.g/.bin/.p3d) and solutions (.q), 3-D only.
//
// The format has no magic number, so the layout is found by trying every consistent reading of
// the header: with or without Fortran record markers (4-byte), either byte order, whole or
// multi-block, single or double precision, with or without IBlank (an int32 per point after the
// coordinates). A layout is consistent when its dimensions are positive, its record markers
// match the record lengths and its data end exactly at the end of the file (or before a run of
// zero bytes, which some writers pad with: NASA's bluntfinq.bin has 484). ASCII files are read as
// whitespace-separated numbers with the same two choices (multi-block, IBlank). 2-D files are not
// supported. Options can force the encoding, precision and byte order.
//
// Solution arrays per point: rho, rho*u, rho*v, rho*w, rho*e0; point fields are named like
// ParaView's: Density, MomentumX/Y/Z, StagnationEnergy and, derived with gamma = 1.4, Pressure,
// VelocityMagnitude and MachNumber.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>

#include "pipeline.hpp"
#include "readers.hpp"

namespace metacell::detail {
namespace {

constexpr double kGamma = 1.4;
using Dims = std::array<std::int64_t, 3>;

std::string read_file_bytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open the file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return std::move(buffer).str();
}

bool is_text(const std::string& bytes) {
  const std::size_t n = std::min<std::size_t>(bytes.size(), 4096);
  if (n == 0) return false;
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (!(std::isprint(c) || std::isspace(c))) return false;
  }
  return true;
}

std::int64_t point_count(const Dims& d) { return d[0] * d[1] * d[2]; }

// ---------------------------------------------------------------- binary layouts

struct BinaryLayout {
  bool fortran = false;
  bool big_endian = false;
  bool multiblock = false;
  bool double_precision = false;
  bool iblank = false;  // grids only

  std::size_t real_size() const { return double_precision ? 8 : 4; }
  std::string describe(bool grid) const {
    std::string text = std::string(fortran ? "Fortran records" : "binary without record markers") + ", " +
                       (big_endian ? "big-endian" : "little-endian") + ", " + (double_precision ? "double" : "single") +
                       " precision, " + (multiblock ? "multi-block" : "whole (one block)");
    if (grid) text += iblank ? ", with IBlank" : ", no IBlank";
    return text;
  }
};

// Where the blocks' data lie in a file, for one layout. `end` may exceed the file (truncated).
struct Plan {
  BinaryLayout layout;
  std::vector<Dims> dims;
  std::vector<std::size_t> data_offset;
  std::size_t end = 0;
};

class ByteView {
 public:
  ByteView(const std::string& bytes, bool big_endian) : bytes_(bytes), swap_(big_endian != (std::endian::native == std::endian::big)) {}

  std::optional<std::int64_t> int32_at(std::size_t offset) const {
    if (offset + 4 > bytes_.size()) return std::nullopt;
    std::uint32_t raw;
    std::memcpy(&raw, bytes_.data() + offset, 4);
    if (swap_) raw = __builtin_bswap32(raw);
    return static_cast<std::int32_t>(raw);
  }
  double real_at(std::size_t offset, bool double_precision) const {
    if (double_precision) {
      std::uint64_t raw;
      std::memcpy(&raw, bytes_.data() + offset, 8);
      if (swap_) raw = __builtin_bswap64(raw);
      return std::bit_cast<double>(raw);
    }
    std::uint32_t raw;
    std::memcpy(&raw, bytes_.data() + offset, 4);
    if (swap_) raw = __builtin_bswap32(raw);
    return static_cast<double>(std::bit_cast<float>(raw));
  }
  std::size_t size() const { return bytes_.size(); }

 private:
  const std::string& bytes_;
  bool swap_;
};

// Walks a header, failing softly (nullopt) on anything inconsistent with the layout.
class HeaderWalk {
 public:
  HeaderWalk(const ByteView& view, bool fortran) : view_(view), fortran_(fortran) {}

  bool marker(std::size_t expected) {
    if (!fortran_) return true;
    const auto value = view_.int32_at(pos_);
    pos_ += 4;
    return value && *value == static_cast<std::int64_t>(expected);
  }
  // Past the end of the file the layout can only be "truncated": the marker is not checked.
  bool marker_unless_past_end(std::size_t expected) {
    if (fortran_ && pos_ + 4 > view_.size()) {
      pos_ += 4;
      return true;
    }
    return marker(expected);
  }
  std::optional<std::int64_t> count(std::int64_t max) {
    const auto value = view_.int32_at(pos_);
    pos_ += 4;
    if (!value || *value < 1 || *value > max) return std::nullopt;
    return value;
  }
  // Block dimensions; each block needs at least `bytes_per_point` bytes per point in the file.
  std::optional<std::vector<Dims>> dims(std::int64_t blocks, std::size_t bytes_per_point) {
    std::vector<Dims> all;
    const auto budget = static_cast<std::int64_t>(view_.size() / bytes_per_point);
    std::int64_t total = 0;
    for (std::int64_t b = 0; b < blocks; ++b) {
      Dims d{};
      std::int64_t points = 1;
      for (auto& n : d) {
        const auto value = count(budget);
        if (!value) return std::nullopt;
        n = *value;
        if (n > budget / points) return std::nullopt;  // checked before multiplying: no overflow
        points *= n;
      }
      total += points;
      if (total > budget) return std::nullopt;
      all.push_back(d);
    }
    return all;
  }
  std::size_t& position() { return pos_; }

 private:
  const ByteView& view_;
  bool fortran_;
  std::size_t pos_ = 0;
};

// Header of either file kind: [nblocks] then the dimensions, each a record when Fortran.
std::optional<std::vector<Dims>> walk_dims(HeaderWalk& walk, const BinaryLayout& layout, std::size_t bytes_per_point,
                                           std::size_t file_size) {
  std::int64_t blocks = 1;
  if (layout.multiblock) {
    if (!walk.marker(4)) return std::nullopt;
    const auto n = walk.count(static_cast<std::int64_t>(file_size / 12));
    if (!n || !walk.marker(4)) return std::nullopt;
    blocks = *n;
  }
  if (!walk.marker(12 * static_cast<std::size_t>(blocks))) return std::nullopt;
  auto dims = walk.dims(blocks, bytes_per_point);
  if (!dims || !walk.marker(12 * static_cast<std::size_t>(blocks))) return std::nullopt;
  return dims;
}

std::optional<Plan> plan_grid(const ByteView& view, const BinaryLayout& layout) {
  const std::size_t per_point = 3 * layout.real_size() + (layout.iblank ? 4 : 0);
  HeaderWalk walk(view, layout.fortran);
  auto dims = walk_dims(walk, layout, per_point, view.size());
  if (!dims) return std::nullopt;
  Plan plan{layout, *dims, {}, 0};
  for (const Dims& d : plan.dims) {
    const std::size_t record = static_cast<std::size_t>(point_count(d)) * per_point;
    if (!walk.marker_unless_past_end(record)) return std::nullopt;
    plan.data_offset.push_back(walk.position());
    walk.position() += record;
    if (!walk.marker_unless_past_end(record)) return std::nullopt;
  }
  plan.end = walk.position();
  return plan;
}

std::optional<Plan> plan_solution(const ByteView& view, const BinaryLayout& layout, const std::vector<Dims>& grid) {
  const std::size_t s = layout.real_size();
  HeaderWalk walk(view, layout.fortran);
  auto dims = walk_dims(walk, layout, 5 * s, view.size());
  if (!dims || *dims != grid) return std::nullopt;
  Plan plan{layout, *dims, {}, 0};
  for (const Dims& d : plan.dims) {
    const std::size_t record = static_cast<std::size_t>(point_count(d)) * 5 * s;
    if (!walk.marker_unless_past_end(4 * s)) return std::nullopt;
    walk.position() += 4 * s;  // fsmach, alpha, re, time
    if (!walk.marker_unless_past_end(4 * s) || !walk.marker_unless_past_end(record)) return std::nullopt;
    plan.data_offset.push_back(walk.position());
    walk.position() += record;
    if (!walk.marker_unless_past_end(record)) return std::nullopt;
  }
  plan.end = walk.position();
  return plan;
}

bool zeros_from(const std::string& bytes, std::size_t offset) {
  return std::all_of(bytes.begin() + static_cast<std::ptrdiff_t>(offset), bytes.end(), [](char c) { return c == 0; });
}

bool allowed(const std::string& forced, std::string_view value_name) { return forced == "auto" || forced == value_name; }

std::vector<BinaryLayout> candidate_layouts(const ConvertOptions& options, bool grid) {
  std::vector<BinaryLayout> layouts;
  for (bool fortran : {false, true})
    for (bool big : {false, true})
      for (bool multi : {false, true})
        for (bool dbl : {false, true})
          for (bool ib : {false, true}) {
            if (!grid && ib) continue;
            if (!allowed(options.plot3d_format, fortran ? "fortran" : "binary")) continue;
            if (!allowed(options.plot3d_byte_order, big ? "big" : "little")) continue;
            if (!allowed(options.plot3d_precision, dbl ? "double" : "single")) continue;
            if (multi && !options.plot3d_multiblock_auto) continue;
            layouts.push_back({fortran, big, multi, dbl, ib});
          }
  return layouts;
}

// The one layout that explains the file: exact size first, then zero-padded; otherwise an
// InputError that says why (truncated, or no layout at all).
template <class PlanFn>
Plan choose_plan(const std::filesystem::path& file, const std::string& bytes, const std::vector<BinaryLayout>& layouts,
                 bool grid, PlanFn plan_for, ConversionReport& report) {
  std::vector<Plan> exact, padded, truncated;
  for (const BinaryLayout& layout : layouts) {
    const ByteView view(bytes, layout.big_endian);
    std::optional<Plan> plan = plan_for(view, layout);
    if (!plan) continue;
    if (plan->end == bytes.size()) exact.push_back(*plan);
    else if (plan->end < bytes.size() && zeros_from(bytes, plan->end)) padded.push_back(*plan);
    else if (plan->end > bytes.size()) truncated.push_back(*plan);
  }
  const std::string kind = grid ? "grid" : "solution";
  if (!exact.empty() || !padded.empty()) {
    const Plan& chosen = exact.empty() ? padded.front() : exact.front();
    std::string note = "Plot3D " + kind + " " + file.filename().string() + ": " + chosen.layout.describe(grid);
    if (exact.empty()) note += ", " + std::to_string(bytes.size() - chosen.end) + " trailing zero bytes ignored";
    if (exact.size() + padded.size() > 1) note += " (other layouts also fit; this one was preferred)";
    report.notes.push_back(note);
    return chosen;
  }
  if (!truncated.empty()) {
    const Plan& t = truncated.front();
    throw InputError(file, "byte offset " + std::to_string(bytes.size()),
                     "truncated Plot3D " + kind + ": the header describes " + std::to_string(t.dims.size()) +
                         " block(s) needing " + std::to_string(t.end) + " bytes (" + t.layout.describe(grid) + ")");
  }
  throw InputError(file, "byte offset 0",
                   "not a 3-D Plot3D " + kind + " file: no layout (Fortran records or none, either byte order, "
                   "single/double, whole/multi-block" + std::string(grid ? ", IBlank or not" : "") +
                   (grid ? "" : ", dimensions equal to the grid's") + ") explains its " + std::to_string(bytes.size()) +
                   " bytes (2-D Plot3D is not supported)");
}

// ---------------------------------------------------------------- ASCII

struct Token {
  std::string_view text;
  std::size_t line;
};

std::vector<Token> tokenize(const std::string& bytes) {
  std::vector<Token> tokens;
  std::size_t line = 1;
  for (std::size_t i = 0; i < bytes.size();) {
    const char c = bytes[i];
    if (c == '\n') ++line;
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',') {
      ++i;
      continue;
    }
    const std::size_t start = i;
    while (i < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[i])) && bytes[i] != ',') ++i;
    tokens.push_back({std::string_view(bytes).substr(start, i - start), line});
  }
  return tokens;
}

std::optional<std::int64_t> as_integer(const Token& token) {
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(token.text.data(), token.text.data() + token.text.size(), value);
  if (error != std::errc() || end != token.text.data() + token.text.size()) return std::nullopt;
  return value;
}

double as_real(const std::filesystem::path& file, const Token& token, const std::string& what) {
  std::string text(token.text);
  std::replace_if(text.begin(), text.end(), [](char c) { return c == 'd' || c == 'D'; }, 'e');  // Fortran 1.0D+00
  double value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size())
    throw InputError(file, "line " + std::to_string(token.line), "expected a number for " + what + ", got '" + text + "'");
  return value;
}

struct AsciiPlan {
  bool multiblock = false;
  bool iblank = false;
  std::vector<Dims> dims;
  std::size_t data_token = 0;  // first token after the header
};

// Header dims as integers: returns nullopt if the tokens do not form one.
std::optional<AsciiPlan> ascii_header(const std::vector<Token>& tokens, bool multiblock) {
  AsciiPlan plan;
  plan.multiblock = multiblock;
  std::size_t t = 0;
  std::int64_t blocks = 1;
  if (multiblock) {
    if (tokens.empty()) return std::nullopt;
    const auto n = as_integer(tokens[t++]);
    if (!n || *n < 1 || *n > static_cast<std::int64_t>(tokens.size())) return std::nullopt;
    blocks = *n;
  }
  std::int64_t total = 0;
  for (std::int64_t b = 0; b < blocks; ++b) {
    Dims d{};
    for (auto& n : d) {
      if (t >= tokens.size()) return std::nullopt;
      const auto value = as_integer(tokens[t++]);
      if (!value || *value < 1 || *value > static_cast<std::int64_t>(tokens.size())) return std::nullopt;
      n = *value;
    }
    const auto budget = static_cast<std::int64_t>(tokens.size());
    if (d[0] > budget / d[1] || d[0] * d[1] > budget / d[2]) return std::nullopt;  // no overflow
    total += point_count(d);
    if (total > static_cast<std::int64_t>(tokens.size())) return std::nullopt;
    plan.dims.push_back(d);
  }
  plan.data_token = t;
  return plan;
}

std::int64_t total_points(const std::vector<Dims>& dims) {
  std::int64_t total = 0;
  for (const Dims& d : dims) total += point_count(d);
  return total;
}

std::optional<AsciiPlan> plan_ascii_grid(const std::vector<Token>& tokens, const ConvertOptions& options) {
  for (bool multi : {false, true}) {
    if (multi && !options.plot3d_multiblock_auto) continue;
    auto plan = ascii_header(tokens, multi);
    if (!plan) continue;
    const auto n = static_cast<std::size_t>(total_points(plan->dims));
    for (bool ib : {false, true})
      if (plan->data_token + n * (ib ? 4 : 3) == tokens.size()) {
        plan->iblank = ib;
        return plan;
      }
  }
  return std::nullopt;
}

std::optional<AsciiPlan> plan_ascii_solution(const std::vector<Token>& tokens, const std::vector<Dims>& grid) {
  for (bool multi : {false, true}) {
    auto plan = ascii_header(tokens, multi);
    if (!plan || plan->dims != grid) continue;
    const auto n = static_cast<std::size_t>(total_points(plan->dims));
    if (plan->data_token + 4 * plan->dims.size() + 5 * n == tokens.size()) return plan;
  }
  return std::nullopt;
}

// ---------------------------------------------------------------- reading values

void require_finite(const std::filesystem::path& file, double value, const std::string& place, const std::string& what) {
  if (!std::isfinite(value)) throw InputError(file, place, what + " is NaN or infinite");
}

struct Grid {
  std::vector<Dims> dims;
  CellMesh mesh;
};

std::string block_place(std::size_t b, std::int64_t p) {
  return "block " + std::to_string(b + 1) + ", point " + std::to_string(p);
}

void add_block(CellMesh& mesh, const Dims& d) {
  StructuredBlock block;
  block.dims = d;
  block.point_offset = static_cast<std::int64_t>(mesh.points.size());
  mesh.blocks.push_back(block);
}

Grid read_binary_grid(const std::filesystem::path& file, const std::string& bytes, const Plan& plan) {
  Grid grid{plan.dims, {}};
  const ByteView view(bytes, plan.layout.big_endian);
  const std::size_t s = plan.layout.real_size();
  for (std::size_t b = 0; b < plan.dims.size(); ++b) {
    const std::int64_t n = point_count(plan.dims[b]);
    add_block(grid.mesh, plan.dims[b]);
    const std::size_t base = plan.data_offset[b];
    for (std::int64_t p = 0; p < n; ++p) {
      std::array<double, 3> point{};
      for (std::size_t k = 0; k < 3; ++k) {
        const std::size_t at = base + (static_cast<std::size_t>(k * n + p)) * s;
        point[k] = view.real_at(at, plan.layout.double_precision);
        require_finite(file, point[k], "byte offset " + std::to_string(at) + " (" + block_place(b, p) + ")", "coordinate");
      }
      grid.mesh.points.push_back(point);
    }
    if (plan.layout.iblank) {
      auto& iblank = grid.mesh.blocks.back().iblank;
      iblank.resize(static_cast<std::size_t>(n));
      const std::size_t ib_base = base + static_cast<std::size_t>(3 * n) * s;
      for (std::int64_t p = 0; p < n; ++p)
        iblank[static_cast<std::size_t>(p)] = static_cast<std::int32_t>(*view.int32_at(ib_base + static_cast<std::size_t>(p) * 4));
    }
  }
  grid.mesh.points_were_float64 = plan.layout.double_precision;
  return grid;
}

Grid read_ascii_grid(const std::filesystem::path& file, const std::vector<Token>& tokens, const AsciiPlan& plan) {
  Grid grid{plan.dims, {}};
  std::size_t t = plan.data_token;
  for (std::size_t b = 0; b < plan.dims.size(); ++b) {
    const std::int64_t n = point_count(plan.dims[b]);
    add_block(grid.mesh, plan.dims[b]);
    const std::size_t first = grid.mesh.points.size();
    grid.mesh.points.resize(first + static_cast<std::size_t>(n));
    for (std::size_t k = 0; k < 3; ++k)
      for (std::int64_t p = 0; p < n; ++p, ++t) {
        const double v = as_real(file, tokens[t], "a coordinate");
        require_finite(file, v, "line " + std::to_string(tokens[t].line) + " (" + block_place(b, p) + ")", "coordinate");
        grid.mesh.points[first + static_cast<std::size_t>(p)][k] = v;
      }
    if (plan.iblank) {
      auto& iblank = grid.mesh.blocks.back().iblank;
      for (std::int64_t p = 0; p < n; ++p, ++t) {
        const auto v = as_integer(tokens[t]);
        if (!v || *v < INT32_MIN || *v > INT32_MAX)
          throw InputError(file, "line " + std::to_string(tokens[t].line), "expected an integer IBlank value");
        iblank.push_back(static_cast<std::int32_t>(*v));
      }
    }
  }
  return grid;
}

// rho, rho u, rho v, rho w, rho e0 per point, all blocks concatenated.
using Solution = std::array<std::vector<double>, 5>;

Solution read_binary_solution(const std::filesystem::path& file, const std::string& bytes, const Plan& plan,
                              ConversionReport& report) {
  Solution q;
  const ByteView view(bytes, plan.layout.big_endian);
  const std::size_t s = plan.layout.real_size();
  for (std::size_t b = 0; b < plan.dims.size(); ++b) {
    const std::int64_t n = point_count(plan.dims[b]);
    const std::size_t base = plan.data_offset[b];
    if (b == 0) {
      const std::size_t c = base - 4 * s - (plan.layout.fortran ? 8 : 0);
      report.notes.push_back("Plot3D solution: fsmach " + std::to_string(view.real_at(c, plan.layout.double_precision)) +
                             ", alpha " + std::to_string(view.real_at(c + s, plan.layout.double_precision)) + ", re " +
                             std::to_string(view.real_at(c + 2 * s, plan.layout.double_precision)) + ", time " +
                             std::to_string(view.real_at(c + 3 * s, plan.layout.double_precision)));
    }
    for (std::size_t k = 0; k < 5; ++k)
      for (std::int64_t p = 0; p < n; ++p) {
        const std::size_t at = base + static_cast<std::size_t>(static_cast<std::int64_t>(k) * n + p) * s;
        const double v = view.real_at(at, plan.layout.double_precision);
        require_finite(file, v, "byte offset " + std::to_string(at) + " (" + block_place(b, p) + ")", "solution value");
        q[k].push_back(v);
      }
  }
  return q;
}

Solution read_ascii_solution(const std::filesystem::path& file, const std::vector<Token>& tokens, const AsciiPlan& plan) {
  Solution q;
  std::size_t t = plan.data_token;
  for (std::size_t b = 0; b < plan.dims.size(); ++b) {
    const std::int64_t n = point_count(plan.dims[b]);
    for (int c = 0; c < 4; ++c, ++t) as_real(file, tokens[t], "fsmach/alpha/re/time");
    for (std::size_t k = 0; k < 5; ++k)
      for (std::int64_t p = 0; p < n; ++p, ++t) {
        const double v = as_real(file, tokens[t], "a solution value");
        require_finite(file, v, "line " + std::to_string(tokens[t].line) + " (" + block_place(b, p) + ")", "solution value");
        q[k].push_back(v);
      }
  }
  return q;
}

// ---------------------------------------------------------------- fields

void add_solution_fields(const std::filesystem::path& file, const Solution& q, const CellMesh& mesh, bool was_float64,
                         std::vector<PointField>& fields, ConversionReport& report) {
  const std::size_t n = q[0].size();
  auto field = [&](const char* name) { return PointField{name, "", std::vector<double>(n), was_float64}; };
  PointField density = field("Density"), mx = field("MomentumX"), my = field("MomentumY"), mz = field("MomentumZ");
  PointField energy = field("StagnationEnergy"), pressure = field("Pressure"), speed = field("VelocityMagnitude");
  PointField mach = field("MachNumber");
  std::int64_t no_sound_speed = 0;
  for (std::size_t p = 0; p < n; ++p) {
    const double rho = q[0][p];
    if (!(rho > 0)) {
      // Name the block-local point so the user can find it.
      std::size_t b = 0;
      while (b + 1 < mesh.blocks.size() && static_cast<std::int64_t>(p) >= mesh.blocks[b + 1].point_offset) ++b;
      throw InputError(file, block_place(b, static_cast<std::int64_t>(p) - mesh.blocks[b].point_offset),
                       "density " + std::to_string(rho) + " is not positive");
    }
    const double m2 = q[1][p] * q[1][p] + q[2][p] * q[2][p] + q[3][p] * q[3][p];
    density.values[p] = rho;
    mx.values[p] = q[1][p];
    my.values[p] = q[2][p];
    mz.values[p] = q[3][p];
    energy.values[p] = q[4][p];
    pressure.values[p] = (kGamma - 1) * (q[4][p] - 0.5 * m2 / rho);
    speed.values[p] = std::sqrt(m2) / rho;
    const double c2 = kGamma * pressure.values[p] / rho;
    if (c2 > 0) {
      mach.values[p] = speed.values[p] / std::sqrt(c2);
    } else {
      mach.values[p] = 0;  // no speed of sound where the pressure is not positive
      ++no_sound_speed;
    }
  }
  if (no_sound_speed > 0)
    report.notes.push_back("Plot3D: " + std::to_string(no_sound_speed) +
                           " points have non-positive pressure; their MachNumber is set to 0");
  for (PointField* f : {&density, &mx, &my, &mz, &energy, &pressure, &speed, &mach}) fields.push_back(std::move(*f));
}

struct Loaded {
  Grid grid;
  bool ascii = false;
};

Loaded load_grid(const std::filesystem::path& file, const ConvertOptions& options, ConversionReport& report) {
  const std::string bytes = read_file_bytes(file);
  if (bytes.empty()) throw InputError(file, "byte offset 0", "empty file");
  const bool ascii = options.plot3d_format == "ascii" || (options.plot3d_format == "auto" && is_text(bytes));
  if (ascii) {
    const std::vector<Token> tokens = tokenize(bytes);
    const auto plan = plan_ascii_grid(tokens, options);
    if (!plan)
      throw InputError(file, "line 1", "not an ASCII 3-D Plot3D grid: " + std::to_string(tokens.size()) +
                                           " numbers do not fit a header of dimensions followed by x, y, z (and IBlank)");
    report.notes.push_back("Plot3D grid " + file.filename().string() + ": ASCII, " +
                           (plan->multiblock ? "multi-block" : "whole (one block)") + (plan->iblank ? ", with IBlank" : ""));
    return {read_ascii_grid(file, tokens, *plan), true};
  }
  const Plan plan = choose_plan(
      file, bytes, candidate_layouts(options, true), true,
      [](const ByteView& view, const BinaryLayout& layout) { return plan_grid(view, layout); }, report);
  return {read_binary_grid(file, bytes, plan), false};
}

Solution load_solution(const std::filesystem::path& file, const std::vector<Dims>& grid_dims, const ConvertOptions& options,
                       bool& was_float64, ConversionReport& report) {
  const std::string bytes = read_file_bytes(file);
  if (bytes.empty()) throw InputError(file, "byte offset 0", "empty file");
  const bool ascii = options.plot3d_format == "ascii" || (options.plot3d_format == "auto" && is_text(bytes));
  if (ascii) {
    const std::vector<Token> tokens = tokenize(bytes);
    const auto plan = plan_ascii_solution(tokens, grid_dims);
    if (!plan)
      throw InputError(file, "line 1", "not an ASCII Plot3D solution for this grid: " + std::to_string(tokens.size()) +
                                           " numbers do not fit dimensions equal to the grid's, 4 constants and 5 arrays per block");
    was_float64 = false;
    return read_ascii_solution(file, tokens, *plan);
  }
  const Plan plan = choose_plan(
      file, bytes, candidate_layouts(options, false), false,
      [&](const ByteView& view, const BinaryLayout& layout) { return plan_solution(view, layout, grid_dims); }, report);
  was_float64 = plan.layout.double_precision;
  return read_binary_solution(file, bytes, plan, report);
}

}  // namespace

bool is_plot3d_stored_field(const std::string& name) {
  return name == "Density" || name == "MomentumX" || name == "MomentumY" || name == "MomentumZ" || name == "StagnationEnergy";
}

bool looks_like_plot3d_grid(const std::filesystem::path& file) {
  const std::string bytes = read_file_bytes(file);
  if (!is_text(bytes)) return true;
  return plan_ascii_grid(tokenize(bytes), ConvertOptions{}).has_value();
}

CellMesh read_plot3d(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options, ConversionReport& report) {
  if (inputs.empty() || inputs.size() > 2) throw InputError(inputs.empty() ? "(no input)" : inputs[0], "", "Plot3D takes a grid file and optionally a solution (q) file");
  report.reader = "plot3d";
  Loaded loaded = load_grid(inputs[0], options, report);
  CellMesh& mesh = loaded.grid.mesh;
  std::int64_t fringe = 0, blanked = 0;
  for (const StructuredBlock& block : mesh.blocks)
    for (std::int32_t v : block.iblank) {
      fringe += v < 0;
      blanked += v == 0;
    }
  if (fringe + blanked > 0)
    report.notes.push_back("Plot3D IBlank: " + std::to_string(blanked) + " blanked points (their cells dropped), " +
                           std::to_string(fringe) + " negative (fringe) points kept");
  if (inputs.size() == 2) {
    bool was_float64 = false;
    const Solution q = load_solution(inputs[1], loaded.grid.dims, options, was_float64, report);
    add_solution_fields(inputs[1], q, mesh, was_float64, mesh.point_fields, report);
  }
  return std::move(mesh);
}

}  // namespace metacell::detail
