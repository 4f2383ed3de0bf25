// Internal: a deterministic parallel loop with progress and cancellation.
// Work is cut into fixed chunks that depend on the item count only, never on the thread count,
// so every per-chunk result (and every reduction over chunks in chunk order) is the same
// whatever the number of threads.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

// Shared by the phases of one call: maps each phase's progress into [0, 1] of the whole call and
// calls the user's callback, never two at once, never with a smaller fraction than before, and
// never while holding a lock that the workers need: a worker that finds the callback busy, or
// finds it too soon for the next call, goes on working. Throttle: the next call comes once the
// fraction has grown by half a percent or 0.1 s have passed (so a cancel gets through on slow
// work), and never sooner after the end of the previous call than that call took, so a slow
// callback costs at most about half of one thread's time. finish() makes the last call, at 1.0,
// and check() afterwards turns its answer into Cancelled or the callback's exception.
class Progress {
 public:
  explicit Progress(const ProgressFn* fn) : fn_(fn && *fn ? fn : nullptr) {}
  // Later phases are mapped into [begin, end) of the whole call (for a call made of steps).
  void scope(double begin, double end) {
    scope_begin_ = begin;
    scope_end_ = end;
  }
  double scope_begin() const { return scope_begin_; }
  double scope_end() const { return scope_end_; }
  // The next phase covers [begin, end) of the current scope.
  void phase(double begin, double end) {
    begin_ = scope_begin_ + (scope_end_ - scope_begin_) * begin;
    end_ = scope_begin_ + (scope_end_ - scope_begin_) * end;
  }
  // Reports `done` of `total` items of the current phase. Returns false once cancelled.
  bool report(size_t done, size_t total);
  // The final call at fraction 1.0 (always made when there is a callback), then check().
  void finish();
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }
  void cancel() { cancelled_.store(true); }
  void fail(std::exception_ptr e);
  // Throws Cancelled or the callback's exception if either happened.
  void check();

 private:
  void call(double fraction);
  using Clock = std::chrono::steady_clock;
  const ProgressFn* fn_;
  double scope_begin_ = 0, scope_end_ = 1;
  double begin_ = 0, end_ = 1;
  // Guarded by mutex_ (held only to decide, never during the callback).
  double last_ = -1;
  Clock::time_point next_time_{};  // no call before this (end of the last call + its duration)
  Clock::time_point slow_time_{};  // a call is due by time after this (0.1 s after the last end)
  bool busy_ = false;
  std::mutex mutex_;
  std::atomic<bool> cancelled_{false};
  std::exception_ptr error_;
};

int resolve_threads(int threads);

// Runs body(begin, end) over [0, count) in chunks of `grain` items on `threads` threads
// (0: hardware concurrency). Reports progress per chunk when `progress` is given and stops
// early when it is cancelled; call progress->check() afterwards. An exception thrown by the
// body is rethrown here after all threads stop.
void parallel_for(size_t count, size_t grain, int threads,
                  const std::function<void(size_t, size_t)>& body, Progress* progress = nullptr);


}  // namespace meshcolors
