// progress.hpp — a one-line progress bar for long commands: phase name, bar, percent and elapsed
// time, drawn on stderr only when stderr is a terminal, so pipes, logs and tests see nothing.
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace metacell::tools {

class Progress {
 public:
  // Active only when `fd` is a terminal (isatty); an inactive bar ignores every call.
  explicit Progress(int fd = 2);
  ~Progress();  // clears the line
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Starts a named phase at 0 % and draws it at once.
  void phase(const std::string& name);
  // Fraction of the current phase done, clamped to [0, 1]; redrawn at most every kInterval (and
  // whenever the whole percent changes by 10 or more), so tight loops may call it freely.
  void update(double fraction);
  // Erases the bar (also done by the destructor); later calls draw again.
  void clear();
  bool active() const { return active_; }

  static constexpr std::chrono::milliseconds kInterval{100};

 private:
  using Clock = std::chrono::steady_clock;
  void draw(Clock::time_point now);
  void write(const std::string& text);

  int fd_;
  bool active_;
  bool shown_ = false;
  std::mutex mutex_;  // later phases may report from worker threads
  std::string phase_;
  double fraction_ = 0;
  int drawn_percent_ = -100;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_draw_{};
};

}  // namespace metacell::tools
