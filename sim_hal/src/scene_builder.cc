#include "aclm/sim_hal/scene_builder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <vector>

#include "aclm/base/install_dirs.h"

namespace aclm::sim_hal {
namespace {

#ifndef ACLM_SIM_HAL_SOURCE_DIR
#define ACLM_SIM_HAL_SOURCE_DIR "."
#endif

// Collision bits (contype / conaffinity): terrain 1; robot links 2 (touch terrain and the
// payload, not each other); payload 4 (touches terrain and robot links); grippers 8 (touch
// terrain only, so gripper–handle contacts never fight the weld).
constexpr const char* kTerrainCollision = "contype=\"1\" conaffinity=\"1\"";
constexpr const char* kPayloadCollision = "contype=\"4\" conaffinity=\"3\"";

std::string Num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", x);
  return buf;
}

std::string Nums(std::initializer_list<double> xs) {
  std::string s;
  for (double x : xs) {
    if (!s.empty()) s += ' ';
    s += Num(x);
  }
  return s;
}

// Quaternion (w x y z) of yaw about z followed by pitch about the new y.
std::array<double, 4> YawPitchQuat(double yaw, double pitch) {
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
  // q = qz(yaw) * qy(pitch)
  return {cy * cp, -sy * sp, cy * sp, sy * cp};
}

std::string QuatAttr(double yaw, double pitch = 0.0) {
  const std::array<double, 4> q = YawPitchQuat(yaw, pitch);
  return "quat=\"" + Nums({q[0], q[1], q[2], q[3]}) + "\"";
}

// Text between "<!-- BEGIN tag -->" and "<!-- END tag -->".
bool Block(const std::string& text, const std::string& tag, std::string* out,
           std::string* error) {
  const std::string b = "<!-- BEGIN " + tag + " -->";
  const std::string e = "<!-- END " + tag + " -->";
  const size_t i = text.find(b);
  const size_t j = text.find(e);
  if (i == std::string::npos || j == std::string::npos || j < i) {
    *error = "robot model: missing the '" + b + "' ... '" + e + "' block";
    return false;
  }
  *out = text.substr(i + b.size(), j - i - b.size());
  return true;
}

std::string Prefix(const std::string& block, const std::string& prefix) {
  static const std::regex kNameAttr(R"re(\b(name|joint|site|objname)="([^"]*)")re");
  return std::regex_replace(block, kNameAttr, "$1=\"" + prefix + "$2\"");
}

int Id(const mjModel* m, mjtObj type, const std::string& name, std::string* missing) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0 && missing->empty()) *missing = name;
  return id;
}

void PayloadXml(const PayloadSpec& p, std::ostringstream& x) {
  const double hx = p.size[0] / 2, hy = p.size[1] / 2, hz = p.size[2] / 2;
  x << "    <body name=\"payload\" pos=\"" << Nums({p.p_W0[0], p.p_W0[1], p.p_W0[2]}) << "\" "
    << QuatAttr(p.yaw_W0) << ">\n";
  x << "      <freejoint name=\"payload_root\"/>\n";
  x << "      <inertial pos=\"0 0 0\" mass=\"" << Num(p.mass) << "\" diaginertia=\""
    << Nums({p.inertia[0], p.inertia[1], p.inertia[2]}) << "\"/>\n";
  const std::string geom_attr = std::string(kPayloadCollision) + " rgba=\"0.2 0.45 0.8 1\"";
  switch (p.kind) {
    case PayloadKind::kNone:
      break;
    case PayloadKind::kBox:
    case PayloadKind::kStretcher:
      x << "      <geom name=\"payload_body\" type=\"box\" size=\"" << Nums({hx, hy, hz}) << "\" "
        << geom_attr << "/>\n";
      break;
    case PayloadKind::kTable:
      x << "      <geom name=\"payload_body\" type=\"cylinder\" size=\"" << Nums({hx, hz})
        << "\" " << geom_attr << "/>\n";
      break;
    case PayloadKind::kFrame: {
      const double t = 0.03;
      x << "      <geom name=\"payload_body\" type=\"box\" pos=\"" << Nums({hx - t, 0, 0})
        << "\" size=\"" << Nums({t, hy, hz}) << "\" " << geom_attr << "/>\n";
      x << "      <geom type=\"box\" pos=\"" << Nums({-(hx - t), 0, 0}) << "\" size=\""
        << Nums({t, hy, hz}) << "\" " << geom_attr << "/>\n";
      x << "      <geom type=\"box\" pos=\"" << Nums({0, hy - t, 0}) << "\" size=\""
        << Nums({hx, t, hz}) << "\" " << geom_attr << "/>\n";
      x << "      <geom type=\"box\" pos=\"" << Nums({0, -(hy - t), 0}) << "\" size=\""
        << Nums({hx, t, hz}) << "\" " << geom_attr << "/>\n";
      break;
    }
  }
  for (size_t k = 0; k < p.handles.size(); ++k) {
    const HandleSpec& h = p.handles[k];
    // Bracket from the nearest point of the body's bounding shape to the handle point.
    double bx = std::clamp(h.p_PH[0], -hx, hx), by = std::clamp(h.p_PH[1], -hy, hy);
    if (p.kind == PayloadKind::kTable) {
      const double r = std::hypot(h.p_PH[0], h.p_PH[1]);
      const double s = r > hx ? hx / r : 1.0;
      bx = h.p_PH[0] * s;
      by = h.p_PH[1] * s;
    }
    const double bz = std::clamp(h.p_PH[2], -hz, hz);
    x << "      <geom type=\"capsule\" size=\"0.012\" fromto=\""
      << Nums({bx, by, bz, h.p_PH[0], h.p_PH[1], h.p_PH[2]})
      << "\" contype=\"0\" conaffinity=\"0\" rgba=\"0.5 0.5 0.55 1\"/>\n";
    // Handle bar along the handle frame's y axis; the gripper closes around it.
    const double c = std::cos(h.yaw), s = std::sin(h.yaw), l = 0.06;
    x << "      <geom name=\"handle_" << k << "\" type=\"capsule\" size=\""
      << Num(p.handle_radius) << "\" fromto=\""
      << Nums({h.p_PH[0] + s * l, h.p_PH[1] - c * l, h.p_PH[2], h.p_PH[0] - s * l,
               h.p_PH[1] + c * l, h.p_PH[2]})
      << "\" " << kPayloadCollision << " rgba=\"0.9 0.8 0.1 1\"/>\n";
    x << "      <site name=\"handle_" << k << "\" pos=\""
      << Nums({h.p_PH[0], h.p_PH[1], h.p_PH[2]}) << "\" " << QuatAttr(h.yaw)
      << " size=\"0.015\" rgba=\"0 1 0 1\" group=\"4\"/>\n";
  }
  x << "    </body>\n";
}

void TerrainXml(const TerrainSpec& t, std::ostringstream& x) {
  const std::string fr = "friction=\"" + Nums({t.friction, 0.02, 0.01}) + "\"";
  if (t.floor) {
    x << "    <geom name=\"floor\" type=\"plane\" size=\"30 30 0.1\" pos=\"0 0 "
      << Num(t.floor_z) << "\" material=\"grid\" " << kTerrainCollision << " " << fr
      << "/>\n";
  }
  for (size_t k = 0; k < t.boxes.size(); ++k) {
    const TerrainBox& b = t.boxes[k];
    x << "    <geom name=\"terrain_box_" << k << "\" type=\"box\" pos=\""
      << Nums({b.center[0], b.center[1], b.center[2]}) << "\" size=\""
      << Nums({b.half_size[0], b.half_size[1], b.half_size[2]}) << "\" "
      << QuatAttr(b.yaw, b.pitch) << " " << kTerrainCollision << " " << fr
      << " rgba=\"0.55 0.5 0.45 1\"/>\n";
  }
  for (size_t k = 0; k < t.cylinders.size(); ++k) {
    const TerrainCylinder& c = t.cylinders[k];
    x << "    <geom name=\"obstacle_" << k << "\" type=\"cylinder\" pos=\""
      << Nums({c.x, c.y, c.height / 2}) << "\" size=\"" << Nums({c.radius, c.height / 2})
      << "\" " << kTerrainCollision << " " << fr << " rgba=\"0.7 0.3 0.3 1\"/>\n";
  }
}

}  // namespace

