// The per-frame pipeline: the frame's flow, the table, the height cut and the clusters (the
// fixture's and the bolts' measurements are in part_detector_fixture.cpp and
// part_detector_bolts.cpp). The only translation unit of perception that includes PCL's
// segmentation headers: keep it that way (they cost seconds to compile).
#include "vfix/perception/part_detector.hpp"

#include <pcl/console/print.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <cmath>
#include <exception>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "part_detector_impl.hpp"

namespace vfix::perception {

using Eigen::Vector3f;

namespace {

cv::Mat grey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat g;
  cv::cvtColor(image, g, cv::COLOR_BGR2GRAY);
  return g;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr voxelized(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, double leaf_m) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr out(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  const float leaf = static_cast<float>(leaf_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*out);
  return out;
}

}  // namespace

PartDetector::Impl::Impl(const StereoCalibration& c, const DetectorConfig& config)
    : calib(c), cfg(config), rectifier(c) {
  cfg.validate();
  // RANSAC on a sparse strided cloud meets collinear samples now and then, and PCL 1.13 reports
  // each at its error level: noise on the console, not news. Every PCL call here is checked by
  // its result instead (the plane's coefficients and inliers, the cloud writer's status).
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  for (const auto& [cls, model] : cfg.cad_models) {
    CadEntry e;
    e.mesh =
        std::make_shared<const constraints::TriangleMesh>(constraints::load_triangle_mesh(model.file, model.scale));
    CadMatchConfig m;
    m.voxel_m = 0.002;
    m.normal_radius_m = 0.005;
    m.feature_radius_m = 0.01;
    m.icp_max_distance_m = 0.004;
    m.upright = true;  // parts stand on the table; a partial view must not tilt them
    e.matcher = std::make_unique<CadMatcher>(sample_surface(*e.mesh, 0.001), m);
    e.height_m = e.mesh->max_corner().z();
    cad.emplace(cls, std::move(e));
  }
  if (cfg.has_self_filter()) {
    self_mask = self_filter_mask();
    cv::dilate(self_mask, self_mask_grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(9, 9)));
  }
  const double fb = c.focal_px() * c.baseline_m();
  full_band = cfg.disparity;
  full_band.min_disparity = std::max(0, static_cast<int>(std::floor(fb / cfg.max_depth_m)));
  const double needed = std::ceil(fb / cfg.min_depth_m) - full_band.min_disparity;
  if (!(needed <= kMaxDisparities)) {
    throw std::invalid_argument(
        "perception.min_depth_m " + std::to_string(cfg.min_depth_m) + " m with this calibration (focal x baseline " +
        std::to_string(fb) + " px m) needs " + std::to_string(static_cast<long long>(needed)) +
        " disparities; at most " + std::to_string(kMaxDisparities) +
        ": min_depth_m >= " + std::to_string(fb / (kMaxDisparities + full_band.min_disparity)) + " m");
  }
  full_band.num_disparities = round_up_16(static_cast<int>(needed));
}

// The self filter's box is fixed in the camera frame, so its image is a fixed region: the
// convex hull of its projected corners (corners behind the camera are pulled in front of it).
cv::Mat PartDetector::Impl::self_filter_mask() const {
  const double f = calib.focal_px(), cx = calib.left.P(0, 2), cy = calib.left.P(1, 2);
  std::vector<cv::Point> corners;
  for (int i = 0; i < 8; ++i) {
    const Vector3d lo = cfg.self_filter_min_camera_m, hi = cfg.self_filter_max_camera_m;
    const Vector3d p((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), std::max(0.01, (i & 4) ? hi.z() : lo.z()));
    corners.emplace_back(cvRound(f * p.x() / p.z() + cx), cvRound(f * p.y() / p.z() + cy));
  }
  std::vector<cv::Point> hull;
  cv::convexHull(corners, hull);
  cv::Mat mask = cv::Mat::zeros(calib.left.image_size, CV_8U);
  cv::fillConvexPoly(mask, hull, cv::Scalar(255));
  return mask;
}

