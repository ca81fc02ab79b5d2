#include "vfix/sim/world.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "vfix/core/low_pass.hpp"

namespace vfix::sim {

using Eigen::Vector3d;

namespace {

constexpr double kFlangeToSensor = 0.03;  // flange plate to the sensor's face
constexpr double kPalmHeight = 0.06;      // sensor face to the finger roots
constexpr double kFingerLength = 0.04;    // finger roots to their tips
constexpr double kPadAboveTip = 0.012;    // the pads' centre, the TCP, above the tips
constexpr double kTcpBelowSensor = kPalmHeight + kFingerLength - kPadAboveTip;
constexpr double kTcpBelowFlange = kFlangeToSensor + kTcpBelowSensor;

std::string tool_xml(const SimWorldConfig& c, const Eigen::Isometry3d& T_base_tool) {
  const Vector3d p = T_base_tool.translation() + Vector3d(0, 0, kTcpBelowFlange);
  const double finger_mass = 0.05, palm_mass = c.gripper_mass_kg - 2 * finger_mass;
  const double half_gap = 0.5 * c.gripper_open_gap_m;
  std::ostringstream x;
  x.precision(9);
  x << "    <body name=\"flange\" pos=\"" << p.x() << " " << p.y() << " " << p.z() << "\">\n"
    << "      <joint name=\"tool_x\" type=\"slide\" axis=\"1 0 0\" armature=\"0\"/>\n"
    << "      <joint name=\"tool_y\" type=\"slide\" axis=\"0 1 0\"/>\n"
    << "      <joint name=\"tool_z\" type=\"slide\" axis=\"0 0 1\"/>\n"
    << "      <joint name=\"tool_rx\" type=\"hinge\" axis=\"1 0 0\"/>\n"
    << "      <joint name=\"tool_ry\" type=\"hinge\" axis=\"0 1 0\"/>\n"
    << "      <joint name=\"tool_rz\" type=\"hinge\" axis=\"0 0 1\"/>\n"
    << "      <inertial pos=\"0 0 0\" mass=\"" << c.arm_mass_kg << "\" diaginertia=\"0.03 0.03 0.03\"/>\n"
    << "      <geom type=\"cylinder\" size=\"0.03 0.01\" pos=\"0 0 0.01\" rgba=\"0.35 0.35 0.38 1\" contype=\"0\" "
       "conaffinity=\"0\" mass=\"0\"/>\n"
    << "      <body name=\"gripper\" pos=\"0 0 " << -kFlangeToSensor << "\">\n"
    << "        <site name=\"ft\" size=\"0.004\"/>\n"
    << "        <geom type=\"cylinder\" size=\"0.025 " << 0.5 * kFlangeToSensor << "\" pos=\"0 0 "
    << 0.5 * kFlangeToSensor << "\" rgba=\"0.3 0.3 0.32 1\" contype=\"0\" conaffinity=\"0\" mass=\"0\"/>\n"
    << "        <geom name=\"palm\" type=\"box\" size=\"0.02 0.05 " << 0.5 * kPalmHeight << "\" pos=\"0 0 "
    << -0.5 * kPalmHeight << "\" rgba=\"0.15 0.15 0.16 1\" contype=\"2\" conaffinity=\"0\" mass=\"" << palm_mass
    << "\"/>\n";
  for (int side : {1, -1}) {
    x << "        <body name=\"finger_" << (side > 0 ? "a" : "b") << "\" pos=\"0 " << side * half_gap << " "
      << -kPalmHeight << "\">\n"
      << "          <joint name=\"finger_" << (side > 0 ? "a" : "b") << "\" type=\"slide\" axis=\"0 " << -side
      << " 0\" limited=\"true\" range=\"0 " << half_gap << "\" damping=\"2\"/>\n"
      << "          <geom type=\"box\" size=\"0.009 0.004 " << 0.5 * kFingerLength << "\" pos=\"0 " << side * 0.004
      << " " << -0.5 * kFingerLength << "\" rgba=\"0.2 0.2 0.22 1\" contype=\"2\" conaffinity=\"0\" mass=\""
      << finger_mass << "\"/>\n"
      << "        </body>\n";
  }
  x << "        <site name=\"tcp\" pos=\"0 0 " << -kTcpBelowSensor << "\" size=\"0.002\"/>\n"
    << "      </body>\n"
    << "    </body>\n";
  return x.str();
}

std::string model_xml(const SimScene& scene, const SimWorldConfig& c) {
  std::ostringstream x;
  const double half_gap = 0.5 * c.gripper_open_gap_m;
  x << "  <actuator>\n"
    << "    <position name=\"finger_a\" joint=\"finger_a\" kp=\"300\" ctrllimited=\"true\" ctrlrange=\"0 " << half_gap
    << "\"/>\n"
    << "    <position name=\"finger_b\" joint=\"finger_b\" kp=\"300\" ctrllimited=\"true\" ctrlrange=\"0 " << half_gap
    << "\"/>\n"
    << "  </actuator>\n"
    << "  <sensor>\n    <force name=\"ft_force\" site=\"ft\"/>\n    <torque name=\"ft_torque\" site=\"ft\"/>\n  "
       "</sensor>\n"
    << "  <equality>\n";
  // A grasp is as stiff as the solver allows (a time constant of two steps): at MuJoCo's default
  // (20 ms) a bolt of a few tens of grams, pushed onto the fixture's rim with 18-23 N, gave way in
  // the weld by millimetres, so the tool went on down as if the bolt had gone in.
  for (const SimBolt& b : scene.bolts) {
    x << "    <weld name=\"grasp" << b.id << "\" body1=\"gripper\" body2=\"bolt" << b.id
      << "\" active=\"false\" solref=\"" << 2 * c.timestep_s << " 1\"/>\n";
  }
  x << "  </equality>\n";
  return x.str();
}

Eigen::Matrix3d R_base_sensor(const mjData* d, int ft_site) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->site_xmat + 9 * ft_site);
}

}  // namespace

