#include "vfix/sim/stereo_camera.hpp"

#include <GL/osmesa.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

namespace vfix::sim {

perception::StereoCalibration StereoRigSpec::calibration() const {
  // MuJoCo's symmetric frustum: fy = (h / 2) / tan(fovy / 2), square pixels, and pixel centres at
  // integer coordinates put the principal point at ((w - 1) / 2, (h - 1) / 2).
  const double f = 0.5 * height / std::tan(0.5 * fovy_deg * M_PI / 180.0);
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  perception::StereoCalibration c;
  for (perception::CameraInfo* cam : {&c.left, &c.right}) {
    cam->image_size = cv::Size(width, height);
    cam->K = cv::Matx33d(f, 0, cx, 0, f, cy, 0, 0, 1);
    cam->distortion_model = "plumb_bob";
    cam->D.assign(5, 0.0);
    cam->R = cv::Matx33d::eye();
    cam->P = cv::Matx34d(f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0);
  }
  c.left.camera_name = "left";
  c.right.camera_name = "right";
  c.right.P(0, 3) = -f * baseline_m;
  c.R_right_left = cv::Matx33d::eye();
  c.T_right_left_m = cv::Vec3d(-baseline_m, 0, 0);
  return c;
}

std::vector<perception::GroundTruthPart> ground_truth_in_view(const SimScene& scene, const StereoRigSpec& rig,
                                                              const Eigen::Isometry3d& T_base_left, double stamp_s) {
  const perception::StereoCalibration c = rig.calibration();
  // Inside the image of the camera at T_base_camera, `margin_m` (at the point's depth) plus
  // `margin_px` from its edges.
  auto inside = [&](const Eigen::Isometry3d& T_base_camera, const Eigen::Vector3d& p_base, double margin_m,
                    double margin_px) {
    const Eigen::Vector3d p = T_base_camera.inverse() * p_base;
    if (p.z() <= 0) return false;
    const double f = c.focal_px(), margin = margin_px + f * margin_m / p.z();
    const double u = f * p.x() / p.z() + c.left.P(0, 2), v = f * p.y() / p.z() + c.left.P(1, 2);
    return u >= margin && v >= margin && u <= rig.width - 1 - margin && v <= rig.height - 1 - margin;
  };
  const Eigen::Isometry3d T_base_right = T_base_left * Eigen::Translation3d(rig.baseline_m, 0, 0);
  std::vector<perception::GroundTruthPart> out;
  for (const SimBolt& b : scene.bolts) {
    const double margin = b.top_radius_m();
    if (inside(T_base_left, b.top_centre_base(), margin, 0.0) &&
        inside(T_base_right, b.top_centre_base(), margin, 0.0)) {
      out.push_back({stamp_s, b.id, "bolt", b.top_centre_base()});
    }
  }
  const SimFixture& fx = scene.fixture;
  bool all_corners = true;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d local(((corner & 1) ? 0.5 : -0.5) * fx.size_x_m, ((corner & 2) ? 0.5 : -0.5) * fx.size_y_m,
                                (corner & 4) ? fx.size_z_m : 0.0);
    all_corners = all_corners &&
                  inside(T_base_left,
                         fx.p_bottom_base + Eigen::AngleAxisd(fx.yaw_rad, Eigen::Vector3d::UnitZ()) * local, 0.0, 3.0);
  }
  if (all_corners) out.push_back({stamp_s, fx.id, "fixture", fx.top_centre_base()});
  return out;
}

struct SimStereoCamera::Impl {
  OSMesaContext gl = nullptr;
  std::vector<unsigned char> gl_buffer;
  mjModel* model = nullptr;
  mjData* data = nullptr;
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  int cam_left = -1, cam_right = -1;
  std::vector<unsigned char> rgb;

  ~Impl() {
    if (model) {
      mjr_freeContext(&context);
      mjv_freeScene(&scene);
    }
    if (data) mj_deleteData(data);
    if (model) mj_deleteModel(model);
    if (gl) OSMesaDestroyContext(gl);
  }

  // MuJoCo cameras look along -z with y up; the optical frame looks along +z with y down.
  void place_camera(int id, const Eigen::Isometry3d& T_base_optical) {
    const Eigen::Matrix3d R = T_base_optical.linear() * Eigen::Vector3d(1, -1, -1).asDiagonal();
    const Eigen::Quaterniond q(R);
    for (int k = 0; k < 3; ++k) model->cam_pos[3 * id + k] = T_base_optical.translation()[k];
    model->cam_quat[4 * id + 0] = q.w();
    model->cam_quat[4 * id + 1] = q.x();
    model->cam_quat[4 * id + 2] = q.y();
    model->cam_quat[4 * id + 3] = q.z();
  }