std::string DefaultRobotModelPath() {
  // A source tree named by the environment (tests), then the installed copies
  // (aclm/base/install_dirs.h: models/ next to the binary, site, shipped), then the source
  // tree this library was built from.
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  if (src != nullptr) return std::string(src) + "/sim_hal/models/b1_z1.xml";
  const std::string installed = base::FindDataFile(base::InstallDirsForThisProcess(), "models", "b1_z1.xml");
  if (!installed.empty()) return installed;
  return std::string(ACLM_SIM_HAL_SOURCE_DIR) + "/models/b1_z1.xml";
}

bool ReadTextFile(const std::string& path, std::string* text, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    *error = "cannot read '" + path + "'";
    return false;
  }
  std::ostringstream s;
  s << f.rdbuf();
  *text = s.str();
  return true;
}

bool ValidateSceneSpec(const SceneSpec& spec, std::string* error) {
  const int r = static_cast<int>(spec.robots.size());
  if (r < 1 || r > hal::kMaxRobots) {
    *error = "scene '" + spec.name + "': robots: " + std::to_string(r) +
             " given, allowed 1.." + std::to_string(hal::kMaxRobots);
    return false;
  }
  if (!(spec.physics_dt >= 0.0002 && spec.physics_dt <= 0.005)) {
    *error = "scene '" + spec.name + "': physics_dt = " + Num(spec.physics_dt) +
             " s, allowed 0.0002..0.005";
    return false;
  }
  if (!(spec.impratio >= 1.0 && spec.impratio <= 100.0)) {
    *error = "scene '" + spec.name + "': impratio = " + Num(spec.impratio) + ", allowed 1..100";
    return false;
  }
  if (spec.noslip_iterations < 0 || spec.noslip_iterations > 100) {
    *error = "scene '" + spec.name + "': noslip_iterations = " + std::to_string(spec.noslip_iterations) +
             ", allowed 0..100";
    return false;
  }
  const PayloadSpec& p = spec.payload;
  if (p.kind != PayloadKind::kNone) {
    if (!(p.mass > 0.0) || !(p.inertia[0] > 0 && p.inertia[1] > 0 && p.inertia[2] > 0)) {
      *error = "scene '" + spec.name + "': payload.mass and payload.inertia must be > 0";
      return false;
    }
    if (!(p.size[0] > 0 && p.size[1] > 0 && p.size[2] > 0)) {
      *error = "scene '" + spec.name + "': payload.size must be > 0";
      return false;
    }
    if (static_cast<int>(p.handles.size()) != r || r > kMaxHandles) {
      *error = "scene '" + spec.name + "': payload.handles: " +
               std::to_string(p.handles.size()) + " handles for " + std::to_string(r) +
               " robots (one handle per robot, at most " + std::to_string(kMaxHandles) + ")";
      return false;
    }
  }
  const GraspWeldParams& w = spec.weld;
  if (!(w.solref_timeconst >= 2.0 * spec.physics_dt) || !(w.solref_dampratio > 0.0) ||
      !(w.torquescale >= 0.0) ||
      !(w.solimp_dmin > 0 && w.solimp_dmin <= w.solimp_dmax && w.solimp_dmax < 1.0)) {
    *error = "scene '" + spec.name +
             "': weld: need solref_timeconst >= 2 physics_dt, dampratio > 0, "
             "0 < solimp_dmin <= solimp_dmax < 1, torquescale >= 0";
    return false;
  }
  return true;
}

