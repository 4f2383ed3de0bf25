#include "parallel.h"

#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

namespace meshcolors {

bool Progress::report(size_t done, size_t total) {
  if (cancelled()) return false;
  if (!fn_) return true;
  const double fraction = begin_ + (end_ - begin_) * (total ? double(done) / double(total) : 1.0);
  const auto now = Clock::now();
  double send;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (busy_ || now < next_time_) return true;
    if (fraction < last_ + 0.005 && now < slow_time_) return true;
    last_ = std::max(last_, fraction);
    send = std::min(last_, 1.0);
    busy_ = true;
  }
  call(send);
  return !cancelled();
}

void Progress::finish() {
  if (!fn_ || cancelled()) return check();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_ = 1.0;
    busy_ = true;  // the workers have stopped; nothing else reports now
  }
  call(1.0);
  check();
}

void Progress::call(double fraction) {
  const auto start = Clock::now();
  bool go = true;
  std::exception_ptr error;
  try {
    go = (*fn_)(fraction);
  } catch (...) {
    error = std::current_exception();
  }
  const auto end = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  if (error && !error_) error_ = error;
  if (error || !go) cancelled_.store(true);
  next_time_ = end + (end - start);
  slow_time_ = end + std::chrono::milliseconds(100);
  busy_ = false;
}

void Progress::fail(std::exception_ptr e) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!error_) error_ = e;
  cancelled_.store(true);
}

void Progress::check() {
  std::exception_ptr error;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    error = error_;
  }
  if (error) std::rethrow_exception(error);
  if (cancelled()) throw Cancelled("cancelled by the progress callback");
}

int resolve_threads(int threads) {
  if (threads > 0) return std::min(threads, 256);
  unsigned hw = std::thread::hardware_concurrency();
  return hw ? int(std::min(hw, 256u)) : 1;
}

void parallel_for(size_t count, size_t grain, int threads,
                  const std::function<void(size_t, size_t)>& body, Progress* progress) {
  if (count == 0) return;
  grain = std::max<size_t>(grain, 1);
  const size_t chunks = (count + grain - 1) / grain;
  const int workers = int(std::min<size_t>(size_t(resolve_threads(threads)), chunks));
  std::atomic<size_t> next{0}, finished{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto run = [&]() {
    for (;;) {
      if (progress && progress->cancelled()) return;
      {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (error) return;
      }
      size_t c = next.fetch_add(1);
      if (c >= chunks) return;
      size_t begin = c * grain, end = std::min(count, begin + grain);
      try {
        body(begin, end);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        return;
      }
      size_t done = finished.fetch_add(1) + 1;
      if (progress) progress->report(done, chunks);
    }
  };
  if (workers <= 1) {
    run();
  } else {
    std::vector<std::thread> pool;
    pool.reserve(workers - 1);
    for (int t = 1; t < workers; ++t) pool.emplace_back(run);
    run();
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace meshcolors
