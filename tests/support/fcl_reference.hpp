#pragma once
// FCL as the reference answer for distances to meshes (tests and the benchmark's baseline).

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <memory>

#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::test {

class FclMesh {
 public:
  explicit FclMesh(const constraints::TriangleMesh& mesh) {
    auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Triangle> tris;
    for (const auto& t : mesh.triangles) tris.emplace_back(t[0], t[1], t[2]);
    model->beginModel();
    model->addSubModel(mesh.vertices_m, tris);
    model->endModel();
    mesh_ = std::make_unique<fcl::CollisionObjectd>(model);
    probe_ = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Sphered>(kProbeRadius));
  }

  struct Answer {
    double distance_m;          ///< From the point to the surface (outside only: FCL's value inside is junk).
    Eigen::Vector3d nearest_m;  ///< Nearest point on the mesh.
  };

  Answer distance(const Eigen::Vector3d& p) const {
    probe_->setTranslation(p);
    probe_->computeAABB();
    fcl::DistanceRequestd request;
    request.enable_nearest_points = true;
    fcl::DistanceResultd result;
    fcl::distance(mesh_.get(), probe_.get(), request, result);
    return {result.min_distance + kProbeRadius, result.nearest_points[0]};
  }

 private:
  static constexpr double kProbeRadius = 1e-5;
  std::unique_ptr<fcl::CollisionObjectd> mesh_;
  std::unique_ptr<fcl::CollisionObjectd> probe_;
};

}  // namespace vfix::test
