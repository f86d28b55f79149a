// libFuzzer target: VTK legacy .vtk (ASCII and BINARY, every dataset type).
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  convert_quietly({write_input("input.vtk", as_text(data, size))});
  return 0;
}
