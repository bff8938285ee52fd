// Time to solution at equal quality: Tumble against Bullet's btDiscreteDynamicsWorld (sequential
// impulse, 10 and 50 iterations) and, when built with it, MuJoCo, on the same scenes.
//
// For every scene and engine the tool sweeps the time step down a geometric ladder (4/15 s
// halved nine times to 1/1920 s) to the first (largest) step at which the engine meets the
// scene's quality criteria, and on past it while each smaller passing step is faster (an
// implicit step's cost is not proportional to 1/h: a large step may take many Newton
// iterations); it reports the fastest passing run's wall time per simulated second, steps per
// second and peak memory. Every run is a forked child process (a clean
// heap, its own peak RSS, a time limit). The criteria are defined once per scene (Criteria,
// below) and applied by one Judge to every engine's stream of body states; penetration is
// measured by Tumble's exact distance queries on each engine's poses, not by the engines' own
// contact reports.
//
//   compare_engines [--scenes tower,pyramid,pile,pile1000,pile10000,mixed1000,chain,chain_accurate]
//                   [--engines tumble,tumble_trapezoidal,tumble_bdf2,bullet,bullet50,
//                              mujoco,mujoco_stiff]
//                   [--pile-boxes N]
//                   [--timeout S] [--quick] [--trace] [--output docs/benchmarks.md]
//
// Exit code 0 when the table was produced (whatever the engines scored), 1 on a usage or
// output error. Results and the criteria in prose: docs/benchmarks.md.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <type_traits>
#include <variant>
#include <vector>

#include "compare_engines.hpp"
#include "random_scenes.hpp"
#include "tumble/body/mass_properties.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/so3.hpp"

