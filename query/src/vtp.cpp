// VTK XML PolyData writer (VTK file formats, "XML File Formats": PolyData, AppendedData raw).
#include <bit>
#include <cstdint>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "metacell/query.hpp"

namespace metacell::query {
namespace {

static_assert(std::endian::native == std::endian::little, "write_vtp writes native little-endian arrays");

// One array of the file: its XML attributes and, for appended output, its raw bytes.
struct VtpArray {
  std::string section;  // "PointData", "Points" or "Polys"
  std::string attributes;
  std::string bytes;    // raw little-endian values
  std::string ascii;    // the same values as text
};

template <typename T, typename Range>
VtpArray make_array(std::string section, std::string attributes, const Range& values) {
  VtpArray a{std::move(section), std::move(attributes), {}, {}};
  std::ostringstream text;
  text << std::setprecision(17);
  for (const auto& v : values) {
    const T value = static_cast<T>(v);
    a.bytes.append(reinterpret_cast<const char*>(&value), sizeof(T));
    if constexpr (sizeof(T) == 1) text << static_cast<int>(value) << ' ';
    else text << value << ' ';
  }
  a.ascii = text.str();
  return a;
}

std::vector<VtpArray> arrays_of(const Surface& s) {
  std::vector<double> coordinates;
  for (const auto& p : s.points) coordinates.insert(coordinates.end(), p.begin(), p.end());
  std::vector<std::int64_t> connectivity, offsets;
  for (const auto& t : s.triangles) {
    connectivity.insert(connectivity.end(), t.begin(), t.end());
    offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
  }
  std::vector<VtpArray> arrays;
  arrays.push_back(make_array<double>("PointData", R"(type="Float64" Name="scalar")", s.scalars));
  if (!s.normals.empty()) {
    std::vector<float> normals;
    for (const auto& n : s.normals) normals.insert(normals.end(), n.begin(), n.end());
    arrays.push_back(make_array<float>("PointData", R"(type="Float32" Name="Normals" NumberOfComponents="3")", normals));
  }
  arrays.push_back(make_array<double>("Points", R"(type="Float64" Name="Points" NumberOfComponents="3")", coordinates));
  arrays.push_back(make_array<std::int64_t>("Polys", R"(type="Int64" Name="connectivity")", connectivity));
  arrays.push_back(make_array<std::int64_t>("Polys", R"(type="Int64" Name="offsets")", offsets));
  return arrays;
}

void write_section(std::ostream& out, const std::string& open_tag, const std::string& section,
                   const std::vector<VtpArray>& arrays, const std::vector<std::uint64_t>& offsets, VtpEncoding encoding) {
  out << "      " << open_tag << "\n";
  for (std::size_t i = 0; i < arrays.size(); ++i) {
    if (arrays[i].section != section) continue;
    if (encoding == VtpEncoding::appended) {
      out << "        <DataArray " << arrays[i].attributes << " format=\"appended\" offset=\"" << offsets[i] << "\"/>\n";
    } else {
      out << "        <DataArray " << arrays[i].attributes << " format=\"ascii\">\n" << arrays[i].ascii << "\n        </DataArray>\n";
    }
  }
  out << "      </" << section << ">\n";
}

}  // namespace

void write_vtp(const std::filesystem::path& path, const Surface& surface, VtpEncoding encoding) {
  if (surface.scalars.size() != surface.points.size() ||
      (!surface.normals.empty() && surface.normals.size() != surface.points.size()))
    throw std::invalid_argument(path.string() + ": surface arrays of different lengths");
  const std::vector<VtpArray> arrays = arrays_of(surface);
  std::vector<std::uint64_t> offsets;
  std::uint64_t next = 0;
  for (const VtpArray& a : arrays) {
    offsets.push_back(next);
    next += sizeof(std::uint64_t) + a.bytes.size();
  }

  AtomicFile file(path);
  std::ostream& out = file.stream();
  out << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      << "  <PolyData>\n"
      << "    <Piece NumberOfPoints=\"" << surface.points.size() << "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" "
      << "NumberOfStrips=\"0\" NumberOfPolys=\"" << surface.triangles.size() << "\">\n";
  write_section(out, surface.normals.empty() ? R"(<PointData Scalars="scalar">)"
                                             : R"(<PointData Scalars="scalar" Normals="Normals">)",
                "PointData", arrays, offsets, encoding);
  write_section(out, "<Points>", "Points", arrays, offsets, encoding);
  write_section(out, "<Polys>", "Polys", arrays, offsets, encoding);
  out << "    </Piece>\n  </PolyData>\n";
  if (encoding == VtpEncoding::appended) {
    out << "  <AppendedData encoding=\"raw\">\n   _";
    for (const VtpArray& a : arrays) {
      const std::uint64_t size = a.bytes.size();
      out.write(reinterpret_cast<const char*>(&size), sizeof size);
      out.write(a.bytes.data(), static_cast<std::streamsize>(a.bytes.size()));
      file.check_written();
    }
    out << "\n  </AppendedData>\n";
  }
  out << "</VTKFile>\n";
  file.commit();
}

}  // namespace metacell::query
