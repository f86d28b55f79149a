// Scratch space for the out-of-core passes: one directory per process, named after the host and
// the pid so that a later run can tell a dead process's leftovers (SIGKILL runs no destructor)
// from a live run's files and remove only the former.
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <string>
#include <system_error>

#include "metacell/preprocess.hpp"

namespace metacell::preprocess {
namespace {

constexpr std::string_view kScratchPrefix = ".metacell-scratch.";

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0) return "host";
  return name;
}

bool process_alive(long pid) { return pid > 0 && (kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM); }

// "<host>.<pid>[.rest]" -> pid when host is this machine, else -1.
long pid_on_this_host(std::string_view rest, const std::string& host) {
  if (!rest.starts_with(host + ".")) return -1;
  rest.remove_prefix(host.size() + 1);
  long pid = 0;
  std::size_t digits = 0;
  while (digits < rest.size() && rest[digits] >= '0' && rest[digits] <= '9') pid = pid * 10 + (rest[digits++] - '0');
  if (digits == 0 || (digits < rest.size() && rest[digits] != '.')) return -1;
  return pid;
}

}  // namespace

std::int64_t remove_stale_scratch(const std::filesystem::path& dir) {
  const std::string host = host_name();
  std::int64_t removed = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    long pid = -1;
    if (name.starts_with(kScratchPrefix)) pid = pid_on_this_host(std::string_view(name).substr(kScratchPrefix.size()), host);
    else if (const auto at = name.find(".tmp."); name.starts_with(".") && at != std::string::npos)
      pid = pid_on_this_host(std::string_view(name).substr(at + 5), host);  // a ContainerWriter temporary
    if (pid < 0 || process_alive(pid)) continue;
    std::error_code remove_ec;
    removed += std::filesystem::remove_all(entry.path(), remove_ec) > 0 ? 1 : 0;
  }
  return removed;
}

ScratchDir::ScratchDir(const std::filesystem::path& parent) {
  const std::filesystem::path where = parent.empty() ? std::filesystem::path(".") : parent;
  remove_stale_scratch(where);
  static int counter = 0;
  path_ = where / (std::string(kScratchPrefix) + host_name() + "." + std::to_string(getpid()) + "." + std::to_string(counter++));
  std::error_code ec;
  if (!std::filesystem::create_directory(path_, ec) || ec)
    throw std::runtime_error(path_.string() + ": cannot create the scratch directory: " + (ec ? ec.message() : "it exists"));
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path ScratchDir::file(const std::string& name) { return path_ / (name + "." + std::to_string(next_++)); }

}  // namespace metacell::preprocess