namespace compare {
namespace {

// ---------------------------------------------------------------------------------------------
// Scenes (the same as scenes/tower_10.json, pyramid_55.json, hanging_chain_50.json; the pile is
// tools/bench/bench_pile.cpp's).

BodySpec box_body(const Eigen::Vector3d& position, const Eigen::Matrix3d& rotation) {
  BodySpec body;
  body.kind = BodySpec::Kind::box;
  body.size = Eigen::Vector3d(0.2, 0.2, 0.2);
  const tumble::MassProperties props = tumble::box_mass_properties(body.size, body.density);
  body.mass = props.mass;
  body.inertia = props.inertia;
  body.position = position;
  body.rotation = rotation;
  return body;
}

SceneSpec tower(double duration) {
  SceneSpec scene;
  scene.name = "tower";
  scene.title = "tower of 10 boxes";
  scene.kind = SceneKind::stack;
  scene.ground = true;
  scene.duration = duration;
  // Boxes 2e-5 m apart (as the shipped scene: about the barrier's resting gap).
  for (int i = 0; i < 10; ++i)
    scene.bodies.push_back(box_body(Eigen::Vector3d(0, 0, 0.1 + 0.2 * i + 2e-5 * (i + 1)),
                                    Eigen::Matrix3d::Identity()));
  return scene;
}

SceneSpec pyramid(double duration) {
  SceneSpec scene;
  scene.name = "pyramid";
  scene.title = "pyramid of 55 boxes";
  scene.kind = SceneKind::stack;
  scene.ground = true;
  scene.duration = duration;
  // Rows of 10 down to 1, boxes 1 cm apart in a row, rows 2e-5 m apart.
  for (int row = 0; row < 10; ++row) {
    const int count = 10 - row;
    for (int j = 0; j < count; ++j)
      scene.bodies.push_back(box_body(
          Eigen::Vector3d(0.21 * (j - 0.5 * (count - 1)), 0, 0.1 + 0.2 * row + 2e-5 * (row + 1)),
          Eigen::Matrix3d::Identity()));
  }
  return scene;
}

SceneSpec pile(int boxes, double duration) {
  SceneSpec scene;
  scene.name = "pile";
  scene.title = "pile of " + std::to_string(boxes) + " boxes";
  scene.kind = SceneKind::pile;
  scene.ground = true;
  scene.duration = duration;
  const int side = std::max(1, static_cast<int>(std::sqrt(boxes / 10.0)));  // about 10 layers
  for (int i = 0; i < boxes; ++i) {
    const int layer = i / (side * side);
    const int in_layer = i % (side * side);
    scene.bodies.push_back(box_body(
        Eigen::Vector3d(0.3 * (in_layer % side) + 0.05 * (layer % 2),
                        0.3 * (in_layer / side) + 0.03 * (layer % 3), 0.101 + 0.201 * layer),
        tumble::so3::exp(Eigen::Vector3d(0.0, 0.0, 0.2 * layer))));
  }
  return scene;
}

// Issue 11's generator (tools/scenegen/random_scenes.hpp) as the scene loader builds it: boxes,
// spheres, capsules, cylinders and hulls of random sizes, orientations, spins, densities and
// materials, dropped into a bin of four fixed walls. Its own time step and integrator are not
// used (the sweep sets them).
constexpr std::uint64_t kMixedPileSeed = 1;

BodySpec body_spec(const tumble::RigidBody& body) {
  BodySpec spec;
  double volume = 0.0;  // m³
  std::visit(
      [&](const auto& shape) {
        using S = std::decay_t<decltype(shape)>;
        if constexpr (std::is_same_v<S, tumble::BoxShape>) {
          spec.kind = BodySpec::Kind::box;
          spec.size = shape.size;
          volume = tumble::box_mass_properties(shape.size, 1.0).volume;
        } else if constexpr (std::is_same_v<S, tumble::SphereShape>) {
          spec.kind = BodySpec::Kind::sphere;
          spec.radius = shape.radius;
          volume = tumble::sphere_mass_properties(shape.radius, 1.0).volume;
        } else if constexpr (std::is_same_v<S, tumble::CapsuleShape>) {
          spec.kind = BodySpec::Kind::capsule;
          spec.radius = shape.radius;
          spec.length = shape.length;
          volume = tumble::capsule_mass_properties(shape.radius, shape.length, 1.0).volume;
        } else if constexpr (std::is_same_v<S, tumble::CylinderShape>) {
          spec.kind = BodySpec::Kind::cylinder;
          spec.radius = shape.radius;
          spec.length = shape.height;
          volume = tumble::cylinder_mass_properties(shape.radius, shape.height, 1.0).volume;
        } else if constexpr (std::is_same_v<S, tumble::ConvexHullShape>) {
          spec.kind = BodySpec::Kind::hull;
          spec.points = shape.hull.vertices;
          volume = tumble::mesh_mass_properties(shape.hull, 1.0).volume;
        } else {
          throw std::invalid_argument("compare_engines: a mesh body in a generated pile");
        }
      },
      body.shape);
  spec.density = body.mass / volume;
  spec.mass = body.mass;
  spec.center_of_mass = body.center_of_mass;
  spec.inertia = body.inertia;
  spec.friction = body.friction;
  spec.position = body.position;
  spec.rotation = body.R0;
  spec.velocity = body.velocity;
  spec.angular_velocity = body.angular_velocity;
  return spec;
}

SceneSpec mixed_pile(int bodies, double duration) {
  tumble::scenegen::PileSettings settings;
  settings.bodies = bodies;
  settings.seed = kMixedPileSeed;
  settings.duration = duration;
  const tumble::Scene loaded =
      tumble::parse_scene(tumble::scenegen::random_pile(settings).dump(), "generated pile", ".");
  const tumble::World& world = loaded.world;
  SceneSpec scene;
  scene.name = "mixed" + std::to_string(bodies);
  scene.title = "random mixed pile of " + std::to_string(bodies);
  scene.kind = SceneKind::mixed_pile;
  scene.ground = world.ground.has_value();
  scene.gravity = world.gravity;
  scene.friction = world.ground_friction;
  scene.duration = duration;
  for (const tumble::RigidBody& body : world.bodies) {
    (body.fixed ? scene.walls : scene.bodies).push_back(body_spec(body));
  }
  return scene;
}

SceneSpec chain(int links, double duration, bool accurate) {
  SceneSpec scene;
  scene.name = accurate ? "chain_accurate" : "chain";
  scene.title =
      "chain of " + std::to_string(links) + " links" + (accurate ? ", ≤ 5% energy loss" : "");
  scene.accurate = accurate;
  scene.kind = SceneKind::chain;
  scene.duration = duration;
  // 1 cm spheres 5 cm apart, ball joints, hung from the origin, released 30 degrees from
  // vertical.
  const double spacing = 0.05, radius = 0.01;
  const Eigen::Vector3d down(std::sin(0.5236), 0.0, -std::cos(0.5236));
  const tumble::MassProperties sphere = tumble::sphere_mass_properties(radius, 1000.0);
  for (int i = 0; i < links; ++i) {
    BodySpec body;
    body.kind = BodySpec::Kind::sphere;
    body.radius = radius;
    body.mass = sphere.mass;
    body.inertia = sphere.inertia;
    body.position = (i + 0.5) * spacing * down;
    scene.bodies.push_back(body);
    BallJointSpec joint;
    joint.a = i;
    joint.point_a = -0.5 * spacing * down;
    joint.b = i - 1;
    joint.point_b = i == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.5 * spacing * down);
    scene.joints.push_back(joint);
  }
  return scene;
}

bool trace = false;  // --trace: print every sample of every run on stderr

// ---------------------------------------------------------------------------------------------
// Quality criteria: defined once per scene, applied to every engine alike.

struct Criteria {
  double max_penetration = 1e-3;  // m, at every sampled step
  double energy_margin = 0.0;     // J: E(t) <= E(0) + margin at every sampled step
  std::string energy_margin_text;
  // stack: every box within this of its start (horizontally and vertically) at every sample
  double max_drift = 0.0;
  // pile: at the end every body slower than this (|v| + |ω| r, r the bounding radius)
  double settle_speed = 0.0;
  // pile: no body below z = -escape_depth, farther than escape_distance horizontally from its
  // start, or faster than escape_speed at any sample
  double escape_depth = 0.1, escape_distance = 5.0, escape_speed = 20.0;
  double max_joint_error = 0.0;  // chain: |p_a - p_b| over all joints, m, at every sample
  // chain, accurate variant: E(0) - E(t) <= max_energy_loss at every sample (0: no bound)
  double max_energy_loss = 0.0;
  std::string energy_loss_text;
};

double total_mass(const SceneSpec& scene) {
  double m = 0.0;
  for (const BodySpec& b : scene.bodies) m += b.mass;
  return m;
}

double potential(const SceneSpec& scene, const std::vector<Eigen::Vector3d>& x) {
  double e = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) e -= scene.bodies[i].mass * scene.gravity.dot(x[i]);
  return e;
}