// The disparity band [lo, hi] (full resolution) of the work volume: heights from just below the
// table to above the cut, as a grid of this frame's pixel rays sees them between those planes.
// The full configured band before a table is known.
cv::Vec2i PartDetector::Impl::work_volume_band(const Eigen::Isometry3d& T) const {
  const cv::Vec2i full(full_band.min_disparity, full_band.min_disparity + full_band.num_disparities);
  if (!last_table) return full;
  const TablePlane table(*last_table);
  double lo = 1e9, hi = 0;
  const int w = calib.left.image_size.width, h = calib.left.image_size.height;
  for (int i = 0; i <= 8; ++i)
    for (int j = 0; j <= 8; ++j) {
      Vector3d o, dir;
      pixel_ray(T, (w - 1) * i / 8.0, (h - 1) * j / 8.0, &o, &dir);
      for (const double height : {-kBandBelowTable, cfg.cut_max_m + kBandAboveCut}) {
        const auto q = table.intersect(o, dir, height);
        if (!q) return full;  // a ray that misses the table: keep the whole band
        const double depth = (*q - o).dot(T.linear().col(2));
        lo = std::min(lo, fb() / depth);
        hi = std::max(hi, fb() / depth);
      }
    }
  return {std::max(full[0], static_cast<int>(std::floor(lo)) - kBandMarginPx),
          std::min(full[1], static_cast<int>(std::ceil(hi)) + kBandMarginPx)};
}

