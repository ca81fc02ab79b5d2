#include "vfix/sim/povray_camera.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "vfix/core/write_file.hpp"
#include "vfix/core/yaml_file.hpp"

namespace vfix::sim {

namespace {

using Eigen::Vector3d;

// POV-Ray multiplies row vectors: p' = p * M, M's last row the translation.
std::string pov_matrix(const Eigen::Isometry3d& T) {
  std::ostringstream os;
  os.precision(9);
  const Eigen::Matrix3d& R = T.linear();
  const Vector3d& t = T.translation();
  os << "matrix <";
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) os << R(col, row) << ", ";
  os << t.x() << ", " << t.y() << ", " << t.z() << ">";
  return os.str();
}

std::string rgb(const Vector3d& c) {
  std::ostringstream os;
  os << "rgb <" << c.x() << ", " << c.y() << ", " << c.z() << ">";
  return os.str();
}

// Four finishes of real bolts, none of them MuJoCo's steel: bright zinc, black oxide, brass,
// stainless. `stamped` adds fine relief on the head's top (markings catch light, not texture).
std::string bolt_texture(int finish, bool threads, bool stamped, double pitch_m) {  // finish: 0..3
  static const char* kFinish[4] = {
      "pigment { rgb <0.72, 0.74, 0.78> } finish { ambient 0.05 diffuse 0.55 specular 0.9 roughness 0.01 "
      "metallic reflection { 0.25 metallic } }",
      "pigment { rgb <0.07, 0.07, 0.08> } finish { ambient 0.03 diffuse 0.5 specular 0.5 roughness 0.03 "
      "reflection { 0.08 } }",
      "pigment { rgb <0.78, 0.60, 0.26> } finish { ambient 0.05 diffuse 0.6 specular 0.8 roughness 0.015 "
      "metallic reflection { 0.2 metallic } }",
      "pigment { rgb <0.60, 0.61, 0.62> } finish { ambient 0.05 diffuse 0.5 specular 0.7 roughness 0.02 "
      "metallic reflection { 0.3 metallic } }"};
  std::ostringstream os;
  os << "texture { " << kFinish[finish];
  if (threads) os << " normal { gradient z 0.9 triangle_wave scale " << pitch_m << " }";
  if (stamped) os << " normal { granite 0.5 scale 0.0015 }";
  os << " }";
  return os.str();
}

// A hexagonal prism of width w across flats from z0 to z1, as three slabs' intersection.
std::string hex_prism(double w, double z0, double z1, double turn_deg = 0) {
  std::ostringstream os;
  const double a = 0.5 * w, big = 2 * w;
  os << "intersection { ";
  for (int k = 0; k < 3; ++k)
    os << "box { <" << -a << ", " << -big << ", " << z0 << ">, <" << a << ", " << big << ", " << z1
       << "> rotate <0, 0, " << 60 * k + turn_deg << "> } ";
  os << "}";
  return os.str();
}

void write_bolt(std::ostream& os, const SimBolt& b, int finish) {
  using Head = constraints::BoltShape::Head;
  const constraints::BoltShape shape = b.shape();
  const double L = b.shank_length_m, h = b.head_height_m, a = 0.5 * b.head_width_m;
  // The shank's thread: the scene's pitch where it models one, else the coarse pitch of its size.
  const double pitch = b.thread_pitch_m > 0        ? b.thread_pitch_m
                       : b.shank_radius_m >= 0.006 ? 0.00175
                       : b.shank_radius_m >= 0.005 ? 0.0015
                                                   : 0.00125;
  os << "union {\n"
     << "  cylinder { <0, 0, 0>, <0, 0, " << L + 0.0005 << ">, " << b.shank_radius_m << " "
     << bolt_texture(finish, true, false, pitch) << " }\n";
  if (b.head == Head::kSocketCap) {
    // A round head with a chamfered top edge and a hexagon socket in its top.
    os << "  difference {\n"
       << "    intersection { cylinder { <0, 0, " << L << ">, <0, 0, " << L + h << ">, " << a << " } cone { <0, 0, "
       << L << ">, " << a + h << ", <0, 0, " << L + h << ">, " << 0.92 * a << " } }\n"
       << "    " << hex_prism(shape.socket_across_flats_m, L + h - shape.socket_depth_m, L + h + 0.001, 30) << "\n"
       << "    " << bolt_texture(finish, false, false, pitch) << "\n"
       << "  }\n";
  } else {
    const double z0 = b.head == Head::kFlange ? L + shape.flange_thickness_m : L;
    if (b.head == Head::kFlange)
      os << "  cylinder { <0, 0, " << L << ">, <0, 0, " << z0 + 0.0002 << ">, " << shape.flange_radius_m << " "
         << bolt_texture(finish, false, false, pitch) << " }\n";
    // A chamfered head: a 30 degree cone cuts the corners of its top, which stays a circle of
    // nearly the width across flats.
    os << "  intersection {\n"
       << "    " << hex_prism(b.head_width_m, z0, L + h) << "\n"
       << "    cone { <0, 0, " << z0 << ">, " << 0.97 * a + std::sqrt(3.0) * (L + h - z0) << ", <0, 0, " << L + h
       << ">, " << 0.97 * a << " }\n"
       << "    " << bolt_texture(finish, false, b.stamped, pitch) << "\n"
       << "  }\n";
  }
  os << "  " << pov_matrix(b.T_base_bolt()) << "\n}\n";
}

}  // namespace