Criteria criteria(const SceneSpec& scene) {
  Criteria c;
  const double g = scene.gravity.norm();
  std::ostringstream text;
  text.precision(3);
  switch (scene.kind) {
    case SceneKind::stack:
    case SceneKind::pile:
    case SceneKind::mixed_pile: {
      // 1% of M g times the box edge: the energy of lifting everything by 2 mm.
      c.energy_margin = 0.01 * total_mass(scene) * g * 0.2;
      text << "0.01 · M g · 0.2 m = " << c.energy_margin << " J";
      if (scene.kind == SceneKind::stack) {
        c.max_drift = 0.01;
      } else if (scene.kind == SceneKind::pile) {
        c.settle_speed = 0.05;
      }
      // A mixed pile is not required to settle: its spheres, capsules and cylinders roll on,
      // with no rolling resistance in any engine (the generated piles of 50 still have bodies
      // at 0.4-0.9 m/s after 3 s under Tumble).
      break;
    }
    case SceneKind::chain: {
      // 1% of the release energy above the chain's straight hanging rest.
      std::vector<Eigen::Vector3d> start, hanging;
      for (std::size_t i = 0; i < scene.bodies.size(); ++i) {
        start.push_back(scene.bodies[i].position);
        hanging.push_back(Eigen::Vector3d(0, 0, -0.05 * (static_cast<double>(i) + 0.5)));
      }
      const double release = potential(scene, start) - potential(scene, hanging);
      c.energy_margin = 0.01 * release;
      text << "0.01 · (release energy " << release << " J) = " << c.energy_margin << " J";
      c.max_joint_error = 1e-3;
      if (scene.accurate) {
        c.max_energy_loss = 0.05 * release;
        std::ostringstream loss;
        loss.precision(3);
        loss << "0.05 · release energy = " << c.max_energy_loss << " J";
        c.energy_loss_text = loss.str();
      }
      break;
    }
  }
  c.energy_margin_text = text.str();
  return c;
}

// What a run measured (plain data: sent from the child process through a pipe).
struct RunResult {
  int status = 0;  // 0 ran, 1 exception in the child, 2 timeout, 3 crashed
  int pass = 0;
  char reason[200] = "";  // first criterion violated (empty when passing)
  double max_penetration = 0.0, max_energy_gain = -std::numeric_limits<double>::infinity();
  double max_drift = 0.0, max_joint_error = 0.0, final_speed = 0.0;
  double final_energy_change = 0.0;  // E(T) - E(0), J (negative: dissipated)
  double step_seconds = 0.0, setup_seconds = 0.0, simulated = 0.0;
  long steps = 0, nonconverged = 0;
  double peak_rss_mb = 0.0;
};

// About the centre of mass, m.
double bounding_radius(const BodySpec& b) {
  switch (b.kind) {
    case BodySpec::Kind::box:
      return 0.5 * b.size.norm();
    case BodySpec::Kind::sphere:
      return b.radius;
    case BodySpec::Kind::capsule:
      return b.radius + 0.5 * b.length;
    case BodySpec::Kind::cylinder:
      return std::hypot(b.radius, 0.5 * b.length);
    case BodySpec::Kind::hull: {
      double r = 0.0;
      for (const Eigen::Vector3d& p : b.points) r = std::max(r, (p - b.center_of_mass).norm());
      return r;
    }
  }
  return 0.0;
}

class Judge {
 public:
  Judge(const SceneSpec& scene, const Criteria& criteria, const std::vector<BodyState>& initial)
      : scene_(scene), c_(criteria), referee_(scene), initial_(initial) {
    e0_ = energy(initial);
    for (const BodySpec& b : scene.bodies) radii_.push_back(bounding_radius(b));
  }

  double energy(const std::vector<BodyState>& s) const {
    double e = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const BodySpec& b = scene_.bodies[i];
      const Eigen::Matrix3d I = s[i].R * b.inertia * s[i].R.transpose();
      e += 0.5 * b.mass * s[i].v.squaredNorm() + 0.5 * s[i].w.dot(I * s[i].w) -
           b.mass * scene_.gravity.dot(s[i].x);
    }
    return e;
  }

  double energy_change(const std::vector<BodyState>& s) const { return energy(s) - e0_; }

  // Returns false at the first violation (reason set).
  bool sample(const std::vector<BodyState>& s, double t, RunResult& r) const {
    char buffer[200];
    for (const BodyState& b : s)
      if (!b.x.allFinite() || !b.R.allFinite() || !b.v.allFinite() || !b.w.allFinite())
        return fail(r, "non-finite state at t = " + fmt(t) + " s");
    const double d = referee_.min_distance(s);
    if (trace) {
      std::fprintf(stderr, "  t=%.4f min_distance=%.3e E-E0=%.3e", t, d, energy(s) - e0_);
      for (std::size_t i = 0; i < std::min<std::size_t>(s.size(), 4); ++i)
        std::fprintf(stderr, " z%zu=%.6f", i, s[i].x.z());
      std::fprintf(stderr, "\n");
    }
    const double penetration = std::max(0.0, -d);
    r.max_penetration = std::max(r.max_penetration, penetration);
    if (penetration >= c_.max_penetration) {
      std::snprintf(buffer, sizeof(buffer), "penetration %.2f mm at t = %.3f s", 1e3 * penetration,
                    t);
      return fail(r, buffer);
    }
    const double gain = energy(s) - e0_;
    r.max_energy_gain = std::max(r.max_energy_gain, gain);
    if (gain > c_.energy_margin) {
      std::snprintf(buffer, sizeof(buffer), "energy gain %.3g J at t = %.3f s", gain, t);
      return fail(r, buffer);
    }
    if (c_.max_energy_loss > 0.0 && -gain > c_.max_energy_loss) {
      std::snprintf(buffer, sizeof(buffer), "energy loss %.3g J at t = %.3f s", -gain, t);
      return fail(r, buffer);
    }
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Eigen::Vector3d delta = s[i].x - initial_[i].x;
      if (scene_.kind == SceneKind::stack) {
        const double drift = std::max(delta.head<2>().norm(), std::abs(delta.z()));
        r.max_drift = std::max(r.max_drift, drift);
        if (drift >= c_.max_drift) {
          std::snprintf(buffer, sizeof(buffer), "box %zu moved %.1f mm at t = %.3f s", i,
                        1e3 * drift, t);
          return fail(r, buffer);
        }
      } else if (scene_.kind == SceneKind::pile || scene_.kind == SceneKind::mixed_pile) {
        const double speed = s[i].v.norm() + s[i].w.norm() * radii_[i];
        if (s[i].x.z() < -c_.escape_depth || delta.head<2>().norm() > c_.escape_distance ||
            speed > c_.escape_speed) {
          std::snprintf(buffer, sizeof(buffer), "body %zu escaped at t = %.3f s", i, t);
          return fail(r, buffer);
        }
      }
    }
    if (scene_.kind == SceneKind::chain) {
      double error = 0.0;
      for (const BallJointSpec& j : scene_.joints) {
        const BodyState& a = s[static_cast<std::size_t>(j.a)];
        const Eigen::Vector3d pa = a.x + a.R * j.point_a;
        Eigen::Vector3d pb = j.point_b;
        if (j.b >= 0) {
          const BodyState& b = s[static_cast<std::size_t>(j.b)];
          pb = b.x + b.R * j.point_b;
        }
        error = std::max(error, (pa - pb).norm());
      }
      r.max_joint_error = std::max(r.max_joint_error, error);
      if (error >= c_.max_joint_error) {
        std::snprintf(buffer, sizeof(buffer), "joint error %.2f mm at t = %.3f s", 1e3 * error, t);
        return fail(r, buffer);
      }
    }
    return true;
  }

  bool finish(const std::vector<BodyState>& s, RunResult& r) const {
    if (scene_.kind != SceneKind::pile) return true;
    double fastest = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i)
      fastest = std::max(fastest, s[i].v.norm() + s[i].w.norm() * radii_[i]);
    r.final_speed = fastest;
    if (fastest >= c_.settle_speed) {
      char buffer[200];
      std::snprintf(buffer, sizeof(buffer), "not settled: %.3f m/s at the end", fastest);
      return fail(r, buffer);
    }
    return true;
  }

 private:
  static std::string fmt(double t) {
    std::ostringstream out;
    out << t;
    return out.str();
  }
  static bool fail(RunResult& r, const std::string& reason) {
    std::snprintf(r.reason, sizeof(r.reason), "%s", reason.c_str());
    r.pass = 0;
    return false;
  }

  const SceneSpec& scene_;
  const Criteria& c_;
  Referee referee_;
  std::vector<BodyState> initial_;
  std::vector<double> radii_;  // bounding radius per body (a hull's is a loop over its points)
  double e0_ = 0.0;
};

