// libFuzzer target: the container reader. The bytes are an HDF5 file; a container that opens is read
// the way query and render read it: every meta-cell (up to a bound), a stab of every field at its
// range's ends and middle, the whole BBIO index, then `verify`. A FormatError is the contract.
#include <cstdio>
#include <cstdlib>

#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"
#include "metacell/format.hpp"

namespace {

void exercise(metacell::format::ContainerReader& reader) {
  const auto& info = reader.info();
  const std::int64_t count = std::min<std::int64_t>(info.metacells, 64);
  for (std::int64_t id = 0; id < count; ++id) (void)reader.read_metacell(id);
  for (std::size_t f = 0; f < info.fields.size(); ++f) {
    for (double v : {info.fields[f].min, info.fields[f].max, 0.5 * (info.fields[f].min + info.fields[f].max)})
      (void)reader.stab(f, v);
    (void)reader.read_index(f);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  const auto file = write_input("container.hdf", as_text(data, size));
  refused_as<metacell::format::FormatError>("FormatError", [&] {
    metacell::format::ContainerReader reader(file);
    exercise(reader);
  });
  refused_as<metacell::format::FormatError>("FormatError (verify)", [&] { (void)metacell::format::verify(file); });
  return 0;
}
