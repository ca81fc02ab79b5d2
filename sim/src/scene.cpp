#include "vfix/sim/scene.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "vfix/constraints/mesh_shapes.hpp"

namespace vfix::sim {

using Eigen::Vector3d;

namespace {

double uniform(std::mt19937& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

struct Footprint {
  Eigen::Vector2d xy;
  double radius;
};

// Rejection sampling of a free spot in the layout rectangle, `gap` clear of every footprint.
bool place(const SceneRandomization& o, const Eigen::Vector2d& centre, double radius, double gap,
           std::vector<Footprint>* taken, std::mt19937& rng, Eigen::Vector2d* out) {
  for (int attempt = 0; attempt < 500; ++attempt) {
    const Eigen::Vector2d p = centre + Eigen::Vector2d(uniform(rng, -o.layout_half_x_m, o.layout_half_x_m),
                                                       uniform(rng, -o.layout_half_y_m, o.layout_half_y_m));
    bool free = true;
    for (const Footprint& f : *taken) free = free && (p - f.xy).norm() > f.radius + radius + gap;
    if (free) {
      taken->push_back({p, radius});
      *out = p;
      return true;
    }
  }
  return false;
}

// Multi-scale noise, like wood grain or printed cardboard: texture for the stereo matcher.
cv::Mat noise_texture(int size, unsigned seed, const cv::Scalar& dark, const cv::Scalar& light) {
  cv::RNG rng(seed);
  cv::Mat sum = cv::Mat::zeros(size, size, CV_32F);
  for (int scale : {1, 3, 9, 27}) {
    cv::Mat n(size / scale + 1, size / scale + 1, CV_32F);
    rng.fill(n, cv::RNG::UNIFORM, 0.0, 1.0);
    cv::resize(n, n, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
    sum += n * (1.0 / std::sqrt(static_cast<double>(scale)));
  }
  cv::normalize(sum, sum, 0.0, 1.0, cv::NORM_MINMAX);
  cv::Mat out(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const float t = sum.at<float>(y, x);
      for (int c = 0; c < 3; ++c)
        out.at<cv::Vec3b>(y, x)[c] = cv::saturate_cast<uchar>(dark[c] + t * (light[c] - dark[c]));
    }
  return out;
}

std::string quat_yaw(double yaw) {
  std::ostringstream os;
  os << std::cos(0.5 * yaw) << " 0 0 " << std::sin(0.5 * yaw);
  return os.str();
}

std::string vec(const Vector3d& v) {
  std::ostringstream os;
  os.precision(9);
  os << v.x() << " " << v.y() << " " << v.z();
  return os.str();
}

constexpr double kGap = 0.015;  // clear table between parts, so the camera sees them apart

std::vector<Footprint> footprints(const SimScene& s, int skip_bolt) {
  std::vector<Footprint> out;
  out.push_back({s.fixture.p_bottom_base.head<2>(), 0.5 * std::hypot(s.fixture.size_x_m, s.fixture.size_y_m)});
  for (int i = 0; i < static_cast<int>(s.bolts.size()); ++i) {
    if (i != skip_bolt)
      out.push_back({s.bolts[i].p_bottom_base.head<2>(), s.bolts[i].head_across_flats_m / std::sqrt(3.0)});
  }
  for (const auto& d : s.distractors)
    out.push_back({d.p_bottom_base.head<2>(), 0.5 * std::hypot(d.size_m.x(), d.size_m.y())});
  return out;
}

}  // namespace

bool relocate_bolt(SimScene* s, std::size_t index, const SceneRandomization& o, std::mt19937& rng) {
  if (index >= s->bolts.size()) return false;
  std::vector<Footprint> taken = footprints(*s, static_cast<int>(index));
  SimBolt& b = s->bolts[index];
  Eigen::Vector2d xy;
  if (!place(o, s->table_centre_xy, b.head_across_flats_m / std::sqrt(3.0), kGap, &taken, rng, &xy)) return false;
  b.p_bottom_base.head<2>() = xy;
  b.yaw_rad = uniform(rng, -M_PI, M_PI);
  return true;
}

void SceneRandomization::validate() const {
  const auto check = [](const char* name, double lo, double hi, double least) {
    if (!(lo >= least && lo <= hi && std::isfinite(hi)))
      throw std::invalid_argument(std::string(name) + ": need " + std::to_string(least) + " <= min <= max, got " +
                                  std::to_string(lo) + ", " + std::to_string(hi));
  };
  check("fixture length [m]", min_fixture_length_m, max_fixture_length_m, 0.03);
  check("fixture width [m]", min_fixture_width_m, max_fixture_width_m, 0.025);
  check("fixture height [m]", min_fixture_height_m, max_fixture_height_m, 0.015);
  if (min_fixture_width_m > max_fixture_length_m) throw std::invalid_argument("fixture width: above every length");
  if (!(head_down_share >= 0 && head_down_share <= 1)) throw std::invalid_argument("head-down share: need 0..1");
  if (!(stamped_share >= 0 && stamped_share <= 1)) throw std::invalid_argument("stamped share: need 0..1");
}

Eigen::Isometry3d SimBolt::T_base_bolt() const {
  Eigen::Isometry3d T = Eigen::Translation3d(p_bottom_base) * Eigen::AngleAxisd(yaw_rad, Vector3d::UnitZ());
  if (head_down) T = T * Eigen::Translation3d(0, 0, height_m()) * Eigen::AngleAxisd(M_PI, Vector3d::UnitX());
  return T;
}

SimScene random_scene(const SceneRandomization& o, std::mt19937& rng) {
  o.validate();
  SimScene s;
  s.table_height_m = uniform(rng, o.min_table_height_m, o.max_table_height_m);
  s.texture_seed = rng();
  s.light_dir = Vector3d(uniform(rng, -0.4, 0.4), uniform(rng, -0.4, 0.4), -1.0).normalized();
  s.light_intensity = uniform(rng, 0.5, 0.9);
  std::vector<Footprint> taken;
  const Eigen::Vector2d c = s.table_centre_xy;
  const double gap = kGap;

  s.fixture.id = 100;
  const auto draw = [&rng](double lo, double hi) { return lo < hi ? uniform(rng, lo, hi) : lo; };
  s.fixture.size_x_m = draw(o.min_fixture_length_m, o.max_fixture_length_m);
  s.fixture.size_y_m = std::min(s.fixture.size_x_m, draw(o.min_fixture_width_m, o.max_fixture_width_m));
  s.fixture.size_z_m = draw(o.min_fixture_height_m, o.max_fixture_height_m);
  s.fixture.hole_depth_m = std::min(s.fixture.hole_depth_m, 0.7 * s.fixture.size_z_m);
  s.fixture.yaw_rad = uniform(rng, -M_PI, M_PI);
  Eigen::Vector2d xy;
  const double fixture_radius = 0.5 * std::hypot(s.fixture.size_x_m, s.fixture.size_y_m);
  if (!place(o, c, fixture_radius, gap, &taken, rng, &xy))
    throw std::runtime_error("random_scene: no room for the fixture");
  s.fixture.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);

  const int n_bolts = std::uniform_int_distribution<int>(o.min_bolts, o.max_bolts)(rng);
  // M8, M10, M12: shank radius, head across flats, head height.
  const double sizes[3][3] = {{0.004, 0.013, 0.0053}, {0.005, 0.016, 0.0064}, {0.006, 0.018, 0.0075}};
  for (int i = 0; i < n_bolts; ++i) {
    SimBolt b;
    b.id = i + 1;
    const auto& m = sizes[std::uniform_int_distribution<int>(0, 2)(rng)];
    b.shank_radius_m = m[0];
    b.head_across_flats_m = m[1];
    b.head_height_m = m[2];
    b.shank_length_m = uniform(rng, 0.030, 0.060) - b.head_height_m;
    b.yaw_rad = uniform(rng, -M_PI, M_PI);
    const auto chance = [&rng](double share) { return share >= 1 || (share > 0 && uniform(rng, 0.0, 1.0) < share); };
    b.head_down = chance(o.head_down_share);
    b.stamped = chance(o.stamped_share);
    if (!place(o, c, b.head_across_flats_m / std::sqrt(3.0), gap, &taken, rng, &xy)) continue;
    b.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);
    s.bolts.push_back(b);
  }
  const int n_distractors = std::uniform_int_distribution<int>(o.min_distractors, o.max_distractors)(rng);
  const Eigen::Vector4d colours[4] = {
      {0.85, 0.15, 0.1, 1}, {0.15, 0.65, 0.2, 1}, {0.9, 0.8, 0.2, 1}, {0.9, 0.9, 0.88, 1}};
  for (int i = 0; i < n_distractors; ++i) {
    SimDistractor d;
    const int kind = std::uniform_int_distribution<int>(0, 3)(rng);
    if (kind == 0) {  // a tall narrow box: a bolt-sized blob in a height map, but square and too tall
      d.shape = SimDistractor::Shape::kBox;
      d.size_m = Vector3d(uniform(rng, 0.02, 0.03), uniform(rng, 0.02, 0.03), uniform(rng, 0.065, 0.09));
    } else if (kind == 1) {  // a can
      d.shape = SimDistractor::Shape::kCylinder;
      const double r = uniform(rng, 0.02, 0.03);
      d.size_m = Vector3d(2 * r, 2 * r, uniform(rng, 0.03, 0.06));
    } else if (kind == 2) {  // a ball
      d.shape = SimDistractor::Shape::kSphere;
      d.size_m = Vector3d::Constant(2 * uniform(rng, 0.015, 0.025));
    } else {  // a flat box
      d.shape = SimDistractor::Shape::kBox;
      d.size_m = Vector3d(uniform(rng, 0.04, 0.06), uniform(rng, 0.03, 0.05), uniform(rng, 0.008, 0.015));
    }
    d.rgba = colours[std::uniform_int_distribution<int>(0, 3)(rng)];
    d.yaw_rad = uniform(rng, -M_PI, M_PI);
    if (!place(o, c, 0.5 * std::hypot(d.size_m.x(), d.size_m.y()), gap, &taken, rng, &xy)) continue;
    d.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);
    s.distractors.push_back(d);
  }
  return s;
}

