// parallel_for: body(i) for every i in [0, count), spread over tumble::thread_count() threads
// (OpenMP, dynamic schedule), each index exactly once. Callers write one result per index and
// combine them in index order, so results do not depend on the thread count (threads.hpp).
// An exception thrown by a body is rethrown on the calling thread after the loop: that of the
// lowest index, as the serial loop would throw it, whatever the thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <mutex>
#include <vector>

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

// start + value(0) + value(1) + ... in index order (so the same bits for any thread count), each
// value(i) computed on any thread.
template <class Value>
double parallel_sum(std::size_t count, const Value& value, double start = 0.0) {
  std::vector<double> values(count);
  parallel_for(count, [&](std::size_t i) { values[i] = value(i); });
  for (double v : values) start += v;
  return start;
}

// Results per pass of parallel_in_order: bounds its buffer (a TermDerivatives is 1.2 kB, so 4096 of
// them are 5 MB) and is well above kMinParallelItems. A buffer of one result per item, allocated
// afresh at each call, cost 10,000 resting boxes (bench_scaling BM_RestingStacks) 1 s of their
// 2.1 s per step in assembly, most of it in page faults (2026-12-24).
inline constexpr std::size_t kResultsPerPass = 4096;

// produce(i, result) for every i in [0, count) on any thread (as parallel_for), then
// consume(i, result) on the calling thread in index order, through `buffer` (kept by the caller
// between calls, e.g. thread_local as assemble() keeps it: at most kResultsPerPass results per
// thread that calls, never freed; its contents are scratch).
template <class T, class Produce, class Consume>
void parallel_in_order(std::size_t count, std::vector<T>& buffer, const Produce& produce,
                       const Consume& consume) {
  if (buffer.size() < std::min(count, kResultsPerPass))
    buffer.resize(std::min(count, kResultsPerPass));
  for (std::size_t first = 0; first < count; first += kResultsPerPass) {
    const std::size_t n = std::min(kResultsPerPass, count - first);
    parallel_for(n, [&](std::size_t k) { produce(first + k, buffer[k]); });
    for (std::size_t k = 0; k < n; ++k) consume(first + k, buffer[k]);
  }
}

}  // namespace tumble
