// A one-slot hand-off to a second thread, so a worker reads the next meta-cell while the current
// one is marched.
//
// Reading (HDF5 + zstd) and marching take similar times, so overlapping them nearly halves a
// worker's job phase when a core is free (with -np 2 on two cores the host mostly sleeps). The
// reading thread keeps every HDF5 and MPI call (neither library is built thread-safe here); the
// consumer thread only marches and writes scratch. A push waits until the consumer is idle, so at
// most two meta-cells are in memory: the one being consumed and the one being read.
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

namespace metacell::query {

template <class Item>
class Handoff {
 public:
  explicit Handoff(std::function<void(Item&&)> consume)
      : consume_(std::move(consume)), thread_([this] { drain(); }) {}
  Handoff(const Handoff&) = delete;
  Handoff& operator=(const Handoff&) = delete;
  ~Handoff() { stop(); }

  // Waits until the consumer is idle; rethrows the consumer's failure (after which nothing is consumed).
  void push(Item&& item) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return (!slot_ && !busy_) || failure_; });
    if (failure_) std::rethrow_exception(failure_);
    slot_.emplace(std::move(item));
    changed_.notify_all();
  }

  // Waits until everything pushed has been consumed; rethrows the consumer's failure.
  void finish() {
    stop();
    if (failure_) std::rethrow_exception(failure_);
  }

 private:
  void stop() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
      changed_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
  }

  void drain() {
    for (;;) {
      std::optional<Item> item;
      {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return slot_ || closed_; });
        if (!slot_) return;
        item.swap(slot_);
        busy_ = true;
      }
      try {
        consume_(std::move(*item));
      } catch (...) {
        std::lock_guard lock(mutex_);
        failure_ = std::current_exception();
        slot_.reset();
        changed_.notify_all();
        return;
      }
      std::lock_guard lock(mutex_);
      busy_ = false;
      changed_.notify_all();
    }
  }

  std::function<void(Item&&)> consume_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<Item> slot_;
  bool closed_ = false, busy_ = false;
  std::exception_ptr failure_;
  std::jthread thread_;  // last: starts after the members it uses exist
};

}  // namespace metacell::query