// Full-resolution disparity of a region of the left image over a band [lo, hi]. The right crop
// is shifted left by lo, so the matcher searches 0..hi-lo and needs only that much extra width
// (OpenCV leaves the first num_disparities columns of its input without a value).
cv::Mat PartDetector::Impl::region_disparity(const cv::Mat& left_grey, const cv::Mat& right_grey, const cv::Rect& roi,
                                             int lo, int hi) const {
  DisparityConfig c = cfg.disparity;
  c.min_disparity = 0;
  c.num_disparities = round_up_16(hi - std::max(0, lo));
  c.pad_left_border = false;
  const int shift = std::max(0, lo);
  cv::Mat out(roi.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  const int x0 = std::max(shift, roi.x - c.num_disparities);  // the right crop starts at x0 - shift >= 0
  if (x0 >= roi.br().x) return out;                           // every match of this region lies left of the right image
  const cv::Rect left_crop(x0, roi.y, roi.br().x - x0, roi.height);
  const cv::Rect right_crop(x0 - shift, roi.y, left_crop.width, roi.height);
  DisparityMatcher matcher(c);
  cv::Mat d = matcher.compute(left_grey(left_crop), right_grey(right_crop));
  d += static_cast<float>(shift);         // NaN stays NaN
  const int first = std::max(roi.x, x0);  // image column of the first region column computed
  d.colRange(first - x0, d.cols).copyTo(out.colRange(first - roi.x, out.cols));
  return out;
}

PartDetector::PartDetector(const StereoCalibration& calibration, const DetectorConfig& config)
    : impl_(std::make_unique<Impl>(calibration, config)) {}
PartDetector::~PartDetector() = default;
const DetectorConfig& PartDetector::config() const { return impl_->cfg; }
bool PartDetector::expects_to_see(const Eigen::Vector3d& p_base, const Eigen::Isometry3d& T_base_camera,
                                  double radius_m) const {
  return impl_->expects_to_see(p_base, T_base_camera, radius_m);
}

FrameResult PartDetector::detect(const cv::Mat& left_raw, const cv::Mat& right_raw,
                                 const std::optional<Eigen::Isometry3d>& pose) {
  Impl& s = *impl_;
  const DetectorConfig& cfg = s.cfg;
  const Eigen::Isometry3d T = pose.value_or(Eigen::Isometry3d::Identity());
  const auto start = std::chrono::steady_clock::now();
  FrameResult out;
  Stopwatch clock;

  cv::Mat right_rect;
  s.rectifier.rectify(left_raw, right_raw, &out.left_rect, &right_rect);
  const cv::Mat left_grey = grey(out.left_rect), right_grey = grey(right_rect);
  out.times.rectify_ms = clock.lap();

  // Coarse disparity: a reduced image over the work volume's band.
  const int k = cfg.coarse_scale;
  const cv::Vec2i band = s.work_volume_band(T);
  out.disparity_band_px = {band[0], band[1] - band[0]};
  {
    DisparityConfig c = cfg.disparity;
    // The speckle filter's window is an area in full-resolution pixels: at 1/k of the resolution
    // it covers k^2 times less. Unscaled, a far bolt head (10 px across at half size, 2-3 px of
    // disparity above the table) was removed as a speckle.
    c.speckle_window = cfg.disparity.speckle_window / (k * k);
    c.min_disparity = band[0] / k;
    const int needed_span = (band[1] + k - 1) / k - c.min_disparity;
    c.num_disparities = round_up_16(needed_span);
    // Keep the matcher (and its buffers: a new one costs a reallocation) while its band covers
    // the one wanted; replace it when it does not, or when it is far too wide (after the first
    // frame's full band). A new band gets 4 px of room (8 at full resolution) on each side.
    const int need_lo = c.min_disparity, need_hi = c.min_disparity + needed_span;
    const bool covers = s.coarse && s.coarse->config().min_disparity <= need_lo &&
                        s.coarse->config().min_disparity + s.coarse->config().num_disparities >= need_hi &&
                        s.coarse->config().num_disparities <= 2 * needed_span + 32;
    if (!covers) {
      c.min_disparity = std::max(0, need_lo - 4);
      c.num_disparities = round_up_16(need_hi + 4 - c.min_disparity);
      s.coarse.emplace(c);
    }
  }
  cv::Mat small_left = left_grey, small_right = right_grey;
  if (k > 1) {
    cv::resize(left_grey, small_left, cv::Size(), 1.0 / k, 1.0 / k, cv::INTER_AREA);
    cv::resize(right_grey, small_right, cv::Size(), 1.0 / k, 1.0 / k, cv::INTER_AREA);
  }
  const cv::Mat coarse = s.coarse->compute(small_left, small_right);
  out.disparity = coarse * static_cast<double>(k);  // in full-resolution pixels, on the reduced grid
  out.times.disparity_ms = clock.lap();
  std::future<Impl::ColourSearch> colour_search = std::async(std::launch::async, [&left = out.left_rect, &cfg] {
    Impl::ColourSearch c;
    Stopwatch w;
    c.blob = find_colour_blob(left, cfg, &c.colour_half);
    c.ms = w.lap();
    return c;
  });

  // Organized cloud in the base frame: one point per reduced pixel, at the full-resolution pixel
  // it covers the centre of.
  auto full_pixel = [k](int i) { return full_resolution_pixel(k, i); };
  auto& cloud = s.last_cloud;
  cloud.width = static_cast<std::uint32_t>(out.disparity.cols);
  cloud.height = static_cast<std::uint32_t>(out.disparity.rows);
  cloud.is_dense = false;
  cloud.points.resize(static_cast<std::size_t>(cloud.width) * cloud.height);
  const bool colour = out.left_rect.channels() == 3;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const float* drow = out.disparity.ptr<float>(static_cast<int>(r));
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      pcl::PointXYZRGB& p = cloud.points[r * cloud.width + c];
      const float d = drow[c];
      const bool hidden =
          !s.self_mask.empty() && s.self_mask.at<uchar>(static_cast<int>(full_pixel(static_cast<int>(r))),
                                                        static_cast<int>(full_pixel(static_cast<int>(c))));
      if (!(d > 0.0f) || hidden) {
        p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const double u = full_pixel(static_cast<int>(c)), v = full_pixel(static_cast<int>(r));
      const Eigen::Vector3f pb = s.point(T, u, v, d).cast<float>();
      p.x = pb.x();
      p.y = pb.y();
      p.z = pb.z();
      const int ui = std::min(out.left_rect.cols - 1, static_cast<int>(u)),
                vi = std::min(out.left_rect.rows - 1, static_cast<int>(v));
      if (colour) {
        const cv::Vec3b bgr = out.left_rect.at<cv::Vec3b>(vi, ui);
        p.b = bgr[0];
        p.g = bgr[1];
        p.r = bgr[2];
      } else {
        p.r = p.g = p.b = out.left_rect.at<uchar>(vi, ui);
      }
    }
  }
  out.times.cloud_ms = clock.lap();

  const Impl::Images images{&out.left_rect, &right_rect, &left_grey, &right_grey, &colour_search};
  s.analyse(T, pose.has_value(), k, &images, clock, out);
  out.times.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

FrameResult PartDetector::detect_in_cloud(const OrganizedCloud& input, const std::optional<Eigen::Isometry3d>& pose) {
  Impl& s = *impl_;
  if (input.width <= 0 || input.height <= 0 ||
      input.points_base.size() != static_cast<std::size_t>(input.width) * input.height) {
    throw std::invalid_argument("detect_in_cloud: points_base must hold width * height points");
  }
  const auto start = std::chrono::steady_clock::now();
  FrameResult out;
  Stopwatch clock;
  auto& cloud = s.last_cloud;
  cloud.width = static_cast<std::uint32_t>(input.width);
  cloud.height = static_cast<std::uint32_t>(input.height);
  cloud.is_dense = false;
  cloud.points.resize(input.points_base.size());
  for (std::size_t i = 0; i < input.points_base.size(); ++i) {
    const Eigen::Vector3f& p = input.points_base[i];
    cloud.points[i].x = p.x();
    cloud.points[i].y = p.y();
    cloud.points[i].z = p.z();
    cloud.points[i].r = cloud.points[i].g = cloud.points[i].b = 128;
  }
  out.times.cloud_ms = clock.lap();
  s.analyse(pose.value_or(Eigen::Isometry3d::Identity()), pose.has_value(), 1, nullptr, clock, out);
  out.times.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

void PartDetector::Impl::analyse(const Eigen::Isometry3d& T, bool have_pose, int k, const Images* images,
                                 Stopwatch& clock, FrameResult& out) {
  const bool refines = images != nullptr && k > 1;  // the coarse test may be looser: the fine one decides
  if (const auto plane = fit_table(T, have_pose, k)) {
    out.table_plane_base = *plane;
    out.table_found = true;
  }
  out.times.plane_ms = clock.lap();
  ColourSearch colour;
  if (images) {
    colour = images->colour->get();
    clock.lap();  // waiting for it is in neither stage (the frame's wall time has it)
  }
  if (!out.table_found) {
    last_table.reset();
    return;
  }
  last_table = out.table_plane_base;
  const TablePlane table(out.table_plane_base);

  // The colour-marked fixture, first: its pixels are kept out of the clusters.
  const cv::Mat fixture_mask = add_fixture(colour, T, table, images, k, out);
  out.times.colour_ms = colour.ms + clock.lap();

  const pcl::PointCloud<pcl::PointXYZ>::Ptr voxels = height_cut(table, k, fixture_mask, colour.colour_half, out);
  out.times.cut_ms = clock.lap();

  const std::vector<Candidate> bolts = bolt_candidates(voxels, table, refines, out.bolt_tests);
  out.times.clusters_ms = clock.lap();

  // The candidates' regions are matched independently: both cores take a share.
  std::vector<std::optional<Detection>> measured(bolts.size());
  std::vector<BoltTest> why(bolts.size());
  std::vector<std::optional<BoltTest>> failed_over_head(bolts.size());
  std::vector<std::exception_ptr> failures(bolts.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(bolts.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      try {
        measured[i] = bolts[i].head_on_table ? measure_above_head(bolts[i], T, table, *images, &why[i])
                                             : measure_bolt(bolts[i], T, table, images, k, refines, &why[i]);
        if (!measured[i] && bolts[i].head_below && refines) {
          failed_over_head[i] = std::move(why[i]);
          const Candidate head{*bolts[i].head_below, {}, true, std::nullopt};
          measured[i] = measure_above_head(head, T, table, *images, &why[i]);
        }
      } catch (...) {
        failures[i] = std::current_exception();
      }
    }
  });
  for (std::size_t i = 0; i < bolts.size(); ++i) {
    if (failures[i]) std::rethrow_exception(failures[i]);
    if (failed_over_head[i]) out.bolt_tests.push_back(std::move(*failed_over_head[i]));
    if (measured[i]) {
      out.detections.push_back(std::move(*measured[i]));
      why[i].stage = "accepted";
      why[i].reason.clear();
    }
    out.bolt_tests.push_back(std::move(why[i]));
  }
  out.times.refine_ms = clock.lap();

  register_bolts(bolts, table, out);
  out.times.cad_ms = clock.lap();
}

// Table plane: RANSAC on a strided (every 8th full-resolution pixel), voxelized copy, normal
// oriented towards the camera; plenty for a plane that fills most of the view.
std::optional<Eigen::Vector4d> PartDetector::Impl::fit_table(const Eigen::Isometry3d& T, bool have_pose, int k) const {
  const auto& cloud = last_cloud;
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  const std::uint32_t stride = static_cast<std::uint32_t>(std::max(1, 8 / k));
  for (std::uint32_t r = 0; r < cloud.height; r += stride)
    for (std::uint32_t c = 0; c < cloud.width; c += stride) {
      const auto& p = cloud.points[r * cloud.width + c];
      if (std::isfinite(p.x)) xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    }
  const pcl::PointCloud<pcl::PointXYZ>::Ptr sparse = voxelized(xyz, cfg.plane_voxel_m);
  if (sparse->size() < 50) return std::nullopt;
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  if (have_pose) {
    sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    sac.setAxis(Eigen::Vector3f::UnitZ());
    sac.setEpsAngle(cfg.max_table_tilt_deg * M_PI / 180.0);
  } else {
    sac.setModelType(pcl::SACMODEL_PLANE);
  }
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(cfg.plane_threshold_m);
  sac.setMaxIterations(300);
  sac.setInputCloud(sparse);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  sac.segment(inliers, coefficients);
  if (coefficients.values.size() != 4 || inliers.indices.size() <= sparse->size() / 5) return std::nullopt;
  Eigen::Vector4d plane(coefficients.values[0], coefficients.values[1], coefficients.values[2], coefficients.values[3]);
  plane /= plane.head<3>().norm();
  if (plane.head<3>().dot(T.translation()) + plane[3] < 0) plane = -plane;
  return plane;
}

// The points between cut_min and cut_max above the table: all of them into the frame's result
// (mask and cut cloud, for the occupancy octree), and, voxelized, those not of the fixture's
// colour (also of a fixture partly out of view, which has no blob) for the clusters.
pcl::PointCloud<pcl::PointXYZ>::Ptr PartDetector::Impl::height_cut(const TablePlane& table, int k,
                                                                   const cv::Mat& fixture_mask,
                                                                   const cv::Mat& colour_half, FrameResult& out) const {
  const auto& cloud = last_cloud;
  out.height_cut_mask = cv::Mat::zeros(static_cast<int>(cloud.height), static_cast<int>(cloud.width), CV_8U);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cut(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::uint32_t r = 0; r < cloud.height; ++r)
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      const auto& p = cloud.points[r * cloud.width + c];
      if (!std::isfinite(p.x)) continue;
      const double h = table.height(Vector3d(p.x, p.y, p.z));
      if (h < cfg.cut_min_m || h > cfg.cut_max_m) continue;
      out.height_cut_mask.at<uchar>(static_cast<int>(r), static_cast<int>(c)) = 255;
      out.cut_points_base.emplace_back(p.x, p.y, p.z);
      const int u = static_cast<int>(full_resolution_pixel(k, static_cast<int>(c))),
                v = static_cast<int>(full_resolution_pixel(k, static_cast<int>(r)));
      if (!fixture_mask.empty() && fixture_mask.at<uchar>(v, u)) continue;
      if (!colour_half.empty() &&
          colour_half.at<uchar>(std::min(v / 2, colour_half.rows - 1), std::min(u / 2, colour_half.cols - 1)))
        continue;
      cut->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    }
  return voxelized(cut, cfg.voxel_m);
}