Eigen::Isometry3d SimWorldConfig::default_hand_eye() {
  // Mounted on the front of the wrist, 6 cm ahead of and 20 cm above the TCP, looking 20 degrees
  // forward from straight down: the gripper stays just out of view, the table ahead of it is seen
  // (15 cm below the TCP: at 0.37 m along the axis).
  return look_at_from_above(Vector3d(0.187, 0.0, -0.15), 0.3725, 20.0 * M_PI / 180.0, 0.0);
}

struct SimWorld::Impl final : devices::SlaveRobot {
  mjModel* model = nullptr;
  mjData* data = nullptr;
  int tcp_site = -1, ft_site = -1, ft_force_adr = -1, finger_act[2] = {-1, -1};
  int tool_dof = -1;  // first of the six tool dofs
  std::vector<int> bolt_body, bolt_weld;
  int fixture_body = -1;
  std::vector<int> part_of_body;   // body id -> part index (bolts, fixture, distractors) or -1
  std::vector<char> gripper_body;  // body id -> part of the gripper (flange, palm, fingers)
  std::vector<mjtNum> jacp, jacr;
  Eigen::Isometry3d T_desired = Eigen::Isometry3d::Identity();
  devices::SlaveState state;
  bool answering = true;

  ~Impl() override {
    if (data) mj_deleteData(data);
    if (model) mj_deleteModel(model);
  }

  Eigen::Isometry3d tcp_pose() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      T.translation()[r] = data->site_xpos[3 * tcp_site + r];
      for (int col = 0; col < 3; ++col) T.linear()(r, col) = data->site_xmat[9 * tcp_site + 3 * r + col];
    }
    return T;
  }

  devices::SlaveState read() noexcept override { return state; }
  void command(const Eigen::Isometry3d& T) noexcept override {
    if (T.matrix().allFinite()) T_desired = T;
  }
};