// ---------------------------------------------------------------------------------------------
// Engines and runs.

struct EngineInfo {
  std::string name;
  std::string label;
  std::function<std::unique_ptr<Engine>(const SceneSpec&, double)> make;
};

std::vector<EngineInfo> all_engines() {
  std::vector<EngineInfo> engines = {
      {"tumble", "Tumble, implicit Euler",
       [](const SceneSpec& s, double h) {
         return make_tumble(s, h, tumble::Integrator::implicit_euler);
       }},
      {"tumble_trapezoidal", "Tumble, trapezoidal",
       [](const SceneSpec& s, double h) {
         return make_tumble(s, h, tumble::Integrator::trapezoidal);
       }},
      {"tumble_bdf2", "Tumble, BDF2",
       [](const SceneSpec& s, double h) { return make_tumble(s, h, tumble::Integrator::bdf2); }},
      {"bullet", "Bullet SI, 10 it.",
       [](const SceneSpec& s, double h) { return make_bullet(s, h, 10); }},
      {"bullet50", "Bullet SI, 50 it.",
       [](const SceneSpec& s, double h) { return make_bullet(s, h, 50); }},
  };
#ifdef TUMBLE_COMPARE_MUJOCO
  engines.push_back({"mujoco", "MuJoCo (defaults)",
                     [](const SceneSpec& s, double h) { return make_mujoco(s, h, 0.02); }});
  engines.push_back({"mujoco_stiff", "MuJoCo, solref 2h",
                     [](const SceneSpec& s, double h) { return make_mujoco(s, h, 2.0 * h); }});
#endif
  return engines;
}

double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

RunResult run_in_child(const SceneSpec& scene, const Criteria& crit, const EngineInfo& engine,
                       double h) {
  using clock = std::chrono::steady_clock;
  RunResult r;
  const auto t0 = clock::now();
  std::unique_ptr<Engine> sim = engine.make(scene, h);
  std::vector<BodyState> states;
  sim->state(states);
  const Judge judge(scene, crit, states);
  r.setup_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  const long steps = std::lround(scene.duration / h);
  const long stride = std::max(1L, std::lround(1.0 / (480.0 * h)));  // sample at least every ~2 ms
  r.pass = 1;
  if (!judge.sample(states, 0.0, r)) return r;
  for (long n = 1; n <= steps; ++n) {
    const auto start = clock::now();
    sim->step();
    r.step_seconds += std::chrono::duration<double>(clock::now() - start).count();
    r.steps = n;
    r.simulated = static_cast<double>(n) * h;
    if (n % stride == 0 || n == steps) {
      sim->state(states);
      if (!judge.sample(states, r.simulated, r)) break;
    }
  }
  if (r.pass) judge.finish(states, r);
  r.final_energy_change = judge.energy_change(states);
  r.nonconverged = sim->nonconverged();
  r.peak_rss_mb = peak_rss_mb();
  return r;
}

