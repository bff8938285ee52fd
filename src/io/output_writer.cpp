#include "tumble/io/output_writer.hpp"

#include <Eigen/Geometry>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace tumble {

namespace {

std::FILE* open_for_writing(const std::filesystem::path& path) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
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

OutputWriter::OutputWriter(const std::filesystem::path& directory, const Scene& scene)
    : directory_(directory) {
  std::error_code error;
  std::filesystem::create_directories(directory_, error);
  if (error)
    throw std::runtime_error(directory_.string() + ": cannot create (" + error.message() + ")");
  scene_info_ = {{"scene", scene.path}, {"version", TUMBLE_VERSION}, {"settings", scene.settings}};
  trajectory_ = open_for_writing(directory_ / "trajectory.csv");
  energy_ = open_for_writing(directory_ / "energy.csv");
  write_all(trajectory_, "step,time,body,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n", "trajectory.csv");
  write_all(energy_,
            "step,time,kinetic,potential,total,gravity,spring,force,px,py,pz,Lx,Ly,Lz,"
            "newton_iterations,gradient_norm,line_search_steps,step_seconds,contact,contacts,min_"
            "gap,joint_error,Lcx,Lcy,Lcz\n",
            "energy.csv");
  if (!scene.output_forces) return;
  body_names_.push_back("world");
  for (const RigidBody& body : scene.world.bodies) body_names_.push_back(body.name);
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

void OutputWriter::write_step(const Simulation& simulation, const StepReport& report,
                              bool trajectory_row) {
  const World& world = simulation.world();
  const std::string prefix = std::to_string(world.step);
  if (trajectory_row) {
    buffer_.clear();
    for (const RigidBody& body : world.bodies) {
      // Rows describe the body frame (the shape origin): position and velocity of that point.
      const Eigen::Matrix3d R = body.R0;
      const Eigen::Vector3d com_offset = R * body.center_of_mass;
      const Eigen::Vector3d origin = body.position - com_offset;
      const Eigen::Vector3d origin_velocity =
          body.velocity - body.angular_velocity.cross(com_offset);
      Eigen::Quaterniond q(R);
      q.normalize();
      if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // canonical sign: w >= 0
      buffer_ += prefix;
      append(buffer_, world.time);
      buffer_ += ",";
      buffer_ += body.name;
      for (double v :
           {origin.x(), origin.y(), origin.z(), q.w(), q.x(), q.y(), q.z(), origin_velocity.x(),
            origin_velocity.y(), origin_velocity.z(), body.angular_velocity.x(),
            body.angular_velocity.y(), body.angular_velocity.z()})
        append(buffer_, v);
      buffer_ += "\n";
    }
    write_all(trajectory_, buffer_, "trajectory.csv");
    if (contacts_ != nullptr) write_forces(simulation, prefix);
  }
  const EnergyReport e = simulation.energies();
  buffer_ = prefix;
  for (double v : {world.time, e.kinetic, e.potential(), e.total(), e.gravity, e.spring, e.force,
                   e.linear_momentum.x(), e.linear_momentum.y(), e.linear_momentum.z(),
                   e.angular_momentum.x(), e.angular_momentum.y(), e.angular_momentum.z()})
    append(buffer_, v);
  buffer_ += "," + std::to_string(report.newton.iterations);
  append(buffer_, report.newton.gradient_norm);
  buffer_ += "," + std::to_string(report.newton.line_search_steps);
  append(buffer_, report.seconds);
  append(buffer_, e.contact);
  buffer_ += "," + std::to_string(e.contacts);
  append(buffer_, e.min_gap);
  append(buffer_, e.joint_error);
  for (double v :
       {e.angular_momentum_com.x(), e.angular_momentum_com.y(), e.angular_momentum_com.z()})
    append(buffer_, v);
  buffer_ += "\n";
  write_all(energy_, buffer_, "energy.csv");
}

void OutputWriter::write_forces(const Simulation& simulation, const std::string& prefix) {
  const double time = simulation.world().time;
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
                       {"symbolic_analyses", symbolic_analyses},
                       {"wall_seconds", totals.wall_seconds}};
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