SimWorld::SimWorld(const SimScene& scene, const StereoRigSpec& rig, const SimWorldConfig& config,
                   const Eigen::Isometry3d& T_base_tool_start, const std::string& dir)
    : impl_(std::make_unique<Impl>()), scene_(scene), config_(config) {
  MjcfExtras extras;
  extras.dynamic_parts = true;
  std::ostringstream option;
  option << "  <option timestep=\"" << config.timestep_s << "\" cone=\"elliptic\" impratio=\"5\"/>\n";
  extras.option_xml = option.str();
  extras.worldbody_xml = tool_xml(config, T_base_tool_start);
  extras.model_xml = model_xml(scene, config);
  mjcf_path_ = write_scene_mjcf(scene, rig.width, rig.height, rig.fovy_deg, dir, extras);

  Impl& s = *impl_;
  char error[1000] = "";
  s.model = mj_loadXML(mjcf_path_.c_str(), nullptr, error, sizeof error);
  if (!s.model) throw std::runtime_error(mjcf_path_ + ": MuJoCo cannot load it: " + error);
  s.data = mj_makeData(s.model);
  s.tcp_site = mj_name2id(s.model, mjOBJ_SITE, "tcp");
  s.ft_site = mj_name2id(s.model, mjOBJ_SITE, "ft");
  const int ft = mj_name2id(s.model, mjOBJ_SENSOR, "ft_force");
  s.ft_force_adr = s.model->sensor_adr[ft];
  s.finger_act[0] = mj_name2id(s.model, mjOBJ_ACTUATOR, "finger_a");
  s.finger_act[1] = mj_name2id(s.model, mjOBJ_ACTUATOR, "finger_b");
  s.tool_dof = s.model->jnt_dofadr[mj_name2id(s.model, mjOBJ_JOINT, "tool_x")];
  for (const SimBolt& b : scene.bolts) {
    s.bolt_body.push_back(mj_name2id(s.model, mjOBJ_BODY, ("bolt" + std::to_string(b.id)).c_str()));
    s.bolt_weld.push_back(mj_name2id(s.model, mjOBJ_EQUALITY, ("grasp" + std::to_string(b.id)).c_str()));
  }
  s.fixture_body = mj_name2id(s.model, mjOBJ_BODY, "fixture");
  s.part_of_body.assign(static_cast<std::size_t>(s.model->nbody), -1);
  s.gripper_body.assign(static_cast<std::size_t>(s.model->nbody), 0);
  for (std::size_t i = 0; i < s.bolt_body.size(); ++i)
    s.part_of_body[static_cast<std::size_t>(s.bolt_body[i])] = static_cast<int>(i);
  const std::size_t n_parts = scene.bolts.size() + 1 + scene.distractors.size();
  if (s.fixture_body >= 0)
    s.part_of_body[static_cast<std::size_t>(s.fixture_body)] = static_cast<int>(scene.bolts.size());
  for (std::size_t i = 0; i < scene.distractors.size(); ++i) {
    const int b = mj_name2id(s.model, mjOBJ_BODY, ("distractor" + std::to_string(i)).c_str());
    if (b >= 0) s.part_of_body[static_cast<std::size_t>(b)] = static_cast<int>(scene.bolts.size() + 1 + i);
  }
  for (const char* name : {"flange", "gripper", "finger_a", "finger_b"}) {
    const int b = mj_name2id(s.model, mjOBJ_BODY, name);
    if (b >= 0) s.gripper_body[static_cast<std::size_t>(b)] = 1;
  }
  gripper_events_.assign(n_parts, 0);
  held_events_.assign(n_parts, 0);
  gripper_touching_.assign(n_parts, 0);
  held_touching_.assign(n_parts, 0);
  touching_now_gripper_.assign(n_parts, 0);
  touching_now_held_.assign(n_parts, 0);
  s.jacp.resize(3 * s.model->nv);
  s.jacr.resize(3 * s.model->nv);
  mj_forward(s.model, s.data);
  s.T_desired = s.tcp_pose();
  s.state.T_base_tool = s.T_desired;
  s.state.valid = true;
  // Start with the sensor's steady reading (the gripper hanging still), as a running filter would.
  F_filtered_ = Vector3d(0, 0, -config.gripper_mass_kg * 9.81);
  s.state.F_ext_base_N = F_filtered_;
}

SimWorld::~SimWorld() = default;

devices::SlaveRobot& SimWorld::arm() noexcept { return *impl_; }

Eigen::Vector3d SimWorld::F_ext_base_N() const noexcept {
  return F_filtered_ - R_base_sensor(impl_->data, impl_->ft_site) * wrist_bias_sensor_N_;
}

void SimWorld::tare_wrist() noexcept {
  wrist_bias_sensor_N_ = R_base_sensor(impl_->data, impl_->ft_site).transpose() * F_filtered_;
  if (impl_->answering) impl_->state.F_ext_base_N = F_ext_base_N();
}

void SimWorld::set_arm_answering(bool answering) noexcept { impl_->answering = answering; }
double SimWorld::time_s() const noexcept { return impl_->data->time; }
Eigen::Isometry3d SimWorld::T_base_tool() const noexcept { return impl_->tcp_pose(); }

double SimWorld::gripper_gap_m() const noexcept {
  const Impl& s = *impl_;
  const int ja = s.model->actuator_trnid[2 * s.finger_act[0]], jb = s.model->actuator_trnid[2 * s.finger_act[1]];
  return config_.gripper_open_gap_m - s.data->qpos[s.model->jnt_qposadr[ja]] - s.data->qpos[s.model->jnt_qposadr[jb]];
}