RunResult run(const SceneSpec& scene, const Criteria& crit, const EngineInfo& engine, double h,
              int timeout) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  std::cout.flush();
  std::cerr.flush();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fds[0]);
    alarm(static_cast<unsigned>(timeout));
    RunResult r;
    try {
      r = run_in_child(scene, crit, engine, h);
    } catch (const std::exception& e) {
      r.status = 1;
      std::snprintf(r.reason, sizeof(r.reason), "exception: %s", e.what());
    }
    const ssize_t written = write(fds[1], &r, sizeof(r));
    _exit(written == static_cast<ssize_t>(sizeof(r)) ? 0 : 1);
  }
  close(fds[1]);
  RunResult r;
  std::size_t got = 0;
  while (got < sizeof(r)) {
    const ssize_t n = read(fds[0], reinterpret_cast<char*>(&r) + got, sizeof(r) - got);
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  close(fds[0]);
  int wstatus = 0;
  waitpid(pid, &wstatus, 0);
  if (got != sizeof(r)) {
    r = RunResult{};
    if (WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGALRM) {
      r.status = 2;
      std::snprintf(r.reason, sizeof(r.reason), "time limit (%d s) exceeded", timeout);
    } else {
      r.status = 3;
      std::snprintf(r.reason, sizeof(r.reason), "crashed (%s)",
                    WIFSIGNALED(wstatus) ? strsignal(WTERMSIG(wstatus)) : "no result");
    }
  }
  return r;
}

double baseline_rss_mb() {
  int fds[2];
  if (pipe(fds) != 0) return 0.0;
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const double mb = peak_rss_mb();
    const ssize_t written = write(fds[1], &mb, sizeof(mb));
    _exit(written == sizeof(mb) ? 0 : 1);
  }
  close(fds[1]);
  double mb = 0.0;
  if (read(fds[0], &mb, sizeof(mb)) != sizeof(mb)) mb = 0.0;
  close(fds[0]);
  waitpid(pid, nullptr, 0);
  return mb;
}

// ---------------------------------------------------------------------------------------------
// Report.

std::string step_text(double h) {
  std::ostringstream out;
  for (int n : {1, 2, 4, 8}) {
    const double denominator = n / h;
    if (std::abs(denominator - std::round(denominator)) < 1e-6) {
      out << n << '/' << std::lround(denominator);
      return out.str();
    }
  }
  out << h;
  return out.str();
}

std::string num(double v, int precision) {
  std::ostringstream out;
  out << std::setprecision(precision) << v;
  return out.str();
}

std::string fixed(double v, int decimals) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(decimals) << v;
  return out.str();
}

std::string cpu_model() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

struct Attempt {
  double h;
  RunResult result;
};

struct Outcome {
  const SceneSpec* scene;
  const EngineInfo* engine;
  std::vector<Attempt> attempts;  // largest h first
  int passed = -1;                // index into attempts: the fastest passing run
  std::string skipped;            // why this engine does not run this scene (empty: it ran)
};

// Issue 13's large scenes: from this many bodies MuJoCo does not run (memory), and above it a
// run's time limit grows with the bodies. Scenes marked `large` (SceneSpec: the pile of 10,000
// and the mixed pile of 1,000, whose Tumble runs take minutes each) run only Tumble's implicit
// Euler, and their sweep stops at the first passing step or at the second time-out in a row.
constexpr int kLargeSceneBodies = 1000;
constexpr int kLargeSceneTimeouts = 2;

// Why an engine is not run on a scene, or "" if it is.
std::string skip_reason(const SceneSpec& scene, const EngineInfo& engine) {
  const int bodies = static_cast<int>(scene.bodies.size());
  const bool mujoco = engine.name.rfind("mujoco", 0) == 0;
  if (mujoco && bodies >= kLargeSceneBodies)
    return "not run: MuJoCo 2.2.2 preallocates an njmax² matrix (njmax = 40 × bodies: 12.8 GB at "
           "1,000 bodies)";
  if (mujoco && scene.kind == SceneKind::mixed_pile)
    return "not run: the MuJoCo adapter builds boxes and spheres only";
  if (scene.large && engine.name.rfind("tumble", 0) == 0 && engine.name != "tumble")
    return "not run: minutes per run; implicit Euler stands for Tumble";
  return "";
}

// The time limit of one run: `timeout`, times bodies / kLargeSceneBodies above that size.
int scene_timeout(const SceneSpec& scene, int timeout) {
  const double scale = std::max(1.0, static_cast<double>(scene.bodies.size()) / kLargeSceneBodies);
  return static_cast<int>(std::lround(timeout * scale));
}

