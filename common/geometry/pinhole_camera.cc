#include "common/geometry/pinhole_camera.h"

#include <cmath>

#include "absl/strings/str_format.h"

namespace p2a {

absl::StatusOr<PinholeCamera> PinholeCamera::Create(const kernels::CameraIntrinsics& k) {
  if (k.width <= 0 || k.height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("camera size must be positive, got width=%d height=%d", k.width, k.height));
  }
  if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) || !std::isfinite(k.fy)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("camera focal lengths must be positive, got fx=%g fy=%g", k.fx, k.fy));
  }
  for (float value : {k.cx, k.cy, k.k1, k.k2, k.p1, k.p2, k.k3}) {
    if (!std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "camera principal point and distortion must be finite, got cx=%g cy=%g k1=%g k2=%g "
          "p1=%g p2=%g k3=%g",
          k.cx, k.cy, k.k1, k.k2, k.p1, k.p2, k.k3));
    }
  }
  return PinholeCamera(k);
}

absl::StatusOr<PinholeCamera> PinholeCamera::Create(int width, int height, double fx, double fy,
                                                    double cx, double cy) {
  kernels::CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = static_cast<float>(fx);
  k.fy = static_cast<float>(fy);
  k.cx = static_cast<float>(cx);
  k.cy = static_cast<float>(cy);
  return Create(k);
}

absl::StatusOr<PinholeCamera> PinholeCamera::FromHorizontalFov(int width, int height,
                                                               double hfov_rad) {
  if (!(hfov_rad > 0 && hfov_rad < M_PI)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("horizontal field of view must lie in (0, pi), got %g", hfov_rad));
  }
  const double f = 0.5 * width / std::tan(0.5 * hfov_rad);
  return Create(width, height, f, f, 0.5 * width - 0.5, 0.5 * height - 0.5);
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d K;
  K << k_.fx, 0, k_.cx, 0, k_.fy, k_.cy, 0, 0, 1;
  return K;
}

std::optional<Eigen::Vector2d> PinholeCamera::Project(const Eigen::Vector3d& p_C) const {
  float u, v;
  if (!kernels::ProjectPoint(
          k_,
          {static_cast<float>(p_C.x()), static_cast<float>(p_C.y()), static_cast<float>(p_C.z())},
          &u, &v)) {
    return std::nullopt;
  }
  return Eigen::Vector2d(u, v);
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& pixel, double depth) const {
  const kernels::Vec3f p = kernels::UnprojectPixel(k_, static_cast<float>(pixel.x()),
                                                   static_cast<float>(pixel.y()), 1.f);
  return Eigen::Vector3d(p.x, p.y, 1.0) * depth;
}

Eigen::Vector3d PinholeCamera::Ray(const Eigen::Vector2d& pixel) const {
  return Unproject(pixel, 1.0).normalized();
}

bool PinholeCamera::Contains(const Eigen::Vector2d& pixel) const {
  // Pixel (0, 0) covers [-0.5, 0.5) in each axis.
  return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < k_.width - 0.5 &&
         pixel.y() < k_.height - 0.5;
}

absl::StatusOr<PinholeCamera> PinholeCamera::Rescaled(int width, int height) const {
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("rescaled size must be positive, got width=%d height=%d", width, height));
  }
  const double sx = static_cast<double>(width) / k_.width;
  const double sy = static_cast<double>(height) / k_.height;
  kernels::CameraIntrinsics k = k_;
  k.width = width;
  k.height = height;
  k.fx = static_cast<float>(k_.fx * sx);
  k.fy = static_cast<float>(k_.fy * sy);
  k.cx = static_cast<float>((k_.cx + 0.5) * sx - 0.5);
  k.cy = static_cast<float>((k_.cy + 0.5) * sy - 0.5);
  return Create(k);
}

Eigen::Vector2d PinholeCamera::ToNormalized(const Eigen::Vector2d& pixel) const {
  return Eigen::Vector2d((pixel.x() + 0.5) / k_.width, (pixel.y() + 0.5) / k_.height);
}

Eigen::Vector2d PinholeCamera::FromNormalized(const Eigen::Vector2d& normalized) const {
  return Eigen::Vector2d(normalized.x() * k_.width - 0.5, normalized.y() * k_.height - 0.5);
}

double PinholeCamera::HorizontalFov() const { return 2.0 * std::atan(0.5 * k_.width / k_.fx); }

}  // namespace p2a
