// parallel_for: body(i) for every i in [0, count), spread over tumble::thread_count() threads
// (OpenMP, dynamic schedule), each index exactly once. Callers write one result per index and
// combine them in index order, so results do not depend on the thread count (threads.hpp).
// An exception thrown by a body is rethrown on the calling thread after the loop: that of the
// lowest index, as the serial loop would throw it, whatever the thread count.
#pragma once

#include <cstddef>
#include <exception>
#include <mutex>

#include "tumble/threads.hpp"

namespace tumble {

// Fewer items than this run on the calling thread. Measured on two cores (2026-12-24): with 64, a
// generated pile of 300 bodies (its first 14 steps) ran 12 % slower on two threads than on one,
// 3.43 against 3.07 s (regions too short for their start-up and the idle threads' spinning);
// with 512 as fast, 3.12 against 3.13 s, and a pile of 1000 boxes 1.23 times faster.
inline constexpr std::size_t kMinParallelItems = 512;

template <class Body>
void parallel_for(std::size_t count, const Body& body) {
  const int threads = thread_count();
  if (threads <= 1 || count < kMinParallelItems) {
    for (std::size_t i = 0; i < count; ++i) body(i);
    return;
  }
  std::exception_ptr error;
  long error_index = -1;
  std::mutex error_mutex;
  const long n = static_cast<long>(count);
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads)
  for (long i = 0; i < n; ++i) {
    try {
      body(static_cast<std::size_t>(i));
    } catch (...) {
      const std::lock_guard<std::mutex> lock(error_mutex);
      if (error_index < 0 || i < error_index) {
        error = std::current_exception();
        error_index = i;
      }
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace tumble