std::string markdown(const std::vector<Outcome>& outcomes, const std::vector<SceneSpec>& scenes,
                     const std::vector<double>& ladder, const std::string& command, double elapsed,
                     double baseline, int timeout) {
  std::ostringstream md;
  char date[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M %Z", std::localtime(&now));
  const char* omp = std::getenv("OMP_NUM_THREADS");
  md << "## Results\n\n"
     << "Generated by `" << command << "` on " << date << " in " << fixed(elapsed / 60.0, 1)
     << " min.\n\n"
     << "- Machine: " << cpu_model() << ", " << std::thread::hardware_concurrency()
     << " logical cores; OMP_NUM_THREADS=" << (omp ? omp : "(unset)") << "\n"
     << "- Compiler: GCC " << __VERSION__ << ", build type " << TUMBLE_COMPARE_BUILD_TYPE << "\n"
     << "- Tumble " << TUMBLE_VERSION << "; Bullet " << bullet_version()
#ifdef TUMBLE_COMPARE_MUJOCO
     << "; MuJoCo " << mujoco_version()
#else
     << "; MuJoCo not built (find_package(mujoco) failed)"
#endif
     << "; Eigen " << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "."
     << EIGEN_MINOR_VERSION << "\n"
     << "- Time steps tried, largest first:";
  for (double h : ladder) md << ' ' << step_text(h);
  md << " s; time limit per run " << timeout << " s (times bodies / " << kLargeSceneBodies
     << " above " << kLargeSceneBodies << " bodies). Peak RSS is the run's child process"
     << " (an idle child: " << fixed(baseline, 1) << " MB).\n\n";

  md << "| scene | engine | fastest passing h | wall s per simulated s | steps/s | peak RSS (MB) "
        "| max penetration (mm) | max energy gain (J) | E(T) − E(0) (J) | max joint error (mm) "
        "| at 2h |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Outcome& o : outcomes) {
    md << "| " << o.scene->title << " | " << o.engine->label << " | ";
    if (!o.skipped.empty()) {
      md << "– | | | | | | | | " << o.skipped << " |\n";
      continue;
    }
    // The run at twice the fastest passing step: its failure, or that it passed more slowly.
    std::string why;
    if (o.passed > 0) {
      const RunResult& above = o.attempts[static_cast<std::size_t>(o.passed - 1)].result;
      why = above.pass ? "(passes, slower: " + num(above.step_seconds / above.simulated, 3) +
                             " wall s per simulated s)"
                       : std::string(above.reason);
    }
    if (o.passed == 0) why = "(passes at the largest step tried)";
    if (o.passed < 0) {
      const Attempt& last = o.attempts.back();
      md << "**none** (down to " << step_text(last.h) << ") | | | | | | | | " << last.result.reason
         << " |\n";
      continue;
    }
    const Attempt& a = o.attempts[static_cast<std::size_t>(o.passed)];
    const RunResult& r = a.result;
    std::string label = step_text(a.h);
    if (o.engine->name.rfind("tumble", 0) == 0 && r.nonconverged > 0)
      label += " (not converged: " + std::to_string(r.nonconverged) + " step" +
               (r.nonconverged > 1 ? "s" : "") + ")";
    md << label << " | " << num(r.step_seconds / r.simulated, 3) << " | "
       << num(static_cast<double>(r.steps) / r.step_seconds, 4) << " | " << fixed(r.peak_rss_mb, 1)
       << " | " << num(1e3 * r.max_penetration, 2) << " | " << num(r.max_energy_gain, 2) << " | "
       << num(r.final_energy_change, 3) << " | "
       << (o.scene->kind == SceneKind::chain ? num(1e3 * r.max_joint_error, 2) : "–") << " | "
       << why << " |\n";
  }

  // Tumble's fastest passing run against the fastest passing peer, scene by scene (issue 13's
  // measure: time to solution at equal quality).
  md << "\nTumble against its fastest peer (wall s per simulated s at each one's fastest passing "
        "step; ratio < 1: Tumble is faster):\n\n| scene | Tumble's fastest | peer's fastest | "
        "Tumble / peer |\n|---|---|---|---|\n";
  for (const SceneSpec& s : scenes) {
    const Outcome* best[2] = {nullptr, nullptr};  // Tumble, peer
    auto cost = [](const Outcome& o) {
      const RunResult& r = o.attempts[static_cast<std::size_t>(o.passed)].result;
      return r.step_seconds / r.simulated;
    };
    for (const Outcome& o : outcomes) {
      if (o.scene != &s || o.passed < 0) continue;
      const Outcome*& slot = best[o.engine->name.rfind("tumble", 0) == 0 ? 0 : 1];
      if (slot == nullptr || cost(o) < cost(*slot)) slot = &o;
    }
    auto cell = [&](const Outcome* o) {
      return o == nullptr ? std::string("none passes") : o->engine->label + ", " + num(cost(*o), 3);
    };
    md << "| " << s.title << " | " << cell(best[0]) << " | " << cell(best[1]) << " | "
       << (best[0] != nullptr && best[1] != nullptr ? num(cost(*best[0]) / cost(*best[1]), 3)
                                                    : std::string("–"))
       << " |\n";
  }

  md << "\nEvery run, largest step first (✓ passes; ✗ the first criterion violated; past the"
        " first pass the sweep goes on while each passing step is faster, except on the pile of"
        " 10,000 and the mixed pile of 1,000, which stop at their first pass or after "
     << kLargeSceneTimeouts
     << " time-outs in a row):\n\n| scene | engine |"
        " runs |\n|---|---|---|\n";
  for (const Outcome& o : outcomes) {
    if (!o.skipped.empty()) continue;
    md << "| " << o.scene->title << " | " << o.engine->label << " | ";
    for (std::size_t i = 0; i < o.attempts.size(); ++i) {
      const Attempt& a = o.attempts[i];
      if (i) md << "; ";
      md << step_text(a.h) << ' '
         << (a.result.pass ? "✓ " + fixed(a.result.step_seconds, 2) + " s wall"
                           : "✗ " + std::string(a.result.reason));
    }
    md << " |\n";
  }

  md << "\n### Criteria (the same code judges every engine)\n\n"
     << "Sampled every step, or every ~2 ms of simulated time at steps below 1/480 s (the"
        " final step always); the run stops at the first violation. Penetration is measured by"
        " Tumble's exact signed distances (`CollisionWorld::min_distance`) on each engine's poses"
        " against the true shapes (sharp boxes, the plane z = 0), jointed pairs excluded. Energy"
        " is computed from the states alike for every engine: E = Σ ½ m|v|² + ½ ωᵀIω − m g·x.\n\n"
     << "| scene | duration | criteria |\n|---|---|---|\n";
  for (const SceneSpec& s : scenes) {
    const Criteria c = criteria(s);
    md << "| " << s.title << " | " << s.duration << " s | penetration < " << 1e3 * c.max_penetration
       << " mm; E(t) − E(0) ≤ " << c.energy_margin_text;
    if (s.kind == SceneKind::stack)
      md << "; every box within " << 1e3 * c.max_drift
         << " mm of its start (horizontally and vertically) at every sample";
    if (s.kind == SceneKind::pile)
      md << "; at the end every box slower than " << c.settle_speed << " m/s (|v| + |ω| r)";
    if (s.kind == SceneKind::pile || s.kind == SceneKind::mixed_pile)
      md << "; no body below z = " << -c.escape_depth << " m, more than " << c.escape_distance
         << " m from its start or faster than " << c.escape_speed << " m/s";
    if (s.kind == SceneKind::chain)
      md << "; joint error max |p_a − p_b| < " << 1e3 * c.max_joint_error << " mm";
    if (c.max_energy_loss > 0.0) md << "; E(0) − E(t) ≤ " << c.energy_loss_text;
    md << " |\n";
  }
  return md.str();
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

int usage(const char* message) {
  std::cerr << "compare_engines: " << message
            << "\nusage: compare_engines [--scenes "
               "tower,pyramid,pile,pile1000,pile10000,mixed1000,chain,chain_accurate]"
               " [--engines tumble,tumble_trapezoidal,tumble_bdf2,bullet,bullet50,mujoco,"
               "mujoco_stiff] "
               "[--pile-boxes N]"
               " [--timeout S]"
               " [--quick] [--output FILE]\n";
  return 1;
}

const char* kIntro =
    "# Benchmarks: Tumble against Bullet and MuJoCo at equal quality\n\n"
    "Time to solution at equal quality: for every scene and engine, the time step down a"
    " halving ladder at which the engine meets the scene's quality criteria fastest (the sweep"
    " goes down to the first passing step, and on while each smaller passing step is faster;"
    " before 2026-12-24 it stopped at the first, the largest), and at that step the wall time"
    " per simulated second, steps per second and peak memory, measured in one run side by side by"
    " `tools/bench/compare_engines.cpp` (built as `compare_engines` with the benchmarks; Bullet's"
    " dynamics and MuJoCo are linked only into that tool, never into the product). Each run is"
    " a forked child process with its own heap and peak RSS.\n\n";

const char* kSettings =
    "\n### Engine settings\n\n"
    "- **Tumble**: the library's defaults (implicit Euler as a minimised incremental potential,"
    " Newton tolerance 1e-9, barrier activation distance 1 mm with the automatic stiffness,"
    " lagged smoothed friction, augmented-Lagrangian joints to 1e-8), `solver.length_scale` ="
    " the largest bounding radius (the scene loader's default), a failed step accepted and"
    " counted (`on_failure = continue`).\n"
    "- **Bullet** (btDiscreteDynamicsWorld, btSequentialImpulseConstraintSolver, double"
    " precision): defaults (ERP 0.2, ERP2 0.2, CFM 0, split impulse on with penetration"
    " threshold −0.04 m, linear slop 0, warm starting, SIMD solver mode) with 10 (the default)"
    " or 50 solver iterations; one internal step of exactly h per call (`stepSimulation(h, 0)`);"
    " box collision margin 1 mm (Bullet keeps the box's outer extents and rounds its edges by"
    " the margin; the default 4 cm would round a 20 cm box visibly), spheres are all margin,"
    " ground `btStaticPlaneShape`; no sleeping (`DISABLE_DEACTIVATION`); restitution 0; body"
    " friction √μ, because Bullet multiplies the two coefficients; chain links"
    " `btPoint2PointConstraint` (default τ 0.3), linked bodies do not collide. The mixed pile:"
    " capsules `btCapsuleShapeZ` (all margin), cylinders `btCylinderShapeZ` with a 1 mm margin"
    " (outer extents kept, as boxes), convex hulls `btConvexHullShape` shrunk by 0.1 mm"
    " (`btConvexHullComputer`, faces moved inwards) with a 0.1 mm margin, which Bullet adds"
    " outside the points: its faces are the true hull's, its corners rounded (1 mm rounded a"
    " random hull's sharp corner 2.5 mm inside the true one); every body in its principal frame"
    " (a hull's is not its shape frame); the bin's walls static boxes; each body's material"
    " friction √μ_i, so that a pair gets √(μ_a μ_b), Tumble's rule.\n"
    "- **MuJoCo** 2.2.2 (Debian's libmujoco-dev): defaults (semi-implicit Euler, Newton solver,"
    " 100 iterations, tolerance 1e-8, pyramidal cones, solimp 0.9 0.95 0.001, solref 0.02 1);"
    " the variant *solref 2h* sets the contact time constant to 2h, the stiffest MuJoCo's safety"
    " rule allows at step h (less sinking per unit of load, but stiffer); friction μ = 0.5"
    " sliding, default torsional and rolling; explicit inertias equal to the other engines'; the"
    " chain as nested bodies with ball joints (reduced coordinates: its joint error is zero by"
    " construction); njmax = max(600, 40 × bodies) constraint rows (2.2.2 preallocates an"
    " njmax² matrix, which dominates its peak memory). 2.2.2's implicit integrator is implicit"
    " only in the velocity derivatives of passive and actuator forces, of which these scenes"
    " have none, so the default Euler is used.\n"
    "- Same for all: box 0.2 m, 1000 kg/m³ (8 kg), Coulomb μ = 0.5 for every pair, g = 9.81"
    " m/s², masses and inertias from Tumble's mass properties. The random mixed pile is"
    " `gen_scene pile --bodies 1000 --seed 1` (tools/scenegen: boxes, spheres, capsules,"
    " cylinders and hulls of 10 random points, random sizes, orientations, spins, densities"
    " 300-3000 kg/m³ and friction materials 0.2-0.9, in a bin of four walls), built by the scene"
    " loader and handed to every engine alike; it is not required to settle (its round bodies"
    " roll on in every engine).\n";

const char* kCommentaryMarker = "<!-- commentary: kept when compare_engines rewrites this file -->";

}  // namespace
}  // namespace compare

