// Stable external merge sort of fixed-size records under a memory budget: sorted runs of what fits
// in the budget go to scratch files, then one k-way merge streams them back in order. Stability
// (ties keep push order, also across runs) makes the output independent of the budget, which is
// what keeps containers byte-identical whatever --memory says.
#pragma once

#include <algorithm>
#include <functional>
#include <queue>
#include <vector>

#include "metacell/preprocess.hpp"
#include "record_file.hpp"

namespace metacell::preprocess {

template <class T, class Less>
class ExternalSorter {
 public:
  ExternalSorter(ScratchDir& scratch, std::string name, std::size_t memory_bytes, Less less = {})
      : scratch_(scratch), name_(std::move(name)), less_(less),
        // Half the budget: std::stable_sort borrows a buffer as large as the one it sorts.
        capacity_(std::max<std::size_t>(memory_bytes / (2 * sizeof(T)), 1024)) {}

  void push(const T& record) {
    if (buffer_.capacity() == 0) buffer_.reserve(capacity_);
    buffer_.push_back(record);
    if (buffer_.size() == capacity_) spill();
  }

  std::size_t runs() const { return runs_.size(); }

  // Calls fn with every record in order; may be called again (it merges the runs again).
  void for_each(const std::function<void(const T&)>& fn) {
    if (runs_.empty()) {
      if (!sorted_) std::stable_sort(buffer_.begin(), buffer_.end(), less_);
      sorted_ = true;
      for (const T& r : buffer_) fn(r);
      return;
    }
    if (!buffer_.empty()) spill();
    std::vector<T>().swap(buffer_);
    merge(fn);
  }

 private:
  void spill() {
    std::stable_sort(buffer_.begin(), buffer_.end(), less_);
    RecordWriter<T> run(scratch_.file(name_ + "-run"), 1 << 14);
    run.append(buffer_);
    run.close();
    runs_.push_back(run.path());
    buffer_.clear();
  }

  struct Cursor {
    std::unique_ptr<RecordReader<T>> reader;
    std::span<const T> batch;
    std::size_t at = 0;
  };

  void merge(const std::function<void(const T&)>& fn) {
    const std::size_t per_run = std::max<std::size_t>(capacity_ / runs_.size(), 256);
    std::vector<Cursor> cursors;
    cursors.reserve(runs_.size());
    for (const auto& run : runs_) {
      Cursor c{std::make_unique<RecordReader<T>>(run, per_run), {}, 0};
      c.batch = c.reader->next();
      cursors.push_back(std::move(c));
    }
    // Heap of run indices; equal records come out in run order, so the merge stays stable.
    auto after = [&](std::size_t a, std::size_t b) {
      const T& ra = cursors[a].batch[cursors[a].at];
      const T& rb = cursors[b].batch[cursors[b].at];
      if (less_(ra, rb)) return false;
      if (less_(rb, ra)) return true;
      return a > b;
    };
    std::priority_queue<std::size_t, std::vector<std::size_t>, decltype(after)> heap(after);
    for (std::size_t i = 0; i < cursors.size(); ++i)
      if (!cursors[i].batch.empty()) heap.push(i);
    while (!heap.empty()) {
      const std::size_t i = heap.top();
      heap.pop();
      Cursor& c = cursors[i];
      fn(c.batch[c.at]);
      if (++c.at == c.batch.size()) {
        c.batch = c.reader->next();
        c.at = 0;
      }
      if (!c.batch.empty()) heap.push(i);
    }
  }

  ScratchDir& scratch_;
  std::string name_;
  Less less_;
  std::size_t capacity_;
  std::vector<T> buffer_;
  std::vector<std::filesystem::path> runs_;
  bool sorted_ = false;
};

}  // namespace metacell::preprocess
