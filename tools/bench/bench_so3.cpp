// Cost of the SO(3) kernel (docs/so3.md records the medians). Three rotation vectors:
//   Small  |w| = 0.1: every coefficient on its series branch, no trigonometry;
//   Medium |w| = 1.5: one sin/cos pair, B..F still on their series;
//   Large  |w| = 4.0: one sin/cos pair, every coefficient in closed form.
// Also: exp_hessian (Sec. 5, direct) against the same 81 numbers assembled from three
// rotate_hessian calls with v = e0, e1, e2, and the Sec. 4 identity forms against the general
// forms evaluated at w = 0.
//   bench_so3 --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "tumble/so3.hpp"
#include "tumble/so3_coefficients.hpp"

namespace {

namespace so3 = tumble::so3;
using so3::Vec3;

const Vec3 kDirection = Vec3(0.36, -0.48, 0.8);  // unit length
const Vec3 kV(0.7, -1.1, 0.4);

Vec3 omega(double t) {
  return t * kDirection;
}

void set_args(benchmark::internal::Benchmark* b) {
  b->ArgName("milli_t")->Arg(100)->Arg(1500)->Arg(4000);
}

double t_of(const benchmark::State& state) {
  return static_cast<double>(state.range(0)) / 1000.0;
}

void BM_coefficients(benchmark::State& state) {
  double t = t_of(state);
  for (auto _ : state) {
    benchmark::DoNotOptimize(t);
    benchmark::DoNotOptimize(so3::coefficients(t));
  }
}
BENCHMARK(BM_coefficients)->Apply(set_args);

void BM_exp(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::exp(w));
  }
}
BENCHMARK(BM_exp)->Apply(set_args);

void BM_log(benchmark::State& state) {
  so3::Mat3 r = so3::exp(omega(t_of(state)));
  for (auto _ : state) {
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(so3::log(r));
  }
}
BENCHMARK(BM_log)->Apply(set_args)->Arg(3141);

void BM_rotate(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::rotate(w, kV));
  }
}
BENCHMARK(BM_rotate)->Apply(set_args);

void BM_rotate_gradient(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::rotate_gradient(w, kV));
  }
}
BENCHMARK(BM_rotate_gradient)->Apply(set_args);

void BM_rotate_hessian(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::rotate_hessian(w, kV));
  }
}
BENCHMARK(BM_rotate_hessian)->Apply(set_args);

void BM_exp_gradient(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::exp_gradient(w));
  }
}
BENCHMARK(BM_exp_gradient)->Apply(set_args);

void BM_exp_hessian(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::exp_hessian(w));
  }
}
BENCHMARK(BM_exp_hessian)->Apply(set_args);

// d^2R/dw_j dw_k (a, b) = d^2 (R e_b)_a / dw_j dw_k: the Sec. 5 Hessian from three Sec. 2 ones.
void BM_exp_hessian_from_3_rotate_hessian(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    const so3::Mat3Array columns[3] = {so3::rotate_hessian(w, Vec3::UnitX()),
                                       so3::rotate_hessian(w, Vec3::UnitY()),
                                       so3::rotate_hessian(w, Vec3::UnitZ())};
    so3::Mat3Grid h;
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) {
        for (int a = 0; a < 3; ++a) {
          for (int b = 0; b < 3; ++b) h[j][k](a, b) = columns[b][a](j, k);
        }
      }
    }
    benchmark::DoNotOptimize(h);
  }
}
BENCHMARK(BM_exp_hessian_from_3_rotate_hessian)->Apply(set_args);

// The three calls alone, without rearranging their output into the Sec. 5 layout.
void BM_3_rotate_hessian_calls(benchmark::State& state) {
  Vec3 w = omega(t_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::rotate_hessian(w, Vec3::UnitX()));
    benchmark::DoNotOptimize(so3::rotate_hessian(w, Vec3::UnitY()));
    benchmark::DoNotOptimize(so3::rotate_hessian(w, Vec3::UnitZ()));
  }
}
BENCHMARK(BM_3_rotate_hessian_calls)->Apply(set_args);

// Sec. 4 identity forms against the general forms at w = 0.
void BM_rotate_gradient_at_identity(benchmark::State& state) {
  Vec3 v = kV;
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    benchmark::DoNotOptimize(so3::rotate_gradient_at_identity(v));
  }
}
BENCHMARK(BM_rotate_gradient_at_identity);

void BM_rotate_gradient_general_at_zero(benchmark::State& state) {
  Vec3 w = Vec3::Zero();
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::rotate_gradient(w, kV));
  }
}
BENCHMARK(BM_rotate_gradient_general_at_zero);

void BM_rotate_hessian_at_identity(benchmark::State& state) {
  Vec3 v = kV;
  for (auto _ : state) {
    benchmark::DoNotOptimize(v);
    benchmark::DoNotOptimize(so3::rotate_hessian_at_identity(v));
  }
}
BENCHMARK(BM_rotate_hessian_at_identity);

void BM_rotate_hessian_general_at_zero(benchmark::State& state) {
  Vec3 w = Vec3::Zero();
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::rotate_hessian(w, kV));
  }
}
BENCHMARK(BM_rotate_hessian_general_at_zero);

void BM_exp_gradient_at_identity(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(so3::exp_gradient_at_identity());
}
BENCHMARK(BM_exp_gradient_at_identity);

void BM_exp_gradient_general_at_zero(benchmark::State& state) {
  Vec3 w = Vec3::Zero();
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::exp_gradient(w));
  }
}
BENCHMARK(BM_exp_gradient_general_at_zero);

void BM_exp_hessian_at_identity(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(so3::exp_hessian_at_identity());
}
BENCHMARK(BM_exp_hessian_at_identity);

void BM_exp_hessian_general_at_zero(benchmark::State& state) {
  Vec3 w = Vec3::Zero();
  for (auto _ : state) {
    benchmark::DoNotOptimize(w);
    benchmark::DoNotOptimize(so3::exp_hessian(w));
  }
}
BENCHMARK(BM_exp_hessian_general_at_zero);

}  // namespace

BENCHMARK_MAIN();
