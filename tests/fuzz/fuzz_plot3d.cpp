// libFuzzer target: Plot3D grid (+ solution). Byte 0 picks the format/precision/byte-order options
// (auto most of the time), then two little-endian bytes give the grid's length; the rest is the q file
// (none when empty).
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  if (size < 1) return 0;
  static const char* kFormats[] = {"auto", "auto", "auto", "auto", "binary", "fortran", "ascii", "auto"};
  static const char* kPrecisions[] = {"auto", "single", "double", "auto"};
  static const char* kOrders[] = {"auto", "little", "big", "auto"};
  metacell::ConvertOptions options;
  options.plot3d_format = kFormats[data[0] & 7];
  options.plot3d_precision = kPrecisions[(data[0] >> 3) & 3];
  options.plot3d_byte_order = kOrders[(data[0] >> 5) & 3];
  options.plot3d_multiblock_auto = (data[0] & 0x80) == 0;
  const TwoParts parts = split_two(as_text(data + 1, size - 1));
  std::vector<std::filesystem::path> inputs{write_input("grid.x", parts.first)};
  if (!parts.second.empty()) inputs.push_back(write_input("solution.q", parts.second));
  convert_quietly(inputs, options);
  return 0;
}
