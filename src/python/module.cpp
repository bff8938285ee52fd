// Python bindings (pybind11): tumble._tumble, re-exported by the package tumble (docs/python.md).
//
// A thin layer over the library: scenes go through the same reader as the CLI (JSON text in, so
// JSON stays inside io), stepping is Simulation::step, and run() is the CLI's loop (io/run.hpp),
// so states and files are bitwise those of `tumble run`. The GIL is released while stepping and
// signals are checked after every step, so Ctrl-C ends step(n) and run() between two steps.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tumble/io/checkpoint.hpp"
#include "tumble/io/output_writer.hpp"
#include "tumble/io/run.hpp"
#include "tumble/io/scene.hpp"
#include "tumble/sim/simulation.hpp"
#include "tumble/so3.hpp"

namespace py = pybind11;

namespace tumble {
namespace {

// A quaternion given from Python may carry rounding, not a wrong scale: |q| must be 1 within this.
constexpr double kQuaternionNormTolerance = 1e-6;

using Rows = py::array_t<double, py::array::c_style | py::array::forcecast>;

const char* stop_name(NewtonStop stop) {
  switch (stop) {
    case NewtonStop::converged:
      return "converged";
    case NewtonStop::iteration_limit:
      return "iteration_limit";
    case NewtonStop::no_descent:
      return "no_descent";
    case NewtonStop::at_separation_floor:
      return "at_separation_floor";
    case NewtonStop::not_factorizable:
      return "not_factorizable";
    case NewtonStop::invalid_system:
      return "invalid_system";
  }
  return "unknown";
}

const char* failure_name(StepFailure failure) {
  switch (failure) {
    case StepFailure::none:
      return "none";
    case StepFailure::newton:
      return "newton";
    case StepFailure::joint_rounds:
      return "joint_rounds";
    case StepFailure::explicit_half_step:
      return "explicit_half_step";
    case StepFailure::invalid_state:
      return "invalid_state";
  }
  return "unknown";
}

// What Python sees of a step: StepReport plus its one-line failure message.
struct PyStepReport {
  StepReport report;
  std::string message;
};

// RunTotals::StageSeconds as a dict of run.json's names (docs/scenes.md, totals.stage_seconds).
py::dict stage_seconds_dict(const RunTotals::StageSeconds& seconds) {
  py::dict out;
  const nlohmann::json object = stage_seconds_json(seconds);  // outlives the loop over its items
  for (const auto& [name, value] : object.items())
    out[py::str(name)] = value.get<double>();
  return out;
}

std::vector<std::string> assignments_of(const py::object& overrides) {
  std::vector<std::string> out;
  if (overrides.is_none()) return out;
  const py::module_ json = py::module_::import("json");
  for (const auto& [key, value] : py::cast<py::dict>(overrides))
    out.push_back(py::str(key).cast<std::string>() + "=" +
                  json.attr("dumps")(value).cast<std::string>());
  return out;
}

class PySimulation {
 public:
  explicit PySimulation(Scene scene) : scene_(std::move(scene)) {
    simulation_ = std::make_unique<Simulation>(std::move(scene_.world));
  }

  static PySimulation from_file(const std::string& path, const py::object& overrides) {
    SceneOverrides o;
    o.assignments = assignments_of(overrides);
    return PySimulation(load_scene(path, o));
  }

  static PySimulation from_dict(const py::object& scene, const py::object& overrides,
                                const std::string& name, const std::string& directory) {
    if (!py::isinstance<py::dict>(scene))
      throw SceneError(name + ": (top level): expected a dict (the scene-file schema)");
    const std::string text = py::module_::import("json").attr("dumps")(scene).cast<std::string>();
    SceneOverrides o;
    o.assignments = assignments_of(overrides);
    return PySimulation(parse_scene(text, name, directory, o));
  }

  PyStepReport step(long n) {
    if (n < 1) throw py::value_error("step(n): n must be at least 1, got " + std::to_string(n));
    const Busy busy(*this);
    PyStepReport last;
    for (long i = 0; i < n; ++i) {
      {
        py::gil_scoped_release release;
        last.report = simulation_->step();
      }
      last_report_ = last.report;
      const bool failed = !last.report.newton.converged;
      if (failed) last.message = simulation_->failure_message(last.report);
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (failed && simulation_->world().settings.on_failure == FailurePolicy::stop) break;
    }
    return last;
  }