Eigen::Isometry3d SimWorld::T_base_bolt(int bolt_id) const {
  const Impl& s = *impl_;
  for (std::size_t i = 0; i < scene_.bolts.size(); ++i) {
    if (scene_.bolts[i].id != bolt_id) continue;
    const int b = s.bolt_body[i];
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    const Eigen::Quaterniond q(s.data->xquat[4 * b], s.data->xquat[4 * b + 1], s.data->xquat[4 * b + 2],
                               s.data->xquat[4 * b + 3]);
    T.linear() = q.toRotationMatrix();
    T.translation() = Vector3d(s.data->xpos[3 * b], s.data->xpos[3 * b + 1], s.data->xpos[3 * b + 2]);
    return T;
  }
  throw std::invalid_argument("SimWorld: no bolt with id " + std::to_string(bolt_id));
}

bool SimWorld::line_of_sight(const Vector3d& from, const Vector3d& to, int part_id) const {
  const Impl& s = *impl_;
  int exclude = part_id == scene_.fixture.id ? s.fixture_body : -1;
  for (std::size_t i = 0; i < scene_.bolts.size(); ++i)
    if (scene_.bolts[i].id == part_id) exclude = s.bolt_body[i];
  const Vector3d ray = to - from;
  const mjtByte drawn[mjNGROUP] = {1, 1, 1, 0, 0, 0};
  int geom = -1;
  // mj_ray measures along `ray` in multiples of its length: below 1, something lies in between.
  const mjtNum x = mj_ray(s.model, s.data, from.data(), ray.data(), drawn, 1, exclude, &geom);
  return x < 0 || x >= 1.0 - 1e-6;
}

void SimWorld::copy_joint_positions(std::vector<double>* qpos) const {
  qpos->assign(impl_->data->qpos, impl_->data->qpos + impl_->model->nq);
}

