#include "common/geometry/rigid_transform.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"

namespace p2a {

RigidTransform::RigidTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
    : rotation_(rotation), translation_(translation) {}

RigidTransform::RigidTransform(const Eigen::Quaterniond& rotation,
                               const Eigen::Vector3d& translation)
    : rotation_(rotation.normalized().toRotationMatrix()), translation_(translation) {}

RigidTransform RigidTransform::FromTranslation(const Eigen::Vector3d& translation) {
  return RigidTransform(Eigen::Matrix3d::Identity(), translation);
}

Eigen::Matrix3d RigidTransform::NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

absl::StatusOr<RigidTransform> RigidTransform::FromMatrix(const Eigen::Matrix4d& matrix,
                                                          double tolerance) {
  if (!matrix.allFinite()) {
    return absl::InvalidArgumentError("transform matrix has non-finite entries");
  }
  const Eigen::RowVector4d last_row = matrix.row(3);
  if ((last_row - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-6) {
    return absl::InvalidArgumentError(
        absl::StrFormat("transform matrix last row is [%g %g %g %g], expected [0 0 0 1]",
                        last_row(0), last_row(1), last_row(2), last_row(3)));
  }
  const Eigen::Matrix3d block = matrix.topLeftCorner<3, 3>();
  const Eigen::Matrix3d rotation = NearestRotation(block);
  const double error = (block - rotation).norm();
  if (error > tolerance || block.determinant() <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "transform matrix rotation block is not a rotation (distance %g, determinant %g)", error,
        block.determinant()));
  }
  return RigidTransform(rotation, matrix.topRightCorner<3, 1>());
}

Eigen::Matrix4d RigidTransform::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_;
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

RigidTransform RigidTransform::inverse() const {
  const Eigen::Matrix3d r_t = rotation_.transpose();
  return RigidTransform(r_t, -(r_t * translation_));
}

RigidTransform RigidTransform::operator*(const RigidTransform& X_BC) const {
  return RigidTransform(rotation_ * X_BC.rotation_, rotation_ * X_BC.translation_ + translation_);
}

bool RigidTransform::IsApprox(const RigidTransform& other, double tolerance) const {
  return (rotation_ - other.rotation_).norm() <= tolerance &&
         (translation_ - other.translation_).norm() <= tolerance;
}

double RigidTransform::AngleTo(const RigidTransform& other) const {
  const double cos_angle = ((rotation_.transpose() * other.rotation_).trace() - 1.0) / 2.0;
  return std::acos(std::clamp(cos_angle, -1.0, 1.0));
}

double RigidTransform::DistanceTo(const RigidTransform& other) const {
  return (translation_ - other.translation_).norm();
}

kernels::Pose34f RigidTransform::ToKernel() const {
  kernels::Pose34f pose;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.r[3 * r + c] = static_cast<float>(rotation_(r, c));
    pose.t[r] = static_cast<float>(translation_(r));
  }
  return pose;
}

}  // namespace p2a
