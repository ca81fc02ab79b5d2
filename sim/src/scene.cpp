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
    if (i != skip_bolt) out.push_back({s.bolts[i].p_bottom_base.head<2>(), s.bolts[i].outline_radius_m()});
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
  if (!place(o, s->table_centre_xy, b.outline_radius_m(), kGap, &taken, rng, &xy)) return false;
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
  check("fixture hole radius [m]", min_fixture_hole_radius_m, max_fixture_hole_radius_m, 0.002);
  if (2 * max_fixture_hole_radius_m >= 0.8 * min_fixture_width_m)
    throw std::invalid_argument("fixture hole radius [m]: the hole must leave a rim (2 r < 0.8 of the least width)");
  check("fixture hue [deg]", min_fixture_hue_deg, max_fixture_hue_deg, 0.0);
  if (max_fixture_hue_deg > 360) throw std::invalid_argument("fixture hue [deg]: at most 360");
  check("fixture gloss", min_fixture_gloss, max_fixture_gloss, 0.0);
  if (max_fixture_gloss > 1) throw std::invalid_argument("fixture gloss: at most 1");
  if (!(head_down_share >= 0 && head_down_share <= 1)) throw std::invalid_argument("head-down share: need 0..1");
  if (!(stamped_share >= 0 && stamped_share <= 1)) throw std::invalid_argument("stamped share: need 0..1");
  for (const auto& [name, share] : {std::pair<const char*, double>{"flange share", flange_share},
                                    {"socket-cap share", socket_cap_share},
                                    {"threaded share", threaded_share},
                                    {"finish share", finish_share}})
    if (!(share >= 0 && share <= 1)) throw std::invalid_argument(std::string(name) + ": need 0..1");
  if (flange_share + socket_cap_share > 1)
    throw std::invalid_argument("flange and socket-cap shares: at most 1 together");
  const auto iso = [](int d) { return d >= 6 && d <= 16 && d % 2 == 0; };
  if (!(iso(min_bolt_size_mm) && iso(max_bolt_size_mm) && min_bolt_size_mm <= max_bolt_size_mm))
    throw std::invalid_argument("bolt sizes: need M6 <= MIN <= MAX <= M16, even (6, 8, 10, 12, 14, 16)");
  check("bolt length [m]", min_bolt_length_m, max_bolt_length_m, 0.018);
  if (max_bolt_length_m > 0.1) throw std::invalid_argument("bolt length [m]: at most 0.1");
  if (!(lookalike_share >= 0 && lookalike_share <= 1)) throw std::invalid_argument("look-alike share: need 0..1");
  if (!(max_extra_lights >= 0 && max_extra_lights <= 3)) throw std::invalid_argument("extra lights: need 0..3");
  check("table contrast", min_table_contrast, max_table_contrast, 0.0);
  if (max_table_contrast > 1) throw std::invalid_argument("table contrast: at most 1");
  check("table gloss", min_table_gloss, max_table_gloss, 0.0);
  if (max_table_gloss > 1) throw std::invalid_argument("table gloss: at most 1");
}

constraints::BoltShape SimBolt::shape() const {
  constraints::BoltShape b;
  b.head = head;
  b.shank_radius_m = shank_radius_m;
  b.shank_length_m = shank_length_m;
  b.head_width_m = head_width_m;
  b.head_height_m = head_height_m;
  // ISO 4162's flange: about 1.4 times the width across flats, a fifth of the head's height.
  b.flange_radius_m = 0.7 * head_width_m;
  b.flange_thickness_m = 0.2 * head_height_m;
  // ISO 4762's socket: 0.8 d across flats (d: the nominal diameter), half the head's height deep.
  b.socket_across_flats_m = 1.6 * shank_radius_m;
  b.socket_depth_m = 0.5 * head_height_m;
  b.thread_pitch_m = thread_pitch_m;
  b.thread_depth_m = 0.6 * thread_pitch_m;  // ISO 68-1: 5/8 of the fundamental triangle's 0.866 P
  return b;
}

double SimFixture::hue_deg() const {
  const double top = rgb.maxCoeff(), chroma = top - rgb.minCoeff();
  if (!(chroma > 0)) return 0;
  const double sextant = top == rgb.x()   ? std::fmod((rgb.y() - rgb.z()) / chroma + 6, 6.0)
                         : top == rgb.y() ? (rgb.z() - rgb.x()) / chroma + 2
                                          : (rgb.x() - rgb.y()) / chroma + 4;
  return 60 * sextant;
}

