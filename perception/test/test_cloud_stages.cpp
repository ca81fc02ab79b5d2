// The detector's cloud stages on synthetic organized clouds: a camera ray-casts analytic scenes.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "vfix/perception/part_detector.hpp"

namespace vfix::perception {
namespace {

using Eigen::Vector3d;

// Analytic solids in the base frame; the ray caster returns the first hit.
struct Cylinder {  // vertical, from z0 to z1
  Eigen::Vector2d xy;
  double r, z0, z1;
};
struct Box {  // axis-aligned
  Vector3d lo, hi;
};
struct Sphere {
  Vector3d centre;
  double r;
};
struct Scene {
  Eigen::Vector4d table{0, 0, 1, 0};  // n.x + d = 0
  std::vector<Cylinder> cylinders;
  std::vector<Box> boxes;
  std::vector<Sphere> spheres;
  void add_bolt(double x, double y, double table_z, double height = 0.04, double shank_r = 0.005,
                double head_r = 0.009) {
    cylinders.push_back({{x, y}, shank_r, table_z, table_z + height - 0.0064});
    cylinders.push_back({{x, y}, head_r, table_z + height - 0.0064, table_z + height});
  }
};

double hit_cylinder(const Cylinder& c, const Vector3d& o, const Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Vector2d oc = o.head<2>() - c.xy, dd = d.head<2>();
  const double a = dd.squaredNorm(), b = 2 * oc.dot(dd), cc = oc.squaredNorm() - c.r * c.r;
  const double disc = b * b - 4 * a * cc;
  if (a > 1e-12 && disc >= 0) {
    for (double t : {(-b - std::sqrt(disc)) / (2 * a), (-b + std::sqrt(disc)) / (2 * a)}) {
      const double z = o.z() + t * d.z();
      if (t > 0 && z >= c.z0 && z <= c.z1) best = std::min(best, t);
    }
  }
  if (std::abs(d.z()) > 1e-12) {  // the top disk
    const double t = (c.z1 - o.z()) / d.z();
    if (t > 0 && ((o + t * d).head<2>() - c.xy).norm() <= c.r) best = std::min(best, t);
  }
  return best;
}

double hit_box(const Box& b, const Vector3d& o, const Vector3d& d) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (o[i] < b.lo[i] || o[i] > b.hi[i]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double a = (b.lo[i] - o[i]) / d[i], c = (b.hi[i] - o[i]) / d[i];
    if (a > c) std::swap(a, c);
    t0 = std::max(t0, a);
    t1 = std::min(t1, c);
  }
  return t0 <= t1 && t0 > 0 ? t0 : std::numeric_limits<double>::infinity();
}

double hit_sphere(const Sphere& s, const Vector3d& o, const Vector3d& d) {
  const Vector3d oc = o - s.centre;
  const double b = oc.dot(d), disc = b * b - (oc.squaredNorm() - s.r * s.r);  // d is a unit vector
  if (disc < 0) return std::numeric_limits<double>::infinity();
  const double t = -b - std::sqrt(disc);
  return t > 0 ? t : std::numeric_limits<double>::infinity();
}

// A 640x480 camera (f = 700 px) at T_base_camera renders the scene into an organized cloud with
// noise along each ray; `missing` is the share of pixels left without a point.
OrganizedCloud render(const Scene& s, const Eigen::Isometry3d& T, double noise_m, double missing, unsigned seed = 1) {
  OrganizedCloud cloud;
  cloud.width = 640;
  cloud.height = 480;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_m);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < cloud.height; ++v)
    for (int x = 0; x < cloud.width; ++x) {
      const Vector3d o = T.translation();
      const Vector3d d = (T.linear() * Vector3d((x - 319.5) / 700.0, (v - 239.5) / 700.0, 1.0)).normalized();
      double t = std::numeric_limits<double>::infinity();
      const double denom = s.table.head<3>().dot(d);
      if (std::abs(denom) > 1e-9) {
        const double tt = -(s.table.head<3>().dot(o) + s.table[3]) / denom;
        if (tt > 0) t = tt;
      }
      for (const auto& c : s.cylinders) t = std::min(t, hit_cylinder(c, o, d));
      for (const auto& b : s.boxes) t = std::min(t, hit_box(b, o, d));
      for (const auto& b : s.spheres) t = std::min(t, hit_sphere(b, o, d));
      if (!std::isfinite(t) || u(rng) < missing) {
        cloud.points_base.emplace_back(nan, nan, nan);
        continue;
      }
      cloud.points_base.push_back((o + (t + noise(rng)) * d).cast<float>());
    }
  return cloud;
}

