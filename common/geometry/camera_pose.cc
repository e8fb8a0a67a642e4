#include "common/geometry/camera_pose.h"

namespace p2a {

CameraPose LookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W,
                  const Eigen::Vector3d& up_W) {
  const Eigen::Vector3d z = (target_W - eye_W).normalized();
  // Image y points down, so it is minus the part of `up` orthogonal to the optical axis.
  const Eigen::Vector3d y = -(up_W - up_W.dot(z) * z).normalized();
  Eigen::Matrix3d rotation;
  rotation << y.cross(z), y, z;
  return CameraPose::FromWorldFromCamera(RigidTransform(rotation, eye_W));
}

}  // namespace p2a
