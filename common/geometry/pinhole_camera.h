// A pinhole camera with optional Brown-Conrady distortion: projection, unprojection, rescaling and
// the normalised [0, 1] image coordinates used on the wire. Numerics live in
// common/kernels/camera_model.h, shared with CUDA code.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/kernels/camera_model.h"

namespace p2a {

class PinholeCamera {
 public:
  PinholeCamera() = default;
  // Checks the numbers (positive size and focal lengths, finite values) and names what is wrong.
  static absl::StatusOr<PinholeCamera> Create(const kernels::CameraIntrinsics& intrinsics);
  static absl::StatusOr<PinholeCamera> Create(int width, int height, double fx, double fy,
                                              double cx, double cy);
  // A centred, undistorted camera with the given horizontal field of view (radians).
  static absl::StatusOr<PinholeCamera> FromHorizontalFov(int width, int height, double hfov_rad);

  int width() const { return k_.width; }
  int height() const { return k_.height; }
  double fx() const { return k_.fx; }
  double fy() const { return k_.fy; }
  double cx() const { return k_.cx; }
  double cy() const { return k_.cy; }
  const kernels::CameraIntrinsics& intrinsics() const { return k_; }
  Eigen::Matrix3d K() const;

  // Pixel of a camera-frame point, or nullopt behind the camera. The pixel may lie outside the
  // image: check with Contains().
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C) const;
  // Camera-frame point at `pixel` whose z equals depth.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth) const;
  // Unit ray direction through a pixel, in camera coordinates.
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const;
  bool Contains(const Eigen::Vector2d& pixel) const;

  // The same optics for an image resized to width x height (pixel areas scale, centres stay).
  absl::StatusOr<PinholeCamera> Rescaled(int width, int height) const;

  // Wire coordinates: (0, 0) is the top-left corner of the image and (1, 1) the bottom-right.
  Eigen::Vector2d ToNormalized(const Eigen::Vector2d& pixel) const;
  Eigen::Vector2d FromNormalized(const Eigen::Vector2d& normalized) const;

  // Horizontal field of view (radians) of the undistorted model.
  double HorizontalFov() const;

 private:
  explicit PinholeCamera(const kernels::CameraIntrinsics& k) : k_(k) {}
  kernels::CameraIntrinsics k_;
};

}  // namespace p2a
