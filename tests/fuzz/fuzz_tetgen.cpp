// libFuzzer target: TetGen .node + .ele. Two little-endian bytes give the .node file's length; the
// rest is the .ele file.
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  const TwoParts parts = split_two(as_text(data, size));
  convert_quietly({write_input("mesh.node", parts.first), write_input("mesh.ele", parts.second)});
  return 0;
}
