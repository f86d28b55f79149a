// libFuzzer target: scattered points (.csv, text .xyz) tetrahedralized by CGAL. Byte 0's low bit
// picks the extension (.xyz also tries the ASCII Plot3D grid first, as convert() does).
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  if (size < 1) return 0;
  const char* name = (data[0] & 1) ? "points.xyz" : "points.csv";
  convert_quietly({write_input(name, as_text(data + 1, size - 1))});
  return 0;
}