// Clusters of the cut cloud, and which of them are bolts (on the coarse cloud); the verdict on
// each one turned down goes to `tests`.
std::vector<PartDetector::Impl::Candidate> PartDetector::Impl::bolt_candidates(
    const pcl::PointCloud<pcl::PointXYZ>::Ptr& voxels, const TablePlane& table, bool refines,
    std::vector<BoltTest>& tests) const {
  std::vector<Candidate> candidates, heads;
  std::vector<std::vector<Vector3d>> all_clusters;
  if (voxels->size() >= static_cast<std::size_t>(cfg.min_cluster_points)) {
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(voxels);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(cfg.cluster_tolerance_m);
    ec.setMinClusterSize(cfg.min_cluster_points);
    ec.setMaxClusterSize(1000000);
    ec.setSearchMethod(tree);
    ec.setInputCloud(voxels);
    std::vector<pcl::PointIndices> clusters;
    ec.extract(clusters);
    for (const auto& cluster : clusters) {
      std::vector<Vector3d> points;
      points.reserve(cluster.indices.size());
      for (int i : cluster.indices) points.push_back(voxels->points[i].getVector3fMap().cast<double>());
      all_clusters.push_back(points);
      const auto top = measure_top_face(points, table, cfg);
      if (top && (refines ? has_bolt_size(*top, cfg, kCoarseSlack) : looks_like_bolt(*top, cfg))) {
        candidates.push_back({*top, std::move(points), false, std::nullopt});
      } else if (top && refines && top->height <= kMaxHeadHeightM && top->extent >= cfg.bolt_min_head_m &&
                 top->extent <= cfg.bolt_max_head_m * kCoarseSlack) {
        heads.push_back({*top, std::move(points), true, std::nullopt});
      } else if (top) {
        std::string reason = bolt_size_failure(*top, cfg, refines ? kCoarseSlack : 1.0);
        if (reason.empty()) reason = "widens below its top (shoulder / top width > bolt_max_shoulder_ratio)";
        tests.push_back(rejection(*top, "coarse", std::move(reason)));
      }
    }
  }
  // A bolt's shank, seen below its head in a tilted view, can come apart as a cluster of its own:
  // a lower candidate standing under a higher one is part of it.
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.top.height > b.top.height; });
  std::vector<Candidate> bolts;
  for (Candidate& c : candidates) {
    bool under_another = false;
    for (const Candidate& kept : bolts) {
      under_another |= (table.coords(c.top.centre) - table.coords(kept.top.centre)).norm() < 0.5 * cfg.bolt_max_head_m;
    }
    if (!under_another)
      bolts.push_back(std::move(c));
    else
      tests.push_back(rejection(c.top, "under_another", "stands under a taller candidate (its shank)"));
  }
  // A head on the table seeds a look above it only where nothing wider stands over it (the foot
  // of a can or a box seen as a cluster of its own has the rest of that part above it).
  const double reach = 0.5 * cfg.bolt_max_head_m;
  const auto under_something_wider = [&](const Candidate& h) {
    const Eigen::Vector2d axis = table.coords(h.top.centre);
    for (const auto& cluster : all_clusters) {
      bool above = false;
      double widest = 0;
      for (const Vector3d& p : cluster) {
        const double r = (table.coords(p) - axis).norm();
        above |= r <= reach && table.height(p) > h.top.height + 0.006;
        widest = std::max(widest, r);
      }
      if (above && widest > reach + 0.003) return true;
    }
    return false;
  };
  const std::size_t standing = bolts.size();
  for (Candidate& h : heads) {
    std::optional<std::size_t> over;  // the nearest standing candidate within a head's width
    double nearest = cfg.bolt_max_head_m;
    for (std::size_t i = 0; i < standing; ++i) {
      const double d = (table.coords(h.top.centre) - table.coords(bolts[i].top.centre)).norm();
      if (d < nearest) {
        nearest = d;
        over = i;
      }
    }
    if (under_something_wider(h)) {
      tests.push_back(rejection(h.top, "under_wider", "the foot of something wider above it"));
    } else if (over) {
      if (!bolts[*over].head_below) bolts[*over].head_below = h.top;
      tests.push_back(rejection(h.top, "under_another",
                                "a head on the table under a standing candidate (looked above if that one fails)"));
    } else {
      bolts.push_back(std::move(h));
    }
  }
  return bolts;
}

void PartDetector::save_last_cloud(const std::string& path) const {
  const auto& cloud = impl_->last_cloud;
  const bool ply = path.size() > 4 && path.substr(path.size() - 4) == ".ply";
  const int rc = ply ? pcl::io::savePLYFileBinary(path, cloud) : pcl::io::savePCDFileBinary(path, cloud);
  if (rc != 0) throw std::runtime_error(path + ": cannot write the cloud");
}

}  // namespace vfix::perception