std::string povray_scene(const SimScene& s, const StereoRigSpec& rig, const Eigen::Isometry3d& T_base_camera) {
  const perception::StereoCalibration calib = rig.calibration();
  const double f = calib.focal_px();
  std::ostringstream os;
  os.precision(9);
  os << "#version 3.7;\n"
     << "global_settings { assumed_gamma 1.0 max_trace_level 6 ambient_light rgb <1, 1, 1> }\n"
     << "background { rgb <0.08, 0.08, 0.1> }\n"
     // A pixel of 1/f: the image plane at z = 1 spans width / f by height / f, pixel centres at
     // half-integers from its edge, i.e. the principal point at ((w - 1) / 2, (h - 1) / 2).
     << "camera { perspective location <0, 0, 0> direction <0, 0, 1> right <" << rig.width / f << ", 0, 0> up <0, "
     << rig.height / f << ", 0> }\n";
  // The base frame seen from the camera, mirrored in y (optical y down to POV-Ray's y up).
  Eigen::Isometry3d mirror = Eigen::Isometry3d::Identity();
  mirror.linear() = Eigen::Vector3d(1, -1, 1).asDiagonal();
  const Eigen::Isometry3d T_pov_base = mirror * T_base_camera.inverse();

  os << "union {\n";
  // A key light from the scene's light direction, with soft shadows, and a dim fill light.
  const Vector3d centre(s.table_centre_xy.x(), s.table_centre_xy.y(), s.table_height_m);
  const Vector3d key = centre - 1.5 * s.light_dir.normalized();
  const double i = 0.6 + 0.6 * s.light_intensity;
  os << "  light_source { <" << key.x() << ", " << key.y() << ", " << key.z() << "> " << rgb(Vector3d::Constant(i))
     << " area_light <0.15, 0, 0>, <0, 0.15, 0>, 3, 3 adaptive 1 jitter }\n"
     << "  light_source { <" << centre.x() + 0.6 << ", " << centre.y() - 0.8 << ", " << centre.z() + 1.0 << "> "
     << rgb(Vector3d::Constant(0.25)) << " shadowless }\n";
  for (std::size_t k = 0; k < s.extra_light_dirs.size(); ++k) {
    const Vector3d at = centre - 1.5 * s.extra_light_dirs[k].normalized();
    os << "  light_source { <" << at.x() << ", " << at.y() << ", " << at.z() << "> "
       << rgb(Vector3d::Constant(0.6 + 0.6 * s.extra_light_intensities[k])) << " }\n";
  }
  // The table: a speckled stone top, a different look from MuJoCo's noise texture.
  os << "  box { <" << centre.x() - 0.5 << ", " << centre.y() - 0.5 << ", " << centre.z() - 0.04 << ">, <"
     << centre.x() + 0.5 << ", " << centre.y() + 0.5 << ", " << centre.z() << ">\n"
     << "    texture { pigment { granite turbulence 0.4 color_map { [0 "
     << rgb(Vector3d(0.5, 0.5, 0.46) + s.table_texture_contrast * Vector3d(-0.28, -0.26, -0.24))
     << "] [0.5 rgb <0.5, 0.5, "
     << "0.46>] [1 " << rgb(Vector3d(0.5, 0.5, 0.46) + s.table_texture_contrast * Vector3d(0.32, 0.3, 0.28))
     << "] } scale 0.006 translate <" << 0.001 * (s.texture_seed % 997)
     << ", 0, 0> } finish { ambient 0.08 diffuse 0.75 specular " << 0.1 + 0.8 * s.table_gloss << " roughness "
     << 0.1 - 0.09 * s.table_gloss << " reflection { " << 0.2 * s.table_gloss << " } } }\n"
     << "  }\n";
  for (const SimBolt& b : s.bolts)
    // The scene's finish where it draws one; else one of the four by the bolt (never MuJoCo's steel).
    write_bolt(os, b,
               b.finish != SimBolt::Finish::kSteel
                   ? static_cast<int>(b.finish) - 1
                   : static_cast<int>((static_cast<unsigned>(b.id) + s.texture_seed) % 4u));
  const SimFixture& fx = s.fixture;
  Eigen::Isometry3d T_base_fixture = Eigen::Translation3d(fx.p_bottom_base) *
                                     Eigen::AngleAxisd(fx.yaw_rad, Vector3d::UnitZ()) * Eigen::Isometry3d::Identity();
  os << "  difference {\n"
     << "    box { <" << -0.5 * fx.size_x_m << ", " << -0.5 * fx.size_y_m << ", 0>, <" << 0.5 * fx.size_x_m << ", "
     << 0.5 * fx.size_y_m << ", " << fx.size_z_m << "> }\n"
     << "    cylinder { <0, 0, " << fx.size_z_m - fx.hole_depth_m << ">, <0, 0, " << fx.size_z_m + 0.001 << ">, "
     << fx.hole_radius_m
     << " }\n"
     // POV-Ray's own paint for the default block, moved with the scene's hue; as glossy as it says.
     << "    texture { pigment { " << rgb(Vector3d(0.04, 0.16, 0.78) + 0.92 * (fx.rgb - SimFixture{}.rgb))
     << " } finish { ambient 0.05 "
     << "diffuse 0.6 specular " << 0.9 * fx.gloss << " roughness " << 0.004 / std::max(0.05, fx.gloss * fx.gloss)
     << " reflection { " << 0.12 * fx.gloss << " } } }\n"
     << "    " << pov_matrix(T_base_fixture) << "\n  }\n";
  for (const SimDistractor& d : s.distractors) {
    const Vector3d c = d.rgba.head<3>();
    const std::string texture =
        d.metallic ? std::string(
                         "texture { pigment { rgb <0.72, 0.73, 0.75> } finish { ambient 0.05 diffuse 0.45 "
                         "specular 0.8 roughness 0.01 metallic reflection { 0.25 } } }")
                   : "texture { pigment { granite color_map { [0 " + rgb(0.55 * c) + "] [1 " + rgb(c) +
                         "] } scale 0.005 } finish { ambient 0.06 diffuse 0.7 specular 0.3 roughness 0.05 } }";
    const Eigen::Isometry3d T = Eigen::Translation3d(d.p_bottom_base) *
                                Eigen::AngleAxisd(d.yaw_rad, Vector3d::UnitZ()) * Eigen::Isometry3d::Identity();
    const Vector3d h = 0.5 * d.size_m;
    switch (d.shape) {
      case SimDistractor::Shape::kBox:
        os << "  box { <" << -h.x() << ", " << -h.y() << ", 0>, <" << h.x() << ", " << h.y() << ", " << d.size_m.z()
           << "> ";
        break;
      case SimDistractor::Shape::kCylinder:
        os << "  cylinder { <0, 0, 0>, <0, 0, " << d.size_m.z() << ">, " << h.x() << " ";
        break;
      case SimDistractor::Shape::kSphere: os << "  sphere { <0, 0, " << h.x() << ">, " << h.x() << " "; break;
      case SimDistractor::Shape::kRing: {
        // A nut: three slabs across its flats; a washer: a disc; either around a through hole.
        const double z = d.size_m.z();
        os << "  difference {\n    ";
        if (d.sides == 6) {
          os << "intersection { ";
          for (int k = 0; k < 3; ++k)
            os << "box { <" << -h.x() << ", -1, 0>, <" << h.x() << ", 1, " << z << "> rotate <0, 0, " << 60 * k
               << "> } ";
          os << "}\n";
        } else {
          os << "cylinder { <0, 0, 0>, <0, 0, " << z << ">, " << h.x() << " }\n";
        }
        os << "    cylinder { <0, 0, -0.001>, <0, 0, " << z + 0.001 << ">, " << d.hole_radius_m << " }\n    ";
        break;
      }
    }
    os << texture << " " << pov_matrix(T) << " }\n";
  }
  os << "  " << pov_matrix(T_pov_base) << "\n}\n";
  return os.str();
}

