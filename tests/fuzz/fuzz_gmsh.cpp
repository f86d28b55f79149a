// libFuzzer target: Gmsh .msh (ASCII and binary, 2.x and 4.x).
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  convert_quietly({write_input("input.msh", as_text(data, size))});
  return 0;
}
