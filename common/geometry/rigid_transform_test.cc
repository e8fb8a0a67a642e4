#include "common/geometry/rigid_transform.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/geometry/camera_pose.h"

namespace p2a {
namespace {

RigidTransform Example() {
  return RigidTransform(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(0.1, -0.4, 1.2));
}

TEST(RigidTransformTest, ComposeAndInverse) {
  const RigidTransform X_AB = Example();
  const RigidTransform X_BC(Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitY())),
                            Eigen::Vector3d(2, 0, -1));
  const Eigen::Vector3d p_C(0.3, 0.2, -0.5);
  EXPECT_TRUE(((X_AB * X_BC) * p_C).isApprox(X_AB * (X_BC * p_C), 1e-12));
  EXPECT_TRUE((X_AB * X_AB.inverse()).IsApprox(RigidTransform(), 1e-12));
  EXPECT_TRUE((X_AB.inverse() * (X_AB * p_C)).isApprox(p_C, 1e-12));
}

TEST(RigidTransformTest, MatrixAndQuaternionRoundTrip) {
  const RigidTransform X = Example();
  absl::StatusOr<RigidTransform> from_matrix = RigidTransform::FromMatrix(X.matrix());
  ASSERT_TRUE(from_matrix.ok()) << from_matrix.status();
  EXPECT_TRUE(from_matrix->IsApprox(X, 1e-12));
  EXPECT_TRUE(RigidTransform(X.quaternion(), X.translation()).IsApprox(X, 1e-12));
  EXPECT_NEAR(X.AngleTo(RigidTransform()), 0.7, 1e-12);
  EXPECT_NEAR(X.DistanceTo(RigidTransform()), X.translation().norm(), 1e-12);
}

TEST(RigidTransformTest, OrthonormalisesSlightlyOffRotations) {
  Eigen::Matrix4d m = Example().matrix();
  m(0, 1) += 4e-4;  // like 7-Scenes' poses
  absl::StatusOr<RigidTransform> X = RigidTransform::FromMatrix(m);
  ASSERT_TRUE(X.ok());
  EXPECT_NEAR((X->rotation().transpose() * X->rotation() - Eigen::Matrix3d::Identity()).norm(), 0,
              1e-12);
  EXPECT_NEAR(X->rotation().determinant(), 1.0, 1e-12);
}

TEST(RigidTransformTest, RejectsNonRigidMatrices) {
  Eigen::Matrix4d scaled = Example().matrix();
  scaled.topLeftCorner<3, 3>() *= 2.0;
  EXPECT_EQ(RigidTransform::FromMatrix(scaled).status().code(), absl::StatusCode::kInvalidArgument);
  Eigen::Matrix4d reflected = Eigen::Matrix4d::Identity();
  reflected(2, 2) = -1;
  EXPECT_FALSE(RigidTransform::FromMatrix(reflected).ok());
  Eigen::Matrix4d bad_row = Eigen::Matrix4d::Identity();
  bad_row(3, 0) = 1;
  EXPECT_NE(RigidTransform::FromMatrix(bad_row).status().message().find("last row"),
            std::string::npos);
  Eigen::Matrix4d nan = Eigen::Matrix4d::Identity();
  nan(0, 3) = std::nan("");
  EXPECT_FALSE(RigidTransform::FromMatrix(nan).ok());
}

TEST(CameraPoseTest, FactoriesAreInverseConventions) {
  const RigidTransform X_WC = Example();
  const CameraPose a = CameraPose::FromWorldFromCamera(X_WC);
  const CameraPose b = CameraPose::FromCameraFromWorld(X_WC.inverse());
  EXPECT_TRUE(a.X_WC().IsApprox(b.X_WC(), 1e-12));
  const Eigen::Vector3d p_C(0.1, 0.2, 2.0);
  EXPECT_TRUE(a.WorldToCamera(a.CameraToWorld(p_C)).isApprox(p_C, 1e-12));
  EXPECT_TRUE(a.position_W().isApprox(X_WC.translation()));
}

TEST(CameraPoseTest, LookAtPointsTheOpticalAxisAtTheTarget) {
  const Eigen::Vector3d eye(0.5, -0.3, 0.6), target(0, 0, 0.05);
  const CameraPose pose = LookAt(eye, target);
  EXPECT_TRUE(pose.forward_W().isApprox((target - eye).normalized(), 1e-12));
  // The target is on the optical axis; the world's up appears as image up (negative y).
  const Eigen::Vector3d target_C = pose.WorldToCamera(target);
  EXPECT_NEAR(target_C.x(), 0, 1e-12);
  EXPECT_NEAR(target_C.y(), 0, 1e-12);
  EXPECT_LT(pose.WorldToCamera(target + Eigen::Vector3d(0, 0, 0.1)).y(), 0);
  EXPECT_NEAR(pose.X_WC().rotation().determinant(), 1.0, 1e-12);
}

}  // namespace
}  // namespace p2a