bool BuildSceneXml(const SceneSpec& spec, const double* init_qpos, int nq, std::string* xml,
                   std::string* error) {
  if (!ValidateSceneSpec(spec, error)) return false;
  const std::string path =
      spec.robot_model_path.empty() ? DefaultRobotModelPath() : spec.robot_model_path;
  std::string robot;
  if (!ReadTextFile(path, &robot, error)) return false;
  std::string defaults, body, actuator, sensor;
  if (!Block(robot, "default", &defaults, error) || !Block(robot, "robot", &body, error) ||
      !Block(robot, "actuator", &actuator, error) || !Block(robot, "sensor", &sensor, error)) {
    *error = path + ": " + *error;
    return false;
  }
  // Stand height of the trunk from the robot file's "stand" keyframe (qpos[2]).
  double stand_z = 0.5;
  {
    static const std::regex kKey(R"re(<key name="stand" qpos="\s*[-0-9.eE+]+\s+[-0-9.eE+]+\s+([-0-9.eE+]+))re");
    std::smatch mt;
    if (!std::regex_search(robot, mt, kKey)) {
      *error = path + ": no keyframe named 'stand'";
      return false;
    }
    stand_z = std::strtod(mt[1].str().c_str(), nullptr);
  }

  const int r = static_cast<int>(spec.robots.size());
  const bool has_payload = spec.payload.kind != PayloadKind::kNone;
  const int nconmax = spec.nconmax > 0 ? spec.nconmax : 40 * r + 40;
  const int njmax = spec.njmax > 0 ? spec.njmax : 6 * nconmax + 40 * r + 64;

  std::ostringstream x;
  x << "<!-- GENERATED by aclm sim_hal scene builder: scene '" << spec.name << "', " << r
    << " robot(s), payload " << ToString(spec.payload.kind) << ", terrain "
    << ToString(spec.terrain.kind) << ". -->\n";
  x << "<mujoco model=\"" << spec.name << "\">\n";
  x << "  <compiler angle=\"radian\" autolimits=\"true\" inertiafromgeom=\"false\"/>\n";
  x << "  <option timestep=\"" << Num(spec.physics_dt)
    << "\" integrator=\"Euler\" gravity=\"0 0 -9.81\" cone=\"" << (spec.elliptic_cone ? "elliptic" : "pyramidal")
    << "\" impratio=\"" << Num(spec.impratio) << "\" noslip_iterations=\"" << spec.noslip_iterations << "\"/>\n";
  x << "  <size nconmax=\"" << nconmax << "\" njmax=\"" << njmax << "\" nstack=\""
    << 400000 + 200000 * r << "\"/>\n";
  x << "  <visual>\n    <global offwidth=\"1280\" offheight=\"720\"/>\n"
    << "    <quality shadowsize=\"2048\"/>\n  </visual>\n";
  x << "  <asset>\n"
    << "    <texture name=\"grid\" type=\"2d\" builtin=\"checker\" rgb1=\"0.55 0.6 0.65\" "
       "rgb2=\"0.45 0.5 0.55\" width=\"512\" height=\"512\"/>\n"
    << "    <material name=\"grid\" texture=\"grid\" texrepeat=\"1 1\" texuniform=\"true\"/>\n"
    << "  </asset>\n";
  x << defaults;
  x << "  <worldbody>\n";
  x << "    <light name=\"sun\" pos=\"0 0 6\" dir=\"0.2 0.3 -1\" directional=\"true\"/>\n";
  TerrainXml(spec.terrain, x);
  for (int i = 0; i < r; ++i) {
    const RobotPlacement& pl = spec.robots[static_cast<size_t>(i)];
    const std::string prefix = "r" + std::to_string(i) + "/";
    std::string b = Prefix(body, prefix);
    const std::regex trunk("(<body name=\"" + prefix + "trunk\"[^>]*?) pos=\"[^\"]*\"");
    b = std::regex_replace(b, trunk,
                           "$1 pos=\"" + Nums({pl.x, pl.y, pl.ground_z + stand_z}) + "\" " +
                               QuatAttr(pl.yaw),
                           std::regex_constants::format_first_only);
    x << b;
  }
  if (has_payload) PayloadXml(spec.payload, x);
  x << "  </worldbody>\n";
  if (has_payload) {
    x << "  <contact>\n";
    for (int i = 0; i < r; ++i) {
      const std::string p = "r" + std::to_string(i) + "/";
      x << "    <exclude body1=\"" << p << "gripper_stator\" body2=\"payload\"/>\n";
      x << "    <exclude body1=\"" << p << "gripper_mover\" body2=\"payload\"/>\n";
    }
    x << "  </contact>\n";
    const GraspWeldParams& w = spec.weld;
    x << "  <equality>\n";
    for (int i = 0; i < r; ++i) {
      const std::string p = "r" + std::to_string(i) + "/";
      x << "    <weld name=\"" << p << "grasp\" body1=\"" << p
        << "gripper_stator\" body2=\"payload\" active=\"false\" solref=\""
        << Nums({w.solref_timeconst, w.solref_dampratio}) << "\" solimp=\""
        << Nums({w.solimp_dmin, w.solimp_dmax, w.solimp_width}) << "\"/>\n";
    }
    x << "  </equality>\n";
  }
  x << "  <actuator>\n";
  for (int i = 0; i < r; ++i) x << Prefix(actuator, "r" + std::to_string(i) + "/");
  x << "  </actuator>\n  <sensor>\n";
  for (int i = 0; i < r; ++i) x << Prefix(sensor, "r" + std::to_string(i) + "/");
  x << "  </sensor>\n";
  if (init_qpos != nullptr && nq > 0) {
    x << "  <keyframe>\n    <key name=\"init\" qpos=\"";
    for (int k = 0; k < nq; ++k) x << (k ? " " : "") << Num(init_qpos[k]);
    x << "\"/>\n  </keyframe>\n";
  }
  x << "</mujoco>\n";
  *xml = x.str();
  return true;
}