int main(int argc, char** argv) {
  using namespace compare;
  std::vector<std::string> scene_names = {"tower",     "pyramid",   "pile",  "pile1000",
                                          "pile10000", "mixed1000", "chain", "chain_accurate"};
  std::vector<std::string> engine_names;
  for (const EngineInfo& e : all_engines()) engine_names.push_back(e.name);
  int pile_boxes = 100, timeout = 300;
  bool quick = false, scenes_given = false;
  std::string output;
  std::string command = argv[0];
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  if (const char* omp = std::getenv("OMP_NUM_THREADS"))
    command = "OMP_NUM_THREADS=" + std::string(omp) + " " + command;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(arg + " needs a value");
      return argv[++i];
    };
    try {
      if (arg == "--scenes") {
        scene_names = split(value());
        scenes_given = true;
      } else if (arg == "--engines")
        engine_names = split(value());
      else if (arg == "--pile-boxes")
        pile_boxes = std::stoi(value());
      else if (arg == "--timeout")
        timeout = std::stoi(value());
      else if (arg == "--output")
        output = value();
      else if (arg == "--quick")
        quick = true;
      else if (arg == "--trace")
        trace = true;
      else if (arg == "--help" || arg == "-h")
        return usage("time to solution at equal quality") == 1 ? 0 : 0;
      else
        return usage(("unknown option " + arg).c_str());
    } catch (const std::exception& e) {
      return usage(e.what());
    }
  }
  if (pile_boxes < 1 || timeout < 1) return usage("--pile-boxes and --timeout must be positive");

  // Scenes and their durations (--quick: a smoke test, a few steps at two step sizes).
  // The smoke test leaves out the large piles unless asked for (the same code as "pile"); the
  // mixed pile stays, as 20 bodies (its shapes are built by code of their own).
  if (quick && !scenes_given)
    std::erase_if(scene_names, [](const std::string& n) { return n.rfind("pile1", 0) == 0; });
  std::vector<SceneSpec> scenes;
  for (const std::string& name : scene_names) {
    if (name == "tower")
      scenes.push_back(tower(quick ? 0.1 : 10.0));
    else if (name == "pyramid")
      scenes.push_back(pyramid(quick ? 0.1 : 5.0));
    else if (name == "pile")
      scenes.push_back(pile(quick ? std::min(pile_boxes, 20) : pile_boxes, quick ? 0.1 : 3.0));
    else if (name == "pile1000" || name == "pile10000") {  // issue 13's large piles, 3 s
      scenes.push_back(pile(quick ? 20 : (name == "pile1000" ? 1000 : 10000), quick ? 0.1 : 3.0));
      scenes.back().name = name;
      scenes.back().large = name == "pile10000";
    } else if (name == "mixed1000") {
      scenes.push_back(mixed_pile(quick ? 20 : 1000, quick ? 0.1 : 3.0));
      scenes.back().name = name;
      scenes.back().large = true;
    } else if (name == "chain" || name == "chain_accurate")
      scenes.push_back(chain(50, quick ? 0.1 : 2.0, name == "chain_accurate"));
    else
      return usage(("unknown scene " + name).c_str());
  }
  const std::vector<EngineInfo> known = all_engines();
  std::vector<EngineInfo> engines;
  for (const std::string& name : engine_names) {
    auto it = std::find_if(known.begin(), known.end(),
                           [&](const EngineInfo& e) { return e.name == name; });
    if (it == known.end()) return usage(("unknown or unavailable engine " + name).c_str());
    engines.push_back(*it);
  }
  std::vector<double> ladder;
  if (quick)
    ladder = {1.0 / 60.0, 1.0 / 120.0};
  else
    for (int k = 0; k < 10; ++k) ladder.push_back(4.0 / (15.0 * std::pow(2.0, k)));

  const auto start = std::chrono::steady_clock::now();
  const double baseline = baseline_rss_mb();
  std::vector<Outcome> outcomes;
  for (const SceneSpec& scene : scenes) {
    const Criteria crit = criteria(scene);
    for (const EngineInfo& engine : engines) {
      Outcome o{&scene, &engine, {}, -1, skip_reason(scene, engine)};
      if (!o.skipped.empty()) {
        std::cerr << scene.name << " " << engine.name << ": " << o.skipped << std::endl;
        outcomes.push_back(o);
        continue;
      }
      int timeouts = 0;  // in a row
      for (double h : ladder) {
        const RunResult r = run(scene, crit, engine, h, scene_timeout(scene, timeout));
        std::cerr << scene.name << " " << engine.name << " h=" << step_text(h) << ": "
                  << (r.pass ? "pass" : "FAIL " + std::string(r.reason)) << " ("
                  << fixed(r.setup_seconds + r.step_seconds, 2) << " s, " << r.steps << " steps)"
                  << std::endl;
        o.attempts.push_back({h, r});
        const int index = static_cast<int>(o.attempts.size()) - 1;
        // Past the first pass: on while each passing step is faster than the best so far (a
        // large scene stops at its first pass or its second time-out in a row: each of its runs
        // takes minutes).
        timeouts = r.status == 2 ? timeouts + 1 : 0;
        if (scene.large && timeouts == kLargeSceneTimeouts) break;
        if (r.pass && o.passed < 0 && scene.large) {
          o.passed = index;
          break;
        }
        if (o.passed >= 0 &&
            (!r.pass ||
             r.step_seconds >= o.attempts[static_cast<size_t>(o.passed)].result.step_seconds))
          break;
        if (r.pass) o.passed = index;
      }
      outcomes.push_back(o);
    }
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string results =
      markdown(outcomes, scenes, ladder, command, elapsed, baseline, timeout);
  std::cout << results;
  if (!output.empty()) {
    std::string commentary;
    {
      std::ifstream old(output);
      std::stringstream text;
      text << old.rdbuf();
      const std::string s = text.str();
      const std::size_t at = s.find(kCommentaryMarker);
      if (at != std::string::npos) commentary = s.substr(at);
    }
    std::ofstream file(output);
    file << kIntro << results << kSettings << "\n"
         << (commentary.empty() ? std::string(kCommentaryMarker) + "\n" : commentary);
    if (!file) {
      std::cerr << "compare_engines: cannot write " << output << "\n";
      return 1;
    }
  }
  return 0;
}
