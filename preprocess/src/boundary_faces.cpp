// A face is on the boundary when no other tet shares it: sort every face's vertex triple once.
#include <algorithm>

#include "metacell/preprocess.hpp"

namespace metacell::preprocess {

std::vector<std::uint8_t> boundary_faces(const std::vector<std::array<std::int64_t, 4>>& tets) {
  struct Face {
    std::array<std::int64_t, 3> v;
    std::int64_t tet;
    int slot;  // face opposite vertex `slot`
  };
  std::vector<Face> faces;
  faces.reserve(tets.size() * 4);
  for (std::size_t t = 0; t < tets.size(); ++t)
    for (int f = 0; f < 4; ++f) {
      std::array<std::int64_t, 3> v{};
      for (int k = 0, n = 0; k < 4; ++k)
        if (k != f) v[n++] = tets[t][k];
      std::sort(v.begin(), v.end());
      faces.push_back({v, static_cast<std::int64_t>(t), f});
    }
  std::sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) { return a.v < b.v; });
  std::vector<std::uint8_t> flags(tets.size(), 0);
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j].v == faces[i].v) ++j;
    if (j - i == 1) flags[static_cast<std::size_t>(faces[i].tet)] |= static_cast<std::uint8_t>(1u << faces[i].slot);
    i = j;
  }
  return flags;
}

}  // namespace metacell::preprocess
