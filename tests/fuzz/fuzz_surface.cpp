// libFuzzer target: closed surfaces meshed by TetGen. Byte 0 picks the extension (.stl .obj .ply
// .off .poly); the rest is the file.
#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  if (size < 1) return 0;
  static const char* kNames[] = {"surface.stl", "surface.obj", "surface.ply", "surface.off", "surface.poly"};
  convert_quietly({write_input(kNames[data[0] % 5], as_text(data + 1, size - 1))});
  return 0;
}