Eigen::Isometry3d look_at_from_above(const Vector3d& target, double distance, double tilt, double yaw) {
  const Vector3d d(std::cos(yaw), std::sin(yaw), 0.0);  // horizontal viewing direction
  const Vector3d from_target = std::cos(tilt) * Vector3d::UnitZ() - std::sin(tilt) * d;
  const Vector3d z = -from_target;                      // optical axis
  const Vector3d y = -(d - d.dot(z) * z).normalized();  // image down = away from d
  const Vector3d x = y.cross(z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = target + distance * from_target;
  return T;
}

std::string write_scene_mjcf(const SimScene& s, int width, int height, double fovy_deg, const std::string& dir,
                             const MjcfExtras& extras) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const fs::path root(dir);
  cv::imwrite((root / "table.png").string(), noise_texture(1024, s.texture_seed, {40, 70, 105}, {150, 190, 225}));
  cv::imwrite((root / "marks.png").string(), noise_texture(256, s.texture_seed + 1, {90, 90, 95}, {235, 235, 240}));
  for (const SimBolt& b : s.bolts) {
    constraints::save_triangle_mesh(
        constraints::make_hex_bolt(b.shank_radius_m, b.shank_length_m, b.head_across_flats_m, b.head_height_m),
        (root / ("bolt" + std::to_string(b.id) + ".stl")).string());
  }
  const SimFixture& f = s.fixture;
  constraints::save_triangle_mesh(
      constraints::make_block_with_hole(f.size_x_m, f.size_y_m, f.size_z_m, f.hole_radius_m, f.hole_depth_m),
      (root / "fixture.stl").string());

  std::ostringstream x;
  x.precision(9);
  x << "<mujoco model=\"vfix_table_scene\">\n"
    << "  <compiler angle=\"radian\" meshdir=\".\" texturedir=\".\"/>\n"
    << extras.option_xml << "  <visual>\n"
    << "    <global offwidth=\"" << width << "\" offheight=\"" << height << "\"/>\n"
    << "    <quality shadowsize=\"4096\" offsamples=\"4\"/>\n"
    << "    <headlight ambient=\"0.3 0.3 0.3\" diffuse=\"0.25 0.25 0.25\" specular=\"0.05 0.05 0.05\"/>\n"
    << "    <map znear=\"0.005\" zfar=\"20\"/>\n"
    << "  </visual>\n"
    << "  <asset>\n"
    << "    <texture name=\"table\" type=\"2d\" file=\"table.png\"/>\n"
    << "    <texture name=\"marks\" type=\"2d\" file=\"marks.png\"/>\n"
    << "    <material name=\"table\" texture=\"table\" texuniform=\"true\" texrepeat=\"2 2\" specular=\"0.1\"/>\n"
    << "    <material name=\"steel\" rgba=\"0.6 0.61 0.63 1\" specular=\"0.7\" shininess=\"0.6\"/>\n"
    << "    <material name=\"stamped\" texture=\"marks\" texuniform=\"true\" texrepeat=\"10 10\" rgba=\"0.85 0.85 0.87 "
       "1\" specular=\"0.4\"/>\n"
    << "    <material name=\"blue\" rgba=\"0.06 0.2 0.85 1\" specular=\"1\" shininess=\"1\" reflectance=\"0.2\"/>\n";
  for (std::size_t i = 0; i < s.distractors.size(); ++i) {
    const auto& c = s.distractors[i].rgba;
    x << "    <material name=\"distractor" << i
      << "\" texture=\"marks\" texuniform=\"true\" texrepeat=\"10 10\" rgba=\"" << c[0] << " " << c[1] << " " << c[2]
      << " " << c[3] << "\"/>\n";
  }
  for (const SimBolt& b : s.bolts) x << "    <mesh name=\"bolt" << b.id << "\" file=\"bolt" << b.id << ".stl\"/>\n";
  x << "    <mesh name=\"fixture\" file=\"fixture.stl\"/>\n"
    << "  </asset>\n"
    << "  <worldbody>\n"
    << "    <light directional=\"true\" castshadow=\"true\" dir=\"" << vec(s.light_dir) << "\" diffuse=\""
    << s.light_intensity << " " << s.light_intensity << " " << s.light_intensity << "\" specular=\"0.3 0.3 0.3\"/>\n"
    << "    <geom name=\"table\" type=\"box\" size=\"0.5 0.5 0.02\" pos=\""
    << vec(Vector3d(s.table_centre_xy.x(), s.table_centre_xy.y(), s.table_height_m - 0.02))
    << "\" material=\"table\" contype=\"1\" conaffinity=\"3\"/>\n";
  for (const SimBolt& b : s.bolts) {
    if (b.head_down && extras.dynamic_parts)
      throw std::invalid_argument("write_scene_mjcf: bolt " + std::to_string(b.id) +
                                  " stands on its head; the physics world's bolts stand head up");
    // A stamped head's top carries markings (texture), as many real bolt heads do.
    const double a = 0.45 * b.head_across_flats_m;
    const Eigen::Isometry3d T = b.T_base_bolt();
    const Eigen::Quaterniond q(T.linear());
    x << "    <body name=\"bolt" << b.id << "\"" << (extras.dynamic_parts ? "" : " mocap=\"true\"") << " pos=\""
      << vec(T.translation()) << "\" quat=\"" << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << "\">\n";
    if (extras.dynamic_parts) {
      // Collision: the shank and the head as square boxes inside them (MuJoCo 2.2's cylinder
      // contacts come from a general convex solver that lets a falling bolt sink into thin
      // floors; boxes collide analytically), each with the mass of the steel cylinder it stands for.
      const double shank_half = 0.5 * b.shank_length_m, head_half = 0.5 * b.head_height_m;
      const double shank_mass = 7850 * M_PI * b.shank_radius_m * b.shank_radius_m * b.shank_length_m;
      const double head_r = 0.5 * b.head_across_flats_m, head_mass = 7850 * M_PI * head_r * head_r * b.head_height_m;
      x << "      <freejoint name=\"bolt" << b.id << "\"/>\n"
        << "      <geom type=\"box\" group=\"3\" mass=\"" << shank_mass << "\" size=\"" << 0.8 * b.shank_radius_m << " "
        << 0.8 * b.shank_radius_m << " " << shank_half << "\" pos=\"0 0 " << shank_half
        << "\" contype=\"1\" conaffinity=\"1\" friction=\"0.6 0.005 0.0001\"/>\n"
        << "      <geom type=\"box\" group=\"3\" mass=\"" << head_mass << "\" size=\"" << 0.8 * head_r << " "
        << 0.8 * head_r << " " << head_half << "\" pos=\"0 0 " << b.shank_length_m + head_half
        << "\" contype=\"1\" conaffinity=\"1\"/>\n";
    }
    x << "      <geom type=\"mesh\" mesh=\"bolt" << b.id << "\" material=\"steel\""
      << (extras.dynamic_parts ? " contype=\"0\" conaffinity=\"0\" mass=\"0\"" : "") << "/>\n";
    if (b.stamped)
      x << "      <geom type=\"box\" size=\"" << a << " " << a * 0.8 << " 0.00005\" pos=\"0 0 "
        << b.height_m() - 0.00004 << "\" material=\"stamped\" contype=\"0\" conaffinity=\"0\"/>\n";
    x << "    </body>\n";
  }
  x << "    <body name=\"fixture\" mocap=\"true\" pos=\"" << vec(f.p_bottom_base) << "\" quat=\"" << quat_yaw(f.yaw_rad)
    << "\">\n      <geom type=\"mesh\" mesh=\"fixture\" material=\"blue\""
    << (extras.dynamic_parts ? " contype=\"0\" conaffinity=\"0\"" : "") << "/>\n";
  if (extras.dynamic_parts) {
    // The block as five boxes: the floor under the hole and four walls around a square hole whose
    // side is the hole's diameter (a mesh collides as its convex hull, which has no hole).
    const double hx = 0.5 * f.size_x_m, hy = 0.5 * f.size_y_m, r = f.hole_radius_m;
    const double floor_h = f.size_z_m - f.hole_depth_m;
    auto box = [&](double cx, double cy, double cz, double sx, double sy, double sz) {
      x << "      <geom type=\"box\" group=\"3\" contype=\"1\" conaffinity=\"3\" pos=\"" << cx << " " << cy << " " << cz
        << "\" size=\"" << sx << " " << sy << " " << sz << "\"/>\n";
    };
    box(0, 0, 0.5 * floor_h, hx, hy, 0.5 * floor_h);
    const double wall_z = floor_h + 0.5 * f.hole_depth_m, wall_h = 0.5 * f.hole_depth_m;
    box(0.5 * (hx + r), 0, wall_z, 0.5 * (hx - r), hy, wall_h);
    box(-0.5 * (hx + r), 0, wall_z, 0.5 * (hx - r), hy, wall_h);
    box(0, 0.5 * (hy + r), wall_z, r, 0.5 * (hy - r), wall_h);
    box(0, -0.5 * (hy + r), wall_z, r, 0.5 * (hy - r), wall_h);
  }
  x << "    </body>\n";
  for (std::size_t i = 0; i < s.distractors.size(); ++i) {
    const SimDistractor& d = s.distractors[i];
    x << "    <body name=\"distractor" << i << "\" mocap=\"true\" pos=\"" << vec(d.p_bottom_base) << "\" quat=\""
      << quat_yaw(d.yaw_rad) << "\">\n      <geom material=\"distractor" << i << "\" ";
    switch (d.shape) {
      case SimDistractor::Shape::kBox:
        x << "type=\"box\" size=\"" << vec(0.5 * d.size_m) << "\" pos=\"0 0 " << 0.5 * d.size_m.z() << "\"";
        break;
      case SimDistractor::Shape::kCylinder:
        x << "type=\"cylinder\" size=\"" << 0.5 * d.size_m.x() << " " << 0.5 * d.size_m.z() << "\" pos=\"0 0 "
          << 0.5 * d.size_m.z() << "\"";
        break;
      case SimDistractor::Shape::kSphere:
        x << "type=\"sphere\" size=\"" << 0.5 * d.size_m.x() << "\" pos=\"0 0 " << 0.5 * d.size_m.x() << "\"";
        break;
    }
    x << "/>\n    </body>\n";
  }
  x << "    <camera name=\"left\" pos=\"0 0 1\" fovy=\"" << fovy_deg << "\"/>\n"
    << "    <camera name=\"right\" pos=\"0.06 0 1\" fovy=\"" << fovy_deg << "\"/>\n"
    << extras.worldbody_xml << "  </worldbody>\n"
    << extras.model_xml << "</mujoco>\n";
  const std::string path = (root / "scene.xml").string();
  std::ofstream out(path);
  out << x.str();
  if (!out) throw std::runtime_error(path + ": cannot write");
  return path;
}

}  // namespace vfix::sim
