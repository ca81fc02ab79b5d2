// CAD model registration with PCL (a PCL-heavy translation unit of its own).
#include "vfix/perception/cad_matcher.hpp"

#include <pcl/common/transforms.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/registration/transformation_estimation_lm.h>
#include <pcl/registration/warp_point_rigid_3d.h>
#include <pcl/search/kdtree.h>

#include <random>
#include <stdexcept>

namespace vfix::perception {
namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// Voxelized copy; normals only where features need them (ICP here is point to point).
Cloud::Ptr prepare(const std::vector<Eigen::Vector3f>& points, const CadMatchConfig& c, bool with_normals) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr raw(new pcl::PointCloud<pcl::PointXYZ>);
  raw->reserve(points.size());
  for (const auto& p : points) {
    if (p.allFinite()) raw->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr sparse(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(raw);
  const float leaf = static_cast<float>(c.voxel_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*sparse);
  Cloud::Ptr out(new Cloud);
  pcl::copyPointCloud(*sparse, *out);
  if (!with_normals) return out;
  pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals;
  normals.setNumberOfThreads(2);
  normals.setRadiusSearch(c.normal_radius_m);
  normals.setInputCloud(out);
  normals.compute(*out);
  return out;
}

Features::Ptr features(const Cloud::Ptr& cloud, const CadMatchConfig& c) {
  Features::Ptr f(new Features);
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> fpfh;
  fpfh.setNumberOfThreads(2);
  fpfh.setRadiusSearch(c.feature_radius_m);
  fpfh.setInputCloud(cloud);
  fpfh.setInputNormals(cloud);
  fpfh.compute(*f);
  return f;
}

}  // namespace

std::vector<Eigen::Vector3f> sample_surface(const constraints::TriangleMesh& mesh, double spacing_m) {
  if (!(spacing_m > 0)) throw std::invalid_argument("sample_surface: spacing must be > 0");
  std::vector<double> cumulative;
  double area = 0;
  for (const auto& t : mesh.triangles) {
    const auto& a = mesh.vertices_m[t[0]];
    area += 0.5 * (mesh.vertices_m[t[1]] - a).cross(mesh.vertices_m[t[2]] - a).norm();
    cumulative.push_back(area);
  }
  const auto n = static_cast<std::size_t>(std::ceil(area / (spacing_m * spacing_m)));
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3f> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * area) -
                                            cumulative.begin());
    const auto& t = mesh.triangles[std::min(k, mesh.triangles.size() - 1)];
    double r1 = std::sqrt(u(rng)), r2 = u(rng);
    const Eigen::Vector3d p =
        (1 - r1) * mesh.vertices_m[t[0]] + r1 * (1 - r2) * mesh.vertices_m[t[1]] + r1 * r2 * mesh.vertices_m[t[2]];
    out.push_back(p.cast<float>());
  }
  return out;
}

struct CadMatcher::Impl {
  CadMatchConfig config;
  Cloud::Ptr model;
  Features::Ptr model_features;
};

CadMatcher::CadMatcher(const std::vector<Eigen::Vector3f>& model_points, const CadMatchConfig& config)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->model = prepare(model_points, config, true);
  if (impl_->model->size() < 10)
    throw std::invalid_argument("CadMatcher: the model has fewer than 10 points after voxelizing");
  impl_->model_features = features(impl_->model, config);
}

CadMatcher::~CadMatcher() = default;

std::optional<CadMatch> CadMatcher::match(const std::vector<Eigen::Vector3f>& scene_points,
                                          const std::optional<Eigen::Isometry3d>& guess) const {
  const CadMatchConfig& c = impl_->config;
  const Cloud::Ptr scene = prepare(scene_points, c, !guess.has_value());
  if (scene->size() < 10) return std::nullopt;
  Eigen::Matrix4f initial = Eigen::Matrix4f::Identity();
  if (guess) initial = guess->matrix().cast<float>();
  if (!guess) {
    const Features::Ptr scene_features = features(scene, c);
    pcl::SampleConsensusPrerejective<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> align;
    align.setInputSource(impl_->model);
    align.setSourceFeatures(impl_->model_features);
    align.setInputTarget(scene);
    align.setTargetFeatures(scene_features);
    align.setMaximumIterations(c.ransac_iterations);
    align.setNumberOfSamples(3);
    align.setCorrespondenceRandomness(c.correspondence_randomness);
    align.setSimilarityThreshold(static_cast<float>(c.similarity));
    align.setMaxCorrespondenceDistance(static_cast<float>(2.5 * c.voxel_m));
    align.setInlierFraction(static_cast<float>(c.inlier_fraction));
    Cloud aligned;
    align.align(aligned);
    if (!align.hasConverged()) return std::nullopt;
    initial = align.getFinalTransformation();
  }
  pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal> icp;
  icp.setInputSource(impl_->model);
  icp.setMaxCorrespondenceDistance(c.icp_max_distance_m);
  icp.setMaximumIterations(c.icp_iterations);
  icp.setTransformationEpsilon(1e-10);
  Cloud refined;
  CadMatch m;
  if (guess && c.upright) {
    // In the guess's frame, a warp of x, y and the turn about z only (Levenberg-Marquardt).
    using Estimation = pcl::registration::TransformationEstimationLM<pcl::PointNormal, pcl::PointNormal>;
    auto estimation = std::make_shared<Estimation>();
    estimation->setWarpFunction(
        std::make_shared<pcl::registration::WarpPointRigid3D<pcl::PointNormal, pcl::PointNormal>>());
    icp.setTransformationEstimation(estimation);
    Cloud::Ptr scene_in_guess(new Cloud);
    pcl::transformPointCloudWithNormals(*scene, *scene_in_guess, Eigen::Matrix4f(initial.inverse()));
    icp.setInputTarget(scene_in_guess);
    icp.align(refined);
    m.T_scene_model.matrix() = (initial * icp.getFinalTransformation()).cast<double>();
    pcl::transformPointCloudWithNormals(refined, refined, initial);
  } else {
    icp.setInputTarget(scene);
    icp.align(refined, initial);
    m.T_scene_model.matrix() = icp.getFinalTransformation().cast<double>();
  }
  // getFitnessScore compares squared distances with its argument.
  m.rmse_m = std::sqrt(icp.getFitnessScore(c.icp_max_distance_m * c.icp_max_distance_m));
  pcl::KdTreeFLANN<pcl::PointNormal> tree;
  tree.setInputCloud(scene);
  std::vector<int> index(1);
  std::vector<float> d2(1);
  int inliers = 0;
  const float limit = static_cast<float>(1.5 * c.voxel_m * 1.5 * c.voxel_m);
  for (const auto& p : refined.points) {
    if (tree.nearestKSearch(p, 1, index, d2) == 1 && d2[0] <= limit) ++inliers;
  }
  m.inlier_ratio = refined.empty() ? 0.0 : static_cast<double>(inliers) / static_cast<double>(refined.size());
  return m;
}

}  // namespace vfix::perception