mjModel* CompileXml(const std::string& xml, std::string* error) {
  // mjVFS is large (fixed arrays): keep it off the stack.
  std::unique_ptr<mjVFS> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  const char* name = "aclm_scene.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
    *error = "MuJoCo VFS: cannot create the scene file";
    return nullptr;
  }
  const int i = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[i], xml.data(), xml.size());
  char err[1024] = {0};
  mjModel* m = mj_loadXML(name, vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (m == nullptr) *error = std::string("MuJoCo could not compile the scene: ") + err;
  return m;
}

bool IndexScene(const mjModel* m, const SceneSpec& spec, SceneIndex* index,
                std::string* error) {
  SceneIndex ix;
  ix.robots = static_cast<int>(spec.robots.size());
  std::string missing;
  for (int i = 0; i < ix.robots; ++i) {
    RobotIndex& ri = ix.robot[static_cast<size_t>(i)];
    const std::string p = "r" + std::to_string(i) + "/";
    ri.trunk_body = Id(m, mjOBJ_BODY, p + "trunk", &missing);
    const int root = Id(m, mjOBJ_JOINT, p + "root", &missing);
    if (root >= 0) {
      ri.root_qpos_adr = m->jnt_qposadr[root];
      ri.root_dof_adr = m->jnt_dofadr[root];
    }
    for (int j = 0; j < hal::kJoints; ++j) {
      const std::string n = p + hal::kJointNames[static_cast<size_t>(j)];
      const int jid = Id(m, mjOBJ_JOINT, n, &missing);
      const int aid = Id(m, mjOBJ_ACTUATOR, n, &missing);
      if (jid < 0 || aid < 0) continue;
      ri.qpos_adr[static_cast<size_t>(j)] = m->jnt_qposadr[jid];
      ri.dof_adr[static_cast<size_t>(j)] = m->jnt_dofadr[jid];
      ri.actuator[static_cast<size_t>(j)] = aid;
      ri.torque_limit[static_cast<size_t>(j)] =
          std::min(std::fabs(m->actuator_ctrlrange[2 * aid]),
                   std::fabs(m->actuator_ctrlrange[2 * aid + 1]));
      if (m->actuator_trnid[2 * aid] != jid) missing = n + " (actuator on the wrong joint)";
    }
    static const char* kFoot[hal::kFeet] = {"lf_foot", "rf_foot", "lh_foot", "rh_foot"};
    for (int f = 0; f < hal::kFeet; ++f) {
      ri.foot_site[static_cast<size_t>(f)] = Id(m, mjOBJ_SITE, p + kFoot[f], &missing);
      ri.foot_geom[static_cast<size_t>(f)] = Id(m, mjOBJ_GEOM, p + kFoot[f], &missing);
    }
    ri.hand_site = Id(m, mjOBJ_SITE, p + "hand", &missing);
    ri.imu_site = Id(m, mjOBJ_SITE, p + "imu", &missing);
    ri.gripper_body = Id(m, mjOBJ_BODY, p + "gripper_stator", &missing);
    const int sq = Id(m, mjOBJ_SENSOR, p + "imu_quat", &missing);
    const int sg = Id(m, mjOBJ_SENSOR, p + "imu_gyro", &missing);
    const int sa = Id(m, mjOBJ_SENSOR, p + "imu_acc", &missing);
    if (sq >= 0) ri.sensor_quat_adr = m->sensor_adr[sq];
    if (sg >= 0) ri.sensor_gyro_adr = m->sensor_adr[sg];
    if (sa >= 0) ri.sensor_acc_adr = m->sensor_adr[sa];
    if (spec.payload.kind != PayloadKind::kNone) {
      ri.weld_eq = Id(m, mjOBJ_EQUALITY, p + "grasp", &missing);
      ri.handle = i;
    }
  }
  if (spec.payload.kind != PayloadKind::kNone) {
    ix.payload_body = Id(m, mjOBJ_BODY, "payload", &missing);
    const int pj = Id(m, mjOBJ_JOINT, "payload_root", &missing);
    if (pj >= 0) {
      ix.payload_qpos_adr = m->jnt_qposadr[pj];
      ix.payload_dof_adr = m->jnt_dofadr[pj];
    }
    ix.handles = static_cast<int>(spec.payload.handles.size());
    for (int k = 0; k < ix.handles; ++k) {
      ix.handle_site[static_cast<size_t>(k)] =
          Id(m, mjOBJ_SITE, "handle_" + std::to_string(k), &missing);
    }
  }
  ix.floor_geom = mj_name2id(m, mjOBJ_GEOM, "floor");
  if (!missing.empty()) {
    *error = "scene '" + spec.name + "': element '" + missing + "' not found in the model";
    return false;
  }
  *index = ix;
  return true;
}

