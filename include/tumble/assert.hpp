// Invariant checks (as Jolt's JPH_ASSERT): a condition the code assumes and never expects to be
// false whatever the input, e.g. per-body arrays of equal length, an orthonormal reference
// rotation, a finite configuration entering Newton. Bad input and numerical failure are not
// invariants: they are reported as SceneError and as data (NewtonStop, StepFailure).
//
// Live when TUMBLE_ASSERTIONS is defined: CMake option TUMBLE_ASSERTIONS, on by default in builds
// with the tests (tools/build, tools/test, tools/test --sanitize) and off otherwise. A failed
// check prints the condition, the message and the place, then aborts (a test dies, a sanitizer
// run stops with a stack trace).
#pragma once

#include <cstdio>
#include <cstdlib>

namespace tumble {

#ifdef TUMBLE_ASSERTIONS
inline constexpr bool kAssertionsEnabled = true;
#else
inline constexpr bool kAssertionsEnabled = false;
#endif

[[noreturn]] inline void assertion_failed(const char* condition, const char* message,
                                          const char* file, int line) {
  std::fprintf(stderr, "%s:%d: TUMBLE_ASSERT(%s) failed: %s\n", file, line, condition, message);
  std::abort();
}

}  // namespace tumble

#ifdef TUMBLE_ASSERTIONS
#define TUMBLE_ASSERT(condition, message) \
  ((condition) ? static_cast<void>(0)     \
               : ::tumble::assertion_failed(#condition, message, __FILE__, __LINE__))
#else
#define TUMBLE_ASSERT(condition, message) static_cast<void>(sizeof(condition))
#endif
