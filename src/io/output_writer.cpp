#include "tumble/io/output_writer.hpp"

#include "tumble/threads.hpp"

#include <unistd.h>
#include <Eigen/Geometry>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace tumble {

namespace {

std::FILE* open_for_writing(const std::filesystem::path& path, bool append = false) {
  std::FILE* file = std::fopen(path.c_str(), append ? "ab" : "wb");
  if (file == nullptr)
    throw std::runtime_error(path.string() + ": cannot write (" + std::strerror(errno) + ")");
  return file;
}

void append(std::string& out, double value) {
  char text[32];
  std::snprintf(text, sizeof text, ",%.17g", value);
  out += text;
}

void write_all(std::FILE* file, const std::string& text, const char* name) {
  if (std::fwrite(text.data(), 1, text.size(), file) != text.size() || std::fflush(file) != 0)
    throw std::runtime_error(std::string("cannot write ") + name + " (" + std::strerror(errno) +
                             ")");
}

}  // namespace

std::vector<EnergyColumn> energy_columns(const EnergyReport& e, const StepReport& report, long step,
                                         double time) {
  return {{"step", static_cast<double>(step), true},
          {"time", time},
          {"kinetic", e.kinetic},
          {"potential", e.potential()},
          {"total", e.total()},
          {"gravity", e.gravity},
          {"spring", e.spring},
          {"force", e.force},
          {"px", e.linear_momentum.x()},
          {"py", e.linear_momentum.y()},
          {"pz", e.linear_momentum.z()},
          {"Lx", e.angular_momentum.x()},
          {"Ly", e.angular_momentum.y()},
          {"Lz", e.angular_momentum.z()},
          {"newton_iterations", static_cast<double>(report.newton.iterations), true},
          {"gradient_norm", report.newton.gradient_norm},
          {"line_search_steps", static_cast<double>(report.newton.line_search_steps), true},
          {"step_seconds", report.seconds},
          {"contact", e.contact},
          {"contacts", static_cast<double>(e.contacts), true},
          {"min_gap", e.min_gap},
          {"joint_error", e.joint_error},
          {"Lcx", e.angular_momentum_com.x()},
          {"Lcy", e.angular_momentum_com.y()},
          {"Lcz", e.angular_momentum_com.z()}};
}

OutputWriter::OutputWriter(const std::filesystem::path& directory, const Scene& scene, bool append)
    : directory_(directory) {
  std::error_code error;
  std::filesystem::create_directories(directory_, error);
  if (error)
    throw std::runtime_error(directory_.string() + ": cannot create (" + error.message() + ")");
  scene_info_ = {{"scene", scene.path}, {"version", TUMBLE_VERSION}, {"settings", scene.settings}};
  if (!append) {
    // An earlier run's checkpoint would not match the files about to be written.
    std::error_code ignored;
    std::filesystem::remove(directory_ / "checkpoint", ignored);
    std::filesystem::remove(directory_ / "checkpoint.tmp", ignored);
  }
  trajectory_ = open_for_writing(directory_ / "trajectory.csv", append);
  energy_ = open_for_writing(directory_ / "energy.csv", append);
  if (append) {
    if (scene.output_forces) {
      contacts_ = open_for_writing(directory_ / "contacts.csv", true);
      joints_ = open_for_writing(directory_ / "joints.csv", true);
    }
    return;
  }
  write_all(trajectory_, "step,time,body,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n", "trajectory.csv");
  std::string header;
  for (const EnergyColumn& column : energy_columns(EnergyReport{}, StepReport{}, 0, 0.0))
    header += (header.empty() ? "" : ",") + std::string(column.name);
  write_all(energy_, header + "\n", "energy.csv");
  if (!scene.output_forces) return;
  contacts_ = open_for_writing(directory_ / "contacts.csv");
  joints_ = open_for_writing(directory_ / "joints.csv");
  write_all(contacts_, "step,time,body_a,body_b,px,py,pz,nx,ny,nz,gap,normal_force,fx,fy,fz\n",
            "contacts.csv");
  write_all(joints_, "step,time,joint,fx,fy,fz,tx,ty,tz\n", "joints.csv");
}

OutputWriter::~OutputWriter() {
  if (trajectory_ != nullptr) std::fclose(trajectory_);
  if (energy_ != nullptr) std::fclose(energy_);
  if (contacts_ != nullptr) std::fclose(contacts_);
  if (joints_ != nullptr) std::fclose(joints_);
}

void OutputWriter::write_state_rows(const Simulation& simulation) {
  const World& world = simulation.world();
  const std::string prefix = std::to_string(world.step);
  buffer_.clear();
  const std::vector<BodyState> states = simulation.body_states();
  for (size_t i = 0; i < states.size(); ++i) {
    const BodyState& state = states[i];
    Eigen::Quaterniond q(state.rotation);
    q.normalize();
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // canonical sign: w >= 0
    buffer_ += prefix;
    append(buffer_, world.time);
    buffer_ += ",";
    buffer_ += world.bodies[i].name;
    for (double v :
         {state.position.x(), state.position.y(), state.position.z(), q.w(), q.x(), q.y(), q.z(),
          state.velocity.x(), state.velocity.y(), state.velocity.z(), state.angular_velocity.x(),
          state.angular_velocity.y(), state.angular_velocity.z()})
      append(buffer_, v);
    buffer_ += "\n";
  }
  write_all(trajectory_, buffer_, "trajectory.csv");
  if (contacts_ != nullptr) write_forces(simulation, prefix);
}