double SolveArmIk(const mjModel* m, const SceneIndex& index, int robot, const double p_W[3],
                  const double R_W[9], mjData* d) {
  const RobotIndex& ri = index.robot[static_cast<size_t>(robot)];
  std::vector<double> jacp(3 * static_cast<size_t>(m->nv)), jacr(3 * static_cast<size_t>(m->nv));
  double err_p = 1e9;
  for (int it = 0; it < 300; ++it) {
    mj_kinematics(m, d);
    mj_comPos(m, d);
    const double* x = d->site_xpos + 3 * ri.hand_site;
    const double* R = d->site_xmat + 9 * ri.hand_site;
    double e[6];
    for (int k = 0; k < 3; ++k) e[k] = p_W[k] - x[k];
    // Orientation error: 0.5 Σ_k (r_k × r_k^target) over the columns of R.
    double eo[3] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) {
      const double a[3] = {R[c], R[3 + c], R[6 + c]};
      const double b[3] = {R_W[c], R_W[3 + c], R_W[6 + c]};
      eo[0] += 0.5 * (a[1] * b[2] - a[2] * b[1]);
      eo[1] += 0.5 * (a[2] * b[0] - a[0] * b[2]);
      eo[2] += 0.5 * (a[0] * b[1] - a[1] * b[0]);
    }
    for (int k = 0; k < 3; ++k) e[3 + k] = 0.5 * eo[k];  // orientation weighted lower
    err_p = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    if (err_p < 1e-6 && std::fabs(eo[0]) + std::fabs(eo[1]) + std::fabs(eo[2]) < 1e-5) break;
    mj_jacSite(m, d, jacp.data(), jacr.data(), ri.hand_site);
    // J (6x6) on the arm dofs; dq = Jᵀ (J Jᵀ + λ²I)⁻¹ e (damped least squares).
    double J[6][6];
    for (int j = 0; j < 6; ++j) {
      const int dof = ri.dof_adr[static_cast<size_t>(hal::ArmJoint(j))];
      for (int k = 0; k < 3; ++k) {
        J[k][j] = jacp[static_cast<size_t>(k * m->nv + dof)];
        J[3 + k][j] = 0.5 * jacr[static_cast<size_t>(k * m->nv + dof)];
      }
    }
    double A[36], rhs[6];
    for (int a = 0; a < 6; ++a) {
      for (int b = 0; b < 6; ++b) {
        double s = 0;
        for (int j = 0; j < 6; ++j) s += J[a][j] * J[b][j];
        A[a * 6 + b] = s + (a == b ? 1e-4 : 0.0);
      }
      rhs[a] = e[a];
    }
    double y[6];
    if (mju_cholFactor(A, 6, 0) != 6) break;
    mju_cholSolve(y, A, rhs, 6);
    for (int j = 0; j < 6; ++j) {
      double dq = 0;
      for (int a = 0; a < 6; ++a) dq += J[a][j] * y[a];
      dq = std::clamp(dq, -0.2, 0.2);
      const int jn = hal::ArmJoint(j);
      const int adr = ri.qpos_adr[static_cast<size_t>(jn)];
      const int jid = m->actuator_trnid[2 * ri.actuator[static_cast<size_t>(jn)]];
      double q = d->qpos[adr] + dq;
      if (m->jnt_limited[jid]) q = std::clamp(q, m->jnt_range[2 * jid], m->jnt_range[2 * jid + 1]);
      d->qpos[adr] = q;
    }
  }
  return err_p;
}

