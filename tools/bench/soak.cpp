// Soak (issue 16): long runs of a shipped scene, watched for what only shows after many steps.
//   soak [--quick] [--scenes DIR]
// 1. tumbling_box.json (trapezoidal, h = 1e-3): 10⁶ steps (10⁴ with --quick); the rule is
//    symmetric, so the energy error must stay bounded (no drift): its largest relative error is
//    reported per tenth of the run, and |L| likewise.
// 2. tower_10.json (implicit Euler, contact, h = 1/60): 10⁵ steps (10³ with --quick); reports
//    steps not converged, the smallest gap and the energy's range.
// For both: no non-finite state (exit 1 otherwise) and the resident set size (VmRSS, VmHWM from
// /proc/self/status) at each tenth, which must stay flat: the simulation allocates per step but
// never accumulates.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"

namespace {

// The trapezoidal rule's energy error is O(h²) without drift: 8e-8 of E0 at h = 1e-3 over 10⁴
// steps; a drift would cross this well within 10⁶.
constexpr double kEnergyErrorBound = 1e-5;
// Allowed growth of the resident set after the first tenth (allocator noise measured at 0.3 MB).
constexpr long kRssGrowthKb = 8 * 1024;

// kB of the named /proc/self/status field (VmRSS, VmHWM), or -1.
long status_kb(const char* field) {
  std::ifstream status("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(field);
  while (std::getline(status, line))
    if (line.compare(0, n, field) == 0 && line.size() > n && line[n] == ':')
      return std::stol(line.substr(n + 1));
  return -1;
}

bool finite_state(const tumble::Simulation& sim) {
  for (const tumble::RigidBody& b : sim.world().bodies)
    if (!b.position.allFinite() || !b.R0.allFinite() || !b.velocity.allFinite() ||
        !b.angular_velocity.allFinite())
      return false;
  return std::isfinite(sim.energies().total());
}

int soak(const std::string& path, long steps, bool conservative) {
  tumble::SceneOverrides overrides;
  overrides.steps = steps;
  tumble::Scene scene = tumble::load_scene(path, overrides);
  tumble::Simulation sim(std::move(scene.world));
  const double e0 = sim.energies().total();
  const double l0 = sim.energies().angular_momentum.norm();
  const double scale = std::max(std::abs(e0), 1e-12);
  double worst_e = 0.0, worst_l = 0.0, lowest = e0, highest = e0, min_gap = 1e300;
  long nonconverged = 0, first_rss = 0;
  std::printf("%s: %ld steps\n", path.c_str(), steps);
  std::printf("%10s %14s %14s %10s %10s %10s\n", "step", conservative ? "max|dE|/E0" : "E min",
              conservative ? "max|d|L||/|L0|" : "E max", "not conv.", "VmRSS kB", "VmHWM kB");
  for (long n = 1; n <= steps; ++n) {
    const tumble::StepReport report = sim.step();
    nonconverged += report.newton.converged ? 0 : 1;
    const tumble::EnergyReport e = sim.energies();
    if (!finite_state(sim)) {
      std::printf("step %ld: the state is not finite\n", n);
      return 1;
    }
    worst_e = std::max(worst_e, std::abs(e.total() - e0) / scale);
    if (l0 > 0.0) worst_l = std::max(worst_l, std::abs(e.angular_momentum.norm() - l0) / l0);
    lowest = std::min(lowest, e.total());
    highest = std::max(highest, e.total());
    min_gap = std::min(min_gap, e.min_gap);
    if (n == std::max(steps / 10, 1L)) first_rss = status_kb("VmRSS");
    if (n % std::max(steps / 10, 1L) == 0)
      std::printf("%10ld %14.3e %14.3e %10ld %10ld %10ld\n", n, conservative ? worst_e : lowest,
                  conservative ? worst_l : highest, nonconverged, status_kb("VmRSS"),
                  status_kb("VmHWM"));
  }
  if (!conservative) std::printf("smallest gap %.3g m\n", min_gap);
  // What must hold (exit 1 otherwise): the symmetric rule's energy error bounded, implicit
  // Euler's energy never above its start, every step converged, every gap positive, and no
  // memory growth beyond allocator noise between the first tenth and the end.
  int failures = 0;
  auto check = [&](bool ok, const char* what) {
    if (!ok) {
      std::printf("FAILED: %s\n", what);
      ++failures;
    }
  };
  if (conservative) check(worst_e < kEnergyErrorBound, "energy error within its bound");
  if (!conservative) check(highest <= e0 + 1e-9 * scale, "energy never above its start");
  check(nonconverged == 0, "every step converged");
  check(conservative || min_gap > 0.0, "every gap positive");
  check(status_kb("VmRSS") <= first_rss + kRssGrowthKb, "resident set flat");
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string scenes = TUMBLE_SCENES_DIR;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[i], "--scenes") == 0 && i + 1 < argc) {
      scenes = argv[++i];
    } else {
      std::fprintf(stderr, "usage: soak [--quick] [--scenes DIR]\n");
      return 2;
    }
  }
  int code = soak(scenes + "/tumbling_box.json", quick ? 10000 : 1000000, true);
  if (code == 0) code = soak(scenes + "/tower_10.json", quick ? 1000 : 100000, false);
  return code;
}