  cv::Mat grab(int id, int w, int h) {
    camera.type = mjCAMERA_FIXED;
    camera.fixedcamid = id;
    mjv_updateScene(model, data, &option, nullptr, &camera, mjCAT_ALL, &scene);
    const mjrRect viewport{0, 0, w, h};
    mjr_render(viewport, &scene, &context);
    rgb.resize(static_cast<std::size_t>(w) * h * 3);
    mjr_readPixels(rgb.data(), nullptr, viewport, &context);
    cv::Mat image(h, w, CV_8UC3, rgb.data()), out;
    cv::flip(image, out, 0);  // OpenGL rows start at the bottom
    cv::cvtColor(out, out, cv::COLOR_RGB2BGR);
    return out;
  }
};

SimStereoCamera::SimStereoCamera(const std::string& mjcf_path, const StereoRigSpec& rig)
    : impl_(std::make_unique<Impl>()), rig_(rig) {
  Impl& s = *impl_;
  s.gl = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!s.gl) throw std::runtime_error("SimStereoCamera: cannot create an OSMesa OpenGL context");
  s.gl_buffer.resize(256 * 256 * 4);
  if (!OSMesaMakeCurrent(s.gl, s.gl_buffer.data(), GL_UNSIGNED_BYTE, 256, 256)) {
    throw std::runtime_error("SimStereoCamera: cannot make the OSMesa context current");
  }
  char error[1000] = "";
  s.model = mj_loadXML(mjcf_path.c_str(), nullptr, error, sizeof error);
  if (!s.model) throw std::runtime_error(mjcf_path + ": MuJoCo cannot load it: " + error);
  if (s.model->vis.global.offwidth < rig.width || s.model->vis.global.offheight < rig.height) {
    throw std::runtime_error(mjcf_path + ": <visual><global offwidth offheight> smaller than the rig's images");
  }
  s.cam_left = mj_name2id(s.model, mjOBJ_CAMERA, "left");
  s.cam_right = mj_name2id(s.model, mjOBJ_CAMERA, "right");
  if (s.cam_left < 0 || s.cam_right < 0) throw std::runtime_error(mjcf_path + ": needs cameras named left and right");
  for (int id : {s.cam_left, s.cam_right}) s.model->cam_fovy[id] = rig.fovy_deg;
  s.data = mj_makeData(s.model);
  mjv_defaultScene(&s.scene);
  mjv_defaultCamera(&s.camera);
  mjv_defaultOption(&s.option);
  mjr_defaultContext(&s.context);
  mjv_makeScene(s.model, &s.scene, 2000);
  mjr_makeContext(s.model, &s.context, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &s.context);
  if (s.context.currentBuffer != mjFB_OFFSCREEN) throw std::runtime_error("SimStereoCamera: no offscreen buffer");
}

SimStereoCamera::~SimStereoCamera() = default;

void SimStereoCamera::set_body_pose(const std::string& body, const Eigen::Isometry3d& T_base_body) {
  Impl& s = *impl_;
  const int id = mj_name2id(s.model, mjOBJ_BODY, body.c_str());
  if (id < 0) throw std::invalid_argument("SimStereoCamera: no body named " + body);
  const int mocap = s.model->body_mocapid[id];
  if (mocap < 0) throw std::invalid_argument("SimStereoCamera: body " + body + " is not a mocap body");
  const Eigen::Quaterniond q(T_base_body.linear());
  for (int k = 0; k < 3; ++k) s.data->mocap_pos[3 * mocap + k] = T_base_body.translation()[k];
  s.data->mocap_quat[4 * mocap + 0] = q.w();
  s.data->mocap_quat[4 * mocap + 1] = q.x();
  s.data->mocap_quat[4 * mocap + 2] = q.y();
  s.data->mocap_quat[4 * mocap + 3] = q.z();
}

void SimStereoCamera::set_joint_positions(const std::vector<double>& qpos) {
  Impl& s = *impl_;
  if (static_cast<int>(qpos.size()) != s.model->nq) {
    throw std::invalid_argument("SimStereoCamera: " + std::to_string(qpos.size()) +
                                " joint positions for a model with " + std::to_string(s.model->nq));
  }
  std::copy(qpos.begin(), qpos.end(), s.data->qpos);
}

void SimStereoCamera::render(const Eigen::Isometry3d& T_base_left, cv::Mat* left, cv::Mat* right) {
  Impl& s = *impl_;
  if (!OSMesaMakeCurrent(s.gl, s.gl_buffer.data(), GL_UNSIGNED_BYTE, 256, 256)) {
    throw std::runtime_error("SimStereoCamera: cannot make the OSMesa context current");
  }
  s.place_camera(s.cam_left, T_base_left);
  s.place_camera(s.cam_right, T_base_left * rig_.T_left_right());
  mj_forward(s.model, s.data);
  *left = s.grab(s.cam_left, rig_.width, rig_.height);
  *right = s.grab(s.cam_right, rig_.width, rig_.height);
}

}  // namespace vfix::sim