  py::dict run(const std::string& directory, std::optional<long> steps,
               std::optional<double> duration) {
    if (steps && duration) throw py::value_error("run: give steps or duration, not both");
    const double h = simulation_->world().settings.time_step;
    long count = scene_.steps;
    if (steps) count = *steps;
    if (duration) {
      try {
        count = steps_for_duration(*duration, h);
      } catch (const std::invalid_argument& e) {
        throw py::value_error(std::string("run: duration: ") + e.what());
      }
    }
    if (count < 0) throw py::value_error("run: the number of steps must not be negative");
    const Busy busy(*this);
    OutputWriter writer(directory, scene_);
    writer.write_summary("running", RunTotals{}, 0);
    RunCallbacks callbacks;
    bool interrupted = false;
    callbacks.stop_requested = [&] {
      py::gil_scoped_acquire acquire;
      interrupted = PyErr_CheckSignals() != 0;
      return interrupted;
    };
    RunPlan plan;
    plan.last_step = simulation_->world().step + count;
    plan.output_every = scene_.output_every;
    plan.checkpoint_every = scene_.checkpoint_every;
    plan.scene_hash = scene_hash(scene_);
    RunOutcome outcome;
    {
      py::gil_scoped_release release;
      outcome = run_steps(*simulation_, writer, plan, callbacks);
    }
    if (interrupted) throw py::error_already_set();
    py::dict out;
    out["status"] = to_string(outcome.status);
    out["steps"] = outcome.totals.steps;
    out["newton_iterations"] = outcome.totals.newton_iterations;
    out["nonconverged_steps"] = outcome.totals.nonconverged_steps;
    out["wall_seconds"] = outcome.totals.wall_seconds;
    out["stage_seconds"] = stage_seconds_dict(outcome.totals.stage_seconds);
    return out;
  }

  Rows positions() const {
    return rows(3, [](const BodyState& s, double* r) {
      for (int k = 0; k < 3; ++k) r[k] = s.position[k];
    });
  }
  Rows orientations() const {
    return rows(4, [](const BodyState& s, double* r) {
      // As trajectory.csv: normalised, w first, canonical sign w >= 0.
      Eigen::Quaterniond q(s.rotation);
      q.normalize();
      if (q.w() < 0.0) q.coeffs() = -q.coeffs();
      r[0] = q.w();
      r[1] = q.x();
      r[2] = q.y();
      r[3] = q.z();
    });
  }
  Rows velocities() const {
    return rows(3, [](const BodyState& s, double* r) {
      for (int k = 0; k < 3; ++k) r[k] = s.velocity[k];
    });
  }
  Rows angular_velocities() const {
    return rows(3, [](const BodyState& s, double* r) {
      for (int k = 0; k < 3; ++k) r[k] = s.angular_velocity[k];
    });
  }

