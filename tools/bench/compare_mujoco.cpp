// MuJoCo adapter of the engine comparison (built only when find_package(mujoco) succeeds).
//
// The scene becomes an MJCF string loaded through a virtual file system. Settings
// (docs/benchmarks.md): MuJoCo 2.2.2's defaults (semi-implicit Euler, Newton solver with 100
// iterations and tolerance 1e-8, pyramidal friction cones, solimp 0.9 0.95 0.001) with the
// contact time constant (solref) given: the default 0.02 s, or 2h, the stiffest MuJoCo's own
// safety rule allows at step h. Inertias are given explicitly (the same numbers as the other
// engines); friction is μ for sliding and MuJoCo's default torsional/rolling coefficients. Ball
// joints are joints of nested bodies (reduced coordinates: the anchors coincide by
// construction).
#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "compare_engines.hpp"

namespace compare {

namespace {

std::string vec(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out.precision(17);
  out << v.x() << ' ' << v.y() << ' ' << v.z();
  return out.str();
}

std::string quat(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  std::ostringstream out;
  out.precision(17);
  out << q.w() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z();
  return out.str();
}

struct Builder {
  const SceneSpec& scene;
  std::vector<int> parent;                 // -1: world (free body or jointed to the world)
  std::vector<int> joint;                  // joint with the parent, -1: free body
  std::vector<std::vector<int>> children;  // per body; index n: the world
  std::ostringstream xml;

  void body(int i) {
    const BodySpec& spec = scene.bodies[static_cast<std::size_t>(i)];
    const int p = parent[static_cast<std::size_t>(i)];
    Eigen::Vector3d pos = spec.position;
    Eigen::Matrix3d rot = spec.rotation;
    if (p >= 0) {
      const BodySpec& ps = scene.bodies[static_cast<std::size_t>(p)];
      pos = ps.rotation.transpose() * (spec.position - ps.position);
      rot = ps.rotation.transpose() * spec.rotation;
    }
    xml << "<body name=\"b" << i << "\" pos=\"" << vec(pos) << "\" quat=\"" << quat(rot) << "\">";
    const int j = joint[static_cast<std::size_t>(i)];
    if (j < 0) {
      xml << "<freejoint/>";
    } else {
      xml << "<joint type=\"ball\" pos=\"" << vec(scene.joints[static_cast<std::size_t>(j)].point_a)
          << "\"/>";
    }
    xml << "<inertial pos=\"0 0 0\" mass=\"" << spec.mass << "\" diaginertia=\""
        << vec(spec.inertia.diagonal()) << "\"/>";
    if (spec.kind == BodySpec::Kind::box) {
      xml << "<geom type=\"box\" size=\"" << vec(0.5 * spec.size) << "\"/>";
    } else {
      xml << "<geom type=\"sphere\" size=\"" << spec.radius << "\"/>";
    }
    for (int c : children[static_cast<std::size_t>(i)]) body(c);
    xml << "</body>\n";
  }
};

std::string mjcf(const SceneSpec& scene, double h, double timeconst) {
  const std::size_t n = scene.bodies.size();
  Builder b{scene,
            std::vector<int>(n, -1),
            std::vector<int>(n, -1),
            std::vector<std::vector<int>>(n + 1),
            {}};
  for (std::size_t j = 0; j < scene.joints.size(); ++j) {
    const BallJointSpec& spec = scene.joints[j];
    if (b.joint[static_cast<std::size_t>(spec.a)] >= 0)
      throw std::runtime_error("MuJoCo adapter: body with two parent joints");
    b.joint[static_cast<std::size_t>(spec.a)] = static_cast<int>(j);
    b.parent[static_cast<std::size_t>(spec.a)] = spec.b;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const int p = b.parent[i];
    b.children[p < 0 ? n : static_cast<std::size_t>(p)].push_back(static_cast<int>(i));
  }
  const int njmax = std::max(600, 40 * static_cast<int>(n));
  b.xml.precision(17);
  b.xml << "<mujoco model=\"" << scene.name << "\">\n"
        << "<compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
        << "<option timestep=\"" << h << "\" gravity=\"" << vec(scene.gravity)
        << "\" integrator=\"Euler\"/>\n"
        << "<size njmax=\"" << njmax << "\" nconmax=\"" << njmax / 4 << "\"/>\n"
        << "<default><geom friction=\"" << scene.friction << " 0.005 0.0001\" solref=\""
        << timeconst << " 1\"/></default>\n"
        << "<worldbody>\n";
  if (scene.ground) b.xml << "<geom name=\"ground\" type=\"plane\" size=\"0 0 1\"/>\n";
  for (int c : b.children[n]) b.body(c);
  b.xml << "</worldbody>\n</mujoco>\n";
  return b.xml.str();
}

class MujocoEngine final : public Engine {
 public:
  MujocoEngine(const SceneSpec& scene, double h, double timeconst) {
    const std::string text = mjcf(scene, h, timeconst);
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    if (mj_makeEmptyFileVFS(vfs.get(), "scene.xml", static_cast<int>(text.size())) != 0)
      throw std::runtime_error("MuJoCo: cannot create the VFS file");
    std::memcpy(vfs->filedata[vfs->nfile - 1], text.data(), text.size());
    char error[1000] = "";
    model_ = mj_loadXML("scene.xml", vfs.get(), error, sizeof(error));
    mj_deleteVFS(vfs.get());
    if (!model_) throw std::runtime_error(std::string("MuJoCo: ") + error);
    data_ = mj_makeData(model_);
    for (std::size_t i = 0; i < scene.bodies.size(); ++i) {
      const std::string name = "b" + std::to_string(i);
      ids_.push_back(mj_name2id(model_, mjOBJ_BODY, name.c_str()));
    }
  }
  ~MujocoEngine() override {
    mj_deleteData(data_);
    mj_deleteModel(model_);
  }

  void step() override { mj_step(model_, data_); }

  void state(std::vector<BodyState>& states) override {
    // mj_step leaves the kinematics at the start of the step: recompute them at the new state.
    mj_kinematics(model_, data_);
    mj_comPos(model_, data_);
    mj_comVel(model_, data_);
    states.resize(ids_.size());
    for (std::size_t i = 0; i < ids_.size(); ++i) {
      const int id = ids_[i];
      const mjtNum* x = data_->xipos + 3 * id;
      const mjtNum* R = data_->ximat + 9 * id;
      mjtNum velocity[6];
      mj_objectVelocity(model_, data_, mjOBJ_BODY, id, velocity, 0);
      states[i].x = Eigen::Vector3d(x[0], x[1], x[2]);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) states[i].R(r, c) = R[3 * r + c];
      states[i].w = Eigen::Vector3d(velocity[0], velocity[1], velocity[2]);
      states[i].v = Eigen::Vector3d(velocity[3], velocity[4], velocity[5]);
    }
  }

  // Contacts or constraint rows dropped because the preallocated buffers were full.
  long nonconverged() const override {
    return data_->warning[mjWARN_CONTACTFULL].number + data_->warning[mjWARN_CNSTRFULL].number;
  }

 private:
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  std::vector<int> ids_;
};

}  // namespace

std::unique_ptr<Engine> make_mujoco(const SceneSpec& scene, double h, double timeconst) {
  return std::make_unique<MujocoEngine>(scene, h, timeconst);
}

std::string mujoco_version() {
  return mj_versionString();
}

}  // namespace compare