void OutputWriter::sync() {
  for (std::FILE* file : {trajectory_, energy_, contacts_, joints_})
    if (file != nullptr && (std::fflush(file) != 0 || ::fdatasync(fileno(file)) != 0))
      throw std::runtime_error(directory_.string() + ": cannot write the output to disk (" +
                               std::strerror(errno) + ")");
}

void OutputWriter::write_step(const Simulation& simulation, const StepReport& report,
                              bool trajectory_row) {
  const World& world = simulation.world();
  const std::string prefix = std::to_string(world.step);
  if (trajectory_row) write_state_rows(simulation);
  buffer_ = prefix;
  const std::vector<EnergyColumn> columns =
      energy_columns(simulation.energies(), report, world.step, world.time);
  for (size_t c = 1; c < columns.size(); ++c) append(buffer_, columns[c].value);
  buffer_ += "\n";
  write_all(energy_, buffer_, "energy.csv");
}

void OutputWriter::write_forces(const Simulation& simulation, const std::string& prefix) {
  const double time = simulation.world().time;
  if (body_names_.empty()) {
    body_names_.push_back("world");
    for (const RigidBody& body : simulation.world().bodies) body_names_.push_back(body.name);
  }
  buffer_.clear();
  for (const ContactForce& c : simulation.contact_forces()) {
    buffer_ += prefix;
    append(buffer_, time);
    buffer_ += "," + body_names_[static_cast<size_t>(c.body_a + 1)] + "," +
               body_names_[static_cast<size_t>(c.body_b + 1)];
    for (double v : {c.point.x(), c.point.y(), c.point.z(), c.normal.x(), c.normal.y(),
                     c.normal.z(), c.gap, c.normal_force, c.force.x(), c.force.y(), c.force.z()})
      append(buffer_, v);
    buffer_ += "\n";
  }
  write_all(contacts_, buffer_, "contacts.csv");
  buffer_.clear();
  const std::vector<JointForce> joints = simulation.joint_forces();
  for (size_t j = 0; j < joints.size(); ++j) {
    buffer_ += prefix;
    append(buffer_, time);
    buffer_ += "," + std::to_string(j);
    for (double v : {joints[j].force.x(), joints[j].force.y(), joints[j].force.z(),
                     joints[j].torque.x(), joints[j].torque.y(), joints[j].torque.z()})
      append(buffer_, v);
    buffer_ += "\n";
  }
  write_all(joints_, buffer_, "joints.csv");
}

void RunTotals::StageSeconds::add(const StepReport& report) {
  step += report.seconds;
  collision += report.collision_seconds;
  assembly += report.newton.timings.assembly;
  analysis += report.newton.timings.analysis;
  factorization += report.newton.timings.factorization;
  solve += report.newton.timings.solve;
  gap_limit += report.newton.timings.gap_limit;
  line_search += report.newton.timings.line_search;
  restitution += report.restitution_seconds;
}

namespace {

// The fields of StageSeconds with their names in run.json, in one place for both directions.
template <typename Seconds, typename F>
void for_each_stage(Seconds& s, F&& f) {
  f("step", s.step);
  f("collision", s.collision);
  f("assembly", s.assembly);
  f("analysis", s.analysis);
  f("factorization", s.factorization);
  f("solve", s.solve);
  f("gap_limit", s.gap_limit);
  f("line_search", s.line_search);
  f("restitution", s.restitution);
}

}  // namespace

nlohmann::json stage_seconds_json(const RunTotals::StageSeconds& seconds) {
  nlohmann::json out = nlohmann::json::object();
  for_each_stage(seconds, [&](const char* name, double value) { out[name] = value; });
  return out;
}

RunTotals::StageSeconds stage_seconds_from_json(const nlohmann::json& object) {
  RunTotals::StageSeconds seconds;
  for_each_stage(seconds,
                 [&](const char* name, double& value) { value = object.value(name, 0.0); });
  return seconds;
}

void OutputWriter::write_summary(const std::string& status, const RunTotals& totals,
                                 int symbolic_analyses, const std::string& message) {
  nlohmann::json summary = scene_info_;
  summary["status"] = status;
  if (!message.empty()) summary["message"] = message;
  summary["totals"] = {{"steps", totals.steps},
                       {"newton_iterations", totals.newton_iterations},
                       {"line_search_steps", totals.line_search_steps},
                       {"nonconverged_steps", totals.nonconverged_steps},
                       {"friction_lag_capped_steps", totals.friction_lag_capped_steps},
                       {"split_steps", totals.split_steps},
                       {"euler_fallback_steps", totals.euler_fallback_steps},
                       {"restitution_impacts", totals.restitution_impacts},
                       {"landing_restart_steps", totals.landing_restart_steps},
                       {"symbolic_analyses", symbolic_analyses},
                       {"wall_seconds", totals.wall_seconds},
                       {"stage_seconds", stage_seconds_json(totals.stage_seconds)},
                       {"threads", thread_count()}};
  nlohmann::json failures = nlohmann::json::array();
  for (const FailedStep& f : totals.failures)
    failures.push_back({{"step", f.step}, {"time", f.time}, {"reason", f.reason}});
  summary["failures"] = failures;
  const std::filesystem::path target = directory_ / "run.json";
  const std::filesystem::path temporary = directory_ / "run.json.tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << summary.dump(2) << "\n";
    out.close();  // flush now: a short file must never replace a good run.json
    if (!out) throw std::runtime_error(temporary.string() + ": cannot write");
  }
  std::filesystem::rename(temporary, target);
}

}  // namespace tumble