PovrayStereoCamera::PovrayStereoCamera(SimScene scene, const StereoRigSpec& rig, std::string work_dir)
    : scene_(std::move(scene)), rig_(rig), work_dir_(std::move(work_dir)) {
  if (std::system("command -v povray > /dev/null 2>&1") != 0)
    throw std::runtime_error("render-dataset --renderer povray: no povray on PATH (Debian: apt install povray)");
  // The render command quotes its paths in single quotes.
  if (work_dir_.find('\'') != std::string::npos)
    throw std::invalid_argument("PovrayStereoCamera: the work folder " + work_dir_ + " holds a ' (not quotable)");
  std::filesystem::create_directories(work_dir_);
}

cv::Mat PovrayStereoCamera::render_one(const Eigen::Isometry3d& T_base_camera, const std::string& name) const {
  namespace fs = std::filesystem;
  const fs::path dir(work_dir_);
  const std::string pov = (dir / (name + ".pov")).string(), png = (dir / (name + ".png")).string(),
                    log = (dir / (name + ".log")).string();
  core::write_file_whole(pov, povray_scene(scene_, rig_, T_base_camera));
  std::ostringstream command;
  command << "povray +I'" << pov << "' +O'" << png << "' +W" << rig_.width << " +H" << rig_.height
          << " +FN -D +A0.2 +AM2 +R2 +Q9 +WT2 -V > '" << log << "' 2>&1";
  if (std::system(command.str().c_str()) != 0) {
    std::string tail;
    try {
      tail = core::read_text_file(log);
      if (tail.size() > 2000) tail = tail.substr(tail.size() - 2000);
    } catch (const std::exception&) {
    }
    throw std::runtime_error("povray failed on " + pov + ":\n" + tail);
  }
  cv::Mat image = cv::imread(png, cv::IMREAD_COLOR);
  if (image.empty() || image.cols != rig_.width || image.rows != rig_.height)
    throw std::runtime_error("povray wrote no " + std::to_string(rig_.width) + "x" + std::to_string(rig_.height) +
                             " image to " + png);
  return image;
}

void PovrayStereoCamera::render(const Eigen::Isometry3d& T_base_left, cv::Mat* left_bgr, cv::Mat* right_bgr) {
  *left_bgr = render_one(T_base_left, "left");
  *right_bgr = render_one(T_base_left * rig_.T_left_right(), "right");
}

}  // namespace vfix::sim
