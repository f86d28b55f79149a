#include "cleanup.hpp"

#include <unistd.h>

#include <array>
#include <atomic>
#include <csignal>
#include <cstring>
#include <mutex>

namespace metacell::query::cleanup {
namespace {

constexpr std::size_t kSlots = 512;  // a host guards one scratch file per worker
constexpr std::size_t kPathBytes = 4096;

struct Slot {
  std::atomic<bool> used{false};
  std::array<char, kPathBytes> path{};
};

std::array<Slot, kSlots> g_slots;
std::mutex g_mutex;  // serialises add/forget; the handler only reads

extern "C" void remove_registered_and_die(int signal_number) {
  for (Slot& s : g_slots)
    if (s.used.load()) ::unlink(s.path.data());
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

}  // namespace

int add(const std::filesystem::path& path) {
  const std::string text = path.string();
  if (text.size() + 1 > kPathBytes) return -1;
  std::lock_guard lock(g_mutex);
  for (std::size_t i = 0; i < kSlots; ++i) {
    if (g_slots[i].used.load()) continue;
    std::memcpy(g_slots[i].path.data(), text.c_str(), text.size() + 1);
    g_slots[i].used.store(true);
    return static_cast<int>(i);
  }
  return -1;
}

void forget(int slot) {
  if (slot < 0 || static_cast<std::size_t>(slot) >= kSlots) return;
  std::lock_guard lock(g_mutex);
  g_slots[static_cast<std::size_t>(slot)].used.store(false);
}

void install_signal_handlers() {
  for (int s : {SIGTERM, SIGINT, SIGHUP, SIGPIPE}) std::signal(s, remove_registered_and_die);
}

}  // namespace metacell::query::cleanup
