#include "tumble/threads.hpp"

#include <omp.h>

#include <atomic>
#include <stdexcept>
#include <string>

namespace tumble {

namespace {

std::atomic<int> configured{0};  // 0: not set, every core

}  // namespace

void set_thread_count(int threads) {
  if (threads < 1)
    throw std::invalid_argument("expected a thread count >= 1, got " + std::to_string(threads));
  configured.store(threads);
}

int thread_count() {
  const int threads = configured.load();
  return threads > 0 ? threads : omp_get_max_threads();
}

}  // namespace tumble
