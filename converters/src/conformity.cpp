// conformity.cpp — every triangular face may be shared by at most two tets.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "metacell/converters.hpp"

namespace metacell {
namespace {

using Face = std::array<std::int64_t, 3>;

std::array<Face, 4> sorted_faces(const std::array<std::int64_t, 4>& t) {
  std::array<Face, 4> faces{Face{t[1], t[2], t[3]}, Face{t[0], t[2], t[3]}, Face{t[0], t[1], t[3]},
                            Face{t[0], t[1], t[2]}};
  for (Face& f : faces) std::sort(f.begin(), f.end());
  return faces;
}

// Counts runs of equal keys in a sorted list: runs of one are boundary faces, of two interior,
// longer ones are a conformity error reported through `describe`.
template <class Key, class Describe>
std::int64_t count_boundary_runs(std::vector<Key>& keys, Describe describe) {
  std::sort(keys.begin(), keys.end());
  std::int64_t boundary = 0;
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i + 1;
    while (j < keys.size() && keys[j] == keys[i]) ++j;
    if (j - i == 1) ++boundary;
    if (j - i > 2)
      throw std::runtime_error("non-conforming mesh: face " + describe(keys[i]) + " is shared by " +
                               std::to_string(j - i) + " tets");
    i = j;
  }
  return boundary;
}

std::string face_text(const Face& f) {
  return "(" + std::to_string(f[0]) + ", " + std::to_string(f[1]) + ", " + std::to_string(f[2]) + ")";
}

}  // namespace

std::int64_t check_conformity(const TetMesh& mesh) {
  // Pack a face into one 64-bit key when the ids fit in 21 bits: a third of the memory and a
  // faster sort on the meshes that are small enough.
  constexpr std::int64_t kPackedLimit = std::int64_t{1} << 21;
  if (static_cast<std::int64_t>(mesh.points.size()) <= kPackedLimit) {
    std::vector<std::uint64_t> keys;
    keys.reserve(mesh.tets.size() * 4);
    for (const auto& tet : mesh.tets)
      for (const Face& f : sorted_faces(tet))
        keys.push_back((static_cast<std::uint64_t>(f[0]) << 42) | (static_cast<std::uint64_t>(f[1]) << 21) |
                       static_cast<std::uint64_t>(f[2]));
    return count_boundary_runs(keys, [](std::uint64_t key) {
      constexpr std::uint64_t mask = (std::uint64_t{1} << 21) - 1;
      return face_text(Face{static_cast<std::int64_t>(key >> 42), static_cast<std::int64_t>((key >> 21) & mask),
                            static_cast<std::int64_t>(key & mask)});
    });
  }
  std::vector<Face> faces;
  faces.reserve(mesh.tets.size() * 4);
  for (const auto& tet : mesh.tets)
    for (const Face& f : sorted_faces(tet)) faces.push_back(f);
  return count_boundary_runs(faces, face_text);
}

}  // namespace metacell