double SetInitialState(const mjModel* m, const SceneSpec& spec, const SceneIndex& index,
                       mjData* d) {
  mj_resetData(m, d);
  // The stand keyframe's joint angles come from the robot file; read them back through a
  // one-robot model so the scene need not carry the keyframe.
  std::vector<double> stand(7 + hal::kJoints, 0.0);
  const std::string path =
      spec.robot_model_path.empty() ? DefaultRobotModelPath() : spec.robot_model_path;
  char e[512];
  mjModel* rm = mj_loadXML(path.c_str(), nullptr, e, sizeof(e));
  if (rm != nullptr) {
    const int key = mj_name2id(rm, mjOBJ_KEY, "stand");
    if (key >= 0 && rm->nq == 7 + hal::kJoints) {
      for (int k = 0; k < rm->nq; ++k) stand[static_cast<size_t>(k)] = rm->key_qpos[key * rm->nq + k];
    }
    mj_deleteModel(rm);
  }
  for (int i = 0; i < index.robots; ++i) {
    const RobotIndex& ri = index.robot[static_cast<size_t>(i)];
    const RobotPlacement& pl = spec.robots[static_cast<size_t>(i)];
    double* q = d->qpos + ri.root_qpos_adr;
    q[0] = pl.x;
    q[1] = pl.y;
    q[2] = pl.ground_z + stand[2];
    q[3] = std::cos(pl.yaw / 2);
    q[4] = 0;
    q[5] = 0;
    q[6] = std::sin(pl.yaw / 2);
    for (int j = 0; j < hal::kJoints; ++j) {
      d->qpos[ri.qpos_adr[static_cast<size_t>(j)]] = stand[static_cast<size_t>(7 + j)];
    }
  }
  if (index.payload_body < 0) {
    mj_forward(m, d);
    return 0.0;
  }
  const PayloadSpec& p = spec.payload;
  double* qp = d->qpos + index.payload_qpos_adr;
  qp[0] = p.p_W0[0];
  qp[1] = p.p_W0[1];
  qp[2] = p.p_W0[2];
  qp[3] = std::cos(p.yaw_W0 / 2);
  qp[4] = 0;
  qp[5] = 0;
  qp[6] = std::sin(p.yaw_W0 / 2);
  mj_kinematics(m, d);
  double worst = 0.0;
  for (int i = 0; i < index.robots; ++i) {
    const RobotIndex& ri = index.robot[static_cast<size_t>(i)];
    const int hs = index.handle_site[static_cast<size_t>(ri.handle)];
    double pw[3], Rh[9], Rt[9];
    for (int k = 0; k < 3; ++k) pw[k] = d->site_xpos[3 * hs + k];
    for (int k = 0; k < 9; ++k) Rh[k] = d->site_xmat[9 * hs + k];
    // Hand frame = handle frame turned by π about z: the hand's x axis points into the
    // payload, its y axis along the bar.
    for (int row = 0; row < 3; ++row) {
      Rt[3 * row + 0] = -Rh[3 * row + 0];
      Rt[3 * row + 1] = -Rh[3 * row + 1];
      Rt[3 * row + 2] = Rh[3 * row + 2];
    }
    worst = std::max(worst, SolveArmIk(m, index, i, pw, Rt, d));
  }
  mj_forward(m, d);
  return worst;
}

}  // namespace aclm::sim_hal