void SimWorld::step() noexcept {
  Impl& s = *impl_;
  mjModel* m = s.model;
  mjData* d = s.data;
  const SimWorldConfig& c = config_;

  // Cartesian impedance at the TCP, through the site Jacobian; gravity of flange and gripper
  // compensated (qfrc_bias of the tool dofs from the previous step holds it).
  const Eigen::Isometry3d T = s.tcp_pose();
  mj_jacSite(m, d, s.jacp.data(), s.jacr.data(), s.tcp_site);
  Vector3d v = Vector3d::Zero(), w = Vector3d::Zero();
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < m->nv; ++j) {
      v[r] += s.jacp[r * m->nv + j] * d->qvel[j];
      w[r] += s.jacr[r * m->nv + j] * d->qvel[j];
    }
  const double mass = c.arm_mass_kg + c.gripper_mass_kg;
  const double D = 2 * c.damping_ratio * std::sqrt(c.stiffness_N_m * mass);
  const double D_rot = 2 * c.damping_ratio * std::sqrt(c.rot_stiffness_Nm_rad * 0.035);
  const Vector3d F = c.stiffness_N_m * (s.T_desired.translation() - T.translation()) - D * v;
  const Eigen::AngleAxisd error(s.T_desired.linear() * T.linear().transpose());
  const Vector3d tau = c.rot_stiffness_Nm_rad * error.angle() * error.axis() - D_rot * w;
  for (int j = 0; j < m->nv; ++j) {
    double q = 0;
    for (int r = 0; r < 3; ++r) q += s.jacp[r * m->nv + j] * F[r] + s.jacr[r * m->nv + j] * tau[r];
    d->qfrc_applied[j] = q;
  }
  for (int k = 0; k < 6; ++k) d->qfrc_applied[s.tool_dof + k] += d->qfrc_bias[s.tool_dof + k];

  // Gripper: position targets; a held bolt keeps the pads at its head's width.
  const double half_open = 0.5 * c.gripper_open_gap_m;
  double half_target = half_open * gripper_cmd_;
  if (grasped_ >= 0) half_target = std::min(half_target, half_open - 0.5 * scene_.bolts[grasped_].head_width_m);
  d->ctrl[s.finger_act[0]] = d->ctrl[s.finger_act[1]] = half_target;

  // Grasp and release.
  if (grasped_ >= 0 && gripper_cmd_ < 0.5) {
    m->eq_active[s.bolt_weld[grasped_]] = 0;
    grasped_ = -1;
  } else if (grasped_ < 0 && gripper_cmd_ >= 0.5) {
    const int gripper = m->site_bodyid[s.tcp_site];
    for (std::size_t i = 0; i < scene_.bolts.size(); ++i) {
      const SimBolt& b = scene_.bolts[i];
      const int body = s.bolt_body[i];
      // The head's centre in the TCP frame.
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_bolt(d->xmat + 9 * body);
      const Vector3d head = Vector3d(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]) +
                            R_bolt * Vector3d(0, 0, b.shank_length_m + 0.5 * b.head_height_m);
      const Vector3d p = T.inverse() * head;
      const bool between = std::abs(p.x()) < 0.009 && std::abs(p.y()) < 0.5 * b.head_width_m && std::abs(p.z()) < 0.012;
      // The pads close onto the head now: a gripper that is already shut grabs nothing.
      const double gap = gripper_gap_m();
      if (!between || gap > b.head_width_m + 0.001 || gap < b.head_width_m - 0.002) continue;
      // Weld at the current relative pose: anchor at the bolt's origin, relpose = q_gripper^-1 q_bolt.
      mjtNum* e = m->eq_data + mjNEQDATA * s.bolt_weld[i];
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_g(d->xmat + 9 * gripper);
      const Vector3d p_rel =
          R_g.transpose() * (Vector3d(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]) -
                             Vector3d(d->xpos[3 * gripper], d->xpos[3 * gripper + 1], d->xpos[3 * gripper + 2]));
      const Eigen::Quaterniond q_g(d->xquat[4 * gripper], d->xquat[4 * gripper + 1], d->xquat[4 * gripper + 2],
                                   d->xquat[4 * gripper + 3]);
      const Eigen::Quaterniond q_b(d->xquat[4 * body], d->xquat[4 * body + 1], d->xquat[4 * body + 2],
                                   d->xquat[4 * body + 3]);
      const Eigen::Quaterniond rel = q_g.conjugate() * q_b;
      for (int k = 0; k < 3; ++k) {
        e[k] = 0;
        e[3 + k] = p_rel[k];
      }
      e[6] = rel.w();
      e[7] = rel.x();
      e[8] = rel.y();
      e[9] = rel.z();
      e[10] = 1;
      m->eq_active[s.bolt_weld[i]] = 1;
      grasped_ = static_cast<int>(i);
      break;
    }
  }

  mj_step(m, d);

  // Contact events: a part touched by the gripper or by the held bolt that was not touched by it
  // in the step before.
  std::fill(touching_now_gripper_.begin(), touching_now_gripper_.end(), 0);
  std::fill(touching_now_held_.begin(), touching_now_held_.end(), 0);
  const int held_body = grasped_ >= 0 ? s.bolt_body[static_cast<std::size_t>(grasped_)] : -1;
  for (int i = 0; i < d->ncon; ++i) {
    const int b1 = m->geom_bodyid[d->contact[i].geom1], b2 = m->geom_bodyid[d->contact[i].geom2];
    for (const auto& [own, other] : {std::pair{b1, b2}, std::pair{b2, b1}}) {
      const int part = s.part_of_body[static_cast<std::size_t>(other)];
      if (part < 0 || other == held_body) continue;
      if (s.gripper_body[static_cast<std::size_t>(own)]) touching_now_gripper_[static_cast<std::size_t>(part)] = 1;
      if (own == held_body) touching_now_held_[static_cast<std::size_t>(part)] = 1;
    }
  }
  for (std::size_t k = 0; k < gripper_events_.size(); ++k) {
    gripper_events_[k] += touching_now_gripper_[k] && !gripper_touching_[k];
    held_events_[k] += touching_now_held_[k] && !held_touching_[k];
  }
  gripper_touching_.swap(touching_now_gripper_);
  held_touching_.swap(touching_now_held_);

  // The wrist sensor: MuJoCo gives the force the flange exerts on the gripper, in the sensor's
  // frame; the external force at the wrist is what the gripper exerts on the flange, in the base
  // frame, low-passed.
  const Eigen::Matrix3d R_ft = R_base_sensor(d, s.ft_site);
  const Vector3d f_sensor(d->sensordata[s.ft_force_adr], d->sensordata[s.ft_force_adr + 1],
                          d->sensordata[s.ft_force_adr + 2]);
  const Vector3d F_raw = -(R_ft * f_sensor);
  F_filtered_ += core::LowPass(c.ft_cutoff_hz, c.timestep_s).alpha * (F_raw - F_filtered_);

  if (s.answering) {
    s.state.stamp_s = d->time;
    s.state.T_base_tool = s.tcp_pose();
    s.state.F_ext_base_N = F_filtered_ - R_ft * wrist_bias_sensor_N_;
    s.state.gripper_holds_object = grasped_ >= 0;
    s.state.valid = true;
  }
}

}  // namespace vfix::sim