double SimBolt::outline_radius_m() const {
  switch (head) {
    case constraints::BoltShape::Head::kFlange: return 0.7 * head_width_m;
    case constraints::BoltShape::Head::kSocketCap: return 0.5 * head_width_m;
    case constraints::BoltShape::Head::kHex: break;
  }
  return head_width_m / std::sqrt(3.0);
}

Eigen::Isometry3d SimBolt::T_base_bolt() const {
  Eigen::Isometry3d T = Eigen::Translation3d(p_bottom_base) * Eigen::AngleAxisd(yaw_rad, Vector3d::UnitZ());
  if (head_down) T = T * Eigen::Translation3d(0, 0, height_m()) * Eigen::AngleAxisd(M_PI, Vector3d::UnitX());
  return T;
}

namespace {

// Things a bolt detector could take for a bolt, or a fixture detector for the fixture.
SimDistractor lookalike(std::mt19937& rng) {
  SimDistractor d;
  const Eigen::Vector4d steel(0.6, 0.61, 0.63, 1), bluish(0.12, 0.28, 0.7, 1);
  const double nominal = 0.002 * std::uniform_int_distribution<int>(3, 8)(rng);  // M6 .. M16 [m]
  switch (std::uniform_int_distribution<int>(0, 5)(rng)) {
    case 0:  // a hex nut (ISO 4032): as wide as a bolt head, with a through hole
      d.shape = SimDistractor::Shape::kRing;
      d.kind = "nut";
      d.sides = 6;
      d.size_m = Vector3d(1.55 * nominal, 1.55 * nominal, 0.85 * nominal);
      d.hole_radius_m = 0.5 * nominal;
      d.metallic = true;
      break;
    case 1:  // a flat washer (ISO 7089)
      d.shape = SimDistractor::Shape::kRing;
      d.kind = "washer";
      d.size_m = Vector3d(2.0 * nominal, 2.0 * nominal, std::max(0.0012, 0.16 * nominal));
      d.hole_radius_m = 0.53 * nominal;
      d.metallic = true;
      break;
    case 2:  // a steel pin standing up: a bolt's shank end without the bolt
      d.shape = SimDistractor::Shape::kCylinder;
      d.kind = "short_cylinder";
      d.size_m = Vector3d(nominal, nominal, uniform(rng, 0.008, 0.025));
      d.metallic = true;
      break;
    case 3:  // a box of a bolt's size
      d.shape = SimDistractor::Shape::kBox;
      d.kind = "bolt_size_box";
      d.size_m = Vector3d(uniform(rng, 0.010, 0.020), uniform(rng, 0.010, 0.020), uniform(rng, 0.015, 0.05));
      d.rgba = steel;
      d.metallic = std::uniform_int_distribution<int>(0, 1)(rng) == 1;
      break;
    case 4:  // a ball of a bolt head's size
      d.shape = SimDistractor::Shape::kSphere;
      d.kind = "bolt_size_ball";
      d.size_m = Vector3d::Constant(uniform(rng, 0.012, 0.024));
      d.metallic = true;
      break;
    default:  // a second blue object, matte, of the fixture's kind of size
      d.shape = std::uniform_int_distribution<int>(0, 1)(rng) == 0 ? SimDistractor::Shape::kBox
                                                                   : SimDistractor::Shape::kCylinder;
      d.kind = "blue_object";
      d.size_m = Vector3d(uniform(rng, 0.03, 0.06), uniform(rng, 0.03, 0.05), uniform(rng, 0.015, 0.04));
      if (d.shape == SimDistractor::Shape::kCylinder) d.size_m.y() = d.size_m.x();
      d.rgba = bluish;
      break;
  }
  return d;
}

// A ring standing on z = 0: a hexagon (sides 6, `across` its flats) or a circle (sides 0,
// `across` its diameter) around a through hole.
constraints::TriangleMesh make_ring(int sides, double across, double hole_radius, double height) {
  constexpr int kSegments = 36;
  const auto outer = [&](double th) {
    if (sides != 6) return 0.5 * across;
    const double sector = std::fmod(th + M_PI / 6.0 + 2 * M_PI, M_PI / 3.0) - M_PI / 6.0;
    return 0.5 * across / std::cos(sector);
  };
  constraints::TriangleMesh m;
  // Rings of vertices: outer bottom, outer top, inner bottom, inner top.
  for (int ring = 0; ring < 4; ++ring) {
    for (int k = 0; k < kSegments; ++k) {
      const double th = 2 * M_PI * k / kSegments, r = ring < 2 ? outer(th) : hole_radius;
      m.vertices_m.emplace_back(r * std::cos(th), r * std::sin(th), (ring % 2) ? height : 0.0);
    }
  }
  const auto v = [](int ring, int k) { return ring * kSegments + (k % kSegments); };
  for (int k = 0; k < kSegments; ++k) {
    m.triangles.emplace_back(v(0, k), v(0, k + 1), v(1, k + 1));  // outside wall, facing out
    m.triangles.emplace_back(v(0, k), v(1, k + 1), v(1, k));
    m.triangles.emplace_back(v(2, k), v(3, k + 1), v(2, k + 1));  // the hole's wall, facing the axis
    m.triangles.emplace_back(v(2, k), v(3, k), v(3, k + 1));
    m.triangles.emplace_back(v(3, k), v(1, k), v(1, k + 1));  // top, facing up
    m.triangles.emplace_back(v(3, k), v(1, k + 1), v(3, k + 1));
    m.triangles.emplace_back(v(2, k), v(0, k + 1), v(0, k));  // bottom, facing down
    m.triangles.emplace_back(v(2, k), v(2, k + 1), v(0, k + 1));
  }
  return m;
}

}  // namespace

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
  s.fixture.hole_radius_m = draw(o.min_fixture_hole_radius_m, o.max_fixture_hole_radius_m);
  if (o.min_fixture_hue_deg < o.max_fixture_hue_deg) {
    // The default paint's saturation and value at another hue (HSV to RGB).
    const double h = uniform(rng, o.min_fixture_hue_deg, o.max_fixture_hue_deg) / 60.0, v = 0.85,
                 chroma = v * (1 - 0.06 / 0.85);
    const double x = chroma * (1 - std::abs(std::fmod(h, 2.0) - 1)), m = v - chroma;
    const int sector = static_cast<int>(h) % 6;
    const Vector3d rgb = sector == 0   ? Vector3d(chroma, x, 0)
                         : sector == 1 ? Vector3d(x, chroma, 0)
                         : sector == 2 ? Vector3d(0, chroma, x)
                         : sector == 3 ? Vector3d(0, x, chroma)
                         : sector == 4 ? Vector3d(x, 0, chroma)
                                       : Vector3d(chroma, 0, x);
    s.fixture.rgb = rgb + Vector3d::Constant(m);
  }
  s.fixture.gloss = draw(o.min_fixture_gloss, o.max_fixture_gloss);
  Eigen::Vector2d xy;
  const double fixture_radius = 0.5 * std::hypot(s.fixture.size_x_m, s.fixture.size_y_m);
  if (!place(o, c, fixture_radius, gap, &taken, rng, &xy))
    throw std::runtime_error("random_scene: no room for the fixture");
  s.fixture.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);

  const int n_bolts = std::uniform_int_distribution<int>(o.min_bolts, o.max_bolts)(rng);
  // M6 .. M16 (ISO 4017): shank radius, head across flats, head height.
  const double iso[6][3] = {{0.003, 0.010, 0.004},  {0.004, 0.013, 0.0053}, {0.005, 0.016, 0.0064},
                            {0.006, 0.018, 0.0075}, {0.007, 0.021, 0.0088}, {0.008, 0.024, 0.010}};
  const int first_size = (o.min_bolt_size_mm - 6) / 2, sizes = (o.max_bolt_size_mm - o.min_bolt_size_mm) / 2 + 1;
  const auto chance = [&rng](double share) { return share >= 1 || (share > 0 && uniform(rng, 0.0, 1.0) < share); };
  for (int i = 0; i < n_bolts; ++i) {
    SimBolt b;
    b.id = i + 1;
    const auto& m = iso[first_size + std::uniform_int_distribution<int>(0, sizes - 1)(rng)];
    b.shank_radius_m = m[0];
    b.head_width_m = m[1];
    b.head_height_m = m[2];
    b.shank_length_m = uniform(rng, o.min_bolt_length_m, o.max_bolt_length_m) - b.head_height_m;
    b.yaw_rad = uniform(rng, -M_PI, M_PI);
    b.head_down = chance(o.head_down_share);
    b.stamped = chance(o.stamped_share);
    // Draws only where a share asks for variety, so that a seed's default scene stays what it was.
    if (o.flange_share + o.socket_cap_share > 0) {
      const double u = uniform(rng, 0.0, 1.0);
      const double overall = b.height_m(), d = 2 * b.shank_radius_m;
      if (u < o.flange_share) {
        b.head = constraints::BoltShape::Head::kFlange;
        b.head_height_m *= 1.5;  // ISO 4162's head with its flange: about 1.5 times ISO 4017's
      } else if (u < o.flange_share + o.socket_cap_share) {
        b.head = constraints::BoltShape::Head::kSocketCap;  // ISO 4762: a round head 1.5 d across, d high
        b.head_width_m = 1.5 * d;
        b.head_height_m = d;
        b.stamped = false;  // its top is the socket's rim: nothing to stamp
      }
      b.shank_length_m = overall - b.head_height_m;
    }
    if (chance(o.threaded_share)) {
      // ISO 261's coarse pitches of M6 .. M16.
      const double pitch[6] = {0.001, 0.00125, 0.0015, 0.00175, 0.002, 0.002};
      b.thread_pitch_m = pitch[static_cast<int>(std::lround(b.shank_radius_m * 1000)) - 3];
    }
    if (chance(o.finish_share)) b.finish = static_cast<SimBolt::Finish>(std::uniform_int_distribution<int>(1, 4)(rng));
    if (!place(o, c, b.outline_radius_m(), gap, &taken, rng, &xy)) continue;
    b.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);
    s.bolts.push_back(b);
  }
  const int n_distractors = std::uniform_int_distribution<int>(o.min_distractors, o.max_distractors)(rng);
  const Eigen::Vector4d colours[4] = {
      {0.85, 0.15, 0.1, 1}, {0.15, 0.65, 0.2, 1}, {0.9, 0.8, 0.2, 1}, {0.9, 0.9, 0.88, 1}};
  for (int i = 0; i < n_distractors; ++i) {
    SimDistractor d;
    if (chance(o.lookalike_share)) {
      d = lookalike(rng);
      d.yaw_rad = uniform(rng, -M_PI, M_PI);
      if (!place(o, c, 0.5 * std::hypot(d.size_m.x(), d.size_m.y()), gap, &taken, rng, &xy)) continue;
      d.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);
      s.distractors.push_back(d);
      continue;
    }
    const int kind = std::uniform_int_distribution<int>(0, 3)(rng);
    if (kind == 0) {  // a tall narrow box: a bolt-sized blob in a height map, but square and too tall
      d.shape = SimDistractor::Shape::kBox;
      d.kind = "tall_box";
      d.size_m = Vector3d(uniform(rng, 0.02, 0.03), uniform(rng, 0.02, 0.03), uniform(rng, 0.065, 0.09));
    } else if (kind == 1) {  // a can
      d.shape = SimDistractor::Shape::kCylinder;
      d.kind = "can";
      const double r = uniform(rng, 0.02, 0.03);
      d.size_m = Vector3d(2 * r, 2 * r, uniform(rng, 0.03, 0.06));
    } else if (kind == 2) {  // a ball
      d.shape = SimDistractor::Shape::kSphere;
      d.kind = "ball";
      d.size_m = Vector3d::Constant(2 * uniform(rng, 0.015, 0.025));
    } else {  // a flat box
      d.shape = SimDistractor::Shape::kBox;
      d.kind = "flat_box";
      d.size_m = Vector3d(uniform(rng, 0.04, 0.06), uniform(rng, 0.03, 0.05), uniform(rng, 0.008, 0.015));
    }
    d.rgba = colours[std::uniform_int_distribution<int>(0, 3)(rng)];
    d.yaw_rad = uniform(rng, -M_PI, M_PI);
    if (!place(o, c, 0.5 * std::hypot(d.size_m.x(), d.size_m.y()), gap, &taken, rng, &xy)) continue;
    d.p_bottom_base = Vector3d(xy.x(), xy.y(), s.table_height_m);
    s.distractors.push_back(d);
  }
  // Drawn last, and only from ranges that are ranges: the scenes of a seed stay what they were.
  if (o.max_extra_lights > 0) {
    const int n = std::uniform_int_distribution<int>(0, o.max_extra_lights)(rng);
    for (int i = 0; i < n; ++i) {
      s.extra_light_dirs.push_back(
          Vector3d(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0), -uniform(rng, 0.3, 1.0)).normalized());
      s.extra_light_intensities.push_back(uniform(rng, 0.2, 0.6));
    }
  }
  if (o.min_table_contrast < o.max_table_contrast)
    s.table_texture_contrast = uniform(rng, o.min_table_contrast, o.max_table_contrast);
  else
    s.table_texture_contrast = o.min_table_contrast;
  if (o.min_table_gloss < o.max_table_gloss)
    s.table_gloss = uniform(rng, o.min_table_gloss, o.max_table_gloss);
  else
    s.table_gloss = o.min_table_gloss;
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
  {
    // Less contrast: the speckle's extremes pulled towards its middle (a plainer table).
    const cv::Scalar dark(40, 70, 105), light(150, 190, 225), mid = 0.5 * (dark + light);
    const double c = s.table_texture_contrast;
    cv::imwrite((root / "table.png").string(),
                noise_texture(1024, s.texture_seed, mid + c * (dark - mid), mid + c * (light - mid)));
  }
  cv::imwrite((root / "marks.png").string(), noise_texture(256, s.texture_seed + 1, {90, 90, 95}, {235, 235, 240}));
  for (const SimBolt& b : s.bolts) {
    constraints::save_triangle_mesh(constraints::make_bolt(b.shape()),
                                    (root / ("bolt" + std::to_string(b.id) + ".stl")).string());
  }
  for (std::size_t i = 0; i < s.distractors.size(); ++i) {
    const SimDistractor& d = s.distractors[i];
    if (d.shape != SimDistractor::Shape::kRing) continue;
    constraints::save_triangle_mesh(make_ring(d.sides, d.size_m.x(), d.hole_radius_m, d.size_m.z()),
                                    (root / ("distractor" + std::to_string(i) + ".stl")).string());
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
    << "    <material name=\"table\" texture=\"table\" texuniform=\"true\" texrepeat=\"2 2\" specular=\""
    << 0.1 + 0.9 * s.table_gloss << "\""
    << (s.table_gloss > 0 ? " shininess=\"" + std::to_string(0.5 + 0.5 * s.table_gloss) + "\" reflectance=\"" +
                                std::to_string(0.3 * s.table_gloss) + "\""
                          : std::string())
    << "/>\n"
    << "    <material name=\"steel\" rgba=\"0.6 0.61 0.63 1\" specular=\"0.7\" shininess=\"0.6\"/>\n"
    // Real bolts' finishes: bright zinc (bluish, mirror-like), black oxide (dark, dull), brass, stainless.
    << "    <material name=\"bright_zinc\" rgba=\"0.72 0.75 0.8 1\" specular=\"1\" shininess=\"0.9\" "
       "reflectance=\"0.25\"/>\n"
    << "    <material name=\"black_oxide\" rgba=\"0.08 0.08 0.09 1\" specular=\"0.35\" shininess=\"0.3\"/>\n"
    << "    <material name=\"brass\" rgba=\"0.78 0.6 0.26 1\" specular=\"0.8\" shininess=\"0.8\" "
       "reflectance=\"0.15\"/>\n"
    << "    <material name=\"stainless\" rgba=\"0.58 0.59 0.6 1\" specular=\"0.6\" shininess=\"0.7\" "
       "reflectance=\"0.2\"/>\n"
    << "    <material name=\"stamped\" texture=\"marks\" texuniform=\"true\" texrepeat=\"10 10\" rgba=\"0.85 0.85 0.87 "
       "1\" specular=\"0.4\"/>\n"
    << "    <material name=\"blue\" rgba=\"" << vec(s.fixture.rgb) << " 1\" specular=\"" << s.fixture.gloss
    << "\" shininess=\"" << s.fixture.gloss << "\" reflectance=\"" << 0.2 * s.fixture.gloss << "\"/>\n";
  for (std::size_t i = 0; i < s.distractors.size(); ++i) {
    const auto& c = s.distractors[i].rgba;
    x << "    <material name=\"distractor" << i
      << "\" texture=\"marks\" texuniform=\"true\" texrepeat=\"10 10\" rgba=\"" << c[0] << " " << c[1] << " " << c[2]
      << " " << c[3] << "\"/>\n";
  }
  for (const SimBolt& b : s.bolts) x << "    <mesh name=\"bolt" << b.id << "\" file=\"bolt" << b.id << ".stl\"/>\n";
  for (std::size_t i = 0; i < s.distractors.size(); ++i)
    if (s.distractors[i].shape == SimDistractor::Shape::kRing)
      x << "    <mesh name=\"distractor" << i << "\" file=\"distractor" << i << ".stl\"/>\n";
  x << "    <mesh name=\"fixture\" file=\"fixture.stl\"/>\n"
    << "  </asset>\n"
    << "  <worldbody>\n"
    << "    <light directional=\"true\" castshadow=\"true\" dir=\"" << vec(s.light_dir) << "\" diffuse=\""
    << s.light_intensity << " " << s.light_intensity << " " << s.light_intensity << "\" specular=\"0.3 0.3 0.3\"/>\n";
  for (std::size_t i = 0; i < s.extra_light_dirs.size(); ++i) {
    const double e = s.extra_light_intensities[i];
    x << "    <light directional=\"true\" castshadow=\"false\" dir=\"" << vec(s.extra_light_dirs[i]) << "\" diffuse=\""
      << e << " " << e << " " << e << "\" specular=\"0.4 0.4 0.4\"/>\n";
  }
  x << "    <geom name=\"table\" type=\"box\" size=\"" << SimScene::kTableHalfWidthM << " "
    << SimScene::kTableHalfWidthM << " 0.02\" pos=\""
    << vec(Vector3d(s.table_centre_xy.x(), s.table_centre_xy.y(), s.table_height_m - 0.02))
    << "\" material=\"table\" contype=\"1\" conaffinity=\"3\"/>\n";
  for (const SimBolt& b : s.bolts) {
    if (b.head_down && extras.dynamic_parts)
      throw std::invalid_argument("write_scene_mjcf: bolt " + std::to_string(b.id) +
                                  " stands on its head; the physics world's bolts stand head up");
    if (b.head != constraints::BoltShape::Head::kHex && extras.dynamic_parts)
      throw std::invalid_argument("write_scene_mjcf: bolt " + std::to_string(b.id) +
                                  " has no hex head; the physics world's gripper grasps hex heads");
    // A stamped head's top carries markings (texture), as many real bolt heads do.
    const double a = 0.45 * b.head_width_m;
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
      const double head_r = 0.5 * b.head_width_m, head_mass = 7850 * M_PI * head_r * head_r * b.head_height_m;
      x << "      <freejoint name=\"bolt" << b.id << "\"/>\n"
        << "      <geom type=\"box\" group=\"3\" mass=\"" << shank_mass << "\" size=\"" << 0.8 * b.shank_radius_m << " "
        << 0.8 * b.shank_radius_m << " " << shank_half << "\" pos=\"0 0 " << shank_half
        << "\" contype=\"1\" conaffinity=\"1\" friction=\"0.6 0.005 0.0001\"/>\n"
        << "      <geom type=\"box\" group=\"3\" mass=\"" << head_mass << "\" size=\"" << 0.8 * head_r << " "
        << 0.8 * head_r << " " << head_half << "\" pos=\"0 0 " << b.shank_length_m + head_half
        << "\" contype=\"1\" conaffinity=\"1\"/>\n";
    }
    static const char* kMaterial[5] = {"steel", "bright_zinc", "black_oxide", "brass", "stainless"};
    x << "      <geom type=\"mesh\" mesh=\"bolt" << b.id << "\" material=\"" << kMaterial[static_cast<int>(b.finish)]
      << "\"" << (extras.dynamic_parts ? " contype=\"0\" conaffinity=\"0\" mass=\"0\"" : "") << "/>\n";
    if (b.stamped && b.head != constraints::BoltShape::Head::kSocketCap)  // a socket cap's top is its socket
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
      << quat_yaw(d.yaw_rad) << "\">\n      <geom material=\"";
    if (d.metallic)
      x << "steel\" ";
    else
      x << "distractor" << i << "\" ";
    switch (d.shape) {
      case SimDistractor::Shape::kRing: x << "type=\"mesh\" mesh=\"distractor" << i << "\""; break;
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
