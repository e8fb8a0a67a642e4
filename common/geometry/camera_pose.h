// The pose of a camera in the world, X_WC (OpenCV camera axes: x right, y down, z forward).
// It is built only through named factories, so camera-to-world and world-to-camera matrices
// cannot be swapped silently: the most common bug in this field is a type error here.
#pragma once

#include <Eigen/Core>

#include "common/geometry/rigid_transform.h"

namespace p2a {

class CameraPose {
 public:
  CameraPose() = default;  // camera at the world origin
  // From X_WC: maps camera coordinates to world coordinates (a "camera-to-world" matrix).
  static CameraPose FromWorldFromCamera(const RigidTransform& X_WC) { return CameraPose(X_WC); }
  // From X_CW: maps world coordinates to camera coordinates (an "extrinsic" / "world-to-camera").
  static CameraPose FromCameraFromWorld(const RigidTransform& X_CW) {
    return CameraPose(X_CW.inverse());
  }

  const RigidTransform& X_WC() const { return X_WC_; }
  RigidTransform X_CW() const { return X_WC_.inverse(); }

  Eigen::Vector3d CameraToWorld(const Eigen::Vector3d& p_C) const { return X_WC_ * p_C; }
  Eigen::Vector3d WorldToCamera(const Eigen::Vector3d& p_W) const { return X_WC_.inverse() * p_W; }
  Eigen::Vector3d position_W() const { return X_WC_.translation(); }
  // The optical axis (camera +z) in world coordinates.
  Eigen::Vector3d forward_W() const { return X_WC_.rotation().col(2); }

 private:
  explicit CameraPose(const RigidTransform& X_WC) : X_WC_(X_WC) {}
  RigidTransform X_WC_;
};

// A camera at eye_W looking at target_W, its image "up" as close to up_W as the view allows.
// up_W must not be parallel to the viewing direction.
CameraPose LookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W,
                  const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

}  // namespace p2a