// Looking down at (0.5, 0, table) from 0.4 m, tilted 15 degrees.
Eigen::Isometry3d camera(double table_z = 0.0) {
  const Vector3d target(0.5, 0.0, table_z);
  const double tilt = 15.0 * M_PI / 180.0;
  const Vector3d from = Vector3d(-std::sin(tilt), 0, std::cos(tilt));
  const Vector3d z = -from, y = -(Vector3d::UnitX() - Vector3d::UnitX().dot(z) * z).normalized(), x = y.cross(z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = target + 0.4 * from;
  return T;
}

std::vector<Detection> bolts(const FrameResult& r) {
  std::vector<Detection> out;
  for (const auto& d : r.detections)
    if (d.class_name == "bolt") out.push_back(d);
  return out;
}

// Every expected top is matched by one detection within `tolerance`, and nothing else is found.
void expect_tops(const std::vector<Detection>& found, const std::vector<Vector3d>& expected, double tolerance) {
  EXPECT_EQ(found.size(), expected.size());
  for (const Vector3d& e : expected) {
    double best = 1e9;
    for (const auto& f : found) best = std::min(best, (f.p_base - e).norm());
    EXPECT_LT(best, tolerance) << "no detection near " << e.transpose();
  }
}

StereoCalibration calibration() {
  StereoCalibration c;
  for (CameraInfo* cam : {&c.left, &c.right}) {
    cam->image_size = cv::Size(640, 480);
    cam->K = cv::Matx33d(700, 0, 319.5, 0, 700, 239.5, 0, 0, 1);
    cam->D.assign(5, 0.0);
    cam->P = cv::Matx34d(700, 0, 319.5, 0, 0, 700, 239.5, 0, 0, 0, 1, 0);
  }
  c.right.P(0, 3) = -700 * 0.06;
  return c;
}

TEST(CloudStages, FindsBoltsOnANoisyTableAndRejectsBoxesAndCans) {
  Scene s;
  s.add_bolt(0.47, -0.04, 0.0);
  s.add_bolt(0.52, 0.03, 0.0, 0.055, 0.006, 0.0105);             // M12, 55 mm
  s.add_bolt(0.55, -0.05, 0.0, 0.032, 0.004, 0.0075);            // M8, 32 mm
  s.boxes.push_back({{0.45, 0.03, 0.0}, {0.475, 0.055, 0.08}});  // a tall narrow box
  s.cylinders.push_back({{0.58, 0.02}, 0.025, 0.0, 0.045});      // a can
  PartDetector detector(calibration(), DetectorConfig{});
  const FrameResult r = detector.detect_in_cloud(render(s, camera(), 0.0005, 0.05), camera());
  ASSERT_TRUE(r.table_found);
  EXPECT_NEAR(r.table_plane_base[2], 1.0, 1e-3);
  expect_tops(bolts(r), {{0.47, -0.04, 0.04}, {0.52, 0.03, 0.055}, {0.55, -0.05, 0.032}}, 0.0015);
}

// A 28 mm ball's top cap is head-sized (16 mm across on the 3 mm voxels) and its flanks 6 mm
// below stay under the largest head (24 mm): only its widening below the cap tells it apart.
TEST(CloudStages, ABallWithAHeadSizedCapIsNoBolt) {
  Scene s;
  s.add_bolt(0.47, -0.04, 0.0);
  s.add_bolt(0.55, -0.05, 0.0, 0.032, 0.004, 0.0075);
  s.spheres.push_back({{0.52, 0.03, 0.014}, 0.014});
  const OrganizedCloud cloud = render(s, camera(), 0.0003, 0.05);
  PartDetector detector(calibration(), DetectorConfig{});
  expect_tops(bolts(detector.detect_in_cloud(cloud, camera())), {{0.47, -0.04, 0.04}, {0.55, -0.05, 0.032}}, 0.0015);

  DetectorConfig no_ratio_test;
  no_ratio_test.bolt_max_shoulder_ratio = 10.0;
  PartDetector lenient(calibration(), no_ratio_test);
  const std::vector<Detection> found = bolts(lenient.detect_in_cloud(cloud, camera()));
  ASSERT_EQ(found.size(), 3u);
  double nearest_to_ball = 1e9;
  for (const Detection& d : found)
    nearest_to_ball = std::min(nearest_to_ball, (d.p_base - Vector3d(0.52, 0.03, 0.028)).norm());
  EXPECT_LT(nearest_to_ball, 0.003);  // the ratio test is what rejects it
}

TEST(CloudStages, HeightsCountFromATiltedTableOfUnknownHeight) {
  Scene s;
  const double z0 = 0.087;
  const Vector3d n = Eigen::AngleAxisd(0.15, Vector3d::UnitY()) * Vector3d::UnitZ();  // 8.6 degrees
  s.table = Eigen::Vector4d(n.x(), n.y(), n.z(), -n.dot(Vector3d(0.5, 0, z0)));
  // Upright bolts on a tilted table stand along its normal: modelled as boxes would be overkill;
  // a small tilt keeps the vertical cylinders close enough to the table's normal.
  std::vector<Vector3d> tops;
  for (const Eigen::Vector2d& xy : {Eigen::Vector2d(0.48, -0.03), Eigen::Vector2d(0.53, 0.04)}) {
    const double table_z = -(n.x() * xy.x() + n.y() * xy.y() + s.table[3]) / n.z();
    s.add_bolt(xy.x(), xy.y(), table_z - 0.002);
    tops.emplace_back(xy.x(), xy.y(), table_z - 0.002 + 0.04);
  }
  PartDetector detector(calibration(), DetectorConfig{});
  const FrameResult r = detector.detect_in_cloud(render(s, camera(z0), 0.0005, 0.0), camera(z0));
  ASSERT_TRUE(r.table_found);
  EXPECT_NEAR(std::acos(r.table_plane_base[2]), 0.15, 0.01) << "the tilt was found";
  expect_tops(bolts(r), tops, 0.002);
}

TEST(CloudStages, PartsCloseTogetherStaySeparate) {
  Scene s;
  s.add_bolt(0.50, -0.012, 0.0);  // heads 18 mm across, 6 mm apart
  s.add_bolt(0.50, 0.012, 0.0);
  PartDetector detector(calibration(), DetectorConfig{});
  const FrameResult r = detector.detect_in_cloud(render(s, camera(), 0.0003, 0.0), camera());
  expect_tops(bolts(r), {{0.50, -0.012, 0.04}, {0.50, 0.012, 0.04}}, 0.0015);
}

TEST(CloudStages, EmptyTableGivesNothing) {
  PartDetector detector(calibration(), DetectorConfig{});
  const FrameResult r = detector.detect_in_cloud(render(Scene{}, camera(), 0.0005, 0.1), camera());
  EXPECT_TRUE(r.table_found);
  EXPECT_TRUE(r.detections.empty());
}

TEST(CloudStages, NanCloudsAreHandled) {
  Scene s;
  s.add_bolt(0.50, 0.0, 0.0);
  PartDetector detector(calibration(), DetectorConfig{});
  const FrameResult none = detector.detect_in_cloud(render(s, camera(), 0.0005, 1.0), camera());
  EXPECT_FALSE(none.table_found) << "an all-NaN cloud has no table";
  EXPECT_TRUE(none.detections.empty());
  const FrameResult half = detector.detect_in_cloud(render(s, camera(), 0.0005, 0.5, 7), camera());
  expect_tops(bolts(half), {{0.50, 0.0, 0.04}}, 0.0015);
  OrganizedCloud wrong;
  wrong.width = 3;
  wrong.height = 3;
  EXPECT_THROW(detector.detect_in_cloud(wrong, camera()), std::invalid_argument);
}

}  // namespace
}  // namespace vfix::perception