  void set_state(const py::object& positions, const py::object& orientations,
                 const py::object& velocities, const py::object& angular_velocities) {
    check_idle();
    std::vector<BodyState> states = simulation_->body_states();
    const size_t n = states.size();
    auto read = [&](const py::object& value, const char* name, long columns) -> Rows {
      Rows array = Rows::ensure(value);
      if (!array || array.ndim() != 2 || static_cast<size_t>(array.shape(0)) != n ||
          array.shape(1) != columns)
        throw py::value_error(std::string("set_state: ") + name + " must be an array of shape (" +
                              std::to_string(n) + ", " + std::to_string(columns) + ")");
      return array;
    };
    if (!positions.is_none()) {
      const Rows a = read(positions, "positions", 3);
      for (size_t i = 0; i < n; ++i)
        states[i].position = Eigen::Vector3d(a.at(i, 0), a.at(i, 1), a.at(i, 2));
    }
    if (!orientations.is_none()) {
      const Rows a = read(orientations, "orientations", 4);
      for (size_t i = 0; i < n; ++i) {
        Eigen::Quaterniond q(a.at(i, 0), a.at(i, 1), a.at(i, 2), a.at(i, 3));
        if (!(std::abs(q.norm() - 1.0) <= kQuaternionNormTolerance))
          throw py::value_error("set_state: orientations[" + std::to_string(i) +
                                "] must be a unit quaternion (w, x, y, z), its norm is " +
                                std::to_string(q.norm()));
        states[i].rotation = q.normalized().toRotationMatrix();
      }
    }
    if (!velocities.is_none()) {
      const Rows a = read(velocities, "velocities", 3);
      for (size_t i = 0; i < n; ++i)
        states[i].velocity = Eigen::Vector3d(a.at(i, 0), a.at(i, 1), a.at(i, 2));
    }
    if (!angular_velocities.is_none()) {
      const Rows a = read(angular_velocities, "angular_velocities", 3);
      for (size_t i = 0; i < n; ++i)
        states[i].angular_velocity = Eigen::Vector3d(a.at(i, 0), a.at(i, 1), a.at(i, 2));
    }
    try {
      simulation_->set_body_states(states);
    } catch (const std::invalid_argument& e) {
      throw py::value_error(std::string("set_state: ") + e.what());
    }
  }

  py::dict energy() const {
    check_idle();
    const World& world = simulation_->world();
    py::dict out;
    for (const EnergyColumn& c :
         energy_columns(simulation_->energies(), last_report_, world.step, world.time))
      if (c.integer)
        out[c.name] = static_cast<long>(c.value);
      else
        out[c.name] = c.value;
    return out;
  }

  std::vector<std::string> body_names() const {
    std::vector<std::string> names;
    for (const RigidBody& body : simulation_->world().bodies) names.push_back(body.name);
    return names;
  }
  double time() const { return simulation_->world().time; }
  long step_index() const { return simulation_->world().step; }
  double time_step() const { return simulation_->world().settings.time_step; }
  const Scene& scene() const { return scene_; }
  py::bytes save_state() const {
    check_idle();
    return py::bytes(simulation_->save_state());
  }
  void load_state(const py::bytes& bytes) {
    check_idle();
    try {
      simulation_->load_state(std::string(bytes));
    } catch (const std::invalid_argument& e) {
      throw py::value_error(std::string("load_state: ") + e.what());
    }
  }

 private:
  // While step() or run() has released the GIL, another Python thread must not touch this
  // simulation: every member checks and raises RuntimeError instead of racing.
  struct Busy {
    explicit Busy(PySimulation& s) : sim(s) {
      if (sim.busy_) throw std::runtime_error("the simulation is stepping in another thread");
      sim.busy_ = true;
    }
    ~Busy() { sim.busy_ = false; }
    PySimulation& sim;
  };
  void check_idle() const {
    if (busy_) throw std::runtime_error("the simulation is stepping in another thread");
  }
  bool busy_ = false;

  template <typename Fill>
  Rows rows(long columns, Fill fill) const {
    check_idle();
    const std::vector<BodyState> states = simulation_->body_states();
    Rows out({static_cast<py::ssize_t>(states.size()), static_cast<py::ssize_t>(columns)});
    for (size_t i = 0; i < states.size(); ++i)
      fill(states[i], out.mutable_data(static_cast<py::ssize_t>(i), 0));
    return out;
  }

