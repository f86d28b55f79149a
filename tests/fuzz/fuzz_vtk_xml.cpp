// libFuzzer target: VTK XML .vtu / .vts. Byte 0's low bit picks the extension.
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  if (size < 1) return 0;
  const char* name = (data[0] & 1) ? "input.vts" : "input.vtu";
  convert_quietly({write_input(name, as_text(data + 1, size - 1))});
  return 0;
}
