#include <gtest/gtest.h>

#include "vfix/teleop/mapping.hpp"

namespace vfix::teleop {
namespace {

using Eigen::Vector3d;

// A camera looking straight down from above, image right = base -y, image down = base -x.
Eigen::Matrix3d looking_down() {
  Eigen::Matrix3d R;
  R.col(0) = Vector3d(0, -1, 0);  // optical x (image right)
  R.col(1) = Vector3d(-1, 0, 0);  // optical y (image down)
  R.col(2) = Vector3d(0, 0, -1);  // optical z (forward)
  return R;
}

TEST(Mapping, StartsWhereBothAre) {
  const MasterSlaveMapping m(MappingConfig{}, Vector3d(0.01, 0.0, 0.02), Vector3d(0.5, 0.0, 0.2), looking_down());
  EXPECT_LT((m.tool_position(Vector3d(0.01, 0.0, 0.02)) - Vector3d(0.5, 0.0, 0.2)).norm(), 1e-12);
}

TEST(Mapping, HandleRightMovesTheToolRightInTheImage) {
  const Eigen::Matrix3d R_base_camera = looking_down();
  const MasterSlaveMapping m(MappingConfig{}, Vector3d::Zero(), Vector3d(0.5, 0.0, 0.2), R_base_camera);
  auto in_camera = [&](const Vector3d& d_base) { return Vector3d(R_base_camera.transpose() * d_base); };
  const Vector3d start(0.5, 0.0, 0.2);
  EXPECT_GT(in_camera(m.tool_position(Vector3d(0, 0.01, 0)) - start).x(), 0.019) << "right (x, scaled by 2)";
  EXPECT_LT(in_camera(m.tool_position(Vector3d(0, 0, 0.01)) - start).y(), -0.019) << "up in the image";
  EXPECT_LT(in_camera(m.tool_position(Vector3d(0.01, 0, 0)) - start).z(), -0.019) << "towards the camera";
}

TEST(Mapping, ClutchHoldsTheToolAndReCentresTheMaster) {
  MasterSlaveMapping m(MappingConfig{}, Vector3d::Zero(), Vector3d(0.5, 0.0, 0.2), looking_down());
  const Vector3d before = m.tool_position(Vector3d(0, 0.02, 0));
  m.set_clutch(true, Vector3d(0, 0.02, 0));
  EXPECT_LT((m.tool_position(Vector3d(0, -0.03, 0)) - before).norm(), 1e-12) << "held while clutched";
  m.set_clutch(false, Vector3d(0, -0.03, 0));
  EXPECT_LT((m.tool_position(Vector3d(0, -0.03, 0)) - before).norm(), 1e-12) << "no jump on release";
  const Vector3d after = m.tool_position(Vector3d(0, -0.02, 0));
  EXPECT_NEAR((after - before).norm(), 0.02, 1e-12) << "then moves on from there";
}

TEST(Mapping, KeepsTheToolInItsWorkspaceAndForcesTurnBack) {
  MappingConfig c;
  const MasterSlaveMapping m(c, Vector3d::Zero(), Vector3d(0.5, 0.0, 0.2), looking_down());
  const Vector3d far = m.tool_position(Vector3d(-1.0, 0.0, 0.0));  // far away from the operator: into the scene, 2 m
  EXPECT_NEAR(far.z(), c.workspace_lo_base_m.z(), 1e-12);
  // A base-frame force and a master motion do the same work whichever frame they are written in.
  const Vector3d F_base(1.0, -2.0, 0.5), v_master(0.1, 0.2, -0.3);
  EXPECT_NEAR(m.to_master(F_base).dot(v_master), F_base.dot(m.to_base(v_master)), 1e-12);
  EXPECT_THROW(MasterSlaveMapping(c, Vector3d::Zero(), Vector3d::Zero(), 2.0 * looking_down()), std::invalid_argument);
}

}  // namespace
}  // namespace vfix::teleop
