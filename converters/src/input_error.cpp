// input_error.cpp — the one exception type every reader throws for bad input.
#include "metacell/converters.hpp"

namespace metacell {
namespace {
// "FILE: PLACE: WHAT", or "FILE: WHAT" when the place is unknown, so messages always lead with
// the file the user has to look at.
std::string compose_input_error(const std::filesystem::path& file, const std::string& place,
                                const std::string& what) {
  std::string message = file.string() + ": ";
  if (!place.empty()) message += place + ": ";
  return message + what;
}
}  // namespace

InputError::InputError(const std::filesystem::path& file, const std::string& place, const std::string& what)
    : std::runtime_error(compose_input_error(file, place, what)) {}

}  // namespace metacell
