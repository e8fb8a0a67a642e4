#include "proto/api_convert.h"

#include <cmath>

#include "absl/strings/str_format.h"

namespace p2a {

absl::StatusOr<RigidTransform> RigidTransformFromProto(const point2act::v1::RigidTransform& proto,
                                                       std::string_view field) {
  const point2act::v1::Vec3& t = proto.translation();
  const point2act::v1::Quaternion& q = proto.rotation();
  for (double v : {t.x(), t.y(), t.z()}) {
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s.translation: (%g, %g, %g) is not finite", field, t.x(), t.y(), t.z()));
    }
  }
  const double norm = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s.rotation: quaternion (w %g, x %g, y %g, z %g) has norm %g, not 1 (the identity is "
        "w = 1)",
        field, q.w(), q.x(), q.y(), q.z(), norm));
  }
  const Eigen::Quaterniond rotation(q.w() / norm, q.x() / norm, q.y() / norm, q.z() / norm);
  return RigidTransform(rotation, Eigen::Vector3d(t.x(), t.y(), t.z()));
}

point2act::v1::RigidTransform RigidTransformToProto(const RigidTransform& X_AB) {
  point2act::v1::RigidTransform proto;
  proto.mutable_translation()->set_x(X_AB.translation().x());
  proto.mutable_translation()->set_y(X_AB.translation().y());
  proto.mutable_translation()->set_z(X_AB.translation().z());
  const Eigen::Quaterniond q = X_AB.quaternion();
  proto.mutable_rotation()->set_w(q.w());
  proto.mutable_rotation()->set_x(q.x());
  proto.mutable_rotation()->set_y(q.y());
  proto.mutable_rotation()->set_z(q.z());
  return proto;
}

absl::StatusOr<PinholeCamera> CameraFromProto(const point2act::v1::CameraIntrinsics& proto,
                                              std::string_view field) {
  kernels::CameraIntrinsics k;
  k.width = proto.width();
  k.height = proto.height();
  k.fx = static_cast<float>(proto.fx());
  k.fy = static_cast<float>(proto.fy());
  k.cx = static_cast<float>(proto.cx());
  k.cy = static_cast<float>(proto.cy());
  k.k1 = static_cast<float>(proto.k1());
  k.k2 = static_cast<float>(proto.k2());
  k.p1 = static_cast<float>(proto.p1());
  k.p2 = static_cast<float>(proto.p2());
  k.k3 = static_cast<float>(proto.k3());
  absl::StatusOr<PinholeCamera> camera = PinholeCamera::Create(k);
  if (!camera.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: %s", field, camera.status().message()));
  }
  return camera;
}

point2act::v1::CameraIntrinsics CameraToProto(const PinholeCamera& camera) {
  const kernels::CameraIntrinsics& k = camera.intrinsics();
  point2act::v1::CameraIntrinsics proto;
  proto.set_width(k.width);
  proto.set_height(k.height);
  proto.set_fx(k.fx);
  proto.set_fy(k.fy);
  proto.set_cx(k.cx);
  proto.set_cy(k.cy);
  proto.set_k1(k.k1);
  proto.set_k2(k.k2);
  proto.set_p1(k.p1);
  proto.set_p2(k.p2);
  proto.set_k3(k.k3);
  return proto;
}

}  // namespace p2a