  Scene scene_;  // what the writer needs: path, settings as run, output options (world moved out)
  std::unique_ptr<Simulation> simulation_;
  StepReport last_report_;
};

py::array_t<double> mat3_array(const so3::Mat3Array& a) {
  py::array_t<double> out({3, 3, 3});
  for (int j = 0; j < 3; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out.mutable_at(j, r, c) = a[static_cast<size_t>(j)](r, c);
  return out;
}

py::array_t<double> mat3_grid(const so3::Mat3Grid& g) {
  py::array_t<double> out({3, 3, 3, 3});
  for (int j = 0; j < 3; ++j)
    for (int k = 0; k < 3; ++k)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          out.mutable_at(j, k, r, c) = g[static_cast<size_t>(j)][static_cast<size_t>(k)](r, c);
  return out;
}

void bind_so3(py::module_& m) {
  py::module_ so3 = m.def_submodule(
      "so3",
      "The SO(3) kernel (include/tumble/so3.hpp): numpy in, numpy out. Conventions: "
      "rotate_gradient(w, v)[a, j] = d(Rv)_a/dw_j, rotate_hessian(w, v)[a, j, k], "
      "exp_gradient(w)[j] = dR/dw_j, exp_hessian(w)[j, k] = d2R/dw_j dw_k.");
  so3.def("cross", &so3::cross, py::arg("v"), "Cross-product matrix [v]x.");
  so3.def("exp", &so3::exp, py::arg("w"), "R(w) by Rodrigues' formula.");
  so3.def("log", &so3::log, py::arg("R"), "Inverse of exp: w with |w| <= pi.");
  so3.def("rotate", &so3::rotate, py::arg("w"), py::arg("v"), "R(w) v.");
  so3.def("rotate_gradient", &so3::rotate_gradient, py::arg("w"), py::arg("v"),
          "d(R(w) v)/dw, 3x3.");
  so3.def(
      "rotate_hessian",
      [](const so3::Vec3& w, const so3::Vec3& v) { return mat3_array(so3::rotate_hessian(w, v)); },
      py::arg("w"), py::arg("v"), "d2(R(w) v)_a/dw_j dw_k as [a, j, k].");
  so3.def(
      "exp_gradient", [](const so3::Vec3& w) { return mat3_array(so3::exp_gradient(w)); },
      py::arg("w"), "dR/dw_j as [j, row, column].");
  so3.def(
      "exp_hessian", [](const so3::Vec3& w) { return mat3_grid(so3::exp_hessian(w)); },
      py::arg("w"), "d2R/dw_j dw_k as [j, k, row, column].");
  so3.def("rotate_gradient_at_identity", &so3::rotate_gradient_at_identity, py::arg("v"));
  so3.def(
      "rotate_hessian_at_identity",
      [](const so3::Vec3& v) { return mat3_array(so3::rotate_hessian_at_identity(v)); },
      py::arg("v"));
  so3.def("exp_gradient_at_identity", [] { return mat3_array(so3::exp_gradient_at_identity()); });
  so3.def("exp_hessian_at_identity", [] { return mat3_grid(so3::exp_hessian_at_identity()); });
}

}  // namespace
}  // namespace tumble

PYBIND11_MODULE(_tumble, m) {
  using namespace tumble;
  m.doc() = "Tumble: rigid bodies by implicit Newton steps on SO(3) (docs/python.md)";
  m.attr("__version__") = TUMBLE_VERSION;
  py::register_exception<SceneError>(m, "SceneError", PyExc_ValueError);

  py::class_<PyStepReport>(m, "StepReport", "What one step did (the last of step(n)).")
      .def_property_readonly("converged",
                             [](const PyStepReport& r) { return r.report.newton.converged; })
      .def_property_readonly("newton_iterations",
                             [](const PyStepReport& r) { return r.report.newton.iterations; })
      .def_property_readonly(
          "line_search_steps",
          [](const PyStepReport& r) { return r.report.newton.line_search_steps; })
      .def_property_readonly("gradient_norm",
                             [](const PyStepReport& r) { return r.report.newton.gradient_norm; })
      .def_property_readonly("solves", [](const PyStepReport& r) { return r.report.solves; })
      .def_property_readonly("joint_iterations",
                             [](const PyStepReport& r) { return r.report.joint_iterations; })
      .def_property_readonly("friction_lag_capped",
                             [](const PyStepReport& r) { return r.report.friction_lag_capped > 0; })
      .def_property_readonly("landing_restart",
                             [](const PyStepReport& r) { return r.report.landing_restarts > 0; })
      .def_property_readonly("step_splits",
                             [](const PyStepReport& r) { return r.report.step_splits; })
      .def_property_readonly("euler_fallbacks",
                             [](const PyStepReport& r) { return r.report.euler_fallbacks; })
      .def_property_readonly("restitution_impacts",
                             [](const PyStepReport& r) { return r.report.restitution_impacts; })
      .def_property_readonly("seconds", [](const PyStepReport& r) { return r.report.seconds; })
      .def_property_readonly("collision_seconds",
                             [](const PyStepReport& r) { return r.report.collision_seconds; })
      .def_property_readonly("stage_seconds",
                             [](const PyStepReport& r) {
                               RunTotals::StageSeconds seconds;
                               seconds.add(r.report);
                               return stage_seconds_dict(seconds);
                             })
      .def_property_readonly("failure",
                             [](const PyStepReport& r) { return failure_name(r.report.failure); })
      .def_property_readonly("newton_stop",
                             [](const PyStepReport& r) { return stop_name(r.report.newton.stop); })
      .def_property_readonly(
          "message", [](const PyStepReport& r) { return r.message; },
          "Why the step did not converge, as the CLI prints it (empty if it "
          "did).")
      .def("__repr__", [](const PyStepReport& r) {
        return "<StepReport converged=" +
               std::string(r.report.newton.converged ? "True" : "False") +
               " newton_iterations=" + std::to_string(r.report.newton.iterations) + ">";
      });

  py::class_<PySimulation>(m, "Simulation", "A scene being simulated (docs/python.md).")
      .def_static("from_file", &PySimulation::from_file, py::arg("path"),
                  py::arg("overrides") = py::none(),
                  "Load a scene file; overrides maps scene paths to values, as --set does "
                  "({'integrator': 'implicit_euler', 'bodies[0].mass': 2}).")
      .def_static("from_dict", &PySimulation::from_dict, py::arg("scene"),
                  py::arg("overrides") = py::none(), py::arg("name") = "<dict>",
                  py::arg("directory") = ".",
                  "Build a scene from a dict in the scene-file schema; `name` labels errors and "
                  "run.json, mesh files are found relative to `directory`.")
      .def("step", &PySimulation::step, py::arg("n") = 1,
           "Make n steps (stopping early at a step that did not converge under "
           "solver.on_failure = 'stop'); returns the last step's report.")
      .def("run", &PySimulation::run, py::arg("directory"), py::arg("steps") = py::none(),
           py::arg("duration") = py::none(),
           "Run from the current state and write the files of `tumble run` into directory "
           "(default length: the scene's steps); returns run.json's status and totals.")
      .def("set_state", &PySimulation::set_state, py::arg("positions") = py::none(),
           py::arg("orientations") = py::none(), py::arg("velocities") = py::none(),
           py::arg("angular_velocities") = py::none(),
           "Replace any subset of the state (arrays as the properties give them). Raises "
           "ValueError, leaving the state unchanged, for a wrong shape, a non-finite value, a "
           "non-unit quaternion, a change to a fixed body or an intersecting configuration.")
      .def("save_state", &PySimulation::save_state,
           "Everything the next step depends on, as bytes (what tumble run's checkpoint holds).")
      .def("load_state", &PySimulation::load_state, py::arg("state"),
           "Restore a save_state() of a simulation of the same scene: stepping then gives "
           "bitwise the states the saved one would have. ValueError for other bytes.")
      .def("energy", &PySimulation::energy,
           "The energy.csv row of the current state, as a dict keyed by its columns.")
      .def_property_readonly("positions", &PySimulation::positions,
                             "N x 3: the body frames' origins (trajectory.csv x, y, z), m.")
      .def_property_readonly("orientations", &PySimulation::orientations,
                             "N x 4: unit quaternions body -> world, w first, w >= 0.")
      .def_property_readonly("velocities", &PySimulation::velocities,
                             "N x 3: velocity of the body frames' origins, m/s.")
      .def_property_readonly("angular_velocities", &PySimulation::angular_velocities,
                             "N x 3: angular velocities (world frame), rad/s.")
      .def_property_readonly("body_names", &PySimulation::body_names)
      .def_property_readonly("time", &PySimulation::time, "Simulated time, s.")
      .def_property_readonly("step_index", &PySimulation::step_index, "Steps made so far.")
      .def_property_readonly("time_step", &PySimulation::time_step, "h, s.")
      .def_property_readonly(
          "steps", [](const PySimulation& s) { return s.scene().steps; },
          "The scene's number of steps (its duration / time_step).");

  bind_so3(m);
}
