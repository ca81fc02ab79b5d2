// The detector's internal plane geometry: completing a part's footprint that the view cuts off.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "geometry.hpp"

namespace vfix::perception {
namespace {

using Eigen::Vector2d;

// The corners of a length x width rectangle, counter-clockwise.
std::vector<Vector2d> rectangle(const Vector2d& centre, double yaw, double length, double width) {
  const Vector2d u(std::cos(yaw), std::sin(yaw)), v(-std::sin(yaw), std::cos(yaw));
  return {centre - 0.5 * length * u - 0.5 * width * v, centre + 0.5 * length * u - 0.5 * width * v,
          centre + 0.5 * length * u + 0.5 * width * v, centre - 0.5 * length * u + 0.5 * width * v};
}

// The polygon's part on the side n.x <= offset (the view); edges the cut makes are not silhouette.
std::vector<FootprintEdge> clipped(const std::vector<Vector2d>& corners, const Vector2d& n, double offset) {
  std::vector<Vector2d> kept;
  std::vector<bool> on_cut;  // whether the edge from kept[i] to kept[i+1] lies on the cut
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const Vector2d& a = corners[i];
    const Vector2d& b = corners[(i + 1) % corners.size()];
    const double da = n.dot(a) - offset, db = n.dot(b) - offset;
    if (da <= 0) {
      kept.push_back(a);
      on_cut.push_back(false);
    }
    if ((da < 0) != (db < 0) && da != db) {
      kept.push_back(a + da / (da - db) * (b - a));
      on_cut.push_back(da < 0);  // leaving the view: the next edge runs along the cut
    }
  }
  std::vector<FootprintEdge> edges;
  for (std::size_t i = 0; i < kept.size(); ++i) edges.push_back({kept[i], kept[(i + 1) % kept.size()], !on_cut[i]});
  return edges;
}

constexpr double kLength = 0.06, kWidth = 0.045, kTolerance = 0.003;

TEST(FitKnownRectangle, AWholeFootprintGivesItsCentreAndLongSide) {
  const Vector2d centre(0.52, -0.03);
  const auto fit = fit_known_rectangle(clipped(rectangle(centre, 0.4, kLength, kWidth), Vector2d(1, 0), 10.0), kLength,
                                       kWidth, kTolerance);
  ASSERT_TRUE(fit);
  EXPECT_LT((fit->centre - centre).norm(), 1e-9);
  EXPECT_NEAR(fit->yaw, 0.4, 1e-9);
}

TEST(FitKnownRectangle, AFootprintHalfOutOfViewIsCompletedFromItsSize) {
  const Vector2d centre(0.52, -0.03);
  for (const double yaw : {-1.2, -0.3, 0.0, 0.7, 1.5}) {
    // Cut by a line 4 mm past the centre: whatever the yaw, the outline left fixes the rectangle.
    const auto corners = rectangle(centre, yaw, kLength, kWidth);
    const auto fit = fit_known_rectangle(
        clipped(corners, Vector2d(1, 0.2).normalized(), Vector2d(1, 0.2).normalized().dot(centre) + 0.004), kLength,
        kWidth, kTolerance);
    ASSERT_TRUE(fit) << "yaw " << yaw;
    EXPECT_LT((fit->centre - centre).norm(), 1e-6) << "yaw " << yaw;
    EXPECT_NEAR(std::abs(std::cos(fit->yaw - yaw)), 1.0, 1e-9) << "yaw " << yaw;  // the long side, either way along it
  }
}

TEST(FitKnownRectangle, ACornerAloneIsNotEnough) {
  // Only a 20 x 15 mm corner in view: the long side could lie along either edge.
  const Vector2d centre(0.0, 0.0);
  auto edges = clipped(rectangle(centre, 0.0, kLength, kWidth), Vector2d(1, 0), -0.01);
  std::vector<Vector2d> corner;
  for (const auto& e : edges) corner.push_back(e.a);
  edges = clipped(corner, Vector2d(0, 1), -0.0075);
  EXPECT_FALSE(fit_known_rectangle(edges, kLength, kWidth, kTolerance));
}

TEST(FitKnownRectangle, APolygonLargerThanThePartIsRefused) {
  EXPECT_FALSE(fit_known_rectangle(clipped(rectangle({0, 0}, 0.2, 0.08, kWidth), Vector2d(1, 0), 10.0), kLength, kWidth,
                                   kTolerance));
}

TEST(FitKnownRectangle, NoSilhouetteNoFit) {
  auto edges = clipped(rectangle({0, 0}, 0.2, kLength, kWidth), Vector2d(1, 0), 10.0);
  for (auto& e : edges) e.silhouette = false;
  EXPECT_FALSE(fit_known_rectangle(edges, kLength, kWidth, kTolerance));
}

// A block's top at 30 mm among its sides (0-30 mm) and its hole's floor (10 mm), with noise.
std::vector<double> block_heights(double noise_m, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, noise_m);
  std::uniform_real_distribution<double> side(0.0, 0.03);
  std::vector<double> h;
  for (int i = 0; i < 600; ++i) h.push_back(0.03 + noise(rng));
  for (int i = 0; i < 300; ++i) h.push_back(side(rng));
  for (int i = 0; i < 100; ++i) h.push_back(0.01 + noise(rng));
  return h;
}

TEST(TopSlab, FindsTheTopAmongSidesAndAHole) {
  std::mt19937 rng(3);
  for (double noise : {0.0003, 0.001}) {
    const auto slab = top_slab(block_heights(noise, rng), 4 * noise, 30, 0.3);
    ASSERT_TRUE(slab);
    EXPECT_NEAR(slab->height_m, 0.03, 0.2 * noise) << "noise " << noise;
    EXPECT_GT(slab->share, 0.5);
  }
}

