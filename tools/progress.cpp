// progress.cpp — the terminal progress bar (see progress.hpp).
#include "progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace metacell::tools {
namespace {

constexpr const char* kEraseLine = "\r\033[2K";  // carriage return, then ANSI "erase whole line"

int terminal_columns(int fd) {
  winsize size{};
  if (ioctl(fd, TIOCGWINSZ, &size) == 0 && size.ws_col > 0) return size.ws_col;
  return 80;
}

}  // namespace

Progress::Progress(int fd) : fd_(fd), active_(isatty(fd) == 1) {}

Progress::~Progress() { clear(); }

void Progress::phase(const std::string& name) {
  if (!active_) return;
  std::lock_guard lock(mutex_);
  phase_ = name;
  fraction_ = 0;
  draw(Clock::now());
}

void Progress::update(double fraction) {
  if (!active_) return;
  std::lock_guard lock(mutex_);
  fraction_ = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
  const Clock::time_point now = Clock::now();
  const int percent = static_cast<int>(fraction_ * 100);
  if (now - last_draw_ >= kInterval || std::abs(percent - drawn_percent_) >= 10) draw(now);
}

void Progress::clear() {
  if (!active_) return;
  std::lock_guard lock(mutex_);
  if (shown_) write(kEraseLine);
  shown_ = false;
}

// "PHASE [#######.............]  35%  12.4 s", cut to the terminal's width so it never wraps.
void Progress::draw(Clock::time_point now) {
  const int percent = static_cast<int>(fraction_ * 100);
  const double seconds = std::chrono::duration<double>(now - start_).count();
  char tail[48];
  std::snprintf(tail, sizeof tail, "] %3d%%  %.1f s", percent, seconds);
  const int columns = terminal_columns(fd_);
  const std::string head = phase_.substr(0, static_cast<std::size_t>(std::max(0, columns / 3))) + " [";
  const int width = std::clamp(columns - 1 - static_cast<int>(head.size()) - static_cast<int>(std::string(tail).size()), 0, 40);
  const int filled = static_cast<int>(std::lround(fraction_ * width));
  std::string line = kEraseLine + head + std::string(static_cast<std::size_t>(filled), '#') +
                     std::string(static_cast<std::size_t>(width - filled), '.') + tail;
  write(line);
  shown_ = true;
  drawn_percent_ = percent;
  last_draw_ = now;
}

void Progress::write(const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n <= 0) return;  // a closed terminal must not stop the command
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace metacell::tools
