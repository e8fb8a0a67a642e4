// A rigid transform X_AB, the pose of frame B in frame A (p_A = X_AB * p_B), with the operations
// every part of the system needs. Name variables X_AB so that X_AB * X_BC = X_AC reads right.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "absl/status/statusor.h"
#include "common/kernels/hd.h"

namespace p2a {

class RigidTransform {
 public:
  RigidTransform() = default;  // identity
  // rotation must be a proper rotation; use Orthonormalized() or FromMatrix() for data from files.
  RigidTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);
  RigidTransform(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);
  static RigidTransform FromTranslation(const Eigen::Vector3d& translation);

  // A homogeneous 4x4 whose rotation block is within `tolerance` (Frobenius) of a rotation: it is
  // re-orthonormalised. Anything else (scale, shear, reflection, a bad last row) is an error.
  static absl::StatusOr<RigidTransform> FromMatrix(const Eigen::Matrix4d& matrix,
                                                   double tolerance = 1e-2);

  // The rotation nearest to m in the Frobenius norm (SVD), with determinant +1.
  static Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  Eigen::Quaterniond quaternion() const { return Eigen::Quaterniond(rotation_).normalized(); }
  Eigen::Matrix4d matrix() const;

  RigidTransform inverse() const;
  RigidTransform operator*(const RigidTransform& X_BC) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& p_B) const {
    return rotation_ * p_B + translation_;
  }

  bool IsApprox(const RigidTransform& other, double tolerance = 1e-9) const;
  // Rotation angle (radians) and translation distance (metres) between two transforms.
  double AngleTo(const RigidTransform& other) const;
  double DistanceTo(const RigidTransform& other) const;

  // Single-precision form for kernels.
  kernels::Pose34f ToKernel() const;

 private:
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_ = Eigen::Vector3d::Zero();
};

}  // namespace p2a