TEST(TopSlab, SpreadHeightsOrTooFewPointsSayNothing) {
  std::vector<double> spread;
  for (int i = 0; i < 1000; ++i) spread.push_back(0.00003 * i);  // 0-30 mm, even
  EXPECT_FALSE(top_slab(spread, 0.002, 30, 0.3));
  EXPECT_FALSE(top_slab({0.03, 0.0301, 0.0302}, 0.002, 30, 0.3));
  EXPECT_FALSE(top_slab({}, 0.002, 0, 0.0));
}

TEST(TopSlab, ADenserMirrorImageBelowTheTopDoesNotWin) {
  // A shiny top mirrors a bolt beside it: its image lies behind the mirror, below the top.
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.0005);
  std::vector<double> h;
  for (int i = 0; i < 300; ++i) h.push_back(0.031 + noise(rng));
  for (int i = 0; i < 450; ++i) h.push_back(0.015 + noise(rng));
  const auto slab = top_slab(h, 0.006, 30, 0.2);
  ASSERT_TRUE(slab);
  EXPECT_NEAR(slab->height_m, 0.031, 0.0003);
}

TEST(TopSlab, OfTwoEqualSlabsTheHigher) {
  std::vector<double> h{0.010, 0.0101, 0.0102, 0.030, 0.0301, 0.0302};
  const auto slab = top_slab(h, 0.001, 3, 0.3);
  ASSERT_TRUE(slab);
  EXPECT_NEAR(slab->height_m, 0.0301, 1e-9);
}

TEST(DensestSlab, TheTopEdgesAmongVerticalEdgesAndAStrayHighCluster) {
  // An outline's heights: the top edges at 30 mm, vertical edges spread from the foot, and a
  // smaller cluster 6 mm too high (a highlight moved the colour's edge in one image).
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.0004);
  std::uniform_real_distribution<double> side(0.0, 0.03);
  std::vector<double> h;
  for (int i = 0; i < 120; ++i) h.push_back(0.030 + noise(rng));
  for (int i = 0; i < 100; ++i) h.push_back(side(rng));
  for (int i = 0; i < 40; ++i) h.push_back(0.036 + noise(rng));
  const auto densest = densest_slab(h, 0.003, 20, 0.15);
  ASSERT_TRUE(densest);
  EXPECT_NEAR(densest->height_m, 0.030, 0.0003);
  const auto highest = top_slab(h, 0.003, 20, 0.15);
  ASSERT_TRUE(highest);
  EXPECT_NEAR(highest->height_m, 0.036, 0.0005) << "the highest slab is the stray one";
  EXPECT_FALSE(densest_slab({0.03, 0.0301}, 0.003, 20, 0.15)) << "too few";
  EXPECT_FALSE(densest_slab({}, 0.003, 0, 0.0));
}

// A flat top 40 mm above the table, sampled on a 0.5 mm grid inside a shape, with 0.3 mm of
// height noise: its rectangularity tells a box's top from a bolt's hexagon or round shank end.
double rectangularity_of(const std::function<bool(double, double)>& inside, double half_m) {
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.0003);
  std::vector<Eigen::Vector3d> points;
  for (double x = -half_m; x <= half_m; x += 0.0005)
    for (double y = -half_m; y <= half_m; y += 0.0005)
      if (inside(x, y)) points.emplace_back(0.3 + x, 0.1 + y, 0.04 + noise(rng));
  const TablePlane table(Eigen::Vector4d(0, 0, 1, 0));
  const auto top = measure_top_face(points, table, DetectorConfig{});
  EXPECT_TRUE(top.has_value());
  return top ? top->rectangularity : -1;
}

TEST(TopFace, ABoxTopFillsItsRectangleAHeadOrAShankEndDoesNot) {
  const double af = 0.016;  // an M10 head's across flats
  const auto hexagon = [af](double x, double y) {
    for (int k = 0; k < 3; ++k) {
      const double a = k * M_PI / 3.0;
      if (std::abs(x * std::cos(a) + y * std::sin(a)) > 0.5 * af) return false;
    }
    return true;
  };
  const double in_a_hexagon = rectangularity_of(hexagon, af);
  const double in_a_circle = rectangularity_of([](double x, double y) { return std::hypot(x, y) <= 0.005; }, 0.006);
  const double on_a_square =
      rectangularity_of([](double x, double y) { return std::max(std::abs(x), std::abs(y)) <= 0.007; }, 0.008);
  const double on_an_oblong = rectangularity_of(
      [](double x, double y) {
        const double u = 0.8 * x + 0.6 * y, v = -0.6 * x + 0.8 * y;  // turned: the rectangle is the smallest one
        return std::abs(u) <= 0.009 && std::abs(v) <= 0.005;
      },
      0.011);
  const DetectorConfig c;
  EXPECT_NEAR(in_a_hexagon, 0.75, 0.06);
  EXPECT_NEAR(in_a_circle, M_PI / 4, 0.06);
  EXPECT_GT(on_a_square, 0.95);
  EXPECT_GT(on_an_oblong, 0.95);
  for (const double bolt : {in_a_hexagon, in_a_circle}) EXPECT_LT(bolt, c.bolt_max_top_rectangularity);
  for (const double box : {on_a_square, on_an_oblong}) EXPECT_GT(box, c.bolt_max_top_rectangularity);
}

}  // namespace
}  // namespace vfix::perception
